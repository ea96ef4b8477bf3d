// The vendored ICT head (labbra/face/scanned_head.h): the packed files are read and checked
// against their manifest, the quads split into triangles, the head rigged by autoRig, and the
// surfaces painted (the kit has no albedo).
#include "labbra/face/scanned_head.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <tuple>

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/trigonometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "face/packed_mesh.h"
#include "face/spatial.h"
#include "labbra/util/files.h"
#include "util/embedded_files.h"
#include "util/glm_bridge.h"
#include "util/json_reader.h"
#include "util/options.h"
#include "util/random.h"
#include "util/sha256.h"

namespace labbra {
namespace {

constexpr std::string_view kEmbeddedRoot = "ict_head/";

// The files of one packed head: from a folder, or from the library.
class PackedHeadFiles {
public:
    explicit PackedHeadFiles(std::string directory) : directory_(std::move(directory)) {}
    std::string name(const std::string& file) const {
        return directory_.empty() ? "engine/data/ict_head/" + file : directory_ + "/" + file;
    }
    Result<std::string> read(const std::string& file) const {
        if (!directory_.empty()) return readFile(directory_ + "/" + file);
        auto bytes = embedded::dataFile(std::string(kEmbeddedRoot) + file);
        if (!bytes) return makeError(name(file) + ": not embedded in this build");
        return std::string(*bytes);
    }
    // A file named by the manifest, checked against its recorded checksum.
    Result<std::string> readChecked(const json::Json& manifest, const std::string& file) const {
        auto bytes = read(file);
        if (!bytes) return bytes.error();
        const auto& files = manifest["files"];
        if (!files.contains(file)) return makeError(name("manifest.json") + ": files." + file + ": missing");
        const auto& entry = files[file];
        if (!entry.is_object() || !entry.contains("sha256") || !entry["sha256"].is_string())
            return makeError(name("manifest.json") + ": files." + file + ".sha256: missing");
        if (sha256Hex(*bytes) != entry["sha256"].get<std::string>())
            return makeError(name(file) + ": SHA-256 differs from the manifest (regenerate with labbra_ict_convert)");
        return bytes;
    }

private:
    std::string directory_;
};

struct PackedHead {
    json::Json manifest;
    PackedMesh mesh;
    std::vector<std::string> partNames;
    std::vector<uint16_t> vertexPart;
    std::vector<bool> partDrawn;
    std::vector<int32_t> landmarks;
};

Result<json::Json> readManifest(const PackedHeadFiles& files) {
    auto text = files.read("manifest.json");
    if (!text) return text.error();
    auto parsed = json::parseText(*text, files.name("manifest.json"));
    if (!parsed) return parsed.error();
    const json::Json& m = parsed.value();
    const std::string source = files.name("manifest.json");
    if (!m.is_object() || m.value("format", "") != "labbra-packed-head")
        return makeError(source + ": format: expected \"labbra-packed-head\"");
    for (const char* key : {"parts", "landmarks_multipie68", "files", "shapes"})
        if (!m.contains(key)) return makeError(source + ": " + key + ": missing");
    if (!m["files"].is_object() || !m["shapes"].is_object())
        return makeError(source + ": files and shapes must be objects");
    return parsed;
}

Result<PackedHead> loadPackedHead(const PackedHeadFiles& files) {
    PackedHead head;
    auto manifest = readManifest(files);
    if (!manifest) return manifest.error();
    head.manifest = std::move(manifest.value());
    auto bytes = files.readChecked(head.manifest, "neutral.bin");
    if (!bytes) return bytes.error();
    auto mesh = decodePackedMesh(*bytes, files.name("neutral.bin"));
    if (!mesh) return mesh.error();
    head.mesh = std::move(mesh.value());
    const size_t n = head.mesh.vertexCount();
    const std::string source = files.name("manifest.json");
    head.vertexPart.assign(n, 0);
    try {
        const auto& parts = head.manifest["parts"];
        if (!parts.is_array() || parts.empty()) return makeError(source + ": parts: expected an array");
        size_t next = 0;
        for (size_t i = 0; i < parts.size(); ++i) {
            const std::string path = "parts[" + std::to_string(i) + "]";
            const auto& p = parts[i];
            const size_t first = p.at("first_vertex").get<size_t>(), count = p.at("vertex_count").get<size_t>();
            if (first != next || count == 0 || first + count > n)
                return makeError(source + ": " + path + ": vertex range does not continue the previous part");
            head.partNames.push_back(p.at("name").get<std::string>());
            head.partDrawn.push_back(p.at("drawn").get<bool>());
            for (size_t v = first; v < first + count; ++v) head.vertexPart[v] = uint16_t(i);
            next = first + count;
        }
        if (next != n)
            return makeError(source + ": parts cover " + std::to_string(next) + " of " + std::to_string(n) +
                             " vertices");
        const auto& landmarks = head.manifest["landmarks_multipie68"];
        if (!landmarks.is_array() || landmarks.size() != 68)
            return makeError(source + ": landmarks_multipie68: expected 68 vertex indices");
        for (const auto& l : landmarks) {
            const int64_t v = l.get<int64_t>();
            if (v < 0 || size_t(v) >= n)
                return makeError(source + ": landmarks_multipie68: vertex " + std::to_string(v) + " out of range");
            head.landmarks.push_back(int32_t(v));
        }
    } catch (const json::Json::exception& e) {
        return makeError(source + ": " + e.what());
    }
    return head;
}

Result<std::vector<Vec3>> loadShape(const PackedHeadFiles& files, const json::Json& manifest, const std::string& name,
                                    size_t vertexCount) {
    const auto& shapes = manifest["shapes"];
    if (!shapes.contains(name) || !shapes[name].is_object() || !shapes[name].contains("file") ||
        !shapes[name]["file"].is_string())
        return makeError(files.name("manifest.json") + ": shapes." + name + ": missing");
    const std::string file = shapes[name]["file"].get<std::string>();
    auto bytes = files.readChecked(manifest, file);
    if (!bytes) return bytes.error();
    auto shape = decodePackedShape(*bytes, files.name(file), vertexCount);
    if (!shape) return shape.error();
    return shapeDisplacementsMm(shape.value());
}

// Quads split along their shorter diagonal (the flatter fold), corners kept counter-clockwise.
std::vector<uint32_t> triangulate(const PackedMesh& mesh, const std::vector<Vec3>& positions) {
    std::vector<uint32_t> out;
    out.reserve(mesh.polygonSizes.size() * 6);
    size_t c = 0;
    for (uint8_t size : mesh.polygonSizes) {
        const uint16_t* p = &mesh.polygonCorners[c];
        c += size;
        if (size == 3) {
            out.insert(out.end(), {p[0], p[1], p[2]});
            continue;
        }
        const float d02 = glm::length(toGlm(positions[p[0]]) - toGlm(positions[p[2]]));
        const float d13 = glm::length(toGlm(positions[p[1]]) - toGlm(positions[p[3]]));
        if (d02 <= d13)
            out.insert(out.end(), {p[0], p[1], p[2], p[0], p[2], p[3]});
        else
            out.insert(out.end(), {p[0], p[1], p[3], p[1], p[2], p[3]});
    }
    return out;
}

// The hairline's measure of where a point lies round the head: its azimuth from the front, 0 to
// pi, about the vertical axis at x = 0, z = 20 mm (on the kit's head, near the crown's middle
// seen from above).
float hairlineAzimuth(glm::vec3 p) { return std::fabs(std::atan2(p.x, p.z - 20.f)); }

// Where the ear's front is, by hairlineAzimuth: the kit's ear regions take in the skin in front
// of it, which the sideburn covers.
constexpr float kEarFrontAzimuth = 1.58f;

glm::vec3 srgb(int r, int g, int b) {
    auto lin = [](int c) {
        const float s = float(c) / 255.f;
        return s <= 0.04045f ? s / 12.92f : std::pow((s + 0.055f) / 1.055f, 2.4f);
    };
    return {lin(r), lin(g), lin(b)};
}

float smoothstep(float e0, float e1, float x) {
    const float t = std::clamp((x - e0) / (e1 - e0), 0.f, 1.f);
    return t * t * (3.f - 2.f * t);
}

// Smooth value noise in [0, 1) (a hash of the integer lattice, blended with a smoothstep in each
// axis): the skin's centimetre-scale blotches, the same on every run.
float latticeValue(int x, int y, int z) {
    uint32_t h = (uint32_t(x) * 0x8da6b343u) ^ (uint32_t(y) * 0xd8163841u) ^ (uint32_t(z) * 0xcb1ab31fu);
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return float(h >> 8) * (1.f / 16777216.f);
}
float valueNoise(glm::vec3 p) {
    const glm::vec3 cell = glm::floor(p);
    glm::vec3 f = p - cell;
    f = f * f * (3.f - 2.f * f);
    const int x = int(cell.x), y = int(cell.y), z = int(cell.z);
    auto lerp = [](float a, float b, float t) { return a + (b - a) * t; };
    const float x00 = lerp(latticeValue(x, y, z), latticeValue(x + 1, y, z), f.x);
    const float x10 = lerp(latticeValue(x, y + 1, z), latticeValue(x + 1, y + 1, z), f.x);
    const float x01 = lerp(latticeValue(x, y, z + 1), latticeValue(x + 1, y, z + 1), f.x);
    const float x11 = lerp(latticeValue(x, y + 1, z + 1), latticeValue(x + 1, y + 1, z + 1), f.x);
    return lerp(lerp(x00, x10, f.y), lerp(x01, x11, f.y), f.z);
}

// Distance from q to the polyline through points, in the image plane (x, y).
float polylineDistance(glm::vec2 q, const std::vector<glm::vec2>& points, float* along = nullptr,
                       glm::vec2* closest = nullptr) {
    float best = 1e30f, bestT = 0.f, total = 0.f, walked = 0.f;
    for (size_t i = 1; i < points.size(); ++i) total += glm::length(points[i] - points[i - 1]);
    for (size_t i = 1; i < points.size(); ++i) {
        const glm::vec2 a = points[i - 1], e = points[i] - a;
        const float len2 = glm::dot(e, e);
        const float t = len2 > 0 ? std::clamp(glm::dot(q - a, e) / len2, 0.f, 1.f) : 0.f;
        const float d = glm::length(q - (a + t * e));
        if (d < best) {
            best = d;
            bestT = (walked + t * std::sqrt(len2)) / std::max(total, 1e-6f);
            if (closest) *closest = a + t * e;
        }
        walked += std::sqrt(len2);
    }
    if (along) *along = bestT;
    return best;
}

bool insidePolygon(glm::vec2 q, const std::vector<glm::vec2>& poly) {
    bool inside = false;
    for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++)
        if ((poly[i].y > q.y) != (poly[j].y > q.y) &&
            q.x < (poly[j].x - poly[i].x) * (q.y - poly[i].y) / (poly[j].y - poly[i].y) + poly[i].x)
            inside = !inside;
    return inside;
}

std::vector<glm::vec3> vertexNormals(const FaceMesh& m) {
    std::vector<glm::vec3> normals(m.vertexCount(), glm::vec3(0.f));
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
        const glm::vec3 a = toGlm(m.positions[m.indices[t]]), b = toGlm(m.positions[m.indices[t + 1]]),
                        c = toGlm(m.positions[m.indices[t + 2]]);
        const glm::vec3 nn = glm::cross(b - a, c - a);
        for (int k = 0; k < 3; ++k) normals[m.indices[t + k]] += nn;
    }
    for (glm::vec3& nn : normals) {
        const float len = glm::length(nn);
        nn = len > 0.f ? nn / len : glm::vec3(0.f, 0.f, 1.f);
    }
    return normals;
}

