// The web player export (gltf.h): the glTF face and animation, the voice, the tracks, the
// engine's camera and lights as JSON, the page and its three.js.
#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "embedded_data.h"
#include "labbra/bridge/articulation_faps.h"
#include "labbra/interop/gltf.h"
#include "labbra/util/files.h"
#include "util/options.h"

#ifndef LABBRA_THREE_DIR
#define LABBRA_THREE_DIR ""
#endif

namespace labbra {

namespace fs = std::filesystem;

bool WebPlayerOptions::isValid(std::string* why) const {
    if (directory.empty()) return invalid(why, "no output directory (--web DIR)");
    if (frames.empty()) return invalid(why, "nothing to play: the animation has no frames");
    if (!(fps >= 1 && fps <= 240)) return invalid(why, "fps must be in [1, 240]");
    if (!articulation.empty() && articulation.size() != frames.size())
        return invalid(why, "one articulatory state per frame, or none");
    return render.isValid(why);
}

namespace {

double rounded(double v, double unit) { return std::round(v / unit) * unit; }

uint8_t srgbByte(float linear) {
    const float c = std::clamp(linear, 0.f, 1.f);
    const float e = c <= 0.0031308f ? c * 12.92f : 1.055f * std::pow(c, 1.f / 2.4f) - 0.055f;
    return static_cast<uint8_t>(std::lround(e * 255.f));
}

}  // namespace

Result<WebPlayerSummary> exportWebPlayer(const Face& face, const DeformRig& rig, const WebPlayerOptions& o) {
    std::string why;
    if (!o.isValid(&why)) return makeError("web player: " + why);
    const fs::path dir(o.directory);
    const fs::path three(o.threeDirectory.empty() ? std::string(LABBRA_THREE_DIR) : o.threeDirectory);
    // three.js as the page imports it: the module build, the glTF loader and its two helpers.
    const char* threeFiles[] = {"build/three.module.js",
                                "build/three.core.js",
                                "examples/jsm/loaders/GLTFLoader.js",
                                "examples/jsm/utils/BufferGeometryUtils.js",
                                "examples/jsm/utils/SkeletonUtils.js",
                                "LICENSE"};
    for (const char* f : threeFiles)
        if (!fs::exists(three / f))
            return makeError("web player: three.js is not installed (" + (three / f).string() +
                             " is missing; .ci/setup installs it with npm from engine/web/package.json)");
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) return makeError(o.directory + ": cannot create the directory (" + ec.message() + ")");
    WebPlayerSummary summary;
    summary.durationS = double(o.frames.size()) / o.fps;

    GltfExportOptions go;
    go.output = (dir / "face.glb").string();
    go.fps = o.fps;
    go.frames = o.frames;
    auto gltf = exportGltf(face, rig, go);
    if (!gltf) return gltf.error();
    summary.gltf = *gltf;
    summary.written.push_back(go.output);

    Audio audio = o.audio;
    if (audio.samples.empty()) audio.samples.assign(size_t(std::ceil(summary.durationS * audio.sampleRate)), 0);
    summary.durationS = std::max(summary.durationS, audio.durationS());
    auto write = [&](const std::string& name, std::string_view bytes) -> Status {
        const std::string path = (dir / name).string();
        if (auto st = writeFileAtomically(path, bytes); !st) return st;
        summary.written.push_back(path);
        return {};
    };
    if (auto st = write("speech.wav", wavBytes(audio)); !st) return st.error();

    // The tracks: given, or measured on the face the page shows.
    std::vector<ArticulatoryState> articulation = o.articulation;
    if (articulation.empty()) {
        std::vector<Vec3> positions, normals;
        for (const FapFrame& f : o.frames) {
            deform(rig, f, positions, normals);
            articulation.push_back(measureArticulation(face, positions));
        }
    }
    nlohmann::ordered_json tracks;
    tracks["fps"] = o.fps;
    for (Articulator a : {Articulator::LH, Articulator::LW, Articulator::UP, Articulator::LP}) {
        std::vector<double> values;
        for (const ArticulatoryState& s : articulation) values.push_back(rounded(s[a], 0.001));
        tracks[std::string(toString(a))] = values;
    }
    nlohmann::ordered_json phones = nlohmann::ordered_json::array();
    for (const PhoneSegment& p : o.phones)
        if (p.phone != "#") {
            const PhoneInfo* info = findPhone(p.phone);
            phones.push_back({{"phone", p.phone},
                              {"ipa", info ? std::string(info->ipa) : p.phone},
                              {"start", rounded(p.startS, 1e-4)},
                              {"end", rounded(p.endS, 1e-4)}});
        }
    tracks["phones"] = phones;
    if (auto st = write("tracks.json", tracks.dump() + "\n"); !st) return st.error();

    // The engine's camera and lights, so the page frames and lights the face as the renderer does.
    nlohmann::ordered_json info;
    info["format"] = "labbra-web-player";
    info["width"] = o.render.width;
    info["height"] = o.render.height;
    info["fps"] = o.fps;
    info["duration_s"] = rounded(summary.durationS, 1e-4);
    info["background_srgb"] = {srgbByte(o.render.background.x), srgbByte(o.render.background.y),
                               srgbByte(o.render.background.z)};
    nlohmann::ordered_json views;
    float fov = 0;
    for (View v : {View::Front, View::Profile}) {
        const CameraPose pose = cameraPose(v, o.render.zoom, o.render.lookAtMm, framingOf(face));
        fov = pose.fovYRad;
        views[std::string(toString(v))] = {{"eye_mm", {pose.eyeMm.x, pose.eyeMm.y, pose.eyeMm.z}},
                                           {"target_mm", {pose.targetMm.x, pose.targetMm.y, pose.targetMm.z}}};
    }
    info["camera"] = {{"fov_y_deg", double(fov) * 180.0 / 3.14159265358979323846}, {"views", views}};
    const Vec3 k = o.render.keyLightDirection, f = o.render.fillLightDirection;
    info["lights"] = {{"key", {k.x, k.y, k.z, o.render.keyLightIntensity}},
                      {"fill", {f.x, f.y, f.z, o.render.fillLightIntensity}}};
    if (auto st = write("labbra.json", info.dump(1) + "\n"); !st) return st.error();

    if (auto st = write("index.html", embedded::web_index_html()); !st) return st.error();
    if (auto st = write("player.js", embedded::web_player_js()); !st) return st.error();
    for (const char* name : threeFiles) {
        auto bytes = readFile((three / name).string());
        if (!bytes) return bytes.error();
        fs::create_directories((dir / "lib/three" / name).parent_path(), ec);
        if (auto st = write((fs::path("lib/three") / name).string(), *bytes); !st) return st.error();
    }
    return summary;
}

}  // namespace labbra
