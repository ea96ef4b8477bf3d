// labbra: the command-line tool. A thin layer: it fills the library's Options structs from the
// arguments, calls one library function and prints its Summary. Errors go to stderr with a
// non-zero exit code.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <iostream>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "labbra/apps/batch.h"
#include "labbra/apps/lipreading.h"
#include "labbra/apps/pose.h"
#include "labbra/apps/speak.h"
#include "labbra/bridge/articulation_faps.h"
#include "labbra/bridge/high_level_faps.h"
#include "labbra/face/deform.h"
#include "labbra/face/face.h"
#include "labbra/face/head.h"
#include "labbra/fitting/fitting.h"
#include "labbra/gpu/check.h"
#include "labbra/interop/gltf.h"
#include "labbra/media/scene.h"
#include "labbra/media/video.h"
#include "labbra/mpeg4/high_level.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/files.h"

#include <malloc.h>
#include <unistd.h>
#include <fstream>
#include <sstream>

namespace {

constexpr const char* kUsage = R"(labbra: an MPEG-4 talking head that speaks Italian

usage:
  labbra render (ANIMATION.json | STREAM.fap | --demo SECONDS) [--scene SCENE.json] [--layout single|side-by-side]
              [--view V] [--size WxH] [--supersample N] [--fps F] [--audio A.wav] [--validate]
              -o OUT.mp4|OUT_DIR/
  labbra say (TEXT | --text-file FILE|- | --align AUDIO.wav PHONES.(TextGrid|segs|pho|lab))
             [--voice pc|lp] [--fps F] [--view front|profile|three-quarter|both] [--size WxH]
             [--model rbf|cohen-massaro] [--slow F] [--captions phones|words] [--still] [--seed N]
             [--scene SCENE.json] [--supersample N] [--validate]
             -o OUT.mp4|OUT_DIR/ [--fap OUT.fap] [--tracks OUT.csv] [--wav OUT.wav] [--textgrid OUT.TextGrid]
  labbra export --gltf OUT.glb [--fap STREAM.fap | --say TEXT [--voice pc|lp] [--still] | ANIMATION.json]
             [--fps F] [--face-description OUT.json]   (the face, its FAPs as morph targets and the
             animation; --say writes OUT.wav too; none of the three: the neutral face)
  labbra export --web DIR (--say TEXT [--voice pc|lp] [--still] | --fap STREAM.fap [--audio A.wav])
             [--size WxH] [--scene SCENE.json]   (a static web player: index.html, three.js, the glTF,
             the voice, the tracks; serve DIR with any static server)
  labbra pose [--fap NAME_OR_NUMBER=VALUE ...] [--scene SCENE.json] [--view front|profile|three-quarter]
              [--size WxH] [--samples N] [--supersample N] [--zoom Z] [--look-at X,Y,Z]
              [--zones FILE.json] [--face FACE.glb DESCRIPTION.json] [--validate] -o OUT.png
  labbra faps [--json]
  labbra fit [--corpus DIR] [-o model.json] [--plot DIR] [--report FILE.json] [--solver lbfgs|bfgs]
             [--write-corpus DIR]
  labbra batch MANIFEST.jsonl -o OUTDIR [--jobs K] [--shard I/N] [--validate]
             (one folder per item: MP4, WAV, .fap, tracks, TextGrid, metadata; resumable; see docs/batch.md)
  labbra batch --slurm-script MANIFEST.jsonl -o OUTDIR --shards N [--partition P] [--time T] [--mem M]
             [--cpus C]   (an sbatch job-array script on stdout: sbatch it)
  labbra evaluate lipreading [-o DIR] [--report FILE.json] [--consonants p,b,m,...] [--vowels a,i,u]
             [--repetitions N] [--seed N] [--conditions front,profile,front-profile,front-small,mouth-small]
             [--size N] [--small-size N] [--validate]   (render /'VCV/ items, read the lips from the
             pixels, write confusion matrices, heat maps and report.json)
  labbra check gpu [--frames N] [--seed S] [--device NAME] [--validate]
  labbra generate-head [--regions OUT.json]
  labbra help
)";

int fail(const std::string& message) {
    std::fprintf(stderr, "labbra: %s\n", message.c_str());
    return 1;
}

bool parseSize(std::string_view text, int& w, int& h) {
    const size_t x = text.find('x');
    if (x == std::string_view::npos) return false;
    try {
        size_t used = 0;
        const std::string a(text.substr(0, x)), b(text.substr(x + 1));
        w = std::stoi(a, &used);
        if (used != a.size()) return false;
        h = std::stoi(b, &used);
        return used == b.size();
    } catch (...) {
        return false;
    }
}

std::optional<std::string> readText(const std::string& path, std::string& error) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        error = path + ": cannot open";
        return std::nullopt;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// The scene named by --scene (anywhere in args), else the default scene.
labbra::Result<labbra::Scene> loadScene(const std::vector<std::string>& args) {
    for (size_t i = 0; i + 1 < args.size(); ++i)
        if (args[i] == "--scene") {
            std::string error;
            auto text = readText(args[i + 1], error);
            if (!text) return labbra::makeError(error);
            return labbra::parseScene(*text, args[i + 1]);
        }
    return labbra::parseScene(labbra::defaultSceneJson(), "scenes/default.json");
}

std::string formatDuration(double s) {
    char b[32];
    std::snprintf(b, sizeof b, "%d:%02d", int(s) / 60, int(s) % 60);
    return b;
}