// Per vertex of the teeth: 0 at its tooth's biting edge, 1 at its neck (the gum line), from the
// tooth's own extent in y (each of the kit's teeth is a separate piece of the mesh: the
// triangles' connected components). Upper teeth bite downwards, lower ones upwards. 0 elsewhere.
std::vector<float> heightWithinTooth(const FaceMesh& m, const std::vector<std::string>& partNames,
                                     const std::vector<uint16_t>& vertexPart) {
    const size_t n = m.vertexCount();
    std::vector<uint32_t> root(n);
    for (size_t v = 0; v < n; ++v) root[v] = uint32_t(v);
    auto find = [&](uint32_t v) {
        while (root[v] != v) v = root[v] = root[root[v]];
        return v;
    };
    auto isTooth = [&](uint32_t v) {
        const std::string& part = partNames[vertexPart[v]];
        return part == "upper_teeth" || part == "lower_teeth";
    };
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
        for (int e = 0; e < 3; ++e) {
            const uint32_t a = m.indices[t + size_t(e)], b = m.indices[t + size_t((e + 1) % 3)];
            if (isTooth(a) && isTooth(b)) root[find(a)] = find(b);
        }
    std::vector<float> low(n, 1e9f), high(n, -1e9f);
    for (uint32_t v = 0; v < n; ++v)
        if (isTooth(v)) {
            const uint32_t r = find(v);
            low[r] = std::min(low[r], m.positions[v].y);
            high[r] = std::max(high[r], m.positions[v].y);
        }
    std::vector<float> height(n, 0.f);
    for (uint32_t v = 0; v < n; ++v) {
        if (!isTooth(v)) continue;
        const uint32_t r = find(v);
        const float extent = std::max(high[r] - low[r], 1e-3f);
        const float fromBottom = (m.positions[v].y - low[r]) / extent;
        height[v] = partNames[vertexPart[v]] == "upper_teeth" ? fromBottom : 1.f - fromBottom;
    }
    return height;
}

struct Palette {
    glm::vec3 skin = srgb(222, 170, 146);
    glm::vec3 skinRed = srgb(214, 140, 122);
    glm::vec3 lip = srgb(178, 92, 88);
    glm::vec3 mouth = srgb(72, 22, 26);
    glm::vec3 teeth = srgb(230, 222, 200);
    glm::vec3 toothEdge = srgb(212, 210, 202);
    glm::vec3 toothNeck = srgb(222, 204, 166);
    glm::vec3 gum = srgb(188, 112, 110);
    glm::vec3 tongue = srgb(198, 112, 108);
    glm::vec3 sclera = srgb(222, 214, 204);  // a white that is not paper: warm, a little grey
    glm::vec3 scleraCorner = srgb(204, 170, 160);
    glm::vec3 iris = srgb(96, 66, 40);
    glm::vec3 irisDark = srgb(52, 36, 24);
    glm::vec3 pupil = srgb(8, 6, 6);
    glm::vec3 lash = srgb(30, 22, 18);
    glm::vec3 socket = srgb(200, 124, 116);
    glm::vec3 caruncle = srgb(196, 104, 104);
};

