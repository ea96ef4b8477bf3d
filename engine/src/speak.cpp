// `labbra say`: speech timing -> coarticulation -> FAPs -> video with the voice (speak.h).
#include "labbra/speak.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "atomic_file.h"
#include "image_draw.h"
#include "labbra/fap_stream.h"
#include "random.h"

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wcast-qual"
#pragma GCC diagnostic ignored "-Wdouble-promotion"
#endif
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace labbra {

namespace fs = std::filesystem;

bool LivelinessOptions::isValid(std::string* why) const {
    if (!(meanBlinkIntervalS >= 1.0 && meanBlinkIntervalS <= 60.0)) {
        if (why) *why = "meanBlinkIntervalS must be in [1, 60] s";
        return false;
    }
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

void Liveliness::apply(double t, FapFrame& f) const {
    if (options_.blinks) {
        auto it = std::upper_bound(blinks_.begin(), blinks_.end(), t);
        if (it != blinks_.begin()) {
            const double s = t - *(it - 1);
            double closed = 0.0;  // 0 open .. 1 closed, smooth in and out
            if (s < kBlinkCloseS)
                closed = 0.5 - 0.5 * std::cos(M_PI * s / kBlinkCloseS);
            else if (s < kBlinkCloseS + kBlinkHoldS)
                closed = 1.0;
            else if (s < kBlinkCloseS + kBlinkHoldS + kBlinkOpenS)
                closed = 0.5 + 0.5 * std::cos(M_PI * (s - kBlinkCloseS - kBlinkHoldS) / kBlinkOpenS);
            // close_t_*_eyelid: 1024 IRISD brings the upper lid down over the iris; the lower lid
            // rises a little (close_b_*_eyelid).
            f[19] += static_cast<float>(1024.0 * closed);
            f[20] += static_cast<float>(1024.0 * closed);
            f[21] += static_cast<float>(120.0 * closed);
            f[22] += static_cast<float>(120.0 * closed);
        }
    }
    if (options_.headMotion) {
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
    // The body toward the palate: at most 0.3 MNS (6 mm on an adult).
    if (rig.fapDriven[45]) faps[46] = tongue.bodyRaise * 0.3f * 1024.f;
}
}  // namespace

Result<FapFrame> speechFapsAt(const Face& face, const DeformRig& rig, const ArticulatoryTrajectory& trajectory,
                              const Liveliness* liveliness, double timeS) {
    auto faps = lipFaps(face, rig, trajectory.evaluate(timeS));
    if (!faps) return faps.error();
    addTongueFaps(face, rig, tongueAt(trajectory, timeS), faps.value());
    if (liveliness) liveliness->apply(timeS, faps.value());
    return faps;
}

Result<SpeechFrames> speechFrames(const Face& face, const DeformRig& rig, const ArticulatoryTrajectory& trajectory,
                                  const Liveliness* liveliness, double fps, double durationS) {
    if (!(fps > 0 && fps <= 1000)) return makeError("fps must be in (0, 1000]");
    SpeechFrames out;
    out.fps = fps;
    const int count = static_cast<int>(std::ceil(durationS * fps - 1e-9));
    out.faps.reserve(size_t(std::max(0, count)));
    for (int i = 0; i < count; ++i) {
        const double t = double(i) / fps;
        auto faps = speechFapsAt(face, rig, trajectory, liveliness, t);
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

bool SayOptions::isValidSpeech(std::string* why) const {
    auto fail = [&](const std::string& m) {
        if (why) *why = m;
        return false;
    };
    const bool aligned = !alignAudioPath.empty() || !alignPath.empty();
    if (aligned && (alignAudioPath.empty() || alignPath.empty()))
        return fail("--align needs both the WAV and the alignment file");
    if (aligned && !text.empty()) return fail("give either text or --align AUDIO ALIGNMENT, not both");
    if (!aligned && text.empty()) return fail("nothing to say: give the text, --text-file, or --align AUDIO ALIGNMENT");
    if (!(fps >= 1 && fps <= 240)) return fail("fps must be in [1, 240]");
    if (!aligned && !festival.isValid(why)) return false;
    return coarticulation.isValid(why) && liveliness.isValid(why);
}

bool SayOptions::isValid(std::string* why) const {
    auto fail = [&](const std::string& m) {
        if (why) *why = m;
        return false;
    };
    if (!isValidSpeech(why)) return false;
    if (output.empty()) return fail("an output is required (-o out.mp4, or -o frames_dir/)");
    if (!(slow >= 0.1 && slow <= 1.0)) return fail("slow must be in [0.1, 1] (a fraction of the normal speed)");
    return render.isValid(why);
}

namespace {

// ASCII for the caption font: accented vowels as Italian writes them without accents (perché ->
// perche').
std::string captionAscii(std::string_view utf8) {
    std::string out;
    for (size_t i = 0; i < utf8.size(); ++i) {
        const unsigned char c = static_cast<unsigned char>(utf8[i]);
        if (c < 0x80) {
            out += static_cast<char>(c);
            continue;
        }
        if ((c & 0xE0) == 0xC0 && i + 1 < utf8.size()) {
            const unsigned cp = ((c & 0x1Fu) << 6) | (static_cast<unsigned char>(utf8[i + 1]) & 0x3Fu);
            ++i;
            static constexpr const char* base = "AAAAAAACEEEEIIIIDNOOOOOxOUUUUYTsaaaaaaaceeeeiiiidnooooo/ouuuuyty";
            if (cp >= 0xC0 && cp <= 0xFF) {
                out += base[cp - 0xC0];
                if ((cp >= 0xC0 && cp <= 0xC1) || (cp >= 0xC8 && cp <= 0xC9) || (cp >= 0xCC && cp <= 0xCD) ||
                    (cp >= 0xD2 && cp <= 0xD3) || (cp >= 0xD9 && cp <= 0xDA) || (cp >= 0xE0 && cp <= 0xE1) ||
                    (cp >= 0xE8 && cp <= 0xE9) || (cp >= 0xEC && cp <= 0xED) || (cp >= 0xF2 && cp <= 0xF3) ||
                    (cp >= 0xF9 && cp <= 0xFA))
                    out += '\'';
                continue;
            }
        }
        while (i + 1 < utf8.size() && (static_cast<unsigned char>(utf8[i + 1]) & 0xC0) == 0x80) ++i;
        out += '?';
    }
    return out;
}

// Draws a caption centred near the bottom of the image: a dark band, then the text in white with
// the current phone in yellow. The font is stb_easy_font's (axis-aligned quads), scaled.
void drawCaption(Image& img, const std::string& before, const std::string& current, const std::string& after) {
    const std::string all = before + current + after;
    if (all.empty()) return;
    const int scale = std::max(1, img.height / 160);
    const int textW = textWidth(all, scale), textH = 12 * scale;
    const int x0 = std::max(0, (img.width - textW) / 2), y0 = img.height - textH - 4 * scale;
    fillRect(img, x0 - 4 * scale, y0 - 3 * scale, x0 + textW + 4 * scale, y0 + textH + scale, {0, 0, 0}, 150);
    int penX = drawText(img, x0, y0, before, {255, 255, 255}, scale);
    penX = drawText(img, penX, y0, current, {255, 214, 64}, scale);
    drawText(img, penX, y0, after, {255, 255, 255}, scale);
}

std::string atempoChain(double speed) {
    // ffmpeg's atempo takes factors in [0.5, 100]; slower speeds chain several.
    std::string chain;
    while (speed < 0.5 - 1e-9) {
        chain += "atempo=0.5,";
        speed /= 0.5;
    }
    char last[32];
    std::snprintf(last, sizeof last, "atempo=%.6f", speed);
    return chain + last;
}

Result<std::string> readWholeFile(const std::string& path) { return readFile(path); }

}  // namespace

Result<Speech> prepareSpeech(const SayOptions& o, const Face& face, const DeformRig& rig, Festival* festival) {
    std::string why;
    if (!o.isValidSpeech(&why)) return makeError(why);
    Speech sp;

    // ---- 1. Audio and phone timing ----
    if (!o.alignPath.empty()) {
        auto format = alignmentFormatFromPath(o.alignPath);
        if (!format)
            return makeError(o.alignPath + ": unknown alignment format (expected .segs, .pho, .lab or .TextGrid)");
        auto wav = readWholeFile(o.alignAudioPath);
        if (!wav) return wav.error();
        auto parsedAudio = parseWav(*wav, o.alignAudioPath);
        if (!parsedAudio) return parsedAudio.error();
        sp.audio = std::move(parsedAudio.value());
        if (sp.audio.samples.empty()) return makeError(o.alignAudioPath + ": the recording is empty");
        auto text = readWholeFile(o.alignPath);
        if (!text) return text.error();
        auto parsed = parseAlignment(*text, o.alignPath, *format);
        if (!parsed) return parsed.error();
        sp.alignment = std::move(parsed.value());
        if (sp.alignment.durationS() > sp.audio.durationS() + 0.1)
            return makeError(o.alignPath + ": the alignment ends at " + std::to_string(sp.alignment.durationS()) +
                             " s, after the end of " + o.alignAudioPath + " (" + std::to_string(sp.audio.durationS()) +
                             " s)");
        if (sp.alignment.durationS() < sp.audio.durationS())
            sp.alignment.phones.push_back({"#", sp.alignment.durationS(), sp.audio.durationS()});
        sp.utterances = 1;
    } else {
        std::unique_ptr<Festival> own;
        if (!festival) {
            auto started = Festival::start(o.festival);
            if (!started) return started.error();
            own = std::move(started.value());
            festival = own.get();
        }
        auto spoken = festival->say(o.text, o.textSource);
        if (!spoken) return spoken.error();
        sp.audio = std::move(spoken->audio);
        sp.alignment = std::move(spoken->alignment);
        sp.warnings = std::move(spoken->warnings);
        sp.utterances = spoken->utterances;
    }

    // ---- 2. Coarticulated trajectories ----
    auto table = italianTargets();
    if (!table) return table.error();
    auto model = italianLipModel();
    if (!model) return model.error();
    auto trajectory = coarticulate(sp.alignment, *table, *model, o.coarticulation);
    if (!trajectory) return trajectory.error();
    sp.trajectory = std::move(trajectory.value());

    // ---- 3. The FAPs on this face ----
    LivelinessOptions lively = o.liveliness;
    if (o.still) lively.blinks = lively.headMotion = false;
    sp.liveliness = Liveliness::make(sp.audio.durationS(), lively);
    auto frames = speechFrames(face, rig, sp.trajectory, &sp.liveliness, o.fps, sp.audio.durationS());
    if (!frames) return frames.error();
    sp.frames = std::move(frames.value());
    return sp;
}

Result<SaySummary> say(const SayOptions& o, Festival* festival, FaceRenderer* faceRenderer) {
    std::string why;
    if (!o.isValid(&why)) return makeError(why);
    const auto start = std::chrono::steady_clock::now();
    SaySummary summary;
    FaceRenderer own;
    auto chosen = givenOrOwnFaceRenderer(faceRenderer, own, FaceSource{}, o.validation);
    if (!chosen) return chosen.error();
    FaceRenderer* const setup = *chosen;
    auto speech = prepareSpeech(o, setup->face, setup->rig, festival);
    if (!speech) return speech.error();
    const Audio& audio = speech->audio;
    const Alignment& alignment = speech->alignment;
    const Liveliness& liveliness = speech->liveliness;
    const ArticulatoryTrajectory* trajectory = &speech->trajectory;
    const SpeechFrames* frames = &speech->frames;
    summary.warnings = speech->warnings;
    summary.utterances = speech->utterances;
    for (const PhoneSegment& p : alignment.phones) summary.phones += p.phone != "#";
    summary.audioS = audio.durationS();

    // ---- 4. The video: frame n shows the speech at n / fps x slow ----
    std::error_code ec;
    std::string audioFile = o.wavPath;
    const bool video = o.output.ends_with(".mp4");
    const std::string wavBytesOut = wavBytes(audio);
    std::string tmpAudio;
    if (!o.wavPath.empty()) {
        if (auto st = writeTextFile(o.wavPath, wavBytesOut); !st) return st.error();
        summary.written.push_back(o.wavPath);
    } else if (video) {
        const fs::path out(o.output);
        tmpAudio = ((out.has_parent_path() ? out.parent_path() : fs::path(".")) /
                    ("." + out.filename().string() + ".audio.wav"))
                       .string();
        if (auto st = writeTextFile(tmpAudio, wavBytesOut); !st) return st.error();
        audioFile = tmpAudio;
    }
    AnimationRenderOptions ro;
    ro.animation.fps = o.fps;
    ro.animation.durationS = summary.audioS / o.slow;
    ro.output = o.output;
    ro.render = o.render;
    ro.layout = o.layout;
    ro.validation = o.validation;
    ro.ffmpegPath = o.ffmpegPath;
    ro.onProgress = o.onProgress;
    ro.faceRenderer = setup;
    ro.encoderThreads = o.encoderThreads;
    if (video) ro.audioPath = audioFile;
    if (video && o.slow < 1.0) {
        // atempo ends a little early (its window): pad the slowed voice to the video's length.
        char pad[64];
        std::snprintf(pad, sizeof pad, ",apad=whole_dur=%.6f", ro.animation.frameCount() / o.fps);
        ro.audioFilter = atempoChain(o.slow) + pad;
    }
    Error frameError;
    bool frameFailed = false;
    const ArticulatoryTrajectory& tr = *trajectory;
    const Face& face = setup->face;
    const DeformRig& rig = setup->rig;
    const SpeechFrames& fr = *frames;
    ro.frames = [&](double videoT) -> FapFrame {
        const double t = videoT * o.slow;
        // At normal speed the frames are exactly the ones of the .fap stream.
        const double index = t * o.fps;
        if (o.slow == 1.0 && std::fabs(index - std::round(index)) < 1e-6 && size_t(std::lround(index)) < fr.faps.size())
            return fr.faps[size_t(std::lround(index))];
        auto f = speechFapsAt(face, rig, tr, &liveliness, t);
        if (!f) {
            if (!frameFailed) frameError = f.error();
            frameFailed = true;
            return FapFrame{};
        }
        return f.value();
    };
    if (o.captions != Captions::None) {
        ro.overlay = [&](int, double videoT, Image& image) {
            const double t = videoT * o.slow;
            if (o.captions == Captions::Words) {
                std::string word;
                for (const WordSegment& w : alignment.words)
                    if (t >= w.startS && t < w.endS + 0.15) word = captionAscii(w.word);
                drawCaption(image, "", word, "");
                return;
            }
            // Phones: the current one in the middle, three either side.
            const auto& ph = alignment.phones;
            auto it =
                std::upper_bound(ph.begin(), ph.end(), t, [](double v, const PhoneSegment& p) { return v < p.endS; });
            if (it == ph.end()) return;
            const size_t at = size_t(it - ph.begin());
            std::string before, after;
            for (size_t k = at >= 3 ? at - 3 : 0; k < at; ++k) before += ph[k].phone + " ";
            for (size_t k = at + 1; k < std::min(ph.size(), at + 4); ++k) after += " " + ph[k].phone;
            drawCaption(image, before, "[" + ph[at].phone + "]", after);
        };
    }
    auto rendered = renderAnimation(ro);
    if (!tmpAudio.empty()) fs::remove(tmpAudio, ec);
    if (!rendered) return rendered.error();
    if (frameFailed) {
        fs::remove(o.output, ec);
        return frameError;
    }
    summary.written.push_back(o.output);
    if (!o.fapPath.empty()) {
        const FapStream stream = makeFapStream(frames->faps, o.fps, fs::path(o.output).stem().string());
        if (auto st = writeTextFile(o.fapPath, writeFapStream(stream)); !st) return st.error();
        summary.written.push_back(o.fapPath);
    }
    if (!o.tracksPath.empty()) {
        if (auto st = writeTextFile(o.tracksPath, tracksCsv(*trajectory, *frames)); !st) return st.error();
        summary.written.push_back(o.tracksPath);
    }
    if (!o.textGridPath.empty()) {
        if (auto st = writeTextFile(o.textGridPath, writeTextGrid(alignment)); !st) return st.error();
        summary.written.push_back(o.textGridPath);
    }
    summary.alignment = alignment;
    summary.deviceName = rendered->deviceName;
    summary.frames = rendered->frames;
    summary.videoS = rendered->frames / o.fps;
    summary.wallS = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return summary;
}

}  // namespace labbra