// A progress bar on stderr when it is a terminal.
std::function<void(const labbra::RenderProgress&)> progressBar() {
    const bool tty = isatty(2);
    return [tty](const labbra::RenderProgress& p) {
        if (!tty) return;
        const double rate = p.elapsedS > 0 ? p.framesDone / p.elapsedS : 0.0;
        const double left = rate > 0 ? (p.frameCount - p.framesDone) / rate : 0.0;
        const int width = 30, filled = p.frameCount ? width * p.framesDone / p.frameCount : width;
        std::fprintf(stderr, "\r[%s%s] %d/%d frames  %.1f fps  %s left ", std::string(size_t(filled), '#').c_str(),
                     std::string(size_t(width - filled), '.').c_str(), p.framesDone, p.frameCount, rate,
                     formatDuration(left).c_str());
        if (p.framesDone == p.frameCount) std::fputc('\n', stderr);
    };
}

bool parseNumber(const std::string* v, double lo, double hi, double& out) {
    if (!v) return false;
    try {
        size_t used = 0;
        out = std::stod(*v, &used);
        return used == v->size() && out >= lo && out <= hi;
    } catch (...) {
        return false;
    }
}

int cmdSay(const std::vector<std::string>& args) {
    auto scene = loadScene(args);
    if (!scene) return fail(scene.error().message);
    labbra::SayOptions options;
    options.render = scene->render;
    options.layout = scene->layout;
    bool haveText = false;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&]() -> const std::string* { return i + 1 < args.size() ? &args[++i] : nullptr; };
        double number = 0;
        if (a == "--scene") {
            ++i;
        } else if (a == "--voice") {
            const std::string* v = value();
            if (!v || (*v != "pc" && *v != "lp")) return fail("--voice must be pc (male) or lp (female)");
            options.festival.voice = *v;
        } else if (a == "--fps") {
            if (!parseNumber(value(), 1, 240, number)) return fail("--fps expects a frame rate in [1, 240]");
            options.fps = number;
        } else if (a == "--view") {
            const std::string* v = value();
            if (v && *v == "both") {
                options.layout = labbra::Layout::SideBySide;
                continue;
            }
            auto view = v ? labbra::parseView(*v) : std::nullopt;
            if (!view) return fail("--view must be front, profile, three-quarter or both");
            options.layout = labbra::Layout::Single;
            options.render.view = *view;
        } else if (a == "--size") {
            const std::string* v = value();
            if (!v || !parseSize(*v, options.render.width, options.render.height))
                return fail("--size expects WxH, e.g. 512x512");
        } else if (a == "--supersample") {
            if (!parseNumber(value(), 1, 4, number)) return fail("--supersample expects 1, 2, 3 or 4");
            options.render.supersample = int(number);
        } else if (a == "--model") {
            const std::string* v = value();
            if (v && *v == "rbf")
                options.coarticulation.model = labbra::CoarticulationModel::Rbf;
            else if (v && *v == "cohen-massaro")
                options.coarticulation.model = labbra::CoarticulationModel::CohenMassaro;
            else
                return fail("--model must be rbf or cohen-massaro");
        } else if (a == "--slow") {
            if (!parseNumber(value(), 0.1, 1.0, number))
                return fail("--slow expects a fraction of the normal speed in [0.1, 1], e.g. 0.5");
            options.slow = number;
        } else if (a == "--captions") {
            const std::string* v = value();
            if (v && *v == "phones")
                options.captions = labbra::Captions::Phones;
            else if (v && *v == "words")
                options.captions = labbra::Captions::Words;
            else
                return fail("--captions must be phones or words");
        } else if (a == "--still") {
            options.still = true;
        } else if (a == "--seed") {
            if (!parseNumber(value(), 0, 4294967295.0, number) || number != double(uint32_t(number)))
                return fail("--seed expects a whole number");
            options.liveliness.seed = uint32_t(number);
        } else if (a == "--validate") {
            options.validation = true;
        } else if (a == "-o" || a == "--output") {
            const std::string* v = value();
            if (!v) return fail("-o needs an .mp4 file or a directory");
            options.output = *v;
        } else if (a == "--fap" || a == "--tracks" || a == "--wav" || a == "--textgrid") {
            const std::string* v = value();
            if (!v) return fail(a + " needs a file name");
            (a == "--fap"      ? options.fapPath
             : a == "--tracks" ? options.tracksPath
             : a == "--wav"    ? options.wavPath
                               : options.textGridPath) = *v;
        } else if (a == "--align") {
            if (i + 2 >= args.size()) return fail("--align needs AUDIO.wav and PHONES.(TextGrid|segs|pho|lab)");
            options.alignAudioPath = args[++i];
            options.alignPath = args[++i];
        } else if (a == "--text-file") {
            const std::string* v = value();
            if (!v) return fail("--text-file needs a file name, or - for standard input");
            if (haveText) return fail("say: give the text once");
            if (*v == "-") {
                std::stringstream ss;
                ss << std::cin.rdbuf();
                options.text = ss.str();
                options.textSource = "stdin";
            } else {
                std::string error;
                auto text = readText(*v, error);
                if (!text) return fail(error);
                options.text = *text;
                options.textSource = *v;
            }
            haveText = true;
        } else if ((a.empty() || a[0] != '-') && !haveText) {
            options.text = a;
            haveText = true;
        } else {
            return fail("say: unknown argument '" + a + "'\n" + kUsage);
        }
    }
    if (haveText && options.text.empty()) return fail(options.textSource + ": the text is empty (nothing to say)");
    options.onProgress = progressBar();
    if (isatty(2))
        std::fprintf(stderr, "labbra: %s, coarticulating, converting to FAPs...\n",
                     options.alignPath.empty()
                         ? ("synthesising with Festival (voice " + options.festival.voice + ")").c_str()
                         : ("reading " + options.alignPath).c_str());
    auto summary = labbra::say(options);
    if (!summary) return fail(summary.error().message);
    for (const std::string& w : summary->warnings) std::fprintf(stderr, "labbra: warning: %s\n", w.c_str());
    std::printf("said %d phones in %d utterance%s: %.2f s of audio, %d frames at %g fps (%.2f s) in %.1f s (%s)\n",
                summary->phones, summary->utterances, summary->utterances == 1 ? "" : "s", summary->audioS,
                summary->frames, options.fps, summary->videoS, summary->wallS, summary->deviceName.c_str());
    for (const std::string& f : summary->written) std::printf("wrote %s\n", f.c_str());
    return 0;
}