// Colours (linear albedo, alpha = specular weight) and the per-fragment details of FaceMesh
// (hairline distance, brow density, nostril metric) for the rigged head.
void paint(Face& face, const std::vector<std::string>& partNames, const std::vector<uint16_t>& vertexPart,
           const std::vector<int32_t>& landmarks) {
    const Palette pal;
    FaceMesh& m = face.mesh;
    const size_t n = m.vertexCount();
    m.colors.assign(n, Vec4{0.f, 0.f, 0.f, 0.f});
    m.details.assign(n, Vec4{-100.f, 0.f, 9.f, 0.f});
    m.surface.assign(n, kSurfaceDefault);
    // The scan's closed surfaces are drawn one-sided (half the triangles of the head face away
    // from any camera), and so are the mouth socket, gums and tongue, whose fronts face the
    // cavity; the eyes stay two-sided.
    for (size_t v = 0; v < n; ++v) {
        const std::string& part = partNames[vertexPart[v]];
        if (part == "face" || part == "head_neck" || part == "eye_socket_l" || part == "eye_socket_r")
            m.surface[v].x = kMaterialSkin;
        else if (part == "upper_teeth" || part == "lower_teeth")
            m.surface[v].x = kMaterialOpaqueOneSided;
        else if (part == "mouth_socket" || part == "gums_tongue")
            m.surface[v].x = kMaterialMouthInside;
    }
    auto lm = [&](int i) { return toGlm(m.positions[size_t(landmarks[size_t(i)])]); };
    auto fpAt = [&](const char* name) { return toGlm(face.featurePoint(*FeaturePointId::parse(name))); };
    std::vector<glm::vec2> outerLip, browL, browR;
    {
        // A closed Catmull-Rom curve through the twelve outer-lip landmarks (48-59).
        std::vector<glm::vec2> k;
        for (int i = 48; i <= 59; ++i) k.push_back(glm::vec2(lm(i)));
        const size_t q = k.size();
        for (size_t i = 0; i < q; ++i)
            for (int step = 0; step < 8; ++step) {
                const float t = float(step) / 8.f, t2 = t * t, t3 = t2 * t;
                const glm::vec2 p0 = k[(i + q - 1) % q], p1 = k[i], p2 = k[(i + 1) % q], p3 = k[(i + 2) % q];
                outerLip.push_back(0.5f * ((2.f * p1) + (-p0 + p2) * t + (2.f * p0 - 5.f * p1 + 4.f * p2 - p3) * t2 +
                                           (-p0 + 3.f * p1 - 3.f * p2 + p3) * t3));
            }
        outerLip.push_back(outerLip.front());
    }
    for (int i = 22; i <= 26; ++i) browL.push_back(glm::vec2(lm(i)));
    for (int i = 17; i <= 21; ++i) browR.push_back(glm::vec2(lm(i)));
    auto polylineLength = [](const std::vector<glm::vec2>& line) {
        float total = 0.f;
        for (size_t i = 1; i < line.size(); ++i) total += glm::length(line[i] - line[i - 1]);
        return total;
    };
    const float browLengthL = polylineLength(browL), browLengthR = polylineLength(browR);
    // The iris is painted about the pupils' centres (the rig fits them to PupilDilate; the
    // feature points 3.5 and 3.6 lie on the kit's pupil ring, 1.4 mm off): painted about 3.5,
    // the real pupil showed beside the painted one as a second disc.
    auto pupilCentre = [&](const char* pivot, const char* point) {
        auto it = face.description.pivots.find(pivot);
        return it != face.description.pivots.end() ? toGlm(it->second) : fpAt(point);
    };
    const glm::vec3 pupilL = pupilCentre("pupil_l", "3.5"), pupilR = pupilCentre("pupil_r", "3.6");
    const glm::vec3 trichion = fpAt("11.1"), noseTip = fpAt("9.3");
    const float lipFrontZ = fpAt("8.3").z - 14.f;
    const float mouthFrontZ = fpAt("9.10").z;  // the upper incisal edge
    const float mouthMidX = fpAt("9.10").x;
    const float browZ = lm(24).z - 25.f;
    const float earTopY = 0.5f * (fpAt("10.1").y + fpAt("10.2").y);
    const float napeY = 0.5f * (fpAt("10.5").y + fpAt("10.6").y) - 22.f;  // below the lobes
    const glm::vec3 noseBase = fpAt("9.15"), chin = fpAt("2.1");
    // The caruncles: the small, moist, pink mounds in the eyes' inner corners, just lateral of
    // the inner canthi and set back from the lid margins. (ISO/IEC 14496-2 names the eyes'
    // corners by the face's left and right: the inner ones are 3.11, the left eye's right corner,
    // and 3.8, the right eye's left corner.)
    const glm::vec3 canthusL = fpAt("3.11"), canthusR = fpAt("3.8");
    const glm::vec3 earLobe = 0.5f * (fpAt("10.7") + fpAt("10.8") * glm::vec3(-1.f, 1.f, 1.f));  // as on the left
    const float earFrontAx = std::fabs(earLobe.x) - 2.f;
    const float browY = 0.5f * (lm(19).y + lm(24).y);

    // Vertex normals, for the ambient occlusion probe.
    const std::vector<glm::vec3> normals = vertexNormals(m);
    std::vector<bool> drawn(n, false);
    for (uint32_t i : m.indices) drawn[i] = true;
    // Occluders for the ambient occlusion: the skin and the mouth (not the lashes, whose strips are
    // mostly empty, nor the eyes, which would grey the lids).
    std::vector<Vec3> drawnPoints;
    for (size_t v = 0; v < n; ++v) {
        const std::string& part = partNames[vertexPart[v]];
        if (drawn[v] && part.rfind("eyelashes", 0) != 0 && part.rfind("sclera", 0) != 0 && part.rfind("iris", 0) != 0)
            drawnPoints.push_back(m.positions[v]);
    }
    const NearestVertex nearest(drawnPoints);
    const std::vector<float> toothHeight = heightWithinTooth(m, partNames, vertexPart);

    for (size_t v = 0; v < n; ++v) {
        const std::string& part = partNames[vertexPart[v]];
        const std::string& region = face.description.regionNames[face.description.vertexRegion[v]];
        const glm::vec3 p = toGlm(m.positions[v]);
        glm::vec3 c = pal.skin;
        float spec = 0.25f;
        const bool skin = part == "face" || part == "head_neck" || part == "eye_socket_l" || part == "eye_socket_r";
        if (skin) {
            const float ax = std::fabs(p.x);
            auto gauss2 = [](float dx, float dy, float sx, float sy) {
                return std::exp(-0.5f * (dx * dx / (sx * sx) + dy * dy / (sy * sy)));
            };
            // Warmer cheeks, nose tip and ears: more blood near the surface.
            const float ear = smoothstep(earFrontAx - 4.f, earFrontAx + 6.f, ax) *
                              smoothstep(earLobe.y - 8.f, earLobe.y, p.y) *
                              (1.f - smoothstep(earTopY, earTopY + 8.f, p.y)) *
                              (1.f - smoothstep(22.f, 32.f, std::fabs(p.z - earLobe.z + 10.f)));
            const float flush = 0.5f * gauss2(ax - 40.f, p.y - (pupilL.y - 40.f), 16.f, 14.f) +
                                0.45f * gauss2(p.x, p.y - noseTip.y, 9.f, 8.f) + 0.5f * ear;
            // Blotches of a few millimetres to a centimetre: brightness and blood both vary.
            const float blotch = 0.6f * valueNoise(p / 9.f) + 0.4f * valueNoise(p / 3.5f + 31.f);
            const float blood = valueNoise(p / 6.f + 57.f);
            c = glm::mix(c, pal.skinRed, std::clamp(flush + 0.35f * (blood - 0.5f), 0.f, 1.f));
            c *= 0.94f + 0.12f * blotch;
            // The forehead a little more yellow, the skin under the eyes a little darker and cooler
            // (thinner skin over the orbicularis).
            const float forehead =
                smoothstep(browY, browY + 15.f, p.y) * (1.f - smoothstep(0.f, 20.f, p.y - trichion.y));
            c *= glm::mix(glm::vec3(1.f), glm::vec3(1.02f, 1.f, 0.95f), forehead);
            const float underEye = gauss2(ax - std::fabs(pupilL.x) + 2.f, p.y - (pupilL.y - 11.f), 11.f, 5.f) *
                                   smoothstep(pupilL.z - 30.f, pupilL.z - 10.f, p.z);
            c *= glm::mix(glm::vec3(1.f), glm::vec3(0.92f, 0.88f, 0.92f), underEye);
            // A shaved beard's shadow: the follicles grey the upper lip, the chin and the jaw up
            // to a line from the nose's base to below the sideburn, and the throat under the jaw.
            // Not on the vermilion, and not behind the jaw's angle.
            const float beardTop =
                noseBase.y - 1.f + (earLobe.y + 12.f - (noseBase.y - 1.f)) * smoothstep(18.f, 62.f, ax);
            const float beardBottom = chin.y - 38.f + 18.f * smoothstep(20.f, 60.f, ax);
            float beard = (1.f - smoothstep(beardTop - 6.f, beardTop + 2.f, p.y)) *
                          smoothstep(beardBottom - 8.f, beardBottom + 4.f, p.y) *
                          smoothstep(earLobe.z - 4.f, earLobe.z + 12.f, p.z) *
                          (1.f - smoothstep(-3.f, -0.8f, m.surface[v].w));
            beard *= 0.75f + 0.5f * valueNoise(p / 4.f + 91.f);
            c *= glm::mix(glm::vec3(1.f), glm::vec3(0.86f, 0.86f, 0.9f), std::clamp(beard, 0.f, 1.f));
            // Oil: the forehead and the nose shine more than the cheeks; the beard's area less.
            const float tZone = std::max(forehead, gauss2(p.x, p.y - noseTip.y - 10.f, 8.f, 22.f));
            spec = 0.22f + 0.1f * tZone - 0.05f * std::clamp(beard, 0.f, 1.f);
            // The vermilion: a signed distance to the outer lip contour seen from the front
            // (> 0 inside), resolved per fragment (face.frag). The inner lip surfaces, behind
            // the contour, are inside too.
            if (part == "face" && p.z > lipFrontZ) {
                const float d = polylineDistance(glm::vec2(p), outerLip);
                if (d < 12.f) m.surface[v].w = insidePolygon(glm::vec2(p), outerLip) ? d : -d;
            }
            if (part == "eye_socket_l" || part == "eye_socket_r") c = pal.socket;
            // The caruncle: without it the white met the lids' skin in the inner corner, a doll's
            // eye. Within 2.5 mm of a point 1.5 mm into the eye from the canthus, only where the
            // skin lies behind the lid margins (the mound sits deeper than the lids).
            for (const glm::vec3& canthus : {canthusL, canthusR}) {
                const float inward = canthus.x > 0.f ? 1.5f : -1.5f;
                const glm::vec3 centre = canthus + glm::vec3(inward, 0.f, -0.5f);
                const float near = 1.f - smoothstep(1.2f, 2.5f, glm::length(p - centre));
                const float deep = smoothstep(-0.1f, 0.4f, canthus.z - p.z);
                const float caruncle = near * deep;
                if (caruncle > 0.f) {
                    c = glm::mix(c, pal.caruncle, caruncle);
                    spec = glm::mix(spec, 0.6f, caruncle);
                }
            }
            // Hairline: a short crop above the trichion, receding at the temples, down to the
            // nape behind the ears (as the procedural head's).
            // Heights along the azimuth round the head: the trichion in front, a receding
            // temple, the sideburn in front of the ear, a margin above the ear, the nape.
            const float a = hairlineAzimuth(p);
            float y = trichion.y + 2.f * std::cos(a * 2.f) - 2.f - 7.f * smoothstep(0.2f, 0.75f, a);
            y += 1.2f * std::sin(a * 11.f + 0.7f) + 0.6f * std::sin(a * 27.f + 2.1f);  // not a ruled line
            // The sideburn comes down just in front of the ear, to about its middle, and the
            // hair then hugs the ear's top (the ear's front is at an azimuth of about 1.6 on the
            // kit's head): ending 2 cm further forward and higher, it left a wedge at the temple
            // and a bald band in front of and above the ear.
            y = y + (earTopY - 22.f - y) * smoothstep(0.85f, 1.3f, a);  // sideburn
            y = y + (earTopY + 3.f - y) * smoothstep(1.52f, 1.68f, a);  // above the ear
            y = y + (napeY - y) * smoothstep(1.7f, 2.6f, a);            // behind the ear to the nape
            m.details[v].x = p.y - y;
            // The ear regions' vertices behind the ear's front carry no hair shell
            // (addHairShells): no painted scalp either, or it showed as a flat brown patch
            // without strands above the ear.
            if ((region == "ear_l" || region == "ear_r") && a > kEarFrontAzimuth)
                m.details[v].x = std::min(m.details[v].x, -5.f);
            // Brows along landmarks 17-21 and 22-26: thick at the head, thin at the tail.
            // The brow's own coordinates go to surface.yz (mm along it from the inner end, mm
            // above it), for face.frag to draw its hairs in: slanted strands, not a stipple.
            if (p.z > browZ) {
                float nearestBrow = 12.f;  // coordinates from the nearer brow, within 12 mm of it
                for (const auto* brow : {&browL, &browR}) {
                    float t = 0.f;
                    glm::vec2 closest(0.f);
                    const float d = polylineDistance(glm::vec2(p), *brow, &t, &closest);
                    const bool leftBrow = brow == &browL;
                    const float tail = leftBrow ? t : 1.f - t;  // 0 at the inner end
                    const float halfH = 3.6f - 2.0f * tail;
                    const float density = (1.f - smoothstep(0.6f * halfH, halfH + 0.8f, d)) * 0.92f;
                    if (d < nearestBrow) {
                        nearestBrow = d;
                        const float length = leftBrow ? browLengthL : browLengthR;
                        float along = tail * length, across = p.y >= closest.y ? d : -d;
                        // Beyond either end, straight on along the end segment (measured from
                        // the end point, the coordinates would turn in circles there).
                        if (t <= 0.f || t >= 1.f) {
                            const auto& line = *brow;
                            const bool first = t <= 0.f;
                            const glm::vec2 end = first ? line.front() : line.back();
                            const glm::vec2 next = first ? line[1] : line[line.size() - 2];
                            const glm::vec2 out = glm::normalize(end - next);
                            const glm::vec2 q = glm::vec2(p) - end;
                            const float beyond = glm::dot(q, out);
                            const bool innerEnd = (tail < 0.5f);
                            along = innerEnd ? -beyond : length + beyond;
                            across = q.y - out.y * beyond >= 0.f ? std::fabs(out.x * q.y - out.y * q.x)
                                                                 : -std::fabs(out.x * q.y - out.y * q.x);
                        }
                        m.surface[v].y = along;
                        m.surface[v].z = across;
                    }
                    m.details[v].y = std::max(m.details[v].y, density);
                }
            }
        } else if (part == "mouth_socket") {
            // The cheeks' insides (buccal mucosa) beside the back teeth are pink as the gums are;
            // the throat behind the opening is dark. (All of it at the throat's colour read as a
            // black hole at the far corner in a three-quarter view.)
            c = glm::mix(pal.mouth, pal.gum * 0.6f, smoothstep(13.f, 24.f, std::fabs(p.x - mouthMidX)));
            spec = 0.3f;
        } else if (part == "upper_teeth" || part == "lower_teeth") {
            // Enamel is thin and translucent at the biting edge (a greyer rim), and the dentine
            // shows through, yellower, towards the gum: uniform white read as plastic.
            const float h = toothHeight[v];
            c = glm::mix(pal.toothEdge, pal.teeth, smoothstep(0.f, 0.15f, h));
            c = glm::mix(c, pal.toothNeck, smoothstep(0.55f, 1.f, h));
            spec = 0.6f;
        } else if (part == "gums_tongue") {
            c = region == "tongue" ? pal.tongue : pal.gum;
            spec = 0.5f;
        } else if (part == "sclera_l" || part == "sclera_r") {
            // The kit's sclera is the whole eyeball, cornea included (made for a refractive
            // shader). Its front carries the iris pattern, as seen through the cornea along the
            // optical axis: from the front it lies over the iris, and from the side the eye keeps
            // its bulge (with the cornea left out, a profile showed a flat white triangle).
            // The back half is only ever seen from inside: dark, as the inside of an eye is.
            const glm::vec3 pupil = part == "sclera_l" ? pupilL : pupilR;
            const glm::vec3 q = p - pupil;
            if (q.z > -9.f) m.surface[v] = Vec4{kMaterialEye, q.x, q.y, 0.f};
            // Towards the corners the white is pinker and duller (the conjunctiva's vessels, the
            // caruncle's shade): an even white across the eye read as a doll's.
            const float fromAxis = std::hypot(q.x, q.y);
            c = q.z < -9.f ? pal.pupil : glm::mix(pal.sclera, pal.scleraCorner, smoothstep(7.5f, 12.5f, fromAxis));
            spec = 0.9f;
        } else if (part == "iris_l" || part == "iris_r") {
            // The kit's "iris" is a whole sphere inside the sclera, textured in its UVs; here the
            // pupil, the iris (11.7 mm across, a darker limbal ring) and the white beyond are
            // painted by the distance from the optical axis (pivot to pupil).
            const bool left = part == "iris_l";
            // The gaze is straight ahead (+z), the pupil at the iris sphere's front (3.5, 3.6).
            const glm::vec3 pupil = left ? pupilL : pupilR;
            const glm::vec3 q = p - pupil;
            const float r = std::hypot(q.x, q.y);
            // Its back half, seen only through the pupil's opening, is the dark inside of the
            // eye (pattern 0: the pupil's colour); painted white it showed as a disc in the pupil.
            m.surface[v] = q.z > -8.f ? Vec4{kMaterialEye, q.x, q.y, 0.f} : Vec4{kMaterialEye, 0.f, 0.f, 0.f};
            c = q.z > -8.f || r > 6.f ? pal.sclera : pal.pupil;
            spec = 0.8f;
        } else if (part == "eyelashes_l" || part == "eyelashes_r") {
            c = pal.lash;
            spec = 0.05f;
        }
        // Ambient occlusion: how close other surfaces come along the normal (2 to 18 mm).
        const bool eye = part.rfind("sclera", 0) == 0 || part.rfind("iris", 0) == 0;  // the lids shade the white
        // (The gums too: between the teeth, their papillae lie in the teeth's shade; lit fully
        // they read as pink spikes along the gum line.)
        const bool gums = part == "gums_tongue" && region != "tongue";
        if (drawn[v] && (skin || eye || gums || part == "mouth_socket")) {
            const glm::vec3 nn = normals[v];
            float occlusion = 0.f, weight = 0.5f;
            for (float h : {2.f, 5.f, 10.f, 18.f}) {
                const glm::vec3 q = p + nn * h;
                const float d = nearest.distanceWithin(q, h);
                occlusion += weight * std::max(0.f, h - d) / h;
                weight *= 0.55f;
            }
            // (The mouth's walls lie in a cavity, where every probe is near a surface: the depth
            // below darkens them instead, and this only a little, or the far cheek's inside read
            // as a black hole in a three-quarter view.)
            c *= std::clamp(1.f - occlusion * 1.1f, part == "mouth_socket" ? 0.6f : gums ? 0.45f : 0.35f, 1.f);
        }
        // Inside the mouth less light arrives the deeper one looks (the lips and cheeks shade
        // it): the opening reads dark, as in a photograph.
        // The teeth catch more of the light that comes in than the cavity's walls: they stay
        // readable (the lower row was a grey-green, unlit blur). The opening still reads dark
        // (lip reading; docs/lipreading.md).
        if (part == "mouth_socket" || part == "gums_tongue" || part == "upper_teeth" || part == "lower_teeth") {
            const float depth = mouthFrontZ - p.z;
            const bool lit = part == "upper_teeth" || part == "lower_teeth";
            const bool tongue = part == "gums_tongue" && region == "tongue";
            // The lower row lies under the upper lip's and the upper teeth's shade: a little darker.
            const float row = part == "lower_teeth" ? 0.85f : 1.f;
            // The cheeks' insides beside the back teeth, which a three-quarter view looks into,
            // keep a little more light than the throat behind the opening (at 10 % they read as
            // a black hole at the far corner).
            const float wall = 0.9f - 0.2f * smoothstep(14.f, 26.f, std::fabs(p.x - mouthMidX));
            // A tooth's inner (lingual, palatal) faces turn away from the opening the light comes
            // in by: a little darker (lit as the outer ones, the far side's seen across the mouth
            // in a three-quarter view read as a grey wall behind the lower incisors).
            const float facing = lit ? 0.7f + 0.3f * smoothstep(-0.4f, 0.5f, normals[v].z) : 1.f;
            // The tongue's front, behind the lower incisors, catches the light that comes in: a
            // muted red under the upper teeth, darker towards the throat.
            const float shade = lit      ? row * facing * (1.f - 0.8f * smoothstep(2.f, 18.f, depth))
                                : tongue ? 0.6f - 0.52f * smoothstep(6.f, 30.f, depth)
                                         : 1.f - wall * smoothstep(0.f, 22.f, depth);
            // What light reaches in comes off the red walls and tongue: the shade is warm (deep
            // teeth darkened in grey read as grey-blue enamel).
            // (The teeth keep their ivory in the shade, a little warmer: tinted as the walls, the
            // far side's read as a grey-brown lump behind the lower incisors.)
            const glm::vec3 warm = lit ? glm::vec3(1.f, 0.92f, 0.84f) : glm::vec3(1.f, 0.78f, 0.7f);
            c *= shade * glm::mix(warm, glm::vec3(1.f), shade);
            // The key light's highlight is shaded as much: on the far side's teeth a full one over
            // the darkened enamel read as grey, ridged stone behind the lower incisors.
            spec *= shade;
        }
        m.colors[v] = toVec4(glm::vec4(c, spec));
    }
}

