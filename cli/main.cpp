// labbra: the command-line tool. A thin layer: each subcommand fills the library's Options struct
// from its arguments (CLI11), makes one library call and prints the Summary's own report. Errors
// go to stderr with a non-zero exit code; `labbra --help` and `labbra COMMAND --help` list it all.
#include <malloc.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "labbra/apps/align.h"
#include "labbra/apps/batch.h"
#include "labbra/apps/export.h"
#include "labbra/apps/human_test.h"
#include "labbra/apps/lipreading.h"
#include "labbra/apps/pose.h"
#include "labbra/apps/render.h"
#include "labbra/apps/speak.h"
#include "labbra/face/head.h"
#include "labbra/face/scanned_head.h"
#include "labbra/fitting/expressions.h"
#include "labbra/fitting/fitting.h"
#include "labbra/gpu/check.h"
#include "labbra/media/scene.h"
#include "labbra/util/files.h"

namespace {

using labbra::Status;

// What a handler returns: the exit code, or an error message (exit code 1).
struct Failure {
    std::string message;
};
Failure failure(const std::string& message) { return {message}; }

// --text-file FILE, or - for standard input: the text, and the name errors give it.
std::optional<Failure> readTextFile(const std::string& path, std::string& text, std::string& source) {
    if (path == "-") {
        std::stringstream in;
        in << std::cin.rdbuf();
        text = in.str();
        source = "stdin";
        return std::nullopt;
    }
    auto read = labbra::readFile(path);
    if (!read) return failure(read.error().message);
    text = std::move(read.value());
    source = path;
    return std::nullopt;
}

// One number parser for the values the CLI splits itself (WxH, I/N, X,Y,Z): the whole text must be
// the number, nothing after it ("2x" is not 2).
template <class T>
bool parseWhole(std::string_view text, T& out) {
    const char* end = text.data() + text.size();
    auto [ptr, ec] = std::from_chars(text.data(), end, out);
    return ec == std::errc() && ptr == end;
}

bool parseSize(const std::string& text, int& w, int& h) {
    const size_t x = text.find('x');
    return x != std::string::npos && parseWhole(std::string_view(text).substr(0, x), w) &&
           parseWhole(std::string_view(text).substr(x + 1), h);
}

// Validators whose message says what the option expects ("--slow: expects a fraction ...").
CLI::Validator oneOf(std::vector<std::string> values, const std::string& message) {
    return CLI::Validator(
        [values, message](std::string& s) { return std::count(values.begin(), values.end(), s) ? "" : message; }, "",
        "oneOf");
}
CLI::Validator within(double lo, double hi, const std::string& message) {
    return CLI::Validator(
        [=](std::string& s) {
            double v = 0;
            return parseWhole(s, v) && v >= lo && v <= hi ? "" : message;
        },
        "", "within");
}

std::vector<std::string> splitList(const std::string& text, char separator = ',') {
    std::vector<std::string> out;
    std::stringstream in(text);
    for (std::string item; std::getline(in, item, separator);)
        if (!item.empty()) out.push_back(item);
    return out;
}

// One progress bar for every long operation, on stderr and only when it is a terminal.
void showProgress(int done, int total, double elapsedS, const std::string& what) {
    if (!isatty(2)) return;
    const double left = done > 0 ? elapsedS * (total - done) / done : 0.0;
    const int width = 30, filled = total ? width * done / total : width;
    std::fprintf(stderr, "\r[%s%s] %d/%d %s  %d:%02d left ", std::string(size_t(filled), '#').c_str(),
                 std::string(size_t(width - filled), '.').c_str(), done, total, what.c_str(), int(left) / 60,
                 int(left) % 60);
    if (done == total) std::fputc('\n', stderr);
}
auto frameProgress() {
    return [](const labbra::RenderProgress& p) { showProgress(p.framesDone, p.frameCount, p.elapsedS, "frames"); };
}

// ---- Option groups declared once, shared by the subcommands ----

// --scene, --view, --size, --supersample (and for pose the camera): a scene file gives the
// defaults, the flags override it.
struct RenderFlags {
    std::string scene, view, size, lookAt;
    float supersample = 0;
    float shadows = -1;
    int samples = 0;
    float zoom = 0;
    bool both = false;  // "--view both": front and profile side by side
    void add(CLI::App& app, bool allowBoth, bool camera) {
        allowBoth_ = allowBoth;
        app.add_option("--scene", scene, "scene file (scenes/*.json): camera, lights, view, size");
        app.add_option("--view", view,
                       allowBoth ? "front, profile, three-quarter or both" : "front, profile or three-quarter");
        app.add_option("--size", size, "WxH in pixels, e.g. 512x512");
        app.add_option("--supersample", supersample,
                       "anti-aliasing: render N x N larger and filter (1, 1.5, 2, 3 or 4; default 1.5)");
        app.add_option("--shadows", shadows,
                       "the key light's soft cast shadows, 0 to 1 (0.85: a studio's; default off: a frame takes 1.65x "
                       "the time with them on lavapipe)");
        if (!camera) return;
        app.add_option("--samples", samples, "MSAA samples (1, 2, 4, 8)");
        app.add_option("--zoom", zoom, "1 frames the head, 4 the mouth");
        app.add_option(
            "--look-at", lookAt,
            "X,Y,Z: the point the camera looks at (mm, the default head's frame; another face is framed alike)");
    }
    labbra::Result<labbra::Scene> apply() const {
        auto text = scene.empty() ? labbra::Result<std::string>(std::string(labbra::defaultSceneJson()))
                                  : labbra::readFile(scene);
        if (!text) return text.error();
        auto s = labbra::parseScene(*text, scene.empty() ? "scenes/default.json" : scene);
        if (!s) return s.error();
        if (allowBoth_ && view == "both") {
            s->layout = labbra::Layout::SideBySide;
        } else if (!view.empty()) {
            auto v = labbra::parseView(view);
            if (!v)
                return labbra::makeError(allowBoth_ ? "--view must be front, profile, three-quarter or both"
                                                    : "--view must be front, profile or three-quarter");
            s->render.view = *v;
            s->layout = labbra::Layout::Single;
        }
        if (!size.empty() && !parseSize(size, s->render.width, s->render.height))
            return labbra::makeError("--size expects WxH, e.g. 512x512");
        if (supersample) s->render.supersample = supersample;
        if (shadows >= 0) {
            if (shadows > 1) return labbra::makeError("--shadows expects a strength from 0 to 1");
            s->render.shadowStrength = shadows;
        }
        if (samples) s->render.samples = samples;
        if (zoom) s->render.zoom = zoom;
        if (!lookAt.empty()) {
            const auto xyz = splitList(lookAt);
            if (xyz.size() != 3 || !parseWhole(xyz[0], s->render.lookAtMm.x) ||
                !parseWhole(xyz[1], s->render.lookAtMm.y) || !parseWhole(xyz[2], s->render.lookAtMm.z))
                return labbra::makeError("--look-at expects X,Y,Z in mm");
        }
        return s;
    }

private:
    bool allowBoth_ = false;
};

// --face FACE.glb DESCRIPTION.json: a glTF head instead of the default one.
// --mesh NAME, repeatable, one name each time (so that say's text may follow it).
void addMeshOption(CLI::App& app, std::vector<std::string>& meshes) {
    app.add_option("--mesh", meshes, "NAME: a mesh of the glTF file that makes the face (repeatable)")
        ->expected(1)
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
        ->allow_extra_args(false);
}

struct FaceFlag {
    std::vector<std::string> paths, meshes;
    std::optional<uint64_t> identitySeed;
    std::string identityCoefficients;
    void add(CLI::App& app) {
        // Exactly two values: what follows them is the command's own (say's text).
        app.add_option("--face", paths,
                       "FACE.glb DESCRIPTION.json: your own glTF head (docs/interop.md); DESCRIPTION.json may be "
                       "'auto': its feature points placed from its own ARKit shapes")
            ->expected(2)
            ->allow_extra_args(false);
        addMeshOption(app, meshes);
        auto* seed =
            app.add_option("--identity", identitySeed,
                           "SEED: another of the default head's speakers, drawn from the seed (docs/default_head.md)");
        app.add_option("--identity-coeffs", identityCoefficients,
                       "FILE.json: a speaker's identity coefficients ({\"identity_coefficients\": [...]})")
            ->excludes(seed);
    }
    labbra::FaceSource source(const std::string& zonesPath) const {
        labbra::FaceSource s{zonesPath, paths.size() == 2 ? paths[0] : "",
                             paths.size() == 2 && paths[1] != "auto" ? paths[1] : "", meshes};
        s.identitySeed = identitySeed;
        s.identityCoefficientsPath = identityCoefficients;
        return s;
    }
};

void addValidate(CLI::App& app, bool& validation) {
    app.add_flag("--validate", validation, "Vulkan validation and synchronization validation (fail on any message)");
}

void addOutput(CLI::App& app, std::string& output, const std::string& what) {
    app.add_option("-o,--output", output, what)->required();
}

// The subcommands register their options on the app, and return the handler to run after parsing.
using Handler = std::function<std::variant<int, Failure>()>;
struct Command {
    CLI::App* app;
    Handler run;
};

Command addPose(CLI::App& app) {
    auto* cmd = app.add_subcommand("pose", "one pose of the face as a PNG");
    auto options = std::make_shared<labbra::PoseOptions>();
    auto flags = std::make_shared<RenderFlags>();
    auto faps = std::make_shared<std::vector<std::string>>();
    auto face = std::make_shared<FaceFlag>();
    cmd->add_option("--fap", *faps, "NAME_OR_NUMBER=VALUE in FAP units (repeatable), e.g. open_jaw=600")
        ->expected(1)
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
    cmd->add_option("--phone", options->phone,
                    "an Italian phone's lip target (e.g. a1, p, f, u1), as speech poses it; --fap adds on top");
    auto expression = std::make_shared<std::string>();
    cmd->add_option("--expression", *expression,
                    "NAME[=INTENSITY]: one of the six expressions (joy, sadness, anger, fear, disgust, surprise) "
                    "at 0..63 (default 63), as FAP 2 poses it; on the default head through its scanned shapes");
    auto shapes = std::make_shared<std::vector<std::string>>();
    cmd->add_option("--shape", *shapes,
                    "NAME=WEIGHT: one of the head's own shapes (e.g. mouthSmile_L=0.8, the default head's scanned "
                    "expressions or an avatar's ARKit targets), weight 0..1 (repeatable)")
        ->expected(1)
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
    auto zones = std::make_shared<std::string>();
    cmd->add_option("--zones", *zones, "zones.json replacing the default head's");
    flags->add(*cmd, false, true);
    face->add(*cmd);
    addValidate(*cmd, options->validation);
    addOutput(*cmd, options->outputPath, "the PNG to write");
    return {cmd, [=]() -> std::variant<int, Failure> {
                if (!expression->empty()) {
                    const size_t eq = expression->find('=');
                    options->expression = expression->substr(0, eq);
                    if (eq != std::string::npos) {
                        const std::string value = expression->substr(eq + 1);
                        char* end = nullptr;
                        const long intensity = std::strtol(value.c_str(), &end, 10);
                        if (value.empty() || *end != '\0' || intensity < 0 || intensity > 63)
                            return failure("--expression " + *expression +
                                           ": the intensity must be a whole number in 0..63");
                        options->expressionIntensity = int(intensity);
                    }
                }
                options->ownShapes.clear();
                for (const std::string& s : *shapes) {
                    const size_t eq = s.find('=');
                    char* end = nullptr;
                    const std::string value = eq == std::string::npos ? "" : s.substr(eq + 1);
                    const float weight = std::strtof(value.c_str(), &end);
                    if (eq == std::string::npos || eq == 0 || value.empty() || *end != '\0' ||
                        !(weight >= 0.f && weight <= 1.f))
                        return failure("--shape " + s + ": expected NAME=WEIGHT with a weight in [0, 1]");
                    options->ownShapes.emplace_back(s.substr(0, eq), weight);
                }
                auto scene = flags->apply();
                if (!scene) return failure(scene.error().message);
                options->render = scene->render;
                options->face = face->source(zones->empty() ? scene->zonesPath : *zones);
                for (const std::string& f : *faps)
                    if (auto st = labbra::parseFapAssignment(f, options->faps); !st) return failure(st.error().message);
                auto summary = labbra::renderPose(*options);
                if (!summary) return failure(summary.error().message);
                std::printf("%s\n", summary->briefReport().c_str());
                for (const auto& m : summary->validationMessages) std::fprintf(stderr, "validation: %s\n", m.c_str());
                return summary->validationMessages.empty() ? 0 : 2;
            }};
}

Command addRender(CLI::App& app) {
    auto* cmd = app.add_subcommand("render", "an animation (.json or .fap) or the demo as MP4 or PNG frames");
    auto options = std::make_shared<labbra::RenderFileOptions>();
    auto flags = std::make_shared<RenderFlags>();
    auto layout = std::make_shared<std::string>();
    cmd->add_option("animation", options->animationPath, "ANIMATION.json or STREAM.fap (docs/animation.md)");
    cmd->add_option("--demo", options->demoSeconds, "the built-in demo animation, this many seconds");
    cmd->add_option("--layout", *layout, "single or side-by-side");
    flags->add(*cmd, false, false);
    cmd->add_option("--fps", options->fps, "frames per second (default: the animation's)");
    cmd->add_option("--audio", options->video.audioPath, "a WAV muxed into the MP4");
    auto face = std::make_shared<FaceFlag>();
    face->add(*cmd);
    auto drive = std::make_shared<std::string>("faps");
    cmd->add_option("--drive", *drive,
                    "faps (as the animation says), arkit (its lips and lids retargeted onto the head's own "
                    "ARKit blendshapes) or visemes (onto its own viseme_* targets)")
        ->check(oneOf({"faps", "arkit", "visemes"}, "must be faps, arkit or visemes"));
    addValidate(*cmd, options->video.validation);
    addOutput(*cmd, options->video.output, "OUT.mp4, or a directory for PNG frames");
    return {cmd, [=]() -> std::variant<int, Failure> {
                auto scene = flags->apply();
                if (!scene) return failure(scene.error().message);
                options->drive = labbra::parseFaceDrive(*drive).value_or(labbra::FaceDrive::Faps);
                options->video.render = scene->render;
                options->video.layout = scene->layout;
                options->video.zonesPath = scene->zonesPath;
                options->face = face->source(scene->zonesPath);
                if (*layout == "single" || *layout == "side-by-side")
                    options->video.layout = *layout == "single" ? labbra::Layout::Single : labbra::Layout::SideBySide;
                else if (!layout->empty())
                    return failure("--layout must be single or side-by-side");
                options->video.onProgress = frameProgress();
                auto summary = labbra::renderAnimationFile(*options);
                if (!summary) return failure(summary.error().message);
                std::printf("%s\n", summary->briefReport().c_str());
                return 0;
            }};
}

Command addSay(CLI::App& app) {
    auto* cmd = app.add_subcommand("say", "Italian text (or a recording and its phones) as a talking-head video");
    auto options = std::make_shared<labbra::SayOptions>();
    auto flags = std::make_shared<RenderFlags>();
    auto textFile = std::make_shared<std::string>();
    auto align = std::make_shared<std::vector<std::string>>();
    auto model = std::make_shared<std::string>("rbf");
    auto captions = std::make_shared<std::string>();
    auto* text = cmd->add_option("text,--text", options->text, "the Italian text to say");
    cmd->add_option("--text-file", *textFile, "read the text from FILE (- for standard input)")->excludes(text);
    cmd->add_option("--align", *align, "AUDIO.wav PHONES.(TextGrid|segs|pho|lab): your recording and its phones")
        ->expected(2)
        ->allow_extra_args(false);
    cmd->add_option("--audio", options->recordingPath,
                    "REC.wav: your recording of the text; its phones are found by aligning it with Festival's");
    cmd->add_option("--voice", options->festival.voice, "Festival voice: pc (male) or lp (female)")
        ->check(oneOf({"pc", "lp"}, "must be pc (male) or lp (female)"));
    cmd->add_option("--fps", options->fps, "frames per second")
        ->check(within(1, 240, "expects a frame rate in [1, 240]"));
    flags->add(*cmd, true, false);
    cmd->add_option("--model", *model, "coarticulation: rbf or cohen-massaro")
        ->check(oneOf({"rbf", "cohen-massaro"}, "must be rbf or cohen-massaro"));
    cmd->add_option("--slow", options->slow, "play at this fraction of the speed, pitch kept (0.1-1)")
        ->check(within(0.1, 1.0, "expects a fraction of the normal speed in [0.1, 1], e.g. 0.5"));
    cmd->add_option("--captions", *captions, "phones or words")
        ->check(oneOf({"phones", "words"}, "must be phones or words"));
    cmd->add_flag("--still", options->still, "no blinks, head motion, gaze or brow motion");
    cmd->add_flag_callback(
        "--no-gaze", [options] { options->liveliness.gaze = false; }, "the eyes look straight ahead, still");
    cmd->add_flag_callback(
        "--no-brows", [options] { options->liveliness.brows = false; }, "no brow raises on stressed syllables");
    cmd->add_option("--seed", options->liveliness.seed, "seed of the blinks, head motion, gaze and brows");
    auto face = std::make_shared<FaceFlag>();
    face->add(*cmd);
    auto drive = std::make_shared<std::string>("faps");
    cmd->add_option("--drive", *drive,
                    "what moves the lips: faps (the engine's rig), arkit (the head's own ARKit blendshapes) or "
                    "visemes (its own viseme_* targets, Oculus' 15)")
        ->check(oneOf({"faps", "arkit", "visemes"}, "must be faps, arkit or visemes"));
    cmd->add_option("--weights", options->weightsPath,
                    "with --drive arkit: also write the per-frame blendshape weights (.json or .csv)");
    addValidate(*cmd, options->validation);
    addOutput(*cmd, options->output, "OUT.mp4, or a directory for PNG frames");
    cmd->add_option("--fap", options->fapPath, "also write the MPEG-4 FAP stream");
    cmd->add_option("--tracks", options->tracksPath, "also write the articulatory tracks (CSV, mm)");
    cmd->add_option("--wav", options->wavPath, "also write the audio");
    cmd->add_option("--textgrid", options->textGridPath, "also write the phones and words (Praat TextGrid)");
    return {cmd, [=]() -> std::variant<int, Failure> {
                auto scene = flags->apply();
                if (!scene) return failure(scene.error().message);
                options->render = scene->render;
                options->layout = scene->layout;
                options->face = face->source(scene->zonesPath);
                options->drive = labbra::parseFaceDrive(*drive).value_or(labbra::FaceDrive::Faps);
                if (text->count() && options->text.empty()) return failure("text: the text is empty (nothing to say)");
                if (align->size() == 2) options->alignAudioPath = (*align)[0], options->alignPath = (*align)[1];
                options->coarticulation.model =
                    *model == "rbf" ? labbra::CoarticulationModel::Rbf : labbra::CoarticulationModel::CohenMassaro;
                if (!captions->empty())
                    options->captions = *captions == "phones" ? labbra::Captions::Phones : labbra::Captions::Words;
                if (!textFile->empty()) {
                    if (auto read = readTextFile(*textFile, options->text, options->textSource)) return *read;
                    if (options->text.empty())
                        return failure(options->textSource + ": the text is empty (nothing to say)");
                }
                options->onProgress = frameProgress();
                auto summary = labbra::say(*options);
                if (!summary) return failure(summary.error().message);
                for (const std::string& w : summary->warnings) std::fprintf(stderr, "labbra: warning: %s\n", w.c_str());
                std::printf("%s", summary->briefReport().c_str());
                return 0;
            }};
}

Command addAlign(CLI::App& app) {
    auto* cmd = app.add_subcommand("align", "a recording and its text -> its phones and words (Praat TextGrid)");
    auto options = std::make_shared<labbra::AlignOptions>();
    auto textFile = std::make_shared<std::string>();
    cmd->add_option("recording", options->recordingPath, "REC.wav (any PCM or float format, rate, channels)")
        ->required();
    auto* text = cmd->add_option("text,--text", options->text, "what the recording says (Italian)");
    cmd->add_option("--text-file", *textFile, "read the text from FILE (- for standard input)")->excludes(text);
    cmd->add_option("--voice", options->festival.voice, "the Festival voice to align with: pc (male) or lp (female)")
        ->check(oneOf({"pc", "lp"}, "must be pc (male) or lp (female)"));
    cmd->add_option("--textgrid", options->textGridPath, "OUT.TextGrid: phones, words and confidence tiers")
        ->required();
    return {cmd, [=]() -> std::variant<int, Failure> {
                if (!textFile->empty())
                    if (auto read = readTextFile(*textFile, options->text, options->textSource)) return *read;
                if (options->text.find_first_not_of(" \t\r\n") == std::string::npos)
                    return failure(options->textSource + ": the text is empty (the recording's transcript is needed)");
                auto summary = labbra::alignRecording(*options);
                if (!summary) return failure(summary.error().message);
                for (const std::string& w : summary->warnings) std::fprintf(stderr, "labbra: warning: %s\n", w.c_str());
                std::printf("%s", summary->briefReport().c_str());
                return 0;
            }};
}

Command addExport(CLI::App& app) {
    auto* cmd = app.add_subcommand("export", "the face and its animation as glTF 2.0 or a web player");
    auto options = std::make_shared<labbra::ExportOptions>();
    auto flags = std::make_shared<RenderFlags>();
    auto fapPath = std::make_shared<std::string>();
    cmd->add_option("--gltf", options->gltfPath, "OUT.glb: morph targets and animation");
    cmd->add_option("--web", options->webDirectory, "DIR: a static web player (serve it with any static server)");
    auto* fap = cmd->add_option("--fap", *fapPath, "animate with an MPEG-4 FAP stream");
    auto* say = cmd->add_option("--say", options->sayText, "animate with Italian text (writes OUT.wav too)");
    cmd->add_option("animation", options->animationPath, "animate with ANIMATION.json")->excludes(fap)->excludes(say);
    fap->excludes(say);
    cmd->add_option("--voice", options->speech.festival.voice, "pc or lp")
        ->check(oneOf({"pc", "lp"}, "must be pc (male) or lp (female)"));
    cmd->add_flag("--still", options->speech.still, "no blinks, head motion, gaze or brow motion");
    cmd->add_flag_callback(
        "--no-gaze", [options] { options->speech.liveliness.gaze = false; }, "the eyes look straight ahead, still");
    cmd->add_flag_callback(
        "--no-brows", [options] { options->speech.liveliness.brows = false; }, "no brow raises on stressed syllables");
    auto drive = std::make_shared<std::string>("faps");
    cmd->add_option("--drive", *drive,
                    "with --say, what moves the lips: faps (the engine's rig), arkit or visemes (the head's own "
                    "ARKit blendshapes or viseme_* targets, exported as its morph targets with their weights)")
        ->check(oneOf({"faps", "arkit", "visemes"}, "must be faps, arkit or visemes"));
    cmd->add_option("--fps", options->fps, "frames per second")
        ->check(within(1, 240, "expects a frame rate in [1, 240]"));
    cmd->add_option("--audio", options->audioPath, "a WAV for the web player of an animation file");
    cmd->add_option("--face-description", options->descriptionPath, "also write the face description (JSON)");
    auto face = std::make_shared<FaceFlag>();
    face->add(*cmd);
    flags->add(*cmd, false, false);
    return {cmd, [=]() -> std::variant<int, Failure> {
                auto scene = flags->apply();
                if (!scene) return failure(scene.error().message);
                options->render = scene->render;
                options->face = face->source(scene->zonesPath);
                options->speech.drive = labbra::parseFaceDrive(*drive).value_or(labbra::FaceDrive::Faps);
                if (!fapPath->empty()) options->animationPath = *fapPath;
                if (say->count() && options->sayText.empty())
                    return failure("text: the text is empty (nothing to say)");
                auto summary = labbra::exportFace(*options);
                if (!summary) return failure(summary.error().message);
                for (const std::string& w : summary->warnings) std::fprintf(stderr, "labbra: warning: %s\n", w.c_str());
                std::printf("%s", summary->briefReport().c_str());
                return 0;
            }};
}

Command addFaps(CLI::App& app) {
    auto* cmd = app.add_subcommand("faps", "the 68 FAPs: unit, direction, feature point, implemented?");
    auto json = std::make_shared<bool>(false);
    cmd->add_flag("--json", *json, "as a JSON array");
    return {cmd, [=]() -> std::variant<int, Failure> {
                auto face = labbra::makeDefaultHead();
                if (!face) return failure(face.error().message);
                std::fputs((*json ? labbra::fapListingJson(*face) : labbra::fapListing(*face)).c_str(), stdout);
                return 0;
            }};
}

Command addCheck(CLI::App& app) {
    auto* cmd = app.add_subcommand("check", "self-checks")->require_subcommand(1);
    auto* gpu = cmd->add_subcommand("gpu", "the compute shaders against the CPU reference, float by float");
    auto options = std::make_shared<labbra::GpuCheckOptions>();
    gpu->add_option("--frames", options->randomFrames, "random FAP frames after the single-FAP ones");
    gpu->add_option("--seed", options->seed, "seed of the random frames");
    gpu->add_option("--device", options->preferredDevice, "substring of the device name, e.g. llvmpipe");
    auto noMorph = std::make_shared<bool>(false);
    gpu->add_flag("--no-blendshapes", *noMorph, "check the FAP rig alone, not the head's own blendshapes with it");
    addValidate(*gpu, options->validation);
    return {cmd, [=]() -> std::variant<int, Failure> {
                options->morphTargets = !*noMorph;
                auto summary = labbra::checkGpuDeformation(*options);
                if (!summary) return failure(summary.error().message);
                std::printf("%s\n", summary->briefReport().c_str());
                for (const auto& m : summary->validationMessages) std::fprintf(stderr, "validation: %s\n", m.c_str());
                return summary->bitExact() && summary->validationMessages.empty() ? 0 : 1;
            }};
}

Command addFit(CLI::App& app, const char* argv0) {
    auto* cmd = app.add_subcommand("fit", "fit the Italian lip model (RBF, quasi-Newton) to a corpus");
    auto options = std::make_shared<labbra::fit::CorpusFitOptions>();
    auto solver = std::make_shared<std::string>("bfgs");
    cmd->add_option("--corpus", options->corpusDirectory, "a directory of .vcv recordings (default: synthetic)");
    cmd->add_option("-o,--output", options->modelPath, "the model JSON the engine loads");
    cmd->add_option("--plot", options->plotDirectory, "a directory for the figures (SVG)");
    cmd->add_option("--report", options->reportPath, "fit statistics per curve (JSON)");
    cmd->add_option("--solver", *solver, "lbfgs or bfgs")->check(oneOf({"lbfgs", "bfgs"}, "must be lbfgs or bfgs"));
    cmd->add_option("--write-corpus", options->corpusCopyDirectory, "also write the corpus as .vcv files");
    return {cmd, [=]() -> std::variant<int, Failure> {
                options->fit.solver = *solver == "lbfgs" ? labbra::fit::Solver::Lbfgs : labbra::fit::Solver::Bfgs;
                labbra::fit::initializeCeresLogging(argv0);
                auto summary = labbra::fit::fitCorpus(*options);
                if (!summary) return failure(summary.error().message);
                std::printf("%s", summary->briefReport().c_str());
                return 0;
            }};
}

Command addBatch(CLI::App& app, const char* argv0) {
    auto* cmd = app.add_subcommand("batch", "a JSONL manifest of utterances, one folder per item (docs/batch.md)");
    auto options = std::make_shared<labbra::BatchOptions>();
    auto slurm = std::make_shared<labbra::SlurmOptions>();
    auto shard = std::make_shared<std::string>();
    auto script = std::make_shared<bool>(false);
    cmd->add_option("manifest", options->manifestPath, "MANIFEST.jsonl")->required();
    addOutput(*cmd, options->outputDir, "OUTDIR: one folder per item, index.jsonl, failures.jsonl");
    cmd->add_option("--jobs", options->jobs, "workers, each with its own Festival and Vulkan device")
        ->check(CLI::Range(1, 64));
    cmd->add_option("--shard", *shard, "I/N: only shard I of N (counted from 1)");
    cmd->add_flag("--slurm-script", *script, "print an sbatch job-array script instead of rendering");
    cmd->add_option("--shards", slurm->shards, "with --slurm-script: array tasks")->check(CLI::Range(1, 100000));
    cmd->add_option("--cpus", slurm->cpusPerTask, "with --slurm-script: CPUs (and workers) per task")
        ->check(CLI::Range(1, 256));
    cmd->add_option("--partition", slurm->partition, "with --slurm-script: #SBATCH --partition");
    cmd->add_option("--time", slurm->time, "with --slurm-script: #SBATCH --time, e.g. 02:00:00");
    cmd->add_option("--mem", slurm->memory, "with --slurm-script: #SBATCH --mem, e.g. 8G");
    addValidate(*cmd, options->validation);
    return {cmd, [=]() -> std::variant<int, Failure> {
                if (!shard->empty()) {
                    const auto parts = splitList(*shard, '/');
                    if (parts.size() != 2 || !parseWhole(parts[0], options->shardIndex) ||
                        !parseWhole(parts[1], options->shardCount) || options->shardIndex < 1 ||
                        options->shardIndex > options->shardCount)
                        return failure("--shard takes I/N with 1 <= I <= N (shard I of N, counted from 1)");
                }
                if (*script) {
                    slurm->manifestPath = options->manifestPath;
                    slurm->outputDir = options->outputDir;
                    std::error_code ec;
                    slurm->labbraPath = std::filesystem::read_symlink("/proc/self/exe", ec).string();
                    if (ec) slurm->labbraPath = argv0;
                    auto text = labbra::prepareSlurmBatch(*slurm);
                    if (!text) return failure(text.error().message);
                    std::fputs(text->c_str(), stdout);
                    return 0;
                }
                const auto start = std::chrono::steady_clock::now();
                options->onProgress = [start](const labbra::BatchProgress& p) {
                    const double elapsed =
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                    showProgress(p.done + p.failed + p.skipped, p.total, elapsed, "items");
                };
                auto summary = labbra::runBatch(*options);
                if (!summary) return failure(summary.error().message);
                for (const auto& f : summary->failures) std::fprintf(stderr, "labbra: %s\n", f.message.c_str());
                std::printf("%s", summary->briefReport().c_str());
                return summary->failed > 0 ? 2 : 0;
            }};
}

Command addEvaluate(CLI::App& app) {
    auto* cmd = app.add_subcommand("evaluate", "measurements of the face")->require_subcommand(1);
    auto* lip = cmd->add_subcommand("lipreading", "render /'VCV/ items, read the lips from the pixels, score them");
    auto options = std::make_shared<labbra::LipreadingOptions>();
    auto outputs = std::make_shared<labbra::LipreadingOutputs>();
    auto consonants = std::make_shared<std::string>(), vowels = std::make_shared<std::string>();
    auto conditions = std::make_shared<std::string>();
    lip->add_option("-o,--output", outputs->directory, "the report's directory");
    lip->add_option("--report", outputs->reportPath, "the JSON report (default: DIR/report.json)");
    lip->add_option("--consonants", *consonants, "p,b,m,... (Festival names; default: all 21)");
    lip->add_option("--vowels", *vowels, "a,i,u");
    lip->add_option("--conditions", *conditions, "front,profile,front-profile,front-small,mouth-small");
    lip->add_option("--repetitions", options->repetitions, "repetitions of each item")->check(CLI::Range(2, 50));
    lip->add_option("--seed", options->seed, "seed of the variability");
    lip->add_option("--size", options->size, "pixels of the front and profile renders")->check(CLI::Range(64, 2048));
    lip->add_option("--small-size", options->smallSize, "pixels of the small conditions")->check(CLI::Range(32, 2048));
    auto lipFace = std::make_shared<FaceFlag>();
    lipFace->add(*lip);
    addValidate(*lip, options->validation);
    auto* al = cmd->add_subcommand("alignment", "the aligner's boundary errors on speech with known phone boundaries");
    auto alignOptions = std::make_shared<labbra::AlignmentEvaluationOptions>();
    auto alignConditions = std::make_shared<std::string>();
    al->add_option("--report", alignOptions->reportPath, "the JSON report");
    al->add_option("--corpus", alignOptions->corpusDirectory, "DIR of NAME.wav + NAME.TextGrid (+ NAME.txt) pairs");
    al->add_option("--conditions", *alignConditions,
                   "cross_speaker_clean,cross_speaker_noise,cross_speaker_reverb,espeak_clean,corpus");
    al->add_option("--sentences", alignOptions->sentences, "test sentences per condition")->check(CLI::Range(1, 200));
    al->add_option("--seed", alignOptions->seed, "seed of the test speakers' variability");
    auto* human = cmd->add_subcommand(
        "human-test", "write a consonant identification test for people: clips, a browser page, the key");
    auto humanOptions = std::make_shared<labbra::HumanTestOptions>();
    auto humanDir = std::make_shared<std::string>();
    auto humanConsonants = std::make_shared<std::string>(), humanVowels = std::make_shared<std::string>();
    auto humanConditions = std::make_shared<std::string>(), humanSnr = std::make_shared<std::string>();
    auto humanSize = std::make_shared<int>(512);
    human->add_option("-o,--output", *humanDir, "the test's folder (new or empty)")->required();
    human->add_option("--consonants", *humanConsonants, "p,b,m,... (Festival names; default: all 21)");
    human->add_option("--vowels", *humanVowels, "a,i,u");
    human->add_option("--repetitions", humanOptions->repetitions, "tokens of each consonant and vowel")
        ->check(CLI::Range(1, 20));
    human->add_option("--conditions", *humanConditions,
                      "video,audio-noise,audiovisual-noise (also audio, audiovisual: without noise)");
    human->add_option("--snr", *humanSnr, "the noisy conditions' SNRs in dB, e.g. --snr -6,-12");
    human->add_option("--replays", humanOptions->replays, "more plays a listener may ask for")->check(CLI::Range(0, 5));
    human->add_option("--padding", humanOptions->paddingS, "seconds of rest before and after each token");
    human->add_option("--stretch", humanOptions->durationStretch,
                      "Festival's Duration_Stretch: 1 its running-speech timing (the pixel reader's), 1.5-2 a word "
                      "said on its own");
    human->add_option("--title", humanOptions->title, "the page's title");
    human->add_option("--speaker", humanOptions->identity,
                      "the speaker's name in the key (default: the identity's seed or file, else \"default\")");
    human->add_option("--seed", humanOptions->seed, "seed of the tokens, the noise and the clip numbers");
    human
        ->add_option("--identities", humanOptions->identities,
                     "several speakers: the default head's identities from these seeds (e.g. 3,7,12; at most 8), "
                     "each saying every token")
        ->delimiter(',');
    human->add_option("--size", *humanSize, "pixels of the (square) video")->check(CLI::Range(64, 2048));
    auto humanFace = std::make_shared<FaceFlag>();
    humanFace->add(*human);
    addValidate(*human, humanOptions->validation);
    auto* results = cmd->add_subcommand("human-results", "score the answers of a human test against its key");
    auto resultFiles = std::make_shared<std::vector<std::string>>();
    auto resultOutputs = std::make_shared<labbra::LipreadingOutputs>();
    resultOutputs->directory = "human-results";
    results->add_option("files", *resultFiles, "the test's key.json and the answers-*.json files")->required();
    results->add_option("-o,--output", resultOutputs->directory, "the report's directory");
    results->add_option("--report", resultOutputs->reportPath, "the JSON report (default: DIR/report.json)");
    auto pixelReport = std::make_shared<std::string>();
    results->add_option("--pixel-report", *pixelReport,
                        "a pixel reader's report.json (evaluate lipreading), scored beside the people's");
    auto* expr = cmd->add_subcommand(
        "expressions", "fit FAPs to the scanned expressions: how far the MPEG-4 rig is from a real face, in mm");
    auto exprOptions = std::make_shared<labbra::fit::ExpressionFitOptions>();
    auto exprOutputs = std::make_shared<labbra::fit::ExpressionOutputs>();
    auto exprShapes = std::make_shared<std::string>(), writeLipRegion = std::make_shared<std::string>();
    expr->add_option("-o,--output", exprOutputs->directory, "figures (scan, FAP fit, error) and report.json");
    expr->add_option("--report", exprOutputs->reportPath, "the JSON report (default: DIR/report.json)");
    expr->add_option("--shapes", *exprShapes, "jawOpen,mouthSmile_L,jawOpen+mouthClose,... (default: the 24 scored)");
    expr->add_option("--zones", exprOptions->zonesPath, "a zones.json (the head's mm) to score instead of the rig's");
    expr->add_option("--lip-region", exprOptions->lipRegionPath,
                     "the lip region's vertex set (default: the committed)");
    expr->add_option("--face-weight", exprOptions->faceWeight, "the fit's weight on the face outside the lips")
        ->check(CLI::Range(0.0, 1.0));
    expr->add_option("--iterations", exprOptions->maxIterations, "Levenberg-Marquardt iterations at most")
        ->check(CLI::Range(1, 1000));
    exprOptions->threads = int(std::max(1u, std::thread::hardware_concurrency()));
    expr->add_option("--threads", exprOptions->threads, "threads (default: every core)")->check(CLI::Range(1, 256));
    expr->add_option("--figure-size", exprOutputs->figureSize, "pixels of each figure panel")
        ->check(CLI::Range(64, 2048));
    expr->add_option("--write-lip-region", *writeLipRegion,
                     "derive the lip region from its rule and write it (fitting/data/ict_lip_region.json), then stop");
    auto exprFace = std::make_shared<FaceFlag>();
    exprFace->add(*expr);
    addValidate(*expr, exprOutputs->validation);
    return {
        cmd, [=]() -> std::variant<int, Failure> {
            if (expr->parsed()) {
                if (!writeLipRegion->empty()) {
                    auto region = labbra::fit::deriveLipRegion();
                    if (!region) return failure(region.error().message);
                    if (auto st = labbra::writeFileAtomically(*writeLipRegion, labbra::fit::writeLipRegion(*region));
                        !st)
                        return failure(st.error().message);
                    std::printf("lip region: %zu vertices\nwrote %s\n", region->size(), writeLipRegion->c_str());
                    return 0;
                }
                const labbra::FaceSource source = exprFace->source("");
                if (!source.gltfPath.empty())
                    return failure("evaluate expressions: --face " + source.gltfPath +
                                   ": the match is against the default head's scanned shapes; a glTF head has "
                                   "none here");
                auto identity = labbra::identityOf(source);
                if (!identity) return failure(identity.error().message);
                exprOptions->identity = std::move(identity.value());
                if (!exprShapes->empty()) exprOptions->shapes = splitList(*exprShapes);
                auto report = labbra::fit::evaluateExpressions(*exprOptions);
                if (!report) return failure(report.error().message);
                auto written = labbra::fit::writeExpressionReport(*report, *exprOptions, *exprOutputs);
                if (!written) return failure(written.error().message);
                std::printf("%s", report->briefReport().c_str());
                for (const std::string& path : *written) std::printf("wrote %s\n", path.c_str());
                return 0;
            }
            if (human->parsed()) {
                if (!humanConsonants->empty()) humanOptions->consonants = splitList(*humanConsonants);
                if (!humanVowels->empty()) humanOptions->vowels = splitList(*humanVowels);
                if (!humanConditions->empty()) {
                    humanOptions->presentations.clear();
                    for (const std::string& c : splitList(*humanConditions)) {
                        auto p = labbra::presentationNamed(c);
                        if (!p)
                            return failure("--conditions: '" + c +
                                           "' is not video, audio, audiovisual, audio-noise or audiovisual-noise");
                        humanOptions->presentations.push_back(*p);
                    }
                }
                if (!humanSnr->empty()) {
                    humanOptions->snrDb.clear();
                    for (const std::string& v : splitList(*humanSnr)) {
                        char* end = nullptr;
                        const double db = std::strtod(v.c_str(), &end);
                        if (v.empty() || *end != 0) return failure("--snr: '" + v + "' is not a number of dB");
                        humanOptions->snrDb.push_back(db);
                    }
                }
                humanOptions->render.width = humanOptions->render.height = *humanSize;
                humanOptions->face = humanFace->source("");
                // The key names the speaker: the identity chosen, unless named otherwise.
                if (humanOptions->identity == "default" && humanFace->identitySeed)
                    humanOptions->identity = "identity-" + std::to_string(*humanFace->identitySeed);
                if (humanOptions->identity == "default" && !humanFace->identityCoefficients.empty())
                    humanOptions->identity = std::filesystem::path(humanFace->identityCoefficients).stem().string();
                const auto start = std::chrono::steady_clock::now();
                humanOptions->onProgress = [start](int done, int total) {
                    const double elapsed =
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                    showProgress(done, total, elapsed, "steps (tokens spoken, then rendered)");
                };
                auto summary = labbra::writeHumanTest(*humanOptions, *humanDir);
                if (!summary) return failure(summary.error().message);
                std::printf("%s\n", summary->briefReport().c_str());
                return 0;
            }
            if (results->parsed()) {
                labbra::HumanResultsOptions scoring;
                scoring.inputs = *resultFiles;
                scoring.pixelReportPath = *pixelReport;
                auto report = labbra::scoreHumanResults(scoring);
                if (!report) return failure(report.error().message);
                auto written = labbra::writeHumanResults(*report, *resultOutputs);
                if (!written) return failure(written.error().message);
                std::printf("%s", report->briefReport().c_str());
                for (const std::string& path : *written) std::printf("wrote %s\n", path.c_str());
                return 0;
            }
            if (al->parsed()) {
                if (!alignConditions->empty()) alignOptions->conditions = splitList(*alignConditions);
                alignOptions->onProgress = [](const std::string& condition, int done, int total) {
                    std::fprintf(stderr, "\r%s: %d/%d   ", condition.c_str(), done + 1, total);
                };
                auto report = labbra::evaluateAlignment(*alignOptions);
                std::fprintf(stderr, "\n");
                if (!report) return failure(report.error().message);
                std::printf("%s", report->briefReport().c_str());
                if (!alignOptions->reportPath.empty()) std::printf("wrote %s\n", alignOptions->reportPath.c_str());
                return 0;
            }
            if (!consonants->empty()) options->consonants = splitList(*consonants);
            if (!vowels->empty()) options->vowels = splitList(*vowels);
            if (!conditions->empty()) options->conditions = splitList(*conditions);
            options->face = lipFace->source("");
            const auto start = std::chrono::steady_clock::now();
            options->onProgress = [start](int done, int total) {
                const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                showProgress(done, total, elapsed, "items rendered and read");
            };
            auto report = labbra::evaluateLipreading(*options);
            if (!report) return failure(report.error().message);
            auto written = labbra::writeLipreadingReport(*report, *outputs);
            if (!written) return failure(written.error().message);
            std::printf("%s", report->briefReport().c_str());
            for (const std::string& path : *written) std::printf("wrote %s\n", path.c_str());
            return 0;
        }};
}

Command addGenerateHead(CLI::App& app) {
    auto* cmd = app.add_subcommand("generate-head", "generate the procedural head (and its region map)");
    auto regions = std::make_shared<std::string>();
    cmd->add_option("--regions", *regions, "write the region map (regions.json format)");
    auto rigTemplate = std::make_shared<std::string>();
    cmd->add_option("--template", *rigTemplate,
                    "write the rig template's positions (engine/data/default_head/template.bin)");
    return {
        cmd, [=]() -> std::variant<int, Failure> {
            auto head = labbra::generateHeadGeometry();
            if (!head) return failure(head.error().message);
            std::printf("%s\n", head->summary.briefReport().c_str());
            if (!regions->empty()) {
                if (auto st = labbra::writeFileAtomically(*regions, labbra::writeFaceDescription(head->description));
                    !st)
                    return failure(st.error().message);
                std::printf("wrote %s\n", regions->c_str());
            }
            if (!rigTemplate->empty()) {
                if (auto st = labbra::writeFileAtomically(*rigTemplate, labbra::encodeRigTemplate(head->mesh)); !st)
                    return failure(st.error().message);
                std::printf("wrote %s\n", rigTemplate->c_str());
            }
            return 0;
        }};
}

Command addRig(CLI::App& app) {
    auto* cmd = app.add_subcommand("rig", "what the rig of your glTF head derived, and whether it works");
    auto paths = std::make_shared<std::vector<std::string>>();
    auto meshes = std::make_shared<std::vector<std::string>>();
    auto zones = std::make_shared<std::string>(), report = std::make_shared<std::string>();
    cmd->add_option("files", *paths, "HEAD.glb DESCRIPTION.json (or 'auto': placed from its own ARKit shapes)")
        ->expected(2)
        ->required();
    addMeshOption(*cmd, *meshes);
    cmd->add_option("--zones", *zones, "zones.json (default: the default head's)");
    cmd->add_option("--report", *report, "also write the report as JSON");
    auto sheet = std::make_shared<std::string>();
    auto sheetFaps = std::make_shared<std::vector<std::string>>();
    cmd->add_option("--sheet", *sheet, "also draw the rig (PNG): regions, feature points and pivots, FAP zones");
    cmd->add_option("--sheet-fap", *sheetFaps, "a FAP whose zone the sheet draws, by name or number (repeatable)");
    return {cmd, [=]() -> std::variant<int, Failure> {
                labbra::GltfFaceOptions o;
                o.gltfPath = (*paths)[0];
                o.descriptionPath = (*paths)[1] == "auto" ? "" : (*paths)[1];
                o.zonesPath = *zones;
                o.meshes = *meshes;
                labbra::GltfFaceSummary summary;
                auto face = labbra::loadGltfFace(o, &summary);
                if (!face) return failure(face.error().message);
                auto described = labbra::describeRig(*face, summary);
                if (!described) return failure(described.error().message);
                std::printf("%s", described->text().c_str());
                if (!report->empty()) {
                    if (auto st = labbra::writeFileAtomically(*report, described->json()); !st)
                        return failure(st.error().message);
                    std::printf("wrote %s\n", report->c_str());
                }
                if (!sheet->empty()) {
                    labbra::RigSheetOptions so;
                    if (!sheetFaps->empty()) so.faps.clear();
                    for (const std::string& f : *sheetFaps) {
                        labbra::FapFrame probe;
                        if (auto st = labbra::parseFapAssignment(f + "=1", probe); !st)
                            return failure("--sheet-fap " + f + ": " + st.error().message);
                        for (int n = 1; n <= labbra::kFapCount; ++n)
                            if (probe[n] != 0.f) so.faps.push_back(n);
                    }
                    auto image = labbra::drawRigSheet(*face, so);
                    if (!image) return failure(image.error().message);
                    if (auto st = labbra::writePng(*image, *sheet); !st) return failure(st.error().message);
                    std::printf("wrote %s\n", sheet->c_str());
                }
                return 0;
            }};
}

Command addDescribeHead(CLI::App& app) {
    auto* cmd =
        app.add_subcommand("describe-head", "how the default head (the ICT scan) was rigged: parts, fits, zones");
    auto table = std::make_shared<bool>(false);
    cmd->add_flag("--feature-points", *table,
                  "also the 84 feature points as a Markdown table: point, vertex, how chosen");
    return {cmd, [=]() -> std::variant<int, Failure> {
                labbra::ScannedHeadSummary summary;
                auto face = labbra::makeScannedHead({}, &summary);
                if (!face) return failure(face.error().message);
                std::printf("%s\n", summary.briefReport().c_str());
                if (*table) std::printf("\n%s", summary.rig.featurePointTableMarkdown().c_str());
                return 0;
            }};
}

// CLI11's messages in the tool's voice, naming the subcommand that was being parsed: "labbra pose:
// unknown argument '--frobnicate'", "labbra: unknown command 'fly'".
std::string failureMessage(const CLI::App* app, const CLI::Error& e) {
    std::string name = app->get_name();
    while (!app->get_subcommands().empty()) {
        app = app->get_subcommands().front();
        name += " " + app->get_name();
    }
    std::string message = e.what();
    const std::string extra = "The following argument was not expected: ";
    if (dynamic_cast<const CLI::ExtrasError*>(&e) && message.starts_with(extra))
        message = std::string(app->get_parent() ? "unknown argument '" : "unknown command '") +
                  message.substr(extra.size()) + "'";
    if (dynamic_cast<const CLI::RequiredError*>(&e) && !app->get_subcommands({}).empty()) {
        message = "expected one of:";
        for (const CLI::App* sub : app->get_subcommands({})) message += " " + sub->get_name();
    }
    return name + ": " + message + " (" + name + " --help lists the options)\n";
}

}  // namespace