int cmdExport(const std::vector<std::string>& args) {
    labbra::GltfExportOptions options;
    std::string fapPath, animationPath;
    labbra::SayOptions speech;
    labbra::WebPlayerOptions web;
    std::string audioPath;
    bool haveSay = false, fpsGiven = false;
    auto scene = loadScene(args);
    if (!scene) return fail(scene.error().message);
    web.render = scene->render;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&]() -> const std::string* { return i + 1 < args.size() ? &args[++i] : nullptr; };
        // The next argument into `out`; false when there is none.
        auto take = [&](std::string& out) {
            const std::string* v = value();
            if (v) out = *v;
            return v != nullptr;
        };
        double number = 0;
        if (a == "--gltf") {
            if (!take(options.output)) return fail("--gltf needs an output .glb");
        } else if (a == "--web") {
            if (!take(web.directory)) return fail("--web needs an output directory");
        } else if (a == "--audio") {
            if (!take(audioPath)) return fail("--audio needs a WAV file");
        } else if (a == "--size") {
            const std::string* v = value();
            if (!v || !parseSize(*v, web.render.width, web.render.height))
                return fail("--size expects WxH, e.g. 512x512");
        } else if (a == "--scene") {
            ++i;  // read by loadScene
        } else if (a == "--fap") {
            if (!take(fapPath)) return fail("--fap needs a .fap file");
        } else if (a == "--face-description") {
            if (!take(options.descriptionOutput)) return fail("--face-description needs an output .json");
        } else if (a == "--say") {
            if (!take(speech.text)) return fail("--say needs the Italian text");
            haveSay = true;
        } else if (a == "--voice") {
            const std::string* v = value();
            if (!v || (*v != "pc" && *v != "lp")) return fail("--voice must be pc (male) or lp (female)");
            speech.festival.voice = *v;
        } else if (a == "--still") {
            speech.still = true;
        } else if (a == "--fps") {
            if (!parseNumber(value(), 1, 240, number)) return fail("--fps expects a frame rate in [1, 240]");
            speech.fps = number;
            options.fps = number;
            fpsGiven = true;
        } else if (!a.empty() && a[0] != '-' && animationPath.empty()) {
            animationPath = a;
        } else {
            return fail("export: unknown argument '" + a + "'\n" + kUsage);
        }
    }
    if (int(!fapPath.empty()) + int(haveSay) + int(!animationPath.empty()) > 1)
        return fail("export: give one of --fap STREAM.fap, --say TEXT or ANIMATION.json (or none: the neutral face)");
    if (options.output.empty() && web.directory.empty()) return fail("export: --gltf OUT.glb or --web DIR is required");
    if (!audioPath.empty() && fapPath.empty() && animationPath.empty())
        return fail("export: --audio goes with --fap or an animation (--say makes its own)");
    auto face = labbra::loadFace(labbra::FaceSource{});
    if (!face) return fail(face.error().message);
    auto rig = labbra::buildRig(*face);
    if (!rig) return fail(rig.error().message);
    std::string wavPath;
    if (haveSay) {
        if (speech.text.empty()) return fail("text: the text is empty (nothing to say)");
        auto spoken = labbra::prepareSpeech(speech, *face, *rig);
        if (!spoken) return fail(spoken.error().message);
        for (const std::string& w : spoken->warnings) std::fprintf(stderr, "labbra: warning: %s\n", w.c_str());
        options.frames = spoken->frames.faps;
        options.fps = speech.fps;
        web.audio = spoken->audio;
        web.phones = spoken->alignment.phones;
        web.articulation = spoken->frames.articulation;
        if (!options.output.empty()) {
            wavPath = std::filesystem::path(options.output).replace_extension(".wav").string();
            if (auto st = labbra::writeFileAtomically(wavPath, labbra::wavBytes(spoken->audio)); !st)
                return fail(st.error().message);
        }
    } else if (!fapPath.empty() || !animationPath.empty()) {
        labbra::FapAnimation animation;
        std::string error;
        const std::string& path = fapPath.empty() ? animationPath : fapPath;
        auto text = readText(path, error);
        if (!text) return fail(error);
        if (!fapPath.empty()) {
            auto stream = labbra::parseFapStream(*text, fapPath);
            if (!stream) return fail(stream.error().message);
            auto highLevel = labbra::defaultHighLevelFaps(*face, *rig);
            if (!highLevel) return fail(highLevel.error().message);
            auto parsed = labbra::fapStreamAnimation(*stream, *highLevel);
            if (!parsed) return fail(fapPath + ": " + parsed.error().message);
            animation = std::move(parsed.value());
        } else {
            auto parsed = labbra::parseAnimation(*text, animationPath);
            if (!parsed) return fail(parsed.error().message);
            animation = std::move(parsed.value());
        }
        if (!fpsGiven) options.fps = animation.fps;  // the stream's own rate
        for (int f = 0; f < int(std::ceil(animation.durationS * options.fps - 1e-9)); ++f)
            options.frames.push_back(animation.evaluate(f / options.fps));
    }
    if (!audioPath.empty()) {
        std::string error;
        auto bytes = readText(audioPath, error);
        if (!bytes) return fail(error);
        auto audio = labbra::parseWav(*bytes, audioPath);
        if (!audio) return fail(audio.error().message);
        web.audio = std::move(audio.value());
    }
    if (!web.directory.empty()) {
        web.frames = options.frames;
        web.fps = options.fps;
        if (web.frames.empty()) web.frames.push_back({});  // the neutral face, still
        auto player = labbra::exportWebPlayer(*face, *rig, web);
        if (!player) return fail(player.error().message);
        std::printf(
            "wrote %s/: a web player (%zu files, %.1f s, %d morph targets; serve it, e.g. python3 -m http.server -d "
            "%s)\n",
            web.directory.c_str(), player->written.size(), player->durationS, player->gltf.morphTargets,
            web.directory.c_str());
        if (options.output.empty()) return 0;
    }
    auto summary = labbra::exportGltf(*face, *rig, options);
    if (!summary) return fail(summary.error().message);
    std::printf(
        "wrote %s: %d vertices, %d morph targets, %d frames at %g fps, %.1f MB; morph animation within %.3f mm of the "
        "engine\n",
        options.output.c_str(), summary->vertices, summary->morphTargets, summary->frames, options.fps,
        double(summary->bytes) / 1e6, summary->maxErrorMm);
    if (!wavPath.empty()) std::printf("wrote %s\n", wavPath.c_str());
    return 0;
}