// The kit's iris is a sphere inside the sclera, made to be seen through a refracting cornea.
// The sclera's front carries the iris pattern here (paint), so the sphere lies wholly behind an
// opaque surface: its triangles are left out (the vertices stay, in the kit's order, and the
// rig's pupil ring still moves with the pupil FAPs).
size_t dropIrisSpheres(Face& face, const std::vector<std::string>& partNames, const std::vector<uint16_t>& vertexPart) {
    FaceMesh& m = face.mesh;
    auto iris = [&](uint32_t v) {
        const std::string& part = partNames[vertexPart[v]];
        return part == "iris_l" || part == "iris_r";
    };
    std::vector<uint32_t> kept;
    kept.reserve(m.indices.size());
    size_t dropped = 0;
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
        if (iris(m.indices[t]) && iris(m.indices[t + 1]) && iris(m.indices[t + 2])) {
            ++dropped;
            continue;
        }
        kept.insert(kept.end(), {m.indices[t], m.indices[t + 1], m.indices[t + 2]});
    }
    m.indices = std::move(kept);
    return dropped;
}

// The kit's upper lashes stand straight out of the lid, and over the outer third they hang:
// 5.6 mm down for 9 mm of lash at the outer corner, so that in profile and three-quarter views
// they lay dark stripes across the white of the eye. Real upper lashes leave the lid margin a
// little upwards and curl up along their length (by some 30 to 40 degrees), the outer ones
// splaying sideways. Each upper strip (setEyelashPatterns: eyelash material, full length) is
// bent here, in place: per position along the lid, its root and its tip's direction from the
// strip itself; the direction raised to at least kLeastRiseDeg over the horizontal, then the lash
// bent upwards along a circular arc that turns kCurlDeg over its length. The vertices keep their
// order and count (the kit's mesh), only move. The head's own shapes that move the lashes (a
// blink, a squint) carry the curled lash as they carried the kit's: rigidly with the lid, in the
// frame of its root, its direction and the lid's tangent there.
class LashCurl {
public:
    static constexpr int kBins = 24;
    static constexpr float kLeastRiseDeg = 12.f, kCurlDeg = 35.f;

