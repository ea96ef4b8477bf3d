#include "labbra/apps/export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "labbra/bridge/high_level_faps.h"
#include "labbra/util/files.h"
#include "util/options.h"

namespace labbra {

bool ExportOptions::isValid(std::string* why) const {
    if (gltfPath.empty() && webDirectory.empty()) return invalid(why, "--gltf OUT.glb or --web DIR is required");
    if (!sayText.empty() && !animationPath.empty())
        return invalid(why, "give one of --fap STREAM.fap, --say TEXT or ANIMATION.json (or none: the neutral face)");
    if (!audioPath.empty() && animationPath.empty())
        return invalid(why, "--audio goes with --fap or an animation (--say makes its own)");
    if (!(fps == 0 || (fps >= 1 && fps <= 240))) return invalid(why, "fps must be in [1, 240]");
    if (drivesOwnShapes(speech.drive) && sayText.empty())
        return invalid(why, "--drive arkit drives speech: it goes with --say TEXT");
    return webDirectory.empty() || render.isValid(why);
}

namespace {

// The frames of the export: speech, an animation file, or none; the audio that goes with them.
struct ExportFrames {
    std::vector<FapFrame> frames;
    double fps = 25;
    std::optional<Speech> speech;
};

Result<ExportFrames> exportFrames(const ExportOptions& o, const Face& face, const DeformRig& rig) {
    ExportFrames out;
    if (!o.sayText.empty()) {
        SayOptions speech = o.speech;
        speech.text = o.sayText;
        if (o.fps > 0) speech.fps = o.fps;
        auto spoken = prepareSpeech(speech, face, rig);
        if (!spoken) return spoken.error();
        out.frames = spoken->frames.faps;
        out.fps = speech.fps;
        out.speech = std::move(spoken.value());
    } else if (!o.animationPath.empty()) {
        auto animation = loadAnimationFile(o.animationPath, face, rig);
        if (!animation) return animation.error();
        out.fps = o.fps > 0 ? o.fps : animation->fps;  // the stream's own rate unless asked
        for (int f = 0; f < int(std::ceil(animation->durationS * out.fps - 1e-9)); ++f)
            out.frames.push_back(animation->evaluate(f / out.fps));
    } else if (o.fps > 0) {
        out.fps = o.fps;
    }
    return out;
}

}  // namespace

Result<ExportSummary> exportFace(const ExportOptions& o) {
    std::string why;
    if (!o.isValid(&why)) return makeError("export: " + why);
    for (const std::string* output : {&o.gltfPath, &o.descriptionPath}) removeStaleTemporaries(*output);
    auto face = loadFace(o.face);
    if (!face) return face.error();
    auto rig = buildRig(*face);
    if (!rig) return rig.error();
    // Speech through the head's own blendshapes: the rig carries them, and the export keeps them
    // as its morph targets, by their own names, with the weights the solve gave.
    const bool ownShapes = !o.sayText.empty() && drivesOwnShapes(o.speech.drive);
    if (ownShapes)
        if (auto st = addMorphTargets(*rig, *face); !st) return st.error();
    auto made = exportFrames(o, *face, *rig);
    if (!made) return made.error();
    // An animation whose expressions (a .fap stream's FAP 2) show through the head's own shapes.
    const bool framesMoveShapes = std::any_of(made->frames.begin(), made->frames.end(), [](const FapFrame& f) {
        return std::any_of(f.morphWeights.begin(), f.morphWeights.end(), [](float w) { return w != 0.f; });
    });
    if (framesMoveShapes && !ownShapes)
        if (auto st = addMorphTargets(*rig, *face); !st) return st.error();
    ExportSummary summary;
    summary.fps = made->fps;
    if (made->speech) summary.warnings = made->speech->warnings;
    if (!o.webDirectory.empty()) {
        WebPlayerOptions web;
        web.directory = o.webDirectory;
        web.render = o.render;
        web.fps = made->fps;
        web.frames = made->frames;
        if (web.frames.empty()) web.frames.push_back({});  // the neutral face, still
        if (made->speech) {
            web.audio = made->speech->audio;
            web.phones = made->speech->alignment.phones;
            web.articulation = made->speech->frames.articulation;
        } else if (!o.audioPath.empty()) {
            auto bytes = readFile(o.audioPath);
            if (!bytes) return bytes.error();
            auto audio = parseWav(*bytes, o.audioPath);
            if (!audio) return audio.error();
            web.audio = std::move(audio.value());
        }
        auto player = exportWebPlayer(*face, *rig, web);
        if (!player) return player.error();
        summary.web = std::move(player.value());
        summary.written.push_back(o.webDirectory + "/");
    }
    if (!o.gltfPath.empty() && !o.face.gltfPath.empty() && drivesOwnShapes(o.speech.drive)) {
        AssetAnimationOptions asset;
        asset.sourcePath = o.face.gltfPath;
        asset.output = o.gltfPath;
        asset.fps = made->fps;
        asset.frames = made->frames;
        auto exported = exportAssetAnimation(*face, asset);
        if (!exported) return exported.error();
        summary.asset = std::move(exported.value());
        summary.written.push_back(o.gltfPath);
        const std::string wavPath = std::filesystem::path(o.gltfPath).replace_extension(".wav").string();
        if (auto st = writeFileAtomically(wavPath, wavBytes(made->speech->audio)); !st) return st.error();
        summary.written.push_back(wavPath);
    } else if (!o.gltfPath.empty()) {
        GltfExportOptions gltf;
        gltf.output = o.gltfPath;
        gltf.descriptionOutput = o.descriptionPath;
        gltf.fps = made->fps;
        gltf.frames = made->frames;
        auto exported = exportGltf(*face, *rig, gltf);
        if (!exported) return exported.error();
        summary.gltf = std::move(exported.value());
        summary.written.push_back(o.gltfPath);
        if (!o.descriptionPath.empty()) summary.written.push_back(o.descriptionPath);
        if (made->speech) {
            const std::string wavPath = std::filesystem::path(o.gltfPath).replace_extension(".wav").string();
            if (auto st = writeFileAtomically(wavPath, wavBytes(made->speech->audio)); !st) return st.error();
            summary.written.push_back(wavPath);
        }
    }
    return summary;
}

std::string ExportSummary::briefReport() const {
    std::string out;
    char line[512];
    if (web) {
        std::snprintf(line, sizeof line,
                      "wrote %s: a web player (%zu files, %.1f s, %d morph targets; serve it, e.g. python3 -m "
                      "http.server -d %s)\n",
                      written.front().c_str(), web->written.size(), web->durationS, web->gltf.morphTargets,
                      written.front().c_str());
        out += line;
    }
    if (asset) {
        std::snprintf(line, sizeof line,
                      "wrote %s: the asset with its own blendshapes animated, %d frames at %g fps, %.1f MB\n",
                      written[web ? 1 : 0].c_str(), asset->frames, fps, double(asset->bytes) / 1e6);
        out += line;
        for (const std::string& n : asset->animatedNodes) out += "  animates " + n + "\n";
        for (size_t i = web ? 2 : 1; i < written.size(); ++i) out += "wrote " + written[i] + "\n";
    }
    if (gltf) {
        std::snprintf(line, sizeof line,
                      "wrote %s: %d vertices, %d morph targets, %d frames at %g fps, %.1f MB; morph animation within "
                      "%.3f mm of the engine\n",
                      written[web ? 1 : 0].c_str(), gltf->vertices, gltf->morphTargets, gltf->frames, fps,
                      double(gltf->bytes) / 1e6, gltf->maxErrorMm);
        out += line;
        for (size_t i = web ? 2 : 1; i < written.size(); ++i) out += "wrote " + written[i] + "\n";
    }
    return out;
}

}  // namespace labbra