int cmdRender(const std::vector<std::string>& args) {
    auto scene = loadScene(args);
    if (!scene) return fail(scene.error().message);
    labbra::AnimationRenderOptions options;
    options.render = scene->render;
    options.layout = scene->layout;
    options.zonesPath = scene->zonesPath;
    std::optional<labbra::FapAnimation> animation;
    std::unique_ptr<labbra::FaceRenderer> faceRenderer;  // built early for a .fap stream
    double fps = 0.0;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&]() -> const std::string* { return i + 1 < args.size() ? &args[++i] : nullptr; };
        if (a == "--scene") {
            ++i;
        } else if (a == "--demo") {
            const std::string* v = value();
            double seconds = 0.0;
            try {
                seconds = v ? std::stod(*v) : 0.0;
            } catch (...) {}
            if (!(seconds > 0.0 && seconds <= 3600.0)) return fail("--demo expects a duration in seconds (0, 3600]");
            animation = labbra::demoAnimation(seconds);
        } else if (a == "--layout") {
            const std::string* v = value();
            if (v && *v == "single")
                options.layout = labbra::Layout::Single;
            else if (v && *v == "side-by-side")
                options.layout = labbra::Layout::SideBySide;
            else
                return fail("--layout must be single or side-by-side");
        } else if (a == "--view") {
            const std::string* v = value();
            auto view = v ? labbra::parseView(*v) : std::nullopt;
            if (!view) return fail("--view must be front, profile or three-quarter");
            options.render.view = *view;
        } else if (a == "--size") {
            const std::string* v = value();
            if (!v || !parseSize(*v, options.render.width, options.render.height))
                return fail("--size expects WxH, e.g. 512x512");
        } else if (a == "--supersample") {
            const std::string* v = value();
            try {
                options.render.supersample = v ? std::stoi(*v) : 0;
            } catch (...) {
                return fail("--supersample expects 1, 2, 3 or 4");
            }
        } else if (a == "--fps") {
            const std::string* v = value();
            try {
                fps = v ? std::stod(*v) : 0.0;
            } catch (...) {}
            if (!(fps > 0.0 && fps <= 1000.0)) return fail("--fps expects a frame rate in (0, 1000]");
        } else if (a == "--audio") {
            const std::string* v = value();
            if (!v) return fail("--audio needs a WAV file");
            options.audioPath = *v;
        } else if (a == "--validate") {
            options.validation = true;
        } else if (a == "-o" || a == "--output") {
            const std::string* v = value();
            if (!v) return fail("-o needs an .mp4 file or a directory");
            options.output = *v;
        } else if (!a.empty() && a[0] != '-' && !animation) {
            std::string error;
            auto text = readText(a, error);
            if (!text) return fail(error);
            if (a.ends_with(".fap")) {
                // An MPEG-4 FAP stream: visemes and expressions resolve on the face it plays on.
                auto stream = labbra::parseFapStream(*text, a);
                if (!stream) return fail(stream.error().message);
                auto setup = labbra::makeFaceRenderer(labbra::FaceSource{options.zonesPath},
                                                      std::find(args.begin(), args.end(), "--validate") != args.end());
                if (!setup) return fail(setup.error().message);
                auto highLevel = labbra::defaultHighLevelFaps(setup->face, setup->rig);
                if (!highLevel) return fail(highLevel.error().message);
                auto parsed = labbra::fapStreamAnimation(*stream, *highLevel);
                if (!parsed) return fail(a + ": " + parsed.error().message);
                animation = std::move(parsed.value());
                faceRenderer = std::make_unique<labbra::FaceRenderer>(std::move(setup.value()));
                continue;
            }
            auto parsed = labbra::parseAnimation(*text, a);
            if (!parsed) return fail(parsed.error().message);
            animation = std::move(parsed.value());
        } else {
            return fail("render: unknown argument '" + a + "'\n" + kUsage);
        }
    }
    if (!animation) return fail("render: give an animation file (.json) or --demo SECONDS");
    options.animation = std::move(*animation);
    if (fps > 0.0) options.animation.fps = fps;
    options.onProgress = progressBar();
    options.faceRenderer = faceRenderer.get();
    auto summary = labbra::renderAnimation(options);
    if (!summary) return fail(summary.error().message);
    std::printf("wrote %s: %d frames at %g fps in %.1f s (%.2fx real time, %s)\n", summary->output.c_str(),
                summary->frames, summary->fps, summary->wallS, summary->realTimeFactor, summary->deviceName.c_str());
    return 0;
}