    explicit LashCurl(const FaceMesh& m) : m_(m) {}

    // The strip (0: right eye, 1: left) and bin of an upper-lash vertex, or -1.
    int binOf(uint32_t v) const {
        const Vec4 s = m_.surface[v];
        if (s.x != kMaterialEyelash || s.w < 0.75f) return -1;  // the lower row is half as long
        const int side = m_.positions[v].x > 0.f ? 1 : 0;
        return side * kBins + std::clamp(int(s.y * float(kBins)), 0, kBins - 1);
    }

    struct Frame {
        glm::vec3 root{0.f}, along{0.f}, tangent{0.f};
        float length = 0.f;
        bool valid = false;
    };
    // Per bin: the lash's root, unit direction and length, and the lid's tangent, for these
    // positions of the mesh's vertices.
    std::vector<Frame> frames(const std::vector<Vec3>& positions) const {
        std::vector<glm::vec4> roots(2 * kBins, glm::vec4(0.f)), tips(2 * kBins, glm::vec4(0.f));
        for (uint32_t v = 0; v < uint32_t(positions.size()); ++v) {
            const int b = binOf(v);
            if (b < 0) continue;
            const float across = m_.surface[v].z;  // 0 at the root, 1 at the tip
            if (across < 0.15f) roots[size_t(b)] += glm::vec4(toGlm(positions[v]), 1.f);
            if (across > 0.85f) tips[size_t(b)] += glm::vec4(toGlm(positions[v]), 1.f);
        }
        std::vector<Frame> out(2 * kBins);
        for (int b = 0; b < 2 * kBins; ++b) {
            // A bin without both ends takes its nearest neighbour's on the same lid.
            int from = -1;
            for (int d = 0; d < kBins && from < 0; ++d)
                for (int c : {b - d, b + d})
                    if (from < 0 && c >= 0 && c < 2 * kBins && c / kBins == b / kBins && roots[size_t(c)].w > 0.f &&
                        tips[size_t(c)].w > 0.f)
                        from = c;
            if (from < 0) continue;
            Frame& f = out[size_t(b)];
            f.root = glm::vec3(roots[size_t(from)]) / roots[size_t(from)].w;
            const glm::vec3 tip = glm::vec3(tips[size_t(from)]) / tips[size_t(from)].w;
            f.length = glm::length(tip - f.root);
            if (f.length < 0.5f) continue;
            f.along = (tip - f.root) / f.length;
            f.valid = true;
        }
        for (int b = 0; b < 2 * kBins; ++b) {
            if (!out[size_t(b)].valid) continue;
            const int lo = b % kBins > 0 && out[size_t(b - 1)].valid ? b - 1 : b;
            const int hi = b % kBins < kBins - 1 && out[size_t(b + 1)].valid ? b + 1 : b;
            glm::vec3 t = out[size_t(hi)].root - out[size_t(lo)].root;
            t -= out[size_t(b)].along * glm::dot(t, out[size_t(b)].along);
            if (hi == lo || glm::length(t) < 1e-4f) {
                out[size_t(b)].valid = false;
                continue;
            }
            out[size_t(b)].tangent = glm::normalize(t);
        }
        return out;
    }

