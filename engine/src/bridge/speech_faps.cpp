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
    return true;
}

namespace {

constexpr double kBlinkCloseS = 0.08, kBlinkHoldS = 0.04, kBlinkOpenS = 0.16;

}  // namespace

Liveliness Liveliness::make(double durationS, const LivelinessOptions& o) {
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

void Liveliness::applyHead(double t, FapFrame& f) const {
    if (!options_.headMotion) return;
    // Slow, small and aperiodic: three incommensurate sinusoids per axis; amplitudes in AU
    // (1e-5 rad): pitch ~1.1 deg, yaw ~1.4 deg, roll ~0.5 deg at most.
    static constexpr double freq[3] = {0.13, 0.29, 0.47};
    static constexpr double amp[3][3] = {{700, 400, 250}, {900, 500, 300}, {300, 200, 100}};
    for (int axis = 0; axis < 3; ++axis) {
        double v = 0;
        for (int k = 0; k < 3; ++k)
            v += amp[axis][k] * std::sin(2.0 * M_PI * freq[k] * t + phases_[size_t(3 * axis + k)]);
        f[48 + axis] += static_cast<float>(v);
    }
}

void Liveliness::apply(double t, FapFrame& f) const {
    if (const double closed = blinkClosure(t); closed > 0.0) {
        // close_t_*_eyelid: 1024 IRISD brings the upper lid down over the iris; the lower lid
        // rises a little (close_b_*_eyelid).
        f[19] += static_cast<float>(1024.0 * closed);
        f[20] += static_cast<float>(1024.0 * closed);
        f[21] += static_cast<float>(120.0 * closed);
        f[22] += static_cast<float>(120.0 * closed);
    }
    applyHead(t, f);
}

namespace {
// The lip and jaw FAPs of one instant: the articulation on this face, with the labiodental contact.
Result<FapFrame> lipFaps(const Face& face, const DeformRig& rig, const ArticulatoryState& s) {
    auto lips = articulationToFaps(face, rig, s);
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
        drive->applyLips(trajectory.evaluate(timeS), f);
        // The tongue rides on the jaw that jawOpen moves: its FAPs are solved with the weights set.
        addTongueFaps(face, rig, tongueAt(trajectory, timeS), f);
        if (liveliness) {
            drive->applyBlink(float(liveliness->blinkClosure(timeS)), f);
            liveliness->applyHead(timeS, f);
        }
        return f;
    }
    auto faps = lipFaps(face, rig, trajectory.evaluate(timeS));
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