int cmdPose(const std::vector<std::string>& args) {
    labbra::PoseOptions options;
    {
        auto scene = loadScene(args);
        if (!scene) return fail(scene.error().message);
        options.render = scene->render;
        options.zonesPath = scene->zonesPath;
    }
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto next = [&](const char* flag) -> const std::string* {
            if (i + 1 >= args.size()) return nullptr;
            (void)flag;
            return &args[++i];
        };
        if (a == "--scene") {
            ++i;
        } else if (a == "--fap") {
            const std::string* v = next("--fap");
            if (!v) return fail("--fap needs NAME_OR_NUMBER=VALUE");
            if (auto st = labbra::parseFapAssignment(*v, options.faps); !st) return fail(st.error().message);
        } else if (a.rfind("--fap=", 0) == 0) {
            if (auto st = labbra::parseFapAssignment(a.substr(6), options.faps); !st) return fail(st.error().message);
        } else if (a == "--view") {
            const std::string* v = next("--view");
            auto view = v ? labbra::parseView(*v) : std::nullopt;
            if (!view) return fail("--view must be front, profile or three-quarter");
            options.render.view = *view;
        } else if (a == "--size") {
            const std::string* v = next("--size");
            if (!v || !parseSize(*v, options.render.width, options.render.height))
                return fail("--size expects WxH, e.g. 512x512");
        } else if (a == "--samples") {
            const std::string* v = next("--samples");
            try {
                options.render.samples = v ? std::stoi(*v) : 0;
            } catch (...) {
                return fail("--samples expects 1, 2, 4 or 8");
            }
        } else if (a == "--supersample") {
            const std::string* v = next("--supersample");
            try {
                options.render.supersample = v ? std::stoi(*v) : 0;
            } catch (...) {
                return fail("--supersample expects 1, 2, 3 or 4");
            }
        } else if (a == "--zoom") {
            const std::string* v = next("--zoom");
            try {
                options.render.zoom = v ? std::stof(*v) : 0.f;
            } catch (...) {
                return fail("--zoom expects a number");
            }
        } else if (a == "--look-at") {
            const std::string* v = next("--look-at");
            float x = 0, y = 0, z = 0;
            if (!v || std::sscanf(v->c_str(), "%f,%f,%f", &x, &y, &z) != 3)
                return fail("--look-at expects X,Y,Z in mm");
            options.render.lookAtMm = {x, y, z};
        } else if (a == "--zones") {
            const std::string* v = next("--zones");
            if (!v) return fail("--zones needs a file");
            options.zonesPath = *v;
        } else if (a == "--face") {
            const std::string* face = next("--face");
            const std::string* description = face ? next("--face") : nullptr;
            if (!face || !description) return fail("--face needs FACE.glb and its DESCRIPTION.json");
            options.gltfFacePath = *face;
            options.faceDescriptionPath = *description;
        } else if (a == "--validate") {
            options.validation = true;
        } else if (a == "-o" || a == "--output") {
            const std::string* v = next("-o");
            if (!v) return fail("-o needs a file name");
            options.outputPath = *v;
        } else {
            return fail("pose: unknown argument '" + a + "'\n" + kUsage);
        }
    }
    auto summary = labbra::renderPose(options);
    if (!summary) return fail(summary.error().message);
    std::printf("wrote %s (%dx%d, %s view, %zu triangles, %s)\n", options.outputPath.c_str(), options.render.width,
                options.render.height, std::string(labbra::toString(options.render.view)).c_str(),
                summary->triangleCount, summary->deviceName.c_str());
    for (const auto& m : summary->validationMessages) std::fprintf(stderr, "validation: %s\n", m.c_str());
    return summary->validationMessages.empty() ? 0 : 2;
}

int cmdFaps(const std::vector<std::string>& args) {
    bool asJson = false;
    for (const auto& a : args) {
        if (a == "--json")
            asJson = true;
        else
            return fail("faps: unknown argument '" + a + "'");
    }
    auto face = labbra::makeDefaultHead();
    if (!face) return fail(face.error().message);
    if (asJson) {
        nlohmann::json out = nlohmann::json::array();
        for (const auto& f : labbra::fapTable()) {
            nlohmann::json row;
            row["number"] = f.number;
            row["name"] = f.name;
            if (!f.alternativeName.empty()) row["alternative_name"] = f.alternativeName;
            row["group"] = f.group;
            row["unit"] = labbra::toString(f.unit);
            row["bidirectional"] = f.bidirectional;
            row["direction"] = labbra::toString(f.direction);
            row["feature_point"] =
                f.featurePoint.valid() ? nlohmann::json(f.featurePoint.toString()) : nlohmann::json(nullptr);
            row["quantiser_step"] = f.quantiserStep;
            row["description"] = f.description;
            row["implemented"] = face->implementsFap(f.number);
            out.push_back(std::move(row));
        }
        std::cout << out.dump(2) << "\n";
        return 0;
    }
    std::printf("%-3s %-22s %-6s %-3s %-15s %-6s %-4s %s\n", "#", "name", "unit", "U/B", "+direction", "FP", "QP",
                "implemented");
    for (const auto& f : labbra::fapTable())
        std::printf("%-3d %-22s %-6s %-3s %-15s %-6s %-4d %s\n", f.number, std::string(f.name).c_str(),
                    std::string(labbra::toString(f.unit)).c_str(), f.bidirectional ? "B" : "U",
                    std::string(labbra::toString(f.direction)).c_str(),
                    f.featurePoint.valid() ? f.featurePoint.toString().c_str() : "-", f.quantiserStep,
                    face->implementsFap(f.number) ? "yes" : (f.number <= 2 ? "high-level" : "no"));
    return 0;
}