    // The curled position of upper-lash vertex v (bin b, frame f of the rest positions).
    glm::vec3 curled(uint32_t v, const Frame& f) const {
        const glm::vec3 up(0.f, 1.f, 0.f);
        const glm::vec3 p = toGlm(m_.positions[v]);
        // The lash's new direction: in the plane of its own and the vertical, risen to at least
        // the least rise (a lash already rising keeps its direction).
        glm::vec3 level = f.along - up * glm::dot(f.along, up);
        if (glm::length(level) < 1e-3f) return p;
        level = glm::normalize(level);
        const float rise = std::max(glm::dot(f.along, up), std::sin(glm::radians(kLeastRiseDeg)));
        const glm::vec3 start = level * std::sqrt(1.f - rise * rise) + up * rise;
        const glm::vec3 bend = glm::normalize(up - start * glm::dot(up, start));  // towards the brow
        const glm::vec3 o = p - f.root;
        const float u = glm::dot(o, f.along);  // how far along the lash
        // Along the lid and across the strip; the kit's own bend in the lash's vertical plane (its
        // first fifth runs forward and down at the outer corner) is straightened out.
        const glm::vec3 ownBend = glm::normalize(up - f.along * glm::dot(up, f.along));
        glm::vec3 aside = o - f.along * u;
        aside -= ownBend * glm::dot(aside, ownBend);
        const float curvature = glm::radians(kCurlDeg) / f.length;
        const float turned = curvature * u;
        return f.root + aside + start * (std::sin(turned) / curvature) + bend * ((1.f - std::cos(turned)) / curvature);
    }

    // The rotation that takes frame a's (direction, tangent) onto frame b's.
    static glm::mat3 carry(const Frame& a, const Frame& b) {
        const glm::mat3 fa(a.along, a.tangent, glm::cross(a.along, a.tangent));
        const glm::mat3 fb(b.along, b.tangent, glm::cross(b.along, b.tangent));
        return fb * glm::transpose(fa);
    }

private:
    const FaceMesh& m_;
};

void curlUpperLashes(Face& face) {
    FaceMesh& m = face.mesh;
    const LashCurl curl(m);
    const std::vector<LashCurl::Frame> rest = curl.frames(m.positions);
    const uint32_t n = uint32_t(m.vertexCount());
    std::vector<glm::vec3> curled(n);
    std::vector<char> moves(n, 0);
    for (uint32_t v = 0; v < n; ++v) {
        const int b = curl.binOf(v);
        if (b < 0 || !rest[size_t(b)].valid) continue;
        curled[v] = curl.curled(v, rest[size_t(b)]);
        moves[v] = 1;
    }
    // The shapes: each lash bin it moves is carried rigidly from its rest frame to its frame in
    // the shape, the curled lash with it.
    for (MorphTarget& target : face.morphTargets) {
        std::vector<Vec3> shaped = m.positions;
        for (size_t k = 0; k < target.vertices.size(); ++k) shaped[target.vertices[k]] += target.deltasMm[k];
        const std::vector<LashCurl::Frame> moved = curl.frames(shaped);
        std::vector<Vec3> delta(n, Vec3{0.f});
        std::vector<char> binMoved(2 * LashCurl::kBins, 0);
        for (size_t k = 0; k < target.vertices.size(); ++k) {
            delta[target.vertices[k]] = target.deltasMm[k];
            if (const int b = curl.binOf(target.vertices[k]); b >= 0) binMoved[size_t(b)] = 1;
        }
        for (uint32_t v = 0; v < n; ++v) {
            if (!moves[v]) continue;
            const int b = curl.binOf(v);
            if (!binMoved[size_t(b)]) continue;
            const LashCurl::Frame &a = rest[size_t(b)], &c = moved[size_t(b)];
            if (!c.valid) continue;
            const glm::vec3 there = c.root + LashCurl::carry(a, c) * (curled[v] - a.root);
            delta[v] = toVec3(there - curled[v]);
        }
        target.vertices.clear();
        target.deltasMm.clear();
        for (uint32_t v = 0; v < n; ++v)
            if (delta[v].x != 0.f || delta[v].y != 0.f || delta[v].z != 0.f) {
                target.vertices.push_back(v);
                target.deltasMm.push_back(delta[v]);
            }
    }
    for (uint32_t v = 0; v < n; ++v)
        if (moves[v]) m.positions[v] = toVec3(curled[v]);
}