int main(int argc, char** argv) {
    // lavapipe and the frame images allocate megabyte buffers every frame; with glibc's default
    // mmap threshold each one is mapped and page-faulted afresh (measured: 43 -> 15 ms per 512x512
    // frame). Keep them on the heap. A process setting, so it belongs to the program, not the library.
    mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
    mallopt(M_TRIM_THRESHOLD, 64 * 1024 * 1024);
    CLI::App app{"labbra: an MPEG-4 talking head that speaks Italian (README.md, docs/)", "labbra"};
    app.require_subcommand(1);
    app.failure_message(failureMessage);
    const Command commands[] = {addSay(app),      addAlign(app), addRender(app),       addPose(app),
                                addExport(app),   addFaps(app),  addFit(app, argv[0]), addBatch(app, argv[0]),
                                addEvaluate(app), addCheck(app), addGenerateHead(app), addDescribeHead(app),
                                addRig(app)};
    app.add_subcommand("help", "this list")->callback([&] { throw CLI::CallForHelp(); });
    if (argc < 2) {
        std::fputs(app.help().c_str(), stderr);
        return 2;
    }
    if (argv[1][0] != '-' &&
        !std::any_of(std::begin(commands), std::end(commands),
                     [&](const Command& c) { return c.app->check_name(argv[1]); }) &&
        std::string_view(argv[1]) != "help") {
        std::fprintf(stderr, "labbra: unknown command '%s' (labbra --help lists the commands)\n", argv[1]);
        return 2;
    }
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2;  // help is a success; a usage error is exit code 2
    }
    for (const Command& command : commands) {
        if (!command.app->parsed()) continue;
        const auto result = command.run();
        if (const auto* f = std::get_if<Failure>(&result)) {
            std::fprintf(stderr, "labbra: %s\n", f->message.c_str());
            return 1;
        }
        return std::get<int>(result);
    }
    return 1;
}