int cmdCheck(const std::vector<std::string>& args) {
    if (args.empty() || args[0] != "gpu") return fail("check: expected 'check gpu'");
    labbra::GpuCheckOptions options;
    for (size_t i = 1; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto number = [&](const char* flag, auto& out) -> bool {
            if (i + 1 >= args.size()) return false;
            try {
                out = static_cast<std::remove_reference_t<decltype(out)>>(std::stoll(args[++i]));
                return true;
            } catch (...) {
                (void)flag;
                return false;
            }
        };
        if (a == "--frames") {
            if (!number("--frames", options.randomFrames)) return fail("--frames expects a number");
        } else if (a == "--seed") {
            if (!number("--seed", options.seed)) return fail("--seed expects a number");
        } else if (a == "--device" && i + 1 < args.size()) {
            options.preferredDevice = args[++i];
        } else if (a == "--validate") {
            options.validation = true;
        } else {
            return fail("check gpu: unknown argument '" + a + "'");
        }
    }
    auto face = labbra::makeDefaultHead();
    if (!face) return fail(face.error().message);
    auto rig = labbra::buildRig(face.value());
    if (!rig) return fail(rig.error().message);
    auto summary = labbra::checkGpuDeformation(face.value(), rig.value(), options);
    if (!summary) return fail(summary.error().message);
    std::printf("%s\n", summary->verdict().c_str());
    if (!summary->bitExact() && !summary->firstMismatch.empty())
        std::printf("first mismatch: %s\n", summary->firstMismatch.c_str());
    for (const auto& m : summary->validationMessages) std::fprintf(stderr, "validation: %s\n", m.c_str());
    return summary->bitExact() && summary->validationMessages.empty() ? 0 : 1;
}

std::string fileSafe(std::string name) {
    std::string out;
    for (char ch : name)
        if (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-') out.push_back(ch);
    return out;
}

int cmdFit(const std::vector<std::string>& args, const char* argv0) {
    std::string corpusDir, modelPath, plotDir, reportPath, writeCorpus;
    labbra::fit::FitOptions options;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&]() -> const std::string* { return i + 1 < args.size() ? &args[++i] : nullptr; };
        const std::string* v = nullptr;
        if (a == "--corpus" && (v = value()))
            corpusDir = *v;
        else if ((a == "-o" || a == "--output") && (v = value()))
            modelPath = *v;
        else if (a == "--plot" && (v = value()))
            plotDir = *v;
        else if (a == "--report" && (v = value()))
            reportPath = *v;
        else if (a == "--write-corpus" && (v = value()))
            writeCorpus = *v;
        else if (a == "--solver" && (v = value())) {
            if (*v == "lbfgs")
                options.solver = labbra::fit::Solver::Lbfgs;
            else if (*v == "bfgs")
                options.solver = labbra::fit::Solver::Bfgs;
            else
                return fail("--solver must be lbfgs or bfgs");
        } else
            return fail("fit: unknown or incomplete argument '" + a + "'");
    }
    labbra::fit::initializeCeresLogging(argv0);
    std::vector<labbra::fit::VcvItem> items;
    if (corpusDir.empty()) {
        auto targets = labbra::italianTargets();
        if (!targets) return fail(targets.error().message);
        auto corpus = labbra::fit::generateSyntheticCorpus(targets.value());
        if (!corpus) return fail(corpus.error().message);
        items = std::move(corpus.value());
        std::printf("corpus: %zu synthetic /'VCV/ items (no real ELITE recordings are public)\n", items.size());
    } else {
        auto corpus = labbra::fit::loadCorpus(corpusDir);
        if (!corpus) return fail(corpus.error().message);
        items = std::move(corpus.value());
        std::printf("corpus: %zu items from %s\n", items.size(), corpusDir.c_str());
    }
    if (!writeCorpus.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(writeCorpus, ec);
        for (const auto& item : items)
            if (auto st = labbra::writeFileAtomically(writeCorpus + "/" + fileSafe(item.name) + ".vcv",
                                                      labbra::fit::writeVcvRecording(item));
                !st)
                return fail(st.error().message);
    }
    const auto start = std::chrono::steady_clock::now();
    std::vector<labbra::fit::ItemFit> fits;
    for (const auto& item : items) {
        auto f = labbra::fit::fitItem(item, options);
        if (!f) return fail(f.error().message);
        fits.push_back(std::move(f.value()));
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    size_t curves = 0;
    for (const auto& f : fits) curves += f.parameters.size() * items.front().repetitions.size();
    const std::string report = labbra::fit::reportJson(fits, items);
    const auto parsed = nlohmann::json::parse(report);
    std::printf("fitted %zu items (%zu curves) in %.2f s (%.0f curves/s), overall RMS %.3f mm, max %.3f mm\n",
                fits.size(), curves, seconds, curves / seconds, parsed["rms_mm"].get<double>(),
                parsed["max_abs_mm"].get<double>());
    if (!modelPath.empty()) {
        if (auto st = labbra::writeFileAtomically(modelPath, labbra::fit::modelJson(fits, items)); !st)
            return fail(st.error().message);
        std::printf("wrote %s\n", modelPath.c_str());
    }
    if (!reportPath.empty()) {
        if (auto st = labbra::writeFileAtomically(reportPath, report); !st) return fail(st.error().message);
        std::printf("wrote %s\n", reportPath.c_str());
    }
    if (!plotDir.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(plotDir, ec);
        size_t written = 0;
        for (size_t i = 0; i < fits.size(); ++i)
            for (const auto& pf : fits[i].parameters) {
                if (pf.articulator != labbra::Articulator::LH && pf.articulator != labbra::Articulator::LW &&
                    pf.articulator != labbra::Articulator::UP && pf.articulator != labbra::Articulator::LP)
                    continue;
                const std::string path = plotDir + "/" + fileSafe(items[i].name) + "_" +
                                         std::string(labbra::toString(pf.articulator)) + ".svg";
                if (auto st = labbra::writeFileAtomically(path, labbra::fit::plotSvg(items[i], pf)); !st)
                    return fail(st.error().message);
                ++written;
            }
        std::printf("wrote %zu figures to %s\n", written, plotDir.c_str());
    }
    return 0;
}