// Each eyelash strip of the kit is a grid in its own rectangle of the UV layout; the strands are
// drawn in the strip's own coordinates (along the lid, root to tip), the root being the end
// nearer the eyeball.
void setEyelashPatterns(Face& face, const PackedMesh& packed, const std::vector<std::string>& partNames,
                        const std::vector<uint16_t>& vertexPart) {
    FaceMesh& m = face.mesh;
    const size_t n = m.vertexCount();
    auto isLash = [&](uint32_t v) {
        const std::string& p = partNames[vertexPart[v]];
        return p == "eyelashes_l" || p == "eyelashes_r";
    };
    std::vector<uint32_t> parent(n);
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](uint32_t a) {
        while (parent[a] != a) a = parent[a] = parent[parent[a]];
        return a;
    };
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
        if (isLash(m.indices[t]))
            for (int k = 1; k < 3; ++k) parent[find(m.indices[t + k])] = find(m.indices[t]);
    struct Strip {
        glm::vec2 lo{1e30f}, hi{-1e30f};
        float nearRoot = 0.f, nearTip = 0.f;
        int rootCount = 0, tipCount = 0;
        float sumY = 0.f;
        int count = 0;
        bool lower = false;
    };
    std::map<uint32_t, Strip> strips;
    auto uv = [&](size_t v) { return glm::vec2(packed.uvs[v][0], packed.uvs[v][1]) * packed.uvStep; };
    for (size_t v = 0; v < n; ++v)
        if (isLash(uint32_t(v))) {
            Strip& s = strips[find(uint32_t(v))];
            s.lo = glm::min(s.lo, uv(v));
            s.hi = glm::max(s.hi, uv(v));
            s.sumY += m.positions[v].y;
            ++s.count;
        }
    const float cornersY =
        0.25f *
        (face.featurePoint(*FeaturePointId::parse("3.7")).y + face.featurePoint(*FeaturePointId::parse("3.11")).y +
         face.featurePoint(*FeaturePointId::parse("3.12")).y + face.featurePoint(*FeaturePointId::parse("3.8")).y);
    for (auto& [root, strip] : strips) strip.lower = strip.sumY / float(std::max(strip.count, 1)) < cornersY;
    auto local = [&](size_t v, const Strip& s) { return (uv(v) - s.lo) / glm::max(s.hi - s.lo, glm::vec2(1e-6f)); };
    for (size_t v = 0; v < n; ++v) {
        if (!isLash(uint32_t(v))) continue;
        Strip& s = strips[find(uint32_t(v))];
        const bool left = partNames[vertexPart[v]] == "eyelashes_l";
        const glm::vec3 centre = toGlm(face.description.pivots.at(left ? "eyeball_l" : "eyeball_r"));
        const float d = glm::length(toGlm(m.positions[v]) - centre);
        const float across = local(v, s).y;
        if (across < 0.25f) {
            s.nearRoot += d;
            ++s.rootCount;
        } else if (across > 0.75f) {
            s.nearTip += d;
            ++s.tipCount;
        }
    }
    for (size_t v = 0; v < n; ++v) {
        if (!isLash(uint32_t(v))) continue;
        const Strip& s = strips[find(uint32_t(v))];
        glm::vec2 q = local(v, s);
        const bool flipped =
            s.rootCount && s.tipCount && s.nearRoot / float(s.rootCount) > s.nearTip / float(s.tipCount);
        if (flipped) q.y = 1.f - q.y;
        // Lower lashes (strips whose root is below the eye's corners) are shorter.
        m.surface[v] = Vec4{kMaterialEyelash, q.x, q.y, s.lower ? 0.5f : 1.f};
    }
}

// The scan ends in an open cut across the chest and shoulders; seen from below or from the side
// its inside shows. A cap closes it: each border edge low on the bust, reversed, fanned to the
// border's centroid (an appended vertex of the neck region).
size_t capTheBust(Face& face, const std::vector<std::string>& partNames, const std::vector<uint16_t>& vertexPart) {
    FaceMesh& m = face.mesh;
    const float belowChin = face.featurePoint(*FeaturePointId::parse("2.1")).y - 50.f;
    std::map<std::pair<uint32_t, uint32_t>, int> count;
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = m.indices[t + k], b = m.indices[t + (k + 1) % 3];
            ++count[{std::min(a, b), std::max(a, b)}];
        }
    auto low = [&](uint32_t v) {
        return v < vertexPart.size() && partNames[vertexPart[v]] == "head_neck" && m.positions[v].y < belowChin;
    };
    std::vector<std::pair<uint32_t, uint32_t>> border;  // as the triangles run them
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = m.indices[t + k], b = m.indices[t + (k + 1) % 3];
            if (count[{std::min(a, b), std::max(a, b)}] == 1 && low(a) && low(b)) border.push_back({a, b});
        }
    if (border.size() < 8) return 0;
    glm::vec3 centre(0.f);
    for (const auto& [a, b] : border) centre += toGlm(m.positions[a]);
    centre /= float(border.size());
    const uint32_t c = uint32_t(m.positions.size());
    const uint32_t like = border.front().first;
    m.positions.push_back(toVec3(centre));
    m.colors.push_back(m.colors[like]);
    m.details.push_back(m.details[like]);
    m.surface.push_back(m.surface[like]);
    face.description.vertexRegion.push_back(face.description.vertexRegion[like]);
    for (const auto& [a, b] : border) m.indices.insert(m.indices.end(), {b, a, c});
    // The bust fades into the background over the last 45 mm before the cut (details.w), as a
    // studio portrait ends: the cut's jagged border and the cap are not seen.
    constexpr float kFadeMm = 45.f;
    std::vector<Vec3> cut;
    for (const auto& [a, b] : border) cut.push_back(m.positions[a]);
    const NearestVertex nearestCut(cut);
    for (size_t v = 0; v < m.vertexCount(); ++v) {
        const float d = nearestCut.distanceWithin(toGlm(m.positions[v]), kFadeMm);
        if (d < kFadeMm) m.details[v].w = std::max(m.details[v].w, 1.f - smoothstep(0.f, kFadeMm, d));
    }
    m.details[c].w = 1.f;  // the cap is all cut
    return border.size();
}

// A short crop as geometry: layers of the scalp offset along its normals, each drawing the
// strands that reach its height (face.frag), shorter towards the hairline. The layers are
// appended after the kit's vertices (whose order is kept) and move with the scalp's regions.
size_t addHairShells(Face& face, const std::vector<std::string>& partNames, const std::vector<uint16_t>& vertexPart) {
    // Three layers: six cost a third of a 512x512 frame on lavapipe
    // (benchmarks/results/2026-12-15-ict-head-2vcpu.md, -speed-2vcpu.md), and the layers'
    // heights skip the bare tips.
    constexpr int kLayers = 3;
    constexpr float kLengthMm = 5.5f;
    const glm::vec3 hair = srgb(52, 38, 31);
    FaceMesh& m = face.mesh;
    const size_t n = m.vertexCount();
    const std::vector<glm::vec3> normals = vertexNormals(m);
    std::vector<bool> onScalp(n, false);
    glm::vec3 centre(0.f);
    int count = 0;
    for (size_t v = 0; v < n; ++v) {
        const std::string& part = partNames[vertexPart[v]];
        const std::string& region = face.description.regionNames[face.description.vertexRegion[v]];
        // Not on the ears, but on the skin in front of them that the ear regions take in (the
        // sideburn's; the ear's front is at an azimuth of about 1.6, the hairline's measure).
        const glm::vec3 p = toGlm(m.positions[v]);
        const bool ear = (region == "ear_l" || region == "ear_r") && hairlineAzimuth(p) > kEarFrontAzimuth;
        if ((part == "face" || part == "head_neck") && m.details[v].x > -4.f && !ear) {
            onScalp[v] = true;
            centre += toGlm(m.positions[v]);
            ++count;
        }
    }
    if (count == 0) return 0;
    centre /= float(count);
    std::vector<uint32_t> scalpTriangles;
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
        if (onScalp[m.indices[t]] && onScalp[m.indices[t + 1]] && onScalp[m.indices[t + 2]])
            scalpTriangles.insert(scalpTriangles.end(), {m.indices[t], m.indices[t + 1], m.indices[t + 2]});
    std::vector<uint32_t> layerVertex(n, 0);
    for (int layer = 1; layer <= kLayers; ++layer) {
        const float height = (float(layer) - 0.4f) / float(kLayers);
        for (size_t v = 0; v < n; ++v) {
            if (!onScalp[v]) continue;
            const glm::vec3 p = toGlm(m.positions[v]);
            // Strands shorten over the last 6 mm before the hairline (face.frag stops them there).
            const float reach = kLengthMm * (0.15f + 0.85f * smoothstep(-1.f, 6.f, m.details[v].x));
            const glm::vec3 q = p + normals[v] * (0.35f + reach * height);
            const glm::vec3 r = p - centre;
            const float azimuth = std::atan2(r.x, r.z), elevation = std::atan2(r.y, std::hypot(r.x, r.z));
            layerVertex[v] = uint32_t(m.positions.size());
            m.positions.push_back(toVec3(q));
            // Deeper layers are darker: the strands above shade them.
            m.colors.push_back(toVec4(glm::vec4(hair * (0.45f + 0.55f * height), 0.12f)));
            m.details.push_back(Vec4{m.details[v].x, 0.f, 9.f, 0.f});
            m.surface.push_back(Vec4{kMaterialHairShell, azimuth, elevation, height});
            face.description.vertexRegion.push_back(face.description.vertexRegion[v]);
        }
        for (uint32_t i : scalpTriangles) m.indices.push_back(layerVertex[i]);
    }
    return size_t(count) * kLayers;
}

}  // namespace

