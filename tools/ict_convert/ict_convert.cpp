// labbra_ict_convert: turns the ICT-FaceKit Light model (its FaceXModel/ folder of OBJ files and
// vertex_indices.json) into the compact files the engine vendors in engine/data/ict_head/
// (docs/default_head.md): the neutral mesh, every expression shape and the identity modes, in mm,
// quantised, with a manifest that records the parts, the landmarks and a SHA-256 per file.
//
//   tar xJf FaceXModel.tar.xz && labbra_ict_convert FaceXModel engine/data/ict_head
//
// The kit's vertex order and count are kept; only the polygons of parts the engine does not draw
// are left out (the lacrimal fluid, eye blend and eye occlusion meshes, made for Unreal's eye
// shaders). The output is deterministic: the same kit gives the same bytes.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "face/packed_mesh.h"
#include "labbra/util/files.h"
#include "util/sha256.h"
#include "util/text_tokens.h"

namespace fs = std::filesystem;
using labbra::Error;
using labbra::Result;
using labbra::Status;

namespace {

constexpr int kKitVertices = 26719;
constexpr float kStepMm = 0.01f;
constexpr float kCmToMm = 10.f;

// The kit's geometry table (its README, "Face Model Topology", "Eyeball Details", "Teeth
// Details"): vertex ranges, first and last inclusive. The teeth and eyeballs are split further
// into what the rig needs. `drawn` = false: the polygons are culled, the vertices kept.
struct KitPart {
    const char* name;
    int first, last;
    bool drawn;
};
constexpr KitPart kParts[] = {
    {"face", 0, 9408, true},
    {"head_neck", 9409, 11247, true},
    {"mouth_socket", 11248, 13293, true},
    {"eye_socket_l", 13294, 13677, true},
    {"eye_socket_r", 13678, 14061, true},
    {"gums_tongue", 14062, 17038, true},
    {"upper_teeth", 17039, 19246, true},
    {"lower_teeth", 19247, 21450, true},
    {"sclera_l", 21451, 22220, true},
    {"iris_l", 22221, 23020, true},
    {"sclera_r", 23021, 23790, true},
    {"iris_r", 23791, 24590, true},
    {"lacrimal_fluid_l", 24591, 24794, false},
    {"lacrimal_fluid_r", 24795, 24998, false},
    {"eye_blend_l", 24999, 25022, false},
    {"eye_blend_r", 25023, 25046, false},
    {"eye_occlusion_l", 25047, 25198, false},
    {"eye_occlusion_r", 25199, 25350, false},
    {"eyelashes_l", 25351, 26034, true},
    {"eyelashes_r", 26035, 26718, true},
};

struct ObjMesh {
    std::vector<std::array<double, 3>> positions;
    std::vector<std::array<double, 2>> uvs;
    std::vector<std::vector<std::array<int, 2>>> polygons;  // (vertex, uv) per corner, 0-based
};

Result<ObjMesh> readObj(const fs::path& path, bool withPolygons) {
    auto text = labbra::readFile(path.string());
    if (!text) return text.error();
    ObjMesh mesh;
    labbra::text::LineReader lines(text.value());
    std::string_view line;
    while (lines.next(line)) {
        const auto fail = [&](const std::string& why) {
            return Error{path.string() + ":" + std::to_string(lines.number()) + ": " + why};
        };
        if (line.rfind("v ", 0) == 0 || line.rfind("vt ", 0) == 0) {
            const bool uv = line[1] == 't';
            double c[3] = {0, 0, 0};
            const int n = uv ? 2 : 3;
            std::string copy(line.substr(uv ? 3 : 2));
            const char* s = copy.c_str();
            for (int i = 0; i < n; ++i) {
                char* end = nullptr;
                c[i] = std::strtod(s, &end);
                if (end == s || !std::isfinite(c[i])) return fail("expected " + std::to_string(n) + " numbers");
                s = end;
            }
            if (uv)
                mesh.uvs.push_back({c[0], c[1]});
            else
                mesh.positions.push_back({c[0], c[1], c[2]});
        } else if (withPolygons && line.rfind("f ", 0) == 0) {
            std::vector<std::array<int, 2>> polygon;
            std::string copy(line.substr(2));
            const char* s = copy.c_str();
            while (*s) {
                while (*s == ' ' || *s == '\t' || *s == '\r') ++s;
                if (!*s) break;
                char* end = nullptr;
                const long v = std::strtol(s, &end, 10);
                long t = 0;
                if (end == s) return fail("expected a vertex index");
                s = end;
                if (*s == '/') {
                    ++s;
                    t = std::strtol(s, &end, 10);
                    s = end;
                    while (*s && *s != ' ' && *s != '\t' && *s != '\r') ++s;  // skip a normal index
                }
                if (v < 1 || t < 1) return fail("expected 1-based vertex/uv indices");
                polygon.push_back({int(v - 1), int(t - 1)});
            }
            if (polygon.size() != 3 && polygon.size() != 4)
                return fail("polygon with " + std::to_string(polygon.size()) + " corners");
            mesh.polygons.push_back(std::move(polygon));
        }
    }
    if (mesh.positions.size() != size_t(kKitVertices))
        return Error{path.string() + ": " + std::to_string(mesh.positions.size()) + " vertices, the kit has " +
                     std::to_string(kKitVertices)};
    for (const auto& polygon : mesh.polygons)
        for (const auto& corner : polygon)
            if (corner[0] >= kKitVertices || corner[1] >= int(mesh.uvs.size()))
                return Error{path.string() + ": a polygon corner is out of range"};
    return mesh;
}

int16_t quantise(double mm, const std::string& what) {
    const double steps = std::round(mm / kStepMm);
    if (steps < -32767 || steps > 32767) {
        std::fprintf(stderr, "labbra_ict_convert: %s: %.2f mm does not fit the int16 range\n", what.c_str(), mm);
        std::exit(1);
    }
    return static_cast<int16_t>(steps);
}

const KitPart* partOf(int vertex) {
    for (const KitPart& p : kParts)
        if (vertex >= p.first && vertex <= p.last) return &p;
    return nullptr;
}

struct Written {
    std::string name;
    size_t bytes;
    std::string sha256;
};

Status writeOutput(const fs::path& dir, const std::string& name, const std::string& bytes, std::vector<Written>& log) {
    if (auto st = labbra::writeFileAtomically((dir / name).string(), bytes); !st) return st;
    log.push_back({name, bytes.size(), labbra::sha256Hex(bytes)});
    return {};
}

int fail(const Error& e) {
    std::fprintf(stderr, "labbra_ict_convert: %s\n", e.message.c_str());
    return 1;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr,
                     "usage: labbra_ict_convert FACEXMODEL_DIR OUTPUT_DIR\n"
                     "  FACEXMODEL_DIR: the kit's FaceXModel folder (tar xJf FaceXModel.tar.xz)\n");
        return 2;
    }
    const fs::path kit = argv[1];
    const fs::path out = argv[2];
    std::error_code ec;
    fs::create_directories(out / "expressions", ec);
    if (ec) return fail(Error{out.string() + ": " + ec.message()});

    auto neutral = readObj(kit / "generic_neutral_mesh.obj", true);
    if (!neutral) return fail(neutral.error());
    labbra::PackedMesh packed;
    packed.positionStepMm = kStepMm;
    packed.positions.resize(kKitVertices);
    packed.uvs.assign(kKitVertices, {0, 0});
    for (int v = 0; v < kKitVertices; ++v)
        for (int c = 0; c < 3; ++c)
            packed.positions[v][c] =
                quantise(neutral->positions[v][c] * kCmToMm, "neutral vertex " + std::to_string(v));
    // One UV per vertex, from the first polygon corner that names it: the seams of the kit's
    // layout run along the face/scalp border and inside the mouth, where the procedural albedo
    // is smooth (docs/default_head.md).
    std::vector<bool> hasUv(kKitVertices, false);
    size_t culled = 0;
    for (const auto& polygon : neutral->polygons) {
        const KitPart* part = partOf(polygon[0][0]);
        for (const auto& corner : polygon) {
            if (hasUv[corner[0]]) continue;
            hasUv[corner[0]] = true;
            const auto& uv = neutral->uvs[corner[1]];
            for (int c = 0; c < 2; ++c)
                packed.uvs[corner[0]][c] =
                    static_cast<uint16_t>(std::clamp(std::round(uv[c] / packed.uvStep), 0.0, 65535.0));
        }
        if (!part || !part->drawn) {
            ++culled;
            continue;
        }
        // The skin parts (face, scalp, mouth and eye sockets) share border polygons; a culled part
        // must not: its polygons are dropped whole.
        for (const auto& corner : polygon)
            if (!partOf(corner[0])->drawn)
                return fail(Error{"generic_neutral_mesh.obj: a polygon joins a culled part to a drawn one"});
        packed.polygonSizes.push_back(static_cast<uint8_t>(polygon.size()));
        for (const auto& corner : polygon) packed.polygonCorners.push_back(static_cast<uint16_t>(corner[0]));
    }
    std::vector<Written> written;
    if (auto st = writeOutput(out, "neutral.bin", labbra::encodePackedMesh(packed), written); !st)
        return fail(st.error());

    // Every expression shape: the OBJ files that are neither the neutral mesh nor identity modes.
    std::vector<std::string> shapeNames;
    for (const auto& entry : fs::directory_iterator(kit, ec)) {
        const std::string name = entry.path().filename().string();
        if (entry.path().extension() != ".obj" || name == "generic_neutral_mesh.obj" || name.rfind("identity", 0) == 0)
            continue;
        shapeNames.push_back(entry.path().stem().string());
    }
    if (ec) return fail(Error{kit.string() + ": " + ec.message()});
    std::sort(shapeNames.begin(), shapeNames.end());
    if (shapeNames.empty()) return fail(Error{kit.string() + ": no expression shapes found"});
    nlohmann::json shapes = nlohmann::json::object();
    for (const std::string& name : shapeNames) {
        auto shape = readObj(kit / (name + ".obj"), false);
        if (!shape) return fail(shape.error());
        labbra::PackedShape delta;
        delta.baseVertexCount = kKitVertices;
        delta.stepMm = kStepMm;
        double maxMm = 0;
        for (int v = 0; v < kKitVertices; ++v) {
            std::array<int16_t, 3> d{};
            bool moved = false;
            for (int c = 0; c < 3; ++c) {
                // Quantised against the quantised neutral, so neutral + delta is the shape to 5 um.
                const int16_t target =
                    quantise(shape->positions[v][c] * kCmToMm, name + " vertex " + std::to_string(v));
                d[c] = static_cast<int16_t>(target - packed.positions[v][c]);
                moved |= d[c] != 0;
            }
            if (!moved) continue;
            delta.vertices.push_back(static_cast<uint16_t>(v));
            delta.deltas.push_back(d);
            maxMm =
                std::max(maxMm, std::sqrt(double(d[0]) * d[0] + double(d[1]) * d[1] + double(d[2]) * d[2]) * kStepMm);
        }
        const std::string file = "expressions/" + name + ".bin";
        if (auto st = writeOutput(out, file, labbra::encodePackedShape(delta), written); !st) return fail(st.error());
        shapes[name] = {{"file", file},
                        {"moved_vertices", delta.vertices.size()},
                        {"max_displacement_mm", std::round(maxMm * 100) / 100}};
    }

    // The identity modes (identity000.obj ... identity099.obj: the neutral mesh plus one PCA
    // mode each, already scaled to a standard deviation): every vertex moves, so each mode is a
    // dense shape, its difference from the neutral mesh quantised directly (not the difference
    // of two quantised meshes, whose rounding noise would not compress), then deflated.
    nlohmann::json identities = nlohmann::json::array();
    for (int mode = 0;; ++mode) {
        char name[32];
        std::snprintf(name, sizeof name, "identity%03d", mode);
        if (!fs::exists(kit / (std::string(name) + ".obj"), ec)) break;
        auto shape = readObj(kit / (std::string(name) + ".obj"), false);
        if (!shape) return fail(shape.error());
        labbra::DenseShape dense;
        dense.stepMm = kStepMm;
        dense.deltas.resize(kKitVertices);
        double maxMm = 0, sumSquares = 0;
        for (int v = 0; v < kKitVertices; ++v) {
            double length2 = 0;
            for (int c = 0; c < 3; ++c) {
                const double mm = (shape->positions[v][c] - neutral->positions[v][c]) * kCmToMm;
                dense.deltas[v][c] = quantise(mm, std::string(name) + " vertex " + std::to_string(v));
                length2 += mm * mm;
            }
            maxMm = std::max(maxMm, std::sqrt(length2));
            sumSquares += length2;
        }
        const std::string file = "identities/" + std::string(name) + ".bin";
        fs::create_directories(out / "identities", ec);
        if (auto st = writeOutput(out, file, labbra::encodeDenseShape(dense), written); !st) return fail(st.error());
        identities.push_back({{"file", file},
                              {"max_displacement_mm", std::round(maxMm * 100) / 100},
                              {"rms_displacement_mm", std::round(std::sqrt(sumSquares / kKitVertices) * 100) / 100}});
    }

    auto indicesText = labbra::readFile((kit / "vertex_indices.json").string());
    if (!indicesText) return fail(indicesText.error());
    nlohmann::json landmarks;
    try {
        landmarks = nlohmann::json::parse(indicesText.value()).at("idx_to_landmark_verts");
    } catch (const std::exception& e) {
        return fail(Error{(kit / "vertex_indices.json").string() + ": idx_to_landmark_verts: " + e.what()});
    }
    if (!landmarks.is_array() || landmarks.size() != 68)
        return fail(Error{"vertex_indices.json: idx_to_landmark_verts is not 68 indices"});

    nlohmann::json parts = nlohmann::json::array();
    for (const KitPart& p : kParts)
        parts.push_back(
            {{"name", p.name}, {"first_vertex", p.first}, {"vertex_count", p.last - p.first + 1}, {"drawn", p.drawn}});
    nlohmann::json files = nlohmann::json::object();
    for (const Written& w : written) files[w.name] = {{"bytes", w.bytes}, {"sha256", w.sha256}};
    nlohmann::json manifest = {
        {"format", "labbra-packed-head"},
        {"version", 1},
        {"name", "ict_head"},
        {"source", "ICT-FaceKit Light (FaceXModel), USC Institute for Creative Technologies, MIT licence: see LICENSE"},
        {"generator", "labbra_ict_convert (tools/ict_convert)"},
        {"units", "mm; +x the face's own left, +y up, +z forward"},
        {"vertex_count", kKitVertices},
        {"culled_polygons", culled},
        {"parts", parts},
        {"landmarks_multipie68", landmarks},
        {"shapes", shapes},
        {"identity_modes", identities},
        {"files", files},
    };
    if (auto st = labbra::writeFileAtomically((out / "manifest.json").string(), manifest.dump(1) + "\n"); !st)
        return fail(st.error());
    std::printf("labbra_ict_convert: %zu files, %zu polygons kept, %zu culled, %zu shapes, %zu identity modes -> %s\n",
                written.size(), packed.polygonSizes.size(), culled, shapeNames.size(), identities.size(),
                out.string().c_str());
    return 0;
}