std::vector<std::string> splitList(const std::string& text) {
    std::vector<std::string> out;
    size_t start = 0;
    while (start <= text.size()) {
        const size_t comma = text.find(',', start);
        const std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        if (!item.empty()) out.push_back(item);
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    return out;
}

bool parseShard(const std::string& text, int& index, int& count) {
    const size_t slash = text.find('/');
    if (slash == std::string::npos) return false;
    double i = 0, n = 0;
    const std::string a = text.substr(0, slash), b = text.substr(slash + 1);
    if (!parseNumber(&a, 1, 100000, i) || !parseNumber(&b, 1, 100000, n) || i != std::floor(i) || n != std::floor(n) ||
        i > n)
        return false;
    index = int(i), count = int(n);
    return true;
}

int cmdBatch(const std::vector<std::string>& args, const char* argv0) {
    labbra::BatchOptions options;
    labbra::SlurmOptions slurm;
    bool script = false;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&]() -> const std::string* { return i + 1 < args.size() ? &args[++i] : nullptr; };
        const std::string* v = nullptr;
        double number = 0;
        if ((a == "-o" || a == "--output") && (v = value()))
            options.outputDir = *v;
        else if (a == "--slurm-script")
            script = true;
        else if (a == "--jobs") {
            if (!parseNumber(value(), 1, 64, number) || number != std::floor(number))
                return fail("--jobs takes a whole number 1-64");
            options.jobs = int(number);
        } else if (a == "--shard") {
            v = value();
            if (!v || !parseShard(*v, options.shardIndex, options.shardCount))
                return fail("--shard takes I/N with 1 <= I <= N (shard I of N, counted from 1)");
        } else if (a == "--shards") {
            if (!parseNumber(value(), 1, 100000, number) || number != std::floor(number))
                return fail("--shards takes a whole number 1-100000");
            slurm.shards = int(number);
        } else if (a == "--cpus") {
            if (!parseNumber(value(), 1, 256, number) || number != std::floor(number))
                return fail("--cpus takes a whole number 1-256");
            slurm.cpusPerTask = int(number);
        } else if (a == "--partition" && (v = value()))
            slurm.partition = *v;
        else if (a == "--time" && (v = value()))
            slurm.time = *v;
        else if (a == "--mem" && (v = value()))
            slurm.memory = *v;
        else if (a == "--validate")
            options.validation = true;
        else if (!a.empty() && a[0] != '-' && options.manifestPath.empty())
            options.manifestPath = a;
        else
            return fail("batch: unknown or incomplete argument '" + a + "'");
    }
    if (script) {
        slurm.manifestPath = options.manifestPath;
        slurm.outputDir = options.outputDir;
        std::error_code ec;
        slurm.labbraPath = std::filesystem::read_symlink("/proc/self/exe", ec).string();
        if (ec) slurm.labbraPath = argv0;
        if (!std::filesystem::exists(options.manifestPath)) return fail(options.manifestPath + ": no such manifest");
        auto text = labbra::slurmScript(slurm);
        if (!text) return fail(text.error().message);
        // Slurm opens each task's log in OUTDIR before the task runs: the folder must exist.
        std::filesystem::create_directories(options.outputDir, ec);
        if (ec) return fail(options.outputDir + ": cannot create the output directory");
        std::fputs(text->c_str(), stdout);
        return 0;
    }
    std::string why;
    if (!options.isValid(&why)) return fail("batch: " + why);
    const bool tty = isatty(2);
    options.onProgress = [tty](const labbra::BatchProgress& p) {
        if (!tty) return;
        const int finished = p.done + p.failed + p.skipped;
        const double left = p.itemsPerS > 0 ? (p.total - finished) / p.itemsPerS : 0.0;
        const int width = 30, filled = p.total ? width * finished / p.total : width;
        std::fprintf(stderr, "\r[%s%s] %d/%d items (%d done, %d failed, %d already complete)  %.2f items/s  %s left ",
                     std::string(size_t(filled), '#').c_str(), std::string(size_t(width - filled), '.').c_str(),
                     finished, p.total, p.done, p.failed, p.skipped, p.itemsPerS, formatDuration(left).c_str());
        if (finished == p.total) std::fputc('\n', stderr);
    };
    auto summary = labbra::runBatch(options);
    if (!summary) return fail(summary.error().message);
    for (const auto& f : summary->failures) std::fprintf(stderr, "labbra: %s\n", f.message.c_str());
    std::printf(
        "batch: %d items in this shard (%d of %d), %d rendered, %d already complete, %d failed; %.1f s of speech in "
        "%.1f s\n",
        summary->items, options.shardIndex, options.shardCount, summary->rendered, summary->skipped, summary->failed,
        summary->audioS, summary->wallS);
    std::printf("wrote %s\nwrote %s\n", summary->indexPath.c_str(), summary->failuresPath.c_str());
    return summary->failed > 0 ? 2 : 0;
}