bool ScannedHeadOptions::isValid(std::string* why) const {
    for (size_t i = 0; i < identity.size(); ++i)
        if (!std::isfinite(identity[i]) || std::fabs(identity[i]) > kIdentityCoefficientLimit)
            return invalid(why, "identity coefficient " + std::to_string(i) + ": " + std::to_string(identity[i]) +
                                    " is outside [-" + std::to_string(int(kIdentityCoefficientLimit)) + ", " +
                                    std::to_string(int(kIdentityCoefficientLimit)) +
                                    "] (each is a z-score of the scanned population)");
    return true;
}

std::vector<float> randomIdentity(uint64_t seed, size_t modes) {
    // The seed hashed first (splitmix64's finaliser): Random steps its state by a constant, so
    // seeds that differ by a multiple of it would give the same draws shifted by one.
    uint64_t z = seed + 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    Random random{z ^ (z >> 31)};
    std::vector<float> c(modes);
    for (float& v : c) v = std::clamp(float(random.normal()), -kRandomIdentityClamp, kRandomIdentityClamp);
    return c;
}

Result<std::vector<float>> parseIdentityCoefficients(std::string_view text, std::string_view sourceName) {
    auto parsed = json::parseText(text, sourceName);
    if (!parsed) return parsed.error();
    try {
        const json::Json& list = json::member(*parsed, "identity_coefficients", "");
        if (!list.is_array() || list.empty())
            throw json::FieldError{"identity_coefficients: expected an array of numbers"};
        std::vector<float> c;
        for (size_t i = 0; i < list.size(); ++i)
            c.push_back(float(json::numberIn(list[i], json::join("identity_coefficients", i),
                                             -kIdentityCoefficientLimit, kIdentityCoefficientLimit)));
        return c;
    } catch (const json::FieldError& e) {
        return makeError(std::string(sourceName) + ": " + e.message);
    }
}

std::string ScannedHeadSummary::briefReport() const {
    return "ICT head: " + std::to_string(vertexCount) + " vertices of the kit (" + std::to_string(culledVertices) +
           " of parts not drawn) + " + std::to_string(hairVertices) + " of hair shells, " +
           std::to_string(triangleCount) + " triangles\n" + rig.briefReport();
}

Result<Face> makeScannedHead(const ScannedHeadOptions& options, ScannedHeadSummary* summary) {
    std::string why;
    if (!options.isValid(&why)) return makeError(why);
    const PackedHeadFiles files(options.dataDirectory);
    auto head = loadPackedHead(files);
    if (!head) return head.error();
    const size_t n = head->mesh.vertexCount();
    AutoRigInput input;
    input.name = "ict_head";
    input.mesh.positions.resize(n);
    for (size_t v = 0; v < n; ++v) input.mesh.positions[v] = head->mesh.positionMm(v);
    ScannedHeadSummary local;
    ScannedHeadSummary& s = summary ? *summary : local;
    // The speaker: the neutral face plus each identity mode times its coefficient, before the
    // rig is derived, so the feature points, FAPU, pivots and zones follow the face.
    s.identityModes = 0;
    if (!options.identity.empty()) {
        const auto& modes = head->manifest["identity_modes"];
        if (!modes.is_array()) return makeError(files.name("manifest.json") + ": identity_modes: missing");
        std::vector<double> moved(n * 3, 0.0);
        for (size_t m = 0; m < std::min(options.identity.size(), modes.size()); ++m) {
            if (options.identity[m] == 0.f) continue;
            if (!modes[m].is_object() || !modes[m].contains("file") || !modes[m]["file"].is_string())
                return makeError(files.name("manifest.json") + ": identity_modes[" + std::to_string(m) +
                                 "]: file missing");
            const std::string file = modes[m]["file"].get<std::string>();
            auto bytes = files.readChecked(head->manifest, file);
            if (!bytes) return bytes.error();
            auto mode = decodeDenseShape(*bytes, files.name(file), n);
            if (!mode) return mode.error();
            const double scale = double(options.identity[m]) * mode->stepMm;
            for (size_t v = 0; v < n; ++v)
                for (int c = 0; c < 3; ++c) moved[v * 3 + size_t(c)] += scale * mode->deltas[v][c];
            ++s.identityModes;
        }
        for (size_t v = 0; v < n; ++v)
            input.mesh.positions[v] += Vec3{float(moved[v * 3]), float(moved[v * 3 + 1]), float(moved[v * 3 + 2])};
    }
    input.mesh.indices = triangulate(head->mesh, input.mesh.positions);
    input.partNames = head->partNames;
    input.vertexPart = head->vertexPart;
    input.landmarks68 = head->landmarks;
    for (const char* shape : {"jawOpen", "eyeBlink_L", "eyeBlink_R", "PupilDilate_L", "PupilDilate_R", "mouthRollLower",
                              "mouthRollUpper"}) {
        auto d = loadShape(files, head->manifest, shape, n);
        if (!d) return d.error();
        input.shapes[shape] = std::move(d.value());
    }
    auto face = autoRig(std::move(input), {}, &s.rig);
    if (!face) return face.error();
    face->name = "ict_head";
    paint(face.value(), head->partNames, head->vertexPart, head->landmarks);
    dropIrisSpheres(face.value(), head->partNames, head->vertexPart);
    setEyelashPatterns(face.value(), head->mesh, head->partNames, head->vertexPart);
    s.hairVertices = addHairShells(face.value(), head->partNames, head->vertexPart);
    capTheBust(face.value(), head->partNames, head->vertexPart);
    // The hair shells' vertices are not the scan's: no shape moves them.
    for (MeasuredFapMotion& motion : face->measuredMotions) motion.perMm.resize(face->mesh.vertexCount(), Vec3{0.f});
    // Every expression shape, as the head's own morph targets by the kit's names (a head driven
    // through its ARKit blendshapes: blendshape_drive.h).
    for (auto it = head->manifest["shapes"].begin(); it != head->manifest["shapes"].end(); ++it) {
        auto d = loadShape(files, head->manifest, it.key(), n);
        if (!d) return d.error();
        MorphTarget target{it.key(), {}, {}};
        for (size_t v = 0; v < n; ++v) {
            const Vec3 delta = (*d)[v];
            if (delta.x == 0.f && delta.y == 0.f && delta.z == 0.f) continue;
            target.vertices.push_back(uint32_t(v));
            target.deltasMm.push_back(delta);
        }
        face->morphTargets.push_back(std::move(target));
    }
    curlUpperLashes(face.value());
    s.vertexCount = n;
    s.triangleCount = face->mesh.triangleCount();
    s.culledVertices = 0;
    for (size_t v = 0; v < n; ++v) s.culledVertices += !head->partDrawn[head->vertexPart[v]];
    s.parts.clear();
    for (size_t p = 0, v = 0; p < head->partNames.size(); ++p) {
        ScannedHeadPart part{head->partNames[p], v, 0, head->partDrawn[p]};
        while (v < n && head->vertexPart[v] == p) ++v, ++part.vertexCount;
        s.parts.push_back(part);
    }
    s.landmarks68 = head->landmarks;
    s.uvs.resize(n);
    for (size_t v = 0; v < n; ++v)
        s.uvs[v] = {float(head->mesh.uvs[v][0]) * head->mesh.uvStep, float(head->mesh.uvs[v][1]) * head->mesh.uvStep};
    return face;
}

Result<std::vector<Vec3>> scannedHeadShape(const std::string& name, const ScannedHeadOptions& options) {
    const PackedHeadFiles files(options.dataDirectory);
    auto manifest = readManifest(files);
    if (!manifest) return manifest.error();
    const size_t n = manifest->value("vertex_count", size_t(0));
    return loadShape(files, *manifest, name, n);
}

Result<std::vector<std::string>> scannedHeadShapeNames(const ScannedHeadOptions& options) {
    const PackedHeadFiles files(options.dataDirectory);
    auto manifest = readManifest(files);
    if (!manifest) return manifest.error();
    std::vector<std::string> names;
    for (auto it = (*manifest)["shapes"].begin(); it != (*manifest)["shapes"].end(); ++it) names.push_back(it.key());
    return names;
}

}  // namespace labbra
