// Speech on a face: liveliness (blinks, head motion), the lip, jaw and tongue FAPs of each
// instant, and the per-frame tracks (speech_faps.h).
#include "labbra/bridge/speech_faps.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "labbra/bridge/articulation_faps.h"
#include "util/options.h"
#include "util/random.h"

namespace labbra {

bool LivelinessOptions::isValid(std::string* why) const {
    if (!(meanBlinkIntervalS >= 1.0 && meanBlinkIntervalS <= 60.0))
        return invalid(why, "meanBlinkIntervalS must be in [1, 60] s");
    if (!(viewerDistanceMm >= 200.0 && viewerDistanceMm <= 1e5))
        return invalid(why, "viewerDistanceMm must be in [200, 100000] mm");
    if (!(browRaiseEns >= 0.0 && browRaiseEns <= 400.0)) return invalid(why, "browRaiseEns must be in [0, 400] ENS");
    return true;
}

namespace {

constexpr double kBlinkCloseS = 0.08, kBlinkHoldS = 0.04, kBlinkOpenS = 0.16;
constexpr double kDegree = M_PI / 180.0;
constexpr double kAuPerRadian = 1e5;  // FAPU AU: 1e-5 rad

// The main sequence of saccades (Carpenter 1988): a saccade of A degrees lasts about
// 21 + 2.2 A ms.
double saccadeDurationS(double amplitudeRad) { return 0.021 + 0.0022 * (amplitudeRad / kDegree); }

// Minimum jerk from 0 to 1 over [0, 1]: a bell-shaped velocity, as a saccade's.
double minimumJerk(double s) {
    s = std::clamp(s, 0.0, 1.0);
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}

// Raised-cosine step from 0 (at or before 0) to 1 (at or after 1).
double smoothStep(double s) { return s <= 0.0 ? 0.0 : s >= 1.0 ? 1.0 : 0.5 - 0.5 * std::cos(M_PI * s); }

struct Span {
    double fromS = 0, toS = 0;
};

// The phrases of an alignment: runs of speech between pauses of 0.2 s or more (a pause phone, a
// gap between phones, or the utterance's edges).
std::vector<Span> phrasesOf(const Alignment& speech) {
    std::vector<Span> phrases;
    constexpr double kPauseS = 0.2;
    for (const PhoneSegment& p : speech.phones) {
        const auto phone = canonicalPhone(p.phone);
        if (!phone || phone->info->phoneClass == PhoneClass::Pause) continue;
        if (phrases.empty() || p.startS - phrases.back().toS >= kPauseS)
            phrases.push_back({p.startS, p.endS});
        else
            phrases.back().toS = std::max(phrases.back().toS, p.endS);
    }
    return phrases;
}

// The gaze's fixations: at the viewer's face most of the time, looking away at the start of a
// phrase and back before its end. Speakers look away as a phrase begins and back at the listener
// toward its end (Kendon 1967); over a face at conversational distance the eyes move between
// the listener's eyes and mouth (a few degrees). Amplitudes of natural saccades are mostly under
// 15 degrees (Bahill, Adler & Stark 1975); after a saccade, another comes no sooner than about
// 0.15 s.
std::vector<Liveliness::Saccade> planGaze(double durationS, double viewerDistanceMm, const std::vector<Span>& phrases,
                                          Random& r) {
    // Aversions: [start, end) with their direction.
    struct Aversion {
        double fromS, toS;
        Liveliness::Gaze at;
    };
    std::vector<double> starts;
    for (const Span& p : phrases)
        if (p.toS - p.fromS >= 0.8 && r.uniform() < 0.6) starts.push_back(std::max(0.0, p.fromS - 0.15));
    // Stretches of more than 4 s without one get one of their own (a speaker does not stare).
    for (size_t k = 0; k <= starts.size(); ++k) {
        const double from = k == 0 ? 0.0 : starts[k - 1], to = k == starts.size() ? durationS : starts[k];
        if (to - from > 4.0) {
            // 2 to 4 s in, and at least 1.6 s before the next: room for its hold (0.35 s or more)
            // and a second at the viewer after it.
            const double at =
                from + 2.0 + std::min({to - from - 3.6, 2.0, 1.5 * -std::log(std::max(1e-9, r.uniform()))});
            starts.insert(starts.begin() + std::ptrdiff_t(k), at);
        }
    }
    std::vector<Aversion> aversions;
    for (size_t k = 0; k < starts.size(); ++k) {
        // The next aversion, or the end: the eyes are back at the viewer a second before either.
        const double next = k + 1 < starts.size() ? starts[k + 1] : durationS;
        double hold = std::min(1.2, 0.35 + 0.35 * -std::log(std::max(1e-9, r.uniform())));
        // Back at the viewer at least a second before the next aversion, and before the phrase's
        // last half second.
        hold = std::min(hold, next - starts[k] - 1.0);
        for (const Span& p : phrases)
            if (starts[k] >= p.fromS - 0.2 && starts[k] < p.toS) hold = std::min(hold, p.toS - 0.5 - starts[k]);
        if (hold < 0.25) continue;
        // 5 to 13 degrees, mostly to a side and a little down, sometimes down, seldom up.
        const double amplitude = (5.0 + 8.0 * r.uniform()) * kDegree;
        const double u = r.uniform(), side = r.uniform() < 0.5 ? -1.0 : 1.0;
        const double angle = u < 0.65  ? r.uniform(-10.0, 25.0) * kDegree
                             : u < 0.9 ? r.uniform(50.0, 80.0) * kDegree
                                       : r.uniform(-60.0, -30.0) * kDegree;
        aversions.push_back(
            {starts[k], starts[k] + hold, {side * amplitude * std::cos(angle), amplitude * std::sin(angle)}});
    }
    // The viewer's face: from 1 m its eyes are 1.8 degrees either side, its mouth 3.5 below;
    // nearer, wider.
    const double near = 1000.0 / viewerDistanceMm;
    const std::array<Liveliness::Gaze, 3> onFace = {
        {{-1.8 * kDegree * near, 0.0}, {1.8 * kDegree * near, 0.0}, {0.0, 3.5 * kDegree * near}}};
    std::vector<Liveliness::Saccade> saccades;
    Liveliness::Gaze at{};
    double ready = 0.0;  // when the last saccade has ended, and the refractory time after it
    auto shift = [&](double startS, Liveliness::Gaze to) {
        if (startS < ready || startS >= durationS) return;
        const double amplitude = std::hypot(to.yaw - at.yaw, to.pitch - at.pitch);
        const double d = saccadeDurationS(amplitude);
        saccades.push_back({startS, d, to});
        at = to;
        ready = startS + d + 0.15;
    };
    // Fixations on the viewer's face, from `fromS` until `toS`, 0.5 s or more each.
    auto onViewer = [&](double fromS, double toS) {
        for (double t = fromS; t < toS;) {
            const double u = r.uniform();
            shift(t, onFace[u < 0.4 ? 0 : u < 0.8 ? 1 : 2]);
            t += 0.5 + 0.8 * -std::log(std::max(1e-9, r.uniform()));
        }
    };
    double t = 0.3;
    for (const Aversion& a : aversions) {
        onViewer(t, a.fromS - 0.5);
        shift(a.fromS, a.at);
        // Back to one of the viewer's eyes.
        shift(a.toS, onFace[r.uniform() < 0.5 ? 0 : 1]);
        t = a.toS + 0.6;
    }
    onViewer(t, durationS);
    return saccades;
}

// Brow raises on stressed syllables: a speaker's brows mark prominence, raised on some accented
// words and not others (Krahmer & Swerts 2004, in Italian and Dutch); a raise begins before the
// accented syllable and peaks at it (Kim, Cvejic & Davis 2014). One in two phrases raises them on
// its first stressed vowel, one stressed vowel in five elsewhere, never twice within 1.2 s.
std::vector<Liveliness::BrowRaise> planBrows(const Alignment& speech, const std::vector<Span>& phrases, Random& r) {
    std::vector<Liveliness::BrowRaise> raises;
    double last = -1e9;
    size_t phrase = 0;
    bool firstInPhrase = true;
    for (const PhoneSegment& p : speech.phones) {
        const auto phone = canonicalPhone(p.phone);
        if (!phone || !phone->info->stressed) continue;
        while (phrase + 1 < phrases.size() && p.startS >= phrases[phrase + 1].fromS) ++phrase, firstInPhrase = true;
        const double chance = firstInPhrase ? 0.5 : 0.2;
        firstInPhrase = false;
        const double u = r.uniform(), amount = r.uniform(0.7, 1.3);
        const double peak = p.startS + 0.05;
        if (u < chance && peak - last >= 1.2) {
            raises.push_back({peak, amount});
            last = peak;
        }
    }
    return raises;
}

constexpr double kBrowRiseS = 0.25, kBrowHoldS = 0.1, kBrowFallS = 0.4;

}  // namespace

Liveliness Liveliness::make(double durationS, const LivelinessOptions& o, const Alignment* speech) {
    Liveliness l;
    l.options_ = o;
    Random r{0x6C61627261ull ^ (uint64_t(o.seed) << 20)};
    // Intervals: a refractory second plus an exponential tail (spontaneous blinking), capped.
    for (double t = 0.4 + r.uniform() * 1.5; t < durationS;) {
        l.blinks_.push_back(t);
        const double u = std::max(1e-9, r.uniform());
        t += std::min(10.0, 1.0 + (o.meanBlinkIntervalS - 1.0) * -std::log(u)) + kBlinkCloseS + kBlinkHoldS +
             kBlinkOpenS;
    }
    for (double& p : l.phases_) p = 2.0 * M_PI * r.uniform();
    // The gaze and the brows draw from streams of their own: the blinks and the head stay as they
    // were without them.
    const std::vector<Span> phrases = speech ? phrasesOf(*speech) : std::vector<Span>{};
    if (o.gaze) {
        Random g{0x67617A65ull ^ (uint64_t(o.seed) << 24)};
        l.saccades_ = planGaze(durationS, o.viewerDistanceMm, phrases, g);
    }
    if (o.brows && speech) {
        Random b{0x62726F77ull ^ (uint64_t(o.seed) << 28)};
        l.browRaises_ = planBrows(*speech, phrases, b);
    }
    return l;
}

double Liveliness::blinkClosure(double t) const {
    if (!options_.blinks) return 0.0;
    auto it = std::upper_bound(blinks_.begin(), blinks_.end(), t);
    if (it == blinks_.begin()) return 0.0;
    const double s = t - *(it - 1);
    // 0 open .. 1 closed, smooth in and out.
    if (s < kBlinkCloseS) return 0.5 - 0.5 * std::cos(M_PI * s / kBlinkCloseS);
    if (s < kBlinkCloseS + kBlinkHoldS) return 1.0;
    if (s < kBlinkCloseS + kBlinkHoldS + kBlinkOpenS)
        return 0.5 + 0.5 * std::cos(M_PI * (s - kBlinkCloseS - kBlinkHoldS) / kBlinkOpenS);
    return 0.0;
}

std::array<double, 3> Liveliness::headAu(double t) const {
    // Slow, small and aperiodic: three incommensurate sinusoids per axis; amplitudes in AU
    // (1e-5 rad): pitch ~1.1 deg, yaw ~1.4 deg, roll ~0.5 deg at most.
    static constexpr double freq[3] = {0.13, 0.29, 0.47};
    static constexpr double amp[3][3] = {{700, 400, 250}, {900, 500, 300}, {300, 200, 100}};
    std::array<double, 3> au{};
    if (!options_.headMotion) return au;
    for (int axis = 0; axis < 3; ++axis)
        for (int k = 0; k < 3; ++k)
            au[size_t(axis)] += amp[axis][k] * std::sin(2.0 * M_PI * freq[k] * t + phases_[size_t(3 * axis + k)]);
    return au;
}

void Liveliness::applyHead(double t, FapFrame& f) const {
    if (!options_.headMotion) return;
    const std::array<double, 3> au = headAu(t);
    for (int axis = 0; axis < 3; ++axis) f[48 + axis] += static_cast<float>(au[size_t(axis)]);
}

Liveliness::Gaze Liveliness::eyeInHead(double t) const {
    const Gaze gaze = gazeAt(t);
    const std::array<double, 3> head = headAu(t);
    return {gaze.yaw - head[1] / kAuPerRadian, gaze.pitch - head[0] / kAuPerRadian};
}

Liveliness::Gaze Liveliness::gazeAt(double t) const {
    auto it = std::upper_bound(saccades_.begin(), saccades_.end(), t,
                               [](double time, const Saccade& s) { return time < s.startS; });
    if (it == saccades_.begin()) return {};
    const Saccade& s = *(it - 1);
    const Gaze from = it - 1 == saccades_.begin() ? Gaze{} : (it - 2)->to;
    const double k = minimumJerk((t - s.startS) / s.durationS);
    return {from.yaw + k * (s.to.yaw - from.yaw), from.pitch + k * (s.to.pitch - from.pitch)};
}

double Liveliness::browRaise(double t) const {
    double raise = 0;
    for (const BrowRaise& b : browRaises_) {
        const double s = t - b.peakS;
        if (s < -kBrowRiseS || s > kBrowHoldS + kBrowFallS) continue;
        const double shape =
            s < 0 ? smoothStep((s + kBrowRiseS) / kBrowRiseS) : 1.0 - smoothStep((s - kBrowHoldS) / kBrowFallS);
        raise = std::max(raise, b.amount * shape);
    }
    return raise;
}

void Liveliness::applyGazeAndBrows(double t, FapFrame& f) const {
    if (options_.gaze) {
        // The eyes hold their target while the head turns (the vestibulo-ocular reflex): in the
        // head's frame they turn by the gaze less the head's own rotation. They converge on the
        // viewer: each turns toward the nose by atan(half the interpupillary distance, 63 mm on
        // adults, over the viewer's distance).
        const Gaze eye = eyeInHead(t);
        const double vergence = std::atan(31.5 / options_.viewerDistanceMm);
        const double yaw = eye.yaw, pitch = eye.pitch;
        f[23] += static_cast<float>((yaw - vergence) * kAuPerRadian);  // the left eye turns right
        f[24] += static_cast<float>((yaw + vergence) * kAuPerRadian);
        f[25] += static_cast<float>(pitch * kAuPerRadian);
        f[26] += static_cast<float>(pitch * kAuPerRadian);
    }
    if (const double raise = browRaise(t); raise > 0.0) {
        // Inner and outer brows together (AU 1+2), the outer end a little less. The three points
        // go up alike: unequal amounts make the brow's line wave between the points' zones.
        const double ens = raise * options_.browRaiseEns;
        f[31] += static_cast<float>(ens), f[32] += static_cast<float>(ens);
        f[33] += static_cast<float>(ens), f[34] += static_cast<float>(ens);
        f[35] += static_cast<float>(0.85 * ens), f[36] += static_cast<float>(0.85 * ens);
    }
}

void Liveliness::apply(double t, FapFrame& f) const {
    // The upper lids follow the eyes down (lid-eye coordination: the lid's margin keeps its
    // place on the cornea): the margin moves by the eyeball's radius times the sine of the pitch,
    // about the iris diameter (1024 IRISD) per radian. Not up: close_t_*_eyelid below 0 is outside
    // what the rig's lid contact is fitted for (0 to 1024), and would draw the lid into the eye.
    // A blink closes them from wherever they are.
    double follow = 0.0;
    if (options_.gaze) {
        const double pitch = eyeInHead(t).pitch;
        follow = pitch > 0.0 ? 1024.0 * std::sin(pitch) : 0.0;
    }
    const double closed = blinkClosure(t);
    if (closed > 0.0 || follow != 0.0) {
        // close_t_*_eyelid: 1024 IRISD brings the upper lid down over the iris; the lower lid
        // rises a little (close_b_*_eyelid).
        const double upper = follow * (1.0 - closed) + 1024.0 * closed;
        f[19] += static_cast<float>(upper);
        f[20] += static_cast<float>(upper);
        f[21] += static_cast<float>(120.0 * closed);
        f[22] += static_cast<float>(120.0 * closed);
    }
    applyGazeAndBrows(t, f);
    applyHead(t, f);
}

namespace {
// The lip and jaw FAPs of one instant: the articulation on this face, with the consonant's own
// jaw and the labiodental contact.
Result<FapFrame> lipFaps(const Face& face, const DeformRig& rig, const ArticulatoryState& s, const JawTarget& jaw) {
    auto lips = articulationToFaps(face, rig, s, {}, jaw);
    if (!lips) return lips;
    return withLabiodentalContact(face, rig, *lips, labiodentalWeight(s));
}

// Where the deformer puts one vertex for these FAPs (the CPU reference on that vertex alone).
// `positions` is scratch space, at least vertex + 1 long; only its element `vertex` is written.
Vec3 deformedVertex(const DeformRig& rig, const FapFrame& faps, uint32_t vertex, std::span<Vec3> positions) {
    deformPositions(rig, makeFrameData(rig, faps), positions, vertex, vertex + 1);
    return positions[vertex];
}

// The tongue's FAPs (43-47 exist on the face; the lip data says nothing of them) for the lips'
// and jaw's FAPs of the same instant. The jaw carries the tongue, so how far the tip must rise to
// reach the alveolar ridge depends on how open the jaw is: the tip (feature point 6.1) is placed
// by solving FAPs 44 (raise) and 45 (thrust) on this face's rig. The deformation is affine in
// them for a fixed jaw (translation, then the jaw's rotation), so two probes give it exactly.
void addTongueFaps(const Face& face, const DeformRig& rig, const TongueState& tongue, FapFrame& faps) {
    const FeaturePointId tipId{6, 1}, incisorId{9, 10};
    if (!face.hasFeaturePoint(tipId) || !face.hasFeaturePoint(incisorId)) return;
    if (!rig.fapDriven[43] || !rig.fapDriven[44]) return;  // FAPs 44 and 45
    const auto tip = static_cast<uint32_t>(face.description.featurePointVertex[size_t(tipId.denseIndex())]);
    // The alveolar ridge behind the upper incisors: about 0.42 MNS above the incisal edge (crown
    // and gum) and 0.28 MNS behind it, 9 and 6 mm on an adult.
    const float mns = face.fapu.unitSize(FapUnit::MNS) * 1024.f;
    const Vec3 incisor = face.featurePoint(incisorId);
    const float ridgeY = incisor.y + 0.42f * mns, ridgeZ = incisor.z - 0.28f * mns;

    faps[44] = faps[45] = 0.f;
    // The body toward the palate first (at most 0.3 MNS, 6 mm on an adult): where its zone reaches
    // the tip, the tip's own FAPs below make up for it.
    if (rig.fapDriven[45]) faps[46] = tongue.bodyRaise * 0.3f * 1024.f;
    std::vector<Vec3> scratch(size_t(tip) + 1);
    const Vec3 base = deformedVertex(rig, faps, tip, scratch);
    constexpr float kProbe = 100.f;
    FapFrame probe = faps;
    probe[44] = kProbe;
    const Vec3 perRaise = (deformedVertex(rig, probe, tip, scratch) - base) / kProbe;
    probe = faps;
    probe[45] = kProbe;
    const Vec3 perThrust = (deformedVertex(rig, probe, tip, scratch) - base) / kProbe;
    const float wantY = tongue.tipRaise * (ridgeY - base.y);
    const float wantZ = tongue.tipBack * (ridgeZ - base.z);
    const float det = perRaise.y * perThrust.z - perThrust.y * perRaise.z;
    if (std::fabs(det) < 1e-12f) return;
    faps[44] = (wantY * perThrust.z - perThrust.y * wantZ) / det;
    faps[45] = (perRaise.y * wantZ - wantY * perRaise.z) / det;
}
}  // namespace

Result<FapFrame> speechFapsAt(const Face& face, const DeformRig& rig, const ArticulatoryTrajectory& trajectory,
                              const Liveliness* liveliness, double timeS, const BlendshapeDrive* drive) {
    if (drive) {
        FapFrame f;
        drive->applyLips(trajectory.evaluate(timeS), f, jawAt(trajectory, timeS));
        // The tongue rides on the jaw that jawOpen moves: its FAPs are solved with the weights set.
        addTongueFaps(face, rig, tongueAt(trajectory, timeS), f);
        if (liveliness) {
            drive->applyBlink(float(liveliness->blinkClosure(timeS)), f);
            liveliness->applyHead(timeS, f);
            // The eyes turn by their FAPs, the lids and skin that follow them and the brows by
            // the head's own eyeLook* and brow* targets where it has them.
            // (Still eyes and brows leave those targets at 0: no solve to run.)
            if (liveliness->movesEyesOrBrows()) {
                liveliness->applyGazeAndBrows(timeS, f);
                const FapFrame faps = f;
                drive->applyEyesAndBrows(rig, faps, f);
            }
        }
        return f;
    }
    auto faps = lipFaps(face, rig, trajectory.evaluate(timeS), jawAt(trajectory, timeS));
    if (!faps) return faps.error();
    addTongueFaps(face, rig, tongueAt(trajectory, timeS), faps.value());
    if (liveliness) liveliness->apply(timeS, faps.value());
    return faps;
}

Result<SpeechFrames> speechFrames(const Face& face, const DeformRig& rig, const ArticulatoryTrajectory& trajectory,
                                  const Liveliness* liveliness, double fps, double durationS,
                                  const BlendshapeDrive* drive) {
    if (!(fps > 0 && fps <= 1000)) return makeError("fps must be in (0, 1000]");
    SpeechFrames out;
    out.fps = fps;
    const int count = static_cast<int>(std::ceil(durationS * fps - 1e-9));
    out.faps.reserve(size_t(std::max(0, count)));
    for (int i = 0; i < count; ++i) {
        const double t = double(i) / fps;
        auto faps = speechFapsAt(face, rig, trajectory, liveliness, t, drive);
        if (!faps) return makeError("frame " + std::to_string(i) + ": " + faps.error().message);
        out.faps.push_back(faps.value());
        out.articulation.push_back(trajectory.evaluate(t));
    }
    return out;
}

std::string tracksCsv(const ArticulatoryTrajectory& trajectory, const SpeechFrames& frames) {
    std::string out =
        "# labbra articulation tracks: millimetres relative to the lips at rest (docs/speech.md)\n"
        "time_s,frame,phone,LH,LW,UP,LP,UL,LL,JAW\n";
    char line[256];
    for (size_t i = 0; i < frames.articulation.size(); ++i) {
        const double t = double(i) / frames.fps;
        const ArticulatoryState& s = frames.articulation[i];
        std::snprintf(line, sizeof line, "%.4f,%zu,%s,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f\n", t, i,
                      std::string(trajectory.phoneAt(t)).c_str(), s[Articulator::LH], s[Articulator::LW],
                      s[Articulator::UP], s[Articulator::LP], s[Articulator::UL], s[Articulator::LL],
                      s[Articulator::JAW]);
        out += line;
    }
    return out;
}

}  // namespace labbra