int cmdEvaluate(const std::vector<std::string>& args) {
    if (args.empty() || args[0] != "lipreading")
        return fail("evaluate: the evaluation to run is 'lipreading' (labbra evaluate lipreading ...)");
    labbra::LipreadingOptions options;
    labbra::LipreadingOutputs outputs;
    for (size_t i = 1; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&]() -> const std::string* { return i + 1 < args.size() ? &args[++i] : nullptr; };
        const std::string* v = nullptr;
        double number = 0;
        if ((a == "-o" || a == "--output") && (v = value()))
            outputs.directory = *v;
        else if (a == "--report" && (v = value()))
            outputs.reportPath = *v;
        else if (a == "--consonants" && (v = value()))
            options.consonants = splitList(*v);
        else if (a == "--vowels" && (v = value()))
            options.vowels = splitList(*v);
        else if (a == "--conditions" && (v = value()))
            options.conditions = splitList(*v);
        else if (a == "--repetitions") {
            if (!parseNumber(value(), 2, 50, number) || number != std::floor(number))
                return fail("--repetitions takes a whole number 2-50");
            options.repetitions = int(number);
        } else if (a == "--seed") {
            if (!parseNumber(value(), 0, 4294967295.0, number) || number != std::floor(number))
                return fail("--seed takes a whole number");
            options.seed = uint32_t(number);
        } else if (a == "--size") {
            if (!parseNumber(value(), 64, 2048, number) || number != std::floor(number))
                return fail("--size takes a whole number of pixels 64-2048");
            options.size = int(number);
        } else if (a == "--small-size") {
            if (!parseNumber(value(), 32, 2048, number) || number != std::floor(number))
                return fail("--small-size takes a whole number of pixels 32-2048");
            options.smallSize = int(number);
        } else if (a == "--validate")
            options.validation = true;
        else
            return fail("evaluate lipreading: unknown or incomplete argument '" + a + "'");
    }
    std::string why;
    if (!options.isValid(&why)) return fail("evaluate lipreading: " + why);
    const bool tty = isatty(2);
    const auto start = std::chrono::steady_clock::now();
    options.onProgress = [tty, start](int done, int total) {
        if (!tty) return;
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        const double left = done > 0 ? elapsed * (total - done) / done : 0.0;
        const int width = 30, filled = total ? width * done / total : width;
        std::fprintf(stderr, "\r[%s%s] %d/%d items rendered and read  %s left ",
                     std::string(size_t(filled), '#').c_str(), std::string(size_t(width - filled), '.').c_str(), done,
                     total, formatDuration(left).c_str());
        if (done == total) std::fputc('\n', stderr);
    };
    auto report = labbra::evaluateLipreading(options);
    if (!report) return fail(report.error().message);
    auto written = labbra::writeLipreadingReport(*report, outputs);
    if (!written) return fail(written.error().message);
    std::printf("%d stimuli (%zu consonants x %zu vowels x %d repetitions), %d frames read in %.1f s on %s\n",
                report->stimuli, report->consonants.size(), report->vowels.size(), report->repetitions,
                report->framesRendered, report->wallS, report->deviceName.c_str());
    std::printf("%-14s %9s %9s %13s %13s %12s\n", "condition", "correct", "groups", "p b m vs rest", "f v vs rest",
                "errors in grp");
    for (const auto& c : report->conditions)
        std::printf(
            "%-14s %8.1f%% %8.1f%% %12.1f%% %12.1f%% %11.1f%%   (chance %.1f%%, %.1f%%, %.1f%%, %.1f%%, %.1f%%)\n",
            c.name.c_str(), 100 * c.accuracy, 100 * c.groupAccuracy, 100 * c.bilabialVsRest.accuracy,
            100 * c.labiodentalVsRest.accuracy, 100 * c.errorsWithinGroups, 100 * c.chance, 100 * c.groupChance,
            100 * c.bilabialVsRest.chance, 100 * c.labiodentalVsRest.chance, 100 * c.errorsWithinGroupsChance);
    for (const std::string& path : *written) std::printf("wrote %s\n", path.c_str());
    return 0;
}

int cmdGenerateHead(const std::vector<std::string>& args) {
    std::string regionsPath;
    for (size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "--regions" && i + 1 < args.size())
            regionsPath = args[++i];
        else
            return fail("generate-head: unknown argument '" + args[i] + "'");
    }
    auto head = labbra::generateHeadGeometry();
    if (!head) return fail(head.error().message);
    std::printf("default head: %zu vertices, %zu triangles, %zu vertices on the inner lip contour\n",
                head->summary.vertexCount, head->summary.triangleCount, head->summary.innerLipContourVertices);
    if (!regionsPath.empty()) {
        if (auto st = labbra::writeFileAtomically(regionsPath, labbra::writeFaceDescription(head->description)); !st)
            return fail(st.error().message);
        std::printf("wrote %s\n", regionsPath.c_str());
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    // lavapipe and the frame images allocate megabyte buffers every frame; with glibc's default
    // mmap threshold each one is mapped and page-faulted afresh (measured: 43 -> 15 ms per 512x512
    // frame). Keep them on the heap. A process setting, so it belongs to the program, not the library.
    mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
    mallopt(M_TRIM_THRESHOLD, 64 * 1024 * 1024);
    if (argc < 2) {
        std::fputs(kUsage, stderr);
        return 1;
    }
    const std::string command = argv[1];
    std::vector<std::string> args(argv + 2, argv + argc);
    if (command == "pose") return cmdPose(args);
    if (command == "render") return cmdRender(args);
    if (command == "say") return cmdSay(args);
    if (command == "export") return cmdExport(args);
    if (command == "faps") return cmdFaps(args);
    if (command == "generate-head") return cmdGenerateHead(args);
    if (command == "check") return cmdCheck(args);
    if (command == "fit") return cmdFit(args, argv[0]);
    if (command == "evaluate") return cmdEvaluate(args);
    if (command == "batch") return cmdBatch(args, argv[0]);
    if (command == "help" || command == "--help" || command == "-h") {
        std::fputs(kUsage, stdout);
        return 0;
    }
    return fail("unknown command '" + command + "'\n" + kUsage);
}
