// Compiling the rig (once per face) and the CPU reference deformer (per frame).
//
// The reference is compiled with -ffp-contract=off (CMakeLists.txt) so that every multiply and
// add is rounded separately, exactly as the GLSL shader marked `precise` does on lavapipe
// (docs/bit_exactness.md). Per-vertex arithmetic uses only + - * / and sqrt.
#include "labbra/face/deform.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <numeric>
#include <optional>
#include <queue>
#include <thread>
#include <tuple>

#include <glm/geometric.hpp>

#include "face/spatial.h"
#include "util/glm_bridge.h"

namespace labbra {
namespace {

// Seed paper figure 3: 1 at the feature point, falling smoothly to 0 at the zone boundary,
// flat over the core. Evaluated once when the rig is built.
float falloff(float normalisedDistance, float core) {
    if (normalisedDistance >= 1.f) return 0.f;
    if (normalisedDistance <= core) return 1.f;
    const float t = (normalisedDistance - core) / (1.f - core);
    const float s = 1.f - t * t;
    return s * s;
}

// Seed paper figure 6: 0 on the A/B border, rising to 1 a third of the way into area B (where the
// skin piles up), back to 0 at the far edge.
float bulgeProfile(float t) {
    if (t <= 0.f || t >= 1.f) return 0.f;
    return 6.75f * t * (1.f - t) * (1.f - t);
}

float normalisedDistance(glm::vec3 p, glm::vec3 centre, glm::vec3 radii) {
    const glm::vec3 q = (p - centre) / radii;
    return std::sqrt(glm::dot(q, q));
}

struct Graph {
    std::vector<uint32_t> offsets;
    std::vector<uint32_t> neighbours;
};

Graph buildGraph(const FaceMesh& mesh) {
    std::vector<std::vector<uint32_t>> adj(mesh.vertexCount());
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3)
        for (int e = 0; e < 3; ++e) {
            const uint32_t a = mesh.indices[t + e], b = mesh.indices[t + (e + 1) % 3];
            adj[a].push_back(b);
            adj[b].push_back(a);
        }
    Graph g;
    g.offsets.push_back(0);
    for (auto& list : adj) {
        std::sort(list.begin(), list.end());
        list.erase(std::unique(list.begin(), list.end()), list.end());
        g.neighbours.insert(g.neighbours.end(), list.begin(), list.end());
        g.offsets.push_back(static_cast<uint32_t>(g.neighbours.size()));
    }
    return g;
}

// Effective W_ki per vertex for one zone, blended across region borders without leaking into
// regions of lower weight: a vertex of weight W ramps down toward the weight L of any region
// with L < W over `blend` mm of geodesic (edge-path) distance. Regions of weight 0 stay exactly 0.
std::vector<float> blendedRegionWeights(const Face& face, const Graph& graph, const Zone& zone,
                                        const std::vector<uint32_t>& candidates, float blend) {
    const auto& d = face.description;
    std::vector<float> regionWeight(d.regionNames.size(), 0.f);
    for (const auto& [name, w] : zone.regionWeights) regionWeight[static_cast<size_t>(d.findRegion(name))] = w;
    const size_t n = face.mesh.vertexCount();
    std::vector<float> raw(n, 0.f);
    for (uint32_t v : candidates) raw[v] = regionWeight[d.vertexRegion[v]];
    std::vector<float> eff(n, 0.f);
    for (uint32_t v : candidates) eff[v] = raw[v];
    if (blend <= 0.f) return eff;
    std::vector<float> levels(regionWeight.begin(), regionWeight.end());
    levels.push_back(0.f);
    std::sort(levels.begin(), levels.end());
    levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
    std::vector<char> isCandidate(n, 0);
    for (uint32_t v : candidates) isCandidate[v] = 1;
    // Vertices outside the candidate set keep their raw region weight for the purpose of
    // being sources (they are in the mesh, only outside the zone).
    auto weightOf = [&](uint32_t v) { return regionWeight[d.vertexRegion[v]]; };
    std::vector<float> dist(n);
    for (float level : levels) {
        // Sources: every vertex whose region weight is <= level and which borders the candidate set.
        std::fill(dist.begin(), dist.end(), 1e30f);
        using Item = std::pair<float, uint32_t>;
        std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
        bool anyAbove = false;
        for (uint32_t v : candidates) {
            if (weightOf(v) <= level) continue;
            anyAbove = true;
            for (uint32_t k = graph.offsets[v]; k < graph.offsets[v + 1]; ++k) {
                const uint32_t u = graph.neighbours[k];
                if (weightOf(u) <= level && dist[u] > 0.f) {
                    dist[u] = 0.f;
                    queue.push({0.f, u});
                }
            }
        }
        if (!anyAbove) continue;
        while (!queue.empty()) {
            auto [du, u] = queue.top();
            queue.pop();
            if (du > dist[u] || du > blend) continue;
            for (uint32_t k = graph.offsets[u]; k < graph.offsets[u + 1]; ++k) {
                const uint32_t v = graph.neighbours[k];
                if (!isCandidate[v] && weightOf(v) <= level) continue;
                const float nd = du + glm::length(toGlm(face.mesh.positions[u]) - toGlm(face.mesh.positions[v]));
                if (nd < dist[v] && nd <= blend) {
                    dist[v] = nd;
                    queue.push({nd, v});
                }
            }
        }
        for (uint32_t v : candidates) {
            const float w = raw[v];
            if (w <= level || dist[v] > blend) continue;
            const float t = dist[v] / blend;
            const float ramp = t * t * (3.f - 2.f * t);
            eff[v] = std::min(eff[v], level + (w - level) * ramp);
        }
    }
    return eff;
}

float regionWeightOf(const Zone& zone, const FaceDescription& d, uint16_t region) {
    for (const auto& [name, w] : zone.regionWeights)
        if (d.findRegion(name) == int(region)) return w;
    return 0.f;
}

void computeRestNormals(const FaceMesh& mesh, const DeformRig& rig, std::vector<float>& out) {
    std::vector<Vec3> pos(mesh.positions.begin(), mesh.positions.end());
    std::vector<Vec3> nrm;
    computeNormals(rig, pos, nrm);
    out.resize(pos.size() * 3);
    for (size_t i = 0; i < pos.size(); ++i) {
        out[i * 3] = nrm[i].x;
        out[i * 3 + 1] = nrm[i].y;
        out[i * 3 + 2] = nrm[i].z;
    }
}

// Contact, not penetration: the lips slide on the teeth instead of passing through them. A lip
// vertex near a row of teeth at rest (the scan's inner lips lie on the incisors) loses the part of
// a translation along the row's nearest vertex's outward normal: all of it within 2 mm of the
// tooth, none beyond 5 mm, smoothly between. Only the half of the FAP's range that moves the
// vertex into the row slides; the other half moves it away and keeps its motion, so a lip
// protrudes, and a corner stretches, by value x FAPU on every speaker. The motion stays linear
// in each half of the FAP's value (equation 1 with a direction per vertex and sign: the halves'
// slots, gpu_shared.h), so the CPU and GPU paths are unchanged in kind.
// - The lower lip, every FAP: it is pushed back against the lower incisors (/f v/) and raised
//   against them (compression at /p b m/).
// - The upper lip, only its protrusion (FAP 17, push_t_lip, and 16): retraction (/ʎ ɲ/, spread
//   lips) pushes it straight back into the upper incisors (0.9 mm before). Its raising FAPs keep
//   their motion: rising over the incisors' curved labial face, a vertex leaves the rest tangent
//   plane within millimetres, and sliding on it took the lining behind the lip into the teeth.
void slideLipsOnTeeth(const Face& face, const std::vector<float>& restNormals,
                      std::vector<std::map<uint32_t, glm::vec3>>& trans) {
    constexpr float kFullMm = 2.f, kNoneMm = 5.f, kBetweenRowsMm = 1.f;
    constexpr uint32_t kPushBottomLip = 16 - 1, kPushTopLip = 17 - 1;  // FAP indices
    const auto& d = face.description;
    const int upperTeeth = d.findRegion("upper_teeth"), lowerTeeth = d.findRegion("lower_teeth");
    const int upperLip = d.findRegion("upper_lip"), lowerLip = d.findRegion("lower_lip");
    // One row of teeth: its vertices, and a search for the nearest of them.
    struct Row {
        std::vector<Vec3> positions;
        std::vector<uint32_t> vertices;
        std::optional<NearestVertex> nearest;
    };
    auto rowOf = [&](int region) {
        Row row;
        for (uint32_t v = 0; v < face.mesh.vertexCount(); ++v)
            if (region >= 0 && int(d.vertexRegion[v]) == region) {
                row.positions.push_back(face.mesh.positions[v]);
                row.vertices.push_back(v);
            }
        return row;
    };
    Row upperRow = rowOf(upperTeeth), lowerRow = rowOf(lowerTeeth);
    // Built in place: the search keeps a reference to its points.
    for (Row* row : {&upperRow, &lowerRow})
        if (!row->positions.empty()) row->nearest.emplace(row->positions);
    for (const bool lower : {true, false}) {
        const int lip = lower ? lowerLip : upperLip;
        if (lip < 0) continue;
        // The lower lip meets either row (at /f v/ the upper incisors), the upper lip its own.
        std::vector<const Row*> rows{&upperRow};
        if (lower) rows.push_back(&lowerRow);
        for (uint32_t v = 0; v < face.mesh.vertexCount(); ++v) {
            if (trans[v].empty() || int(d.vertexRegion[v]) != lip) continue;
            const glm::vec3 p = toGlm(face.mesh.positions[v]);
            struct Contact {
                float clearance;
                float share;
                glm::vec3 normal;
                // The vertex lies on the side the tooth's normal faces. Behind that tangent plane
                // (a lining tucked round an incisal edge, where the normals turn within a
                // millimetre) which way is away is not known: both halves slide there.
                bool facing;
                const Row* row;
            };
            std::vector<Contact> contacts;
            for (const Row* row : rows) {
                if (!row->nearest) continue;
                const uint32_t k = (*row->nearest)(p);
                const float clearance = glm::length(toGlm(row->positions[k]) - p);
                if (clearance >= kNoneMm) continue;
                const float t = std::clamp((clearance - kFullMm) / (kNoneMm - kFullMm), 0.f, 1.f);
                const uint32_t w = row->vertices[k];
                const glm::vec3 normal{restNormals[w * 3], restNormals[w * 3 + 1], restNormals[w * 3 + 2]};
                // share: 1 within kFullMm, 0 from kNoneMm
                contacts.push_back({clearance, 1.f - t * t * (3.f - 2.f * t), normal,
                                    glm::dot(p - toGlm(row->positions[k]), normal) > 0.f, row});
            }
            if (contacts.empty()) continue;
            std::sort(contacts.begin(), contacts.end(),
                      [](const Contact& a, const Contact& b) { return a.clearance < b.clearance; });
            // The lower lip slides on the upper incisors only where they are its nearest row (a
            // lining tucked at their edge): elsewhere it has to reach them at /f v/, where the
            // labiodental contact places it (bridge/articulation_faps.h).
            if (lower && contacts.front().row != &upperRow)
                std::erase_if(contacts, [&](const Contact& c) { return c.row == &upperRow; });
            // A farther row holds the vertex too only where it lies between both rows' edges,
            // about as near to each (within kBetweenRowsMm): an inner lip resting on the upper
            // incisors still goes back under their edge at /f v/, over the lower ones.
            if (contacts.size() > 1 && contacts.back().clearance >= contacts.front().clearance + kBetweenRowsMm)
                contacts.pop_back();
            // Only the half of a FAP's range that moves the vertex into a row slides on it; the
            // other half moves it away from that row freely (a protruding lip leaves the incisors
            // whole). A FAP whose halves differ reads them from their own slots (gpu_shared.h).
            std::map<uint32_t, glm::vec3> split;
            for (auto& [fapIndex, motion] : trans[v]) {
                if (fapIndex >= gpu::kFapSlots || !(lower || fapIndex == kPushTopLip || fapIndex == kPushBottomLip))
                    continue;
                // A half slides on each row within reach that it moves the vertex into (on the
                // tooth's rest tangent plane, nearest row first), and keeps its motion where it
                // moves away from every one. Per unit of value the positive half moves the vertex
                // by +positive, the negative half by -negative (sense -1).
                auto slid = [&contacts](glm::vec3 m, float sense) {
                    for (const Contact& c : contacts)
                        if (!c.facing || sense * glm::dot(m, c.normal) < 0.f)
                            m -= c.normal * (c.share * glm::dot(m, c.normal));
                    return m;
                };
                const glm::vec3 positive = slid(motion, 1.f), negative = slid(motion, -1.f);
                if (positive == motion && negative == motion) continue;
                split[gpu::kPositiveHalfSlots + fapIndex] = positive;
                split[gpu::kNegativeHalfSlots + fapIndex] = negative;
                motion = glm::vec3(0.f);
            }
            for (const auto& [slot, motion] : split) trans[v][slot] = motion;
        }
    }
}

// How much of a measured motion (face.h) each vertex takes: all of it, but for the lips' tissue
// near the teeth, which keeps equation (1)'s zones and slides on the teeth (slideLipsOnTeeth): a
// scanned shape moves the lining behind a lip as freely as the lip (mouthRollLower takes the lower
// lip's inside 13 mm back, over the lower incisors). None within 2 mm of a tooth at rest, all from
// 5 mm, smoothly between.
std::vector<float> shareOfMeasuredMotion(const Face& face) {
    constexpr float kNoneMm = 2.f, kAllMm = 5.f;
    const auto& d = face.description;
    const size_t n = face.mesh.vertexCount();
    std::vector<float> share(n, 1.f);
    const int upperTeeth = d.findRegion("upper_teeth"), lowerTeeth = d.findRegion("lower_teeth");
    const int upperLip = d.findRegion("upper_lip"), lowerLip = d.findRegion("lower_lip");
    std::vector<Vec3> teeth;
    for (size_t v = 0; v < n; ++v)
        if (int region = int(d.vertexRegion[v]); region >= 0 && (region == upperTeeth || region == lowerTeeth))
            teeth.push_back(face.mesh.positions[v]);
    if (teeth.empty()) return share;
    const NearestVertex nearest(teeth);
    for (size_t v = 0; v < n; ++v) {
        const int region = int(d.vertexRegion[v]);
        if (region < 0 || (region != upperLip && region != lowerLip)) continue;
        const glm::vec3 p = toGlm(face.mesh.positions[v]);
        const float clearance = glm::length(toGlm(teeth[nearest(p)]) - p);
        const float t = std::clamp((clearance - kNoneMm) / (kAllMm - kNoneMm), 0.f, 1.f);
        share[v] = t * t * (3.f - 2.f * t);
    }
    return share;
}

// Below this share of a measured rotation a vertex is left still: the scan's noise, not motion.
constexpr float kLeastMeasuredShare = 0.02f;

// A measured motion within its zone (W_j = 0 outside it, as for every FAP) fades out over the
// zone's outer fifth: 1 inside, smoothly 0 at the border (nd: normalisedDistance to the centre).
float measuredFadeAtZoneEdge(float nd) {
    const float edge = std::clamp((1.f - nd) / 0.2f, 0.f, 1.f);
    return edge * edge * (3.f - 2.f * edge);
}

// For a rotating FAP with a measured motion (the jaw, from jawOpen): per vertex, the share of
// the rotation it follows, or -1 where the shape says nothing (too near the axis). The skin does
// not turn rigidly with the mandible: a vertex's share is the part of its measured motion along
// the rotation's own (the velocity x (p - pivot) about the axis), relative to the same measure
// on the rigid parts the rotation carries whole (the lower teeth, which the hinge is fitted to),
// in [0, 1]. -1 everywhere when the rigid parts show no motion.
std::vector<float> shareOfMeasuredRotation(const Face& face, const FapRig& fr, const RotationChannelDef& def,
                                           const MeasuredFapMotion& m) {
    constexpr float kLeastLeverMm = 8.f;  // nearer the axis a motion's direction is noise
    const size_t n = face.mesh.vertexCount();
    const auto& d = face.description;
    glm::vec3 axis(0.f);
    axis[def.axis] = 1.f;
    std::vector<float> along(n, -1.f);
    std::vector<char> evidence(n, 0);
    for (size_t v = 0; v < n; ++v) {
        const glm::vec3 velocity = glm::cross(axis, toGlm(face.mesh.positions[v]) - toGlm(def.pivot));
        const float lever2 = glm::dot(velocity, velocity);
        if (lever2 < kLeastLeverMm * kLeastLeverMm) continue;
        along[v] = glm::dot(toGlm(m.perMm[v]), velocity) / lever2;
        evidence[v] = 1;
    }
    double rigidSum = 0.0;
    size_t rigidCount = 0;
    for (const Zone& zone : fr.zones)
        for (const std::string& name : zone.rigidRegions) {
            const int region = d.findRegion(name);
            for (size_t v = 0; v < n; ++v)
                if (evidence[v] && int(d.vertexRegion[v]) == region) {
                    rigidSum += along[v];
                    ++rigidCount;
                }
        }
    std::vector<float> share(n, -1.f);
    if (rigidCount == 0 || rigidSum <= 0.0) return share;
    const float whole = float(rigidSum / double(rigidCount));
    for (size_t v = 0; v < n; ++v)
        if (evidence[v]) share[v] = std::clamp(along[v] / whole, 0.f, 1.f);
    return share;
}

// The eye's outer surface, seen from its centre: every triangle of the eyeball region (a scan's
// sclera includes the cornea). The inner iris sphere may be among them; along a ray from the
// centre the outermost hit is the surface.
struct EyeSurface {
    glm::vec3 centre{0.f};
    std::vector<std::array<glm::vec3, 3>> triangles;  // relative to the centre, the front half
    // Per triangle, a cone from the centre that holds it (unit axis, cosine of the half-angle):
    // most rays are turned away by one dot product.
    std::vector<glm::vec4> cones;
    // The triangles whose cones reach each cell of directions (azimuth atan2(x, z), elevation
    // asin(y), kCellRad square): a ray looks at a handful, not at the whole eye.
    static constexpr float kCellRad = 0.05f;
    static constexpr int kAzimuthCells = 126, kElevationCells = 63;  // 2 pi and pi
    std::vector<std::vector<uint32_t>> cells;

    static int azimuthCell(float a) { return std::clamp(int((a + 3.14159265f) / kCellRad), 0, kAzimuthCells - 1); }
    static int elevationCell(float e) { return std::clamp(int((e + 1.5707963f) / kCellRad), 0, kElevationCells - 1); }

    void index() {
        cells.assign(size_t(kAzimuthCells * kElevationCells), {});
        for (uint32_t i = 0; i < cones.size(); ++i) {
            const glm::vec3 axis(cones[i]);
            const float half = std::acos(std::clamp(cones[i].w, -1.f, 1.f)) + kCellRad;
            const float elevation = std::asin(std::clamp(axis.y, -1.f, 1.f)), azimuth = std::atan2(axis.x, axis.z);
            const float widest = std::cos(std::min(std::fabs(elevation) + half, 1.55f));
            const float spread = half / std::max(widest, 0.02f);
            for (int e = elevationCell(elevation - half); e <= elevationCell(elevation + half); ++e)
                for (int a = azimuthCell(azimuth - spread); a <= azimuthCell(azimuth + spread); ++a)
                    cells[size_t(e * kAzimuthCells + a)].push_back(i);
            // Across the seam at azimuth +-pi.
            if (azimuth + spread > 3.14159265f || azimuth - spread < -3.14159265f)
                for (int e = elevationCell(elevation - half); e <= elevationCell(elevation + half); ++e)
                    for (int a = 0; a < kAzimuthCells; ++a) {
                        auto& list = cells[size_t(e * kAzimuthCells + a)];
                        if (list.empty() || list.back() != i) list.push_back(i);
                    }
        }
    }

    // Positive outside the eye, negative inside, in mm; no hit (beside the eye): far outside.
    float clearance(glm::vec3 p) const {
        const glm::vec3 r = p - centre;
        const float l = glm::length(r);
        if (l < 1e-4f) return -1e9f;
        const glm::vec3 dir = r / l;
        float surface = -1.f;
        const auto& candidates = cells[size_t(elevationCell(std::asin(std::clamp(dir.y, -1.f, 1.f))) * kAzimuthCells +
                                              azimuthCell(std::atan2(dir.x, dir.z)))];
        for (uint32_t i : candidates) {  // Moller-Trumbore, the ray from the centre along dir
            if (glm::dot(dir, glm::vec3(cones[i])) < cones[i].w) continue;
            const auto& t = triangles[i];
            const glm::vec3 e1 = t[1] - t[0], e2 = t[2] - t[0];
            const glm::vec3 h = glm::cross(dir, e2);
            const float det = glm::dot(e1, h);
            if (std::fabs(det) < 1e-9f) continue;
            const glm::vec3 s = -t[0];
            const float u = glm::dot(s, h) / det;
            if (u < 0.f || u > 1.f) continue;
            const glm::vec3 q = glm::cross(s, e1);
            const float w = glm::dot(dir, q) / det;
            if (w < 0.f || u + w > 1.f) continue;
            surface = std::max(surface, glm::dot(e2, q) / det);
        }
        return surface > 0.f ? l - surface : 1e9f;
    }
};

EyeSurface eyeSurface(const Face& face, const char* eyeRegion, const char* pivot) {
    EyeSurface e;
    const auto& d = face.description;
    const int region = d.findRegion(eyeRegion);
    auto it = d.pivots.find(pivot);
    if (region < 0 || it == d.pivots.end()) return e;
    e.centre = toGlm(it->second);
    const auto& m = face.mesh;
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
        std::array<glm::vec3, 3> tri;
        bool inside = true, front = false;
        for (int k = 0; k < 3; ++k) {
            const uint32_t v = m.indices[t + size_t(k)];
            inside = inside && int(d.vertexRegion[v]) == region;
            tri[size_t(k)] = toGlm(m.positions[v]) - e.centre;
            front = front || tri[size_t(k)].z > 0.f;
        }
        if (!inside || !front) continue;
        const glm::vec3 axis = glm::normalize(tri[0] + tri[1] + tri[2]);
        float cosine = 1.f;
        for (const glm::vec3& corner : tri) cosine = std::min(cosine, glm::dot(axis, glm::normalize(corner)));
        e.triangles.push_back(tri);
        e.cones.push_back(glm::vec4(axis, cosine - 1e-4f));
    }
    e.index();
    return e;
}

// Contact for the lids: a closing lid rides over the eye instead of through it. An upper lid
// (FAPs 19 and 20, close_t_l/r_eyelid) turns about its fitted pivot (the path eyeBlink gives it),
// and a vertex that only partly follows the rotation cuts the chord of its arc, so near the
// cornea's bulge some vertices dip into the eye on the way down; a lower lid rises straight up
// (FAPs 21, 22, and 41, 42, the cheek pushing it in a smile), into the curve of the eye. Each
// such vertex gets a push outward from the eye's centre, linear in the FAP value like every
// translation of equation (1), just large enough to keep kClearMm from the eye over the range.
void keepLidsOffTheEyes(const Face& face, const DeformRig& rig,
                        const std::vector<std::vector<gpu::RotationInfluence>>& rots,
                        std::vector<std::map<uint32_t, glm::vec3>>& trans) {
    constexpr float kClearMm = 0.15f;
    const auto& d = face.description;
    std::vector<char> drawn(face.mesh.vertexCount(), 0);
    for (uint32_t i : face.mesh.indices) drawn[i] = 1;
    const std::map<std::string, EyeSurface, std::less<>> eyes{
        {"eyeball_l", eyeSurface(face, "eyeball_l", "eyeball_l")},
        {"eyeball_r", eyeSurface(face, "eyeball_r", "eyeball_r")}};
    // The upper lids through a blink; the lower lids as far as they rise (closing, or pushed up
    // by the cheek in a smile, FAPs 41 and 42).
    for (auto [fap, lidName, eyeName, most] : {std::tuple{19, "upper_eyelid_l", "eyeball_l", 1024.f},
                                               {20, "upper_eyelid_r", "eyeball_r", 1024.f},
                                               {21, "lower_eyelid_l", "eyeball_l", 512.f},
                                               {22, "lower_eyelid_r", "eyeball_r", 512.f},
                                               {41, "lower_eyelid_l", "eyeball_l", 512.f},
                                               {42, "lower_eyelid_r", "eyeball_r", 512.f}}) {
        const int lid = d.findRegion(lidName);
        const EyeSurface& eye = eyes.find(eyeName)->second;
        if (lid < 0 || eye.triangles.empty()) continue;
        const uint32_t fapIndex = uint32_t(fap - 1);
        int channel = -1;
        for (size_t c = 0; c < rig.channels.size(); ++c)
            if (rig.channels[c].fapNumber == fap) channel = int(c);
        std::vector<gpu::FrameData> frames;
        std::vector<float> values;
        for (int k = 1; k <= 16; ++k) {
            FapFrame f;
            f[fap] = most * float(k) / 16.f;
            values.push_back(f[fap]);
            frames.push_back(makeFrameData(rig, f));
        }
        for (uint32_t v = 0; v < face.mesh.vertexCount(); ++v) {
            const float material = face.mesh.surface.empty() ? kMaterialOpaque : face.mesh.surface[v].x;
            if (int(d.vertexRegion[v]) != lid || !drawn[v] || !isOpaqueMaterial(material)) continue;
            const glm::vec3 rest = toGlm(face.mesh.positions[v]);
            // Tucked behind the eye in the scan, or close to it at rest: it keeps what it has.
            const float restClearance = eye.clearance(rest);
            if (restClearance <= 0.f) continue;
            const float keep = std::min(kClearMm, restClearance);
            // Out from the eye, across the lid's own motion (y, the FAP's direction): the feature
            // point still moves by value x FAPU.
            glm::vec3 out = rest - eye.centre;
            out.y = 0.f;
            if (glm::length(out) < 1e-3f) continue;
            out = glm::normalize(out);
            // Where FAP `fap` alone puts the vertex at each sampled value (the arithmetic of
            // deformPositions for this vertex and this FAP).
            auto moved = [&](size_t s) {
                glm::vec3 p = rest;
                auto t = trans[v].find(fapIndex);
                if (t != trans[v].end()) p += values[s] * t->second;
                for (const auto& r : rots[v]) {
                    if (int(r.channel) != channel) continue;
                    const gpu::RotationChannel& c = frames[s].channels[r.channel];
                    if (c.pivot.w == 0.f) continue;
                    const glm::vec3 q = p - glm::vec3(c.pivot.x, c.pivot.y, c.pivot.z);
                    const glm::vec3 dq{c.row0.x * q.x + c.row0.y * q.y + c.row0.z * q.z + c.row0.w,
                                       c.row1.x * q.x + c.row1.y * q.y + c.row1.z * q.z + c.row1.w,
                                       c.row2.x * q.x + c.row2.y * q.y + c.row2.z * q.z + c.row2.w};
                    p += r.weight * dq;
                }
                return p;
            };
            // A few rounds: the push is rotated with the vertex, so its outward share is measured.
            for (int round = 0; round < 4; ++round) {
                float need = 0.f;
                for (size_t s = 0; s < values.size(); ++s)
                    need = std::max(need, (keep - eye.clearance(moved(s))) / values[s]);
                if (need <= 0.f) break;
                trans[v][fapIndex] += out * (need * 1.05f);
            }
        }
    }
}

Vec3 pivotPosition(const Face& face, const std::string& name) {
    auto it = face.description.pivots.find(name);
    if (it != face.description.pivots.end()) return it->second;
    return face.featurePoint(*FeaturePointId::parse(name));
}

}  // namespace

Result<DeformRig> buildRig(const Face& face, RigSummary* summary) {
    if (auto st = validateFace(face); !st) return st.error();
    const FaceMesh& mesh = face.mesh;
    const auto n = static_cast<uint32_t>(mesh.vertexCount());
    DeformRig rig;
    rig.vertexCount = n;
    rig.restPositions.resize(size_t(n) * 3);
    for (uint32_t i = 0; i < n; ++i) {
        rig.restPositions[i * 3] = mesh.positions[i].x;
        rig.restPositions[i * 3 + 1] = mesh.positions[i].y;
        rig.restPositions[i * 3 + 2] = mesh.positions[i].z;
    }
    rig.triangles = mesh.indices;
    // Vertex -> adjacent triangles, ascending (a fixed gather order for the normals).
    {
        std::vector<uint32_t> counts(n + 1, 0);
        for (uint32_t idx : mesh.indices) ++counts[idx + 1];
        for (uint32_t i = 0; i < n; ++i) counts[i + 1] += counts[i];
        rig.adjacencyOffsets = counts;
        rig.adjacentTriangles.resize(mesh.indices.size());
        std::vector<uint32_t> fill(counts.begin(), counts.end() - 1);
        for (uint32_t t = 0; t < mesh.indices.size() / 3; ++t)
            for (int k = 0; k < 3; ++k) {
                const uint32_t v = mesh.indices[t * 3 + k];
                // A degenerate triangle naming a vertex twice is gathered once.
                const uint32_t begin = rig.adjacencyOffsets[v];
                if (fill[v] > begin && rig.adjacentTriangles[fill[v] - 1] == t) continue;
                rig.adjacentTriangles[fill[v]++] = t;
            }
        // Compact (duplicates skipped above leave holes).
        std::vector<uint32_t> compact;
        std::vector<uint32_t> offsets{0};
        for (uint32_t v = 0; v < n; ++v) {
            for (uint32_t k = rig.adjacencyOffsets[v]; k < fill[v]; ++k) compact.push_back(rig.adjacentTriangles[k]);
            offsets.push_back(static_cast<uint32_t>(compact.size()));
        }
        rig.adjacentTriangles = std::move(compact);
        rig.adjacencyOffsets = std::move(offsets);
    }
    computeRestNormals(mesh, rig, rig.restNormals);
    const Graph graph = buildGraph(mesh);
    const auto& d = face.description;

    // Accumulate per-vertex influences: translation vectors merged per FAP; rotation weights.
    std::vector<std::map<uint32_t, glm::vec3>> trans(n);
    std::vector<std::vector<gpu::RotationInfluence>> rots(n);
    RigSummary sum;
    std::vector<char> bulged(n, 0);

    auto zoneCandidates = [&](const Zone& zone, glm::vec3 centre) {
        std::vector<uint32_t> out;
        std::vector<int> rigid;
        for (const auto& r : zone.rigidRegions) rigid.push_back(d.findRegion(r));
        for (uint32_t v = 0; v < n; ++v) {
            const bool isRigid = std::find(rigid.begin(), rigid.end(), int(d.vertexRegion[v])) != rigid.end();
            if (isRigid || normalisedDistance(toGlm(mesh.positions[v]), centre, toGlm(zone.radiiMm)) < 1.f)
                out.push_back(v);
        }
        return out;
    };

    std::vector<float> measuredShare;  // shareOfMeasuredMotion, when a FAP has a measured motion
    // Where a measured jaw share reaches past the zone's regions: the upper lip's corners, and the
    // neck under the jaw, which the scan's jawOpen stretches (left out, it kept still where the
    // jaw's skin turned: a fold along the jaw line in profile).
    const int upperLip = d.findRegion("upper_lip"), neck = d.findRegion("neck");
    for (int f = kFirstLowLevelFap; f <= kFapCount; ++f) {
        const auto& fr = face.zones.faps[f - 1];
        if (!fr) continue;
        const FapInfo& info = fapInfo(f);
        const float unit = face.fapu.unitSize(info.unit);
        const uint32_t fapIndex = static_cast<uint32_t>(f - 1);
        int channel = -1;
        if (fr->motion == FapMotion::Rotate) {
            RotationChannelDef def;
            def.fapNumber = f;
            def.pivot = pivotPosition(face, fr->pivot);
            if (info.unit == FapUnit::AU) {
                def.axis = info.direction == FapDirection::Left ? 1 : info.direction == FapDirection::Down ? 0 : 2;
            } else {
                def.axis = 0;
                def.solveFromFeaturePoint = true;
                def.featurePoint = face.featurePoint(info.featurePoint);
                def.signedUnitMm = unit * (info.direction == FapDirection::Up ? 1.f : -1.f);
                def.maxAngleRad = fr->maxAngleDeg * 3.14159265f / 180.f;
            }
            if (rig.channels.size() >= gpu::kMaxRotationChannels)
                return makeError(face.name + ": more than " + std::to_string(gpu::kMaxRotationChannels) +
                                 " rotating FAPs");
            channel = static_cast<int>(rig.channels.size());
            rig.channels.push_back(def);
        }
        // Tongue roll (concave upward): both borders rise, by a lever arm (zone.leverX).
        const glm::vec3 dir = info.direction == FapDirection::ConcaveUpward ? glm::vec3(0.f, 1.f, 0.f)
                                                                            : toGlm(directionVector(info.direction));
        // A motion measured on this head (face.h, MeasuredFapMotion) is the translation's W_j *
        // W_ki * direction at every vertex: it replaces the zones' translation (not their rigid
        // parts, rotations or bulges).
        const MeasuredFapMotion* measured = nullptr;
        for (const MeasuredFapMotion& m : face.measuredMotions)
            if (m.fapNumber == f && fr->motion == FapMotion::Translate) measured = &m;
        // A rotation's measured motion (the jaw's, from jawOpen) gives each vertex of the skin
        // the share of the rotation it follows, in place of the zone's W_j * W_ki.
        std::vector<float> measuredRotationShare;
        if (fr->motion == FapMotion::Rotate)
            for (const MeasuredFapMotion& m : face.measuredMotions)
                if (m.fapNumber == f)
                    measuredRotationShare = shareOfMeasuredRotation(face, *fr, rig.channels.back(), m);
        std::vector<char> measuredDone;
        glm::vec3 measuredAcross(0.f);
        if (measured) {
            if (measuredShare.empty()) measuredShare = shareOfMeasuredMotion(face);  // once per rig
            measuredDone.assign(n, 0);
            // MPEG-4 moves the feature point along the FAP's direction only: the part of the
            // measured motion across it there is taken out, in proportion to the zone's falloff.
            const glm::vec3 atPoint =
                toGlm(measured->perMm[size_t(d.featurePointVertex[size_t(info.featurePoint.denseIndex())])]);
            measuredAcross = atPoint - dir * glm::dot(atPoint, dir);
        }
        for (const Zone& zone : fr->zones) {
            const glm::vec3 centre = toGlm(face.featurePoint(zone.centre) + zone.offsetMm);
            const auto candidates = zoneCandidates(zone, centre);
            const auto regionW = blendedRegionWeights(face, graph, zone, candidates,
                                                      zone.blendMm >= 0.f ? zone.blendMm : face.zones.blendDistanceMm);
            std::vector<int> rigid;
            for (const auto& r : zone.rigidRegions) rigid.push_back(d.findRegion(r));
            for (uint32_t v : candidates) {
                const glm::vec3 p = toGlm(mesh.positions[v]);
                const bool isRigid = std::find(rigid.begin(), rigid.end(), int(d.vertexRegion[v])) != rigid.end();
                // Equation (1): W_j (falloff) x W_ki (region weight). A rigid part (teeth, tongue)
                // moves as one body: neither the falloff nor the blending at its borders applies
                // (a scanned head's gums join the upper and lower teeth in one surface).
                float w = isRigid ? regionWeightOf(zone, d, d.vertexRegion[v])
                                  : falloff(normalisedDistance(p, centre, toGlm(zone.radiiMm)), zone.core) * regionW[v];
                if (!isRigid && !measuredRotationShare.empty() && measuredRotationShare[v] >= 0.f &&
                    (regionW[v] > 0.f || int(d.vertexRegion[v]) == upperLip || int(d.vertexRegion[v]) == neck)) {
                    // The measured share replaces W_j * W_ki over the zone's regions and the upper
                    // lip, whose corners follow the jaw a part of the way (a third at the corner):
                    // not over what the zone leaves out (the upper teeth, the palate). Within the
                    // zone (W_j = 0 outside it, as for every FAP), faded out over its outer fifth
                    // as a measured translation is.
                    w = measuredRotationShare[v] >= kLeastMeasuredShare
                            ? measuredRotationShare[v] *
                                  measuredFadeAtZoneEdge(normalisedDistance(p, centre, toGlm(zone.radiiMm)))
                            : 0.f;
                }
                if (zone.leverX) w *= std::fabs(p.x - centre.x);
                if (w == 0.f) continue;
                if (measured && !isRigid) {
                    // The measured motion within the zone (W_j = 0 outside it, as for every FAP),
                    // faded out over the zone's outer fifth, and the zones' own motion for the
                    // lips' tissue at the teeth (shareOfMeasuredMotion).
                    const float nd = normalisedDistance(p, centre, toGlm(zone.radiiMm));
                    const float fade = measuredFadeAtZoneEdge(nd);
                    const glm::vec3 perMm = toGlm(measured->perMm[v]) - measuredAcross * falloff(nd, zone.core);
                    if (!measuredDone[v] && regionW[v] > 0.f) {
                        measuredDone[v] = 1;
                        trans[v][fapIndex] += perMm * (unit * measuredShare[v] * fade);
                    }
                    w *= 1.f - measuredShare[v];
                }
                rig.fapDriven[fapIndex] = true;
                if (fr->motion == FapMotion::Rotate) {
                    rots[v].push_back({static_cast<uint32_t>(channel), w});
                } else if (fr->motion == FapMotion::Pupil) {
                    // Radial growth in the iris plane (gaze along +z in the neutral face): the
                    // pupil's diameter grows by value x IRISD, so its rim moves by half of that.
                    glm::vec3 radial = p - centre;
                    radial.z = 0.f;
                    const float len = glm::length(radial);
                    if (len < 1e-4f) continue;
                    // Inside the pupil the disc scales about its centre, so it never inverts.
                    const float rim = zone.core * zone.radiiMm.x;
                    const float inside = rim > 0.f ? std::min(1.f, len / rim) : 1.f;
                    trans[v][fapIndex] += (radial / len) * (0.5f * unit * w * inside);
                } else {
                    trans[v][fapIndex] += dir * (unit * w);
                }
            }
        }
        // The feature point's own share of the rotation, for the solve (RotationChannelDef). A
        // point that follows less than half of it is not carried by this rotation: left at 1.
        if (channel >= 0 && rig.channels[size_t(channel)].solveFromFeaturePoint) {
            const int32_t fv = d.featurePointVertex[size_t(info.featurePoint.denseIndex())];
            if (fv >= 0)
                for (const auto& influence : rots[size_t(fv)])
                    if (influence.channel == uint32_t(channel) && influence.weight >= 0.5f)
                        rig.channels[size_t(channel)].featurePointShare = std::min(influence.weight, 1.f);
        }
        // Equation (2): bulges and furrows along the outward rest normal.
        for (const Bulge& bulge : fr->bulges) {
            const glm::vec3 centre = toGlm(face.featurePoint(bulge.zone.centre) + bulge.zone.offsetMm);
            const glm::vec3 borderPoint = centre + toGlm(bulge.borderPointOffsetMm);
            const auto candidates = zoneCandidates(bulge.zone, centre);
            const auto regionW =
                blendedRegionWeights(face, graph, bulge.zone, candidates,
                                     bulge.zone.blendMm >= 0.f ? bulge.zone.blendMm : face.zones.blendDistanceMm);
            for (uint32_t v : candidates) {
                const glm::vec3 p = toGlm(mesh.positions[v]);
                const float w1 = falloff(normalisedDistance(p, centre, toGlm(bulge.zone.radiiMm)), bulge.zone.core);
                const float intoB = glm::dot(p - borderPoint, toGlm(bulge.borderNormal));
                const float w2 = bulgeProfile(intoB / bulge.widthMm);
                const float w = w1 * w2 * regionW[v] * bulge.k;
                if (w == 0.f) continue;
                const glm::vec3 normal{rig.restNormals[v * 3], rig.restNormals[v * 3 + 1], rig.restNormals[v * 3 + 2]};
                trans[v][fapIndex] += normal * (unit * w);
                rig.fapDriven[fapIndex] = true;
                bulged[v] = 1;
            }
        }
    }
    slideLipsOnTeeth(face, rig.restNormals, trans);
    keepLidsOffTheEyes(face, rig, rots, trans);
    for (RotationChannelDef& def : rig.channels) {
        if (!def.solveFromFeaturePoint) continue;
        const int32_t fv = d.featurePointVertex[fapInfo(def.fapNumber).featurePoint.denseIndex()];
        if (fv < 0) continue;
        auto shift = trans[size_t(fv)].find(uint32_t(def.fapNumber - 1));
        if (shift != trans[size_t(fv)].end()) def.featurePointShiftPerUnit = toVec3(shift->second);
    }
    rig.translationOffsets.push_back(0);
    rig.rotationOffsets.push_back(0);
    for (uint32_t v = 0; v < n; ++v) {
        for (const auto& [slot, vec] : trans[v]) {
            if (vec.x == 0.f && vec.y == 0.f && vec.z == 0.f) continue;
            rig.translations.push_back({slot, vec.x, vec.y, vec.z});
            if (const int f = fapIndexOfSlot(slot); f >= 0 && slot != uint32_t(f)) rig.signDependent[size_t(f)] = true;
        }
        rig.translationOffsets.push_back(static_cast<uint32_t>(rig.translations.size()));
        // Rotations apply in channel order (FAP order): jaw, eyelids, eyeballs, head.
        std::stable_sort(rots[v].begin(), rots[v].end(), [](auto& a, auto& b) { return a.channel < b.channel; });
        rig.rotations.insert(rig.rotations.end(), rots[v].begin(), rots[v].end());
        rig.rotationOffsets.push_back(static_cast<uint32_t>(rig.rotations.size()));
    }
    sum.translationInfluences = rig.translations.size();
    sum.rotationInfluences = rig.rotations.size();
    sum.channels = rig.channels.size();
    sum.bulgeVertices = static_cast<size_t>(std::count(bulged.begin(), bulged.end(), 1));
    if (summary) *summary = sum;
    return rig;
}

Status addMorphTargets(DeformRig& rig, const Face& face) {
    if (face.morphTargets.size() > gpu::kMorphTargetSlots)
        return makeError(face.name + ": " + std::to_string(face.morphTargets.size()) + " morph targets, at most " +
                         std::to_string(gpu::kMorphTargetSlots) + " can be driven");
    const uint32_t n = rig.vertexCount;
    // Per vertex, the targets that move it, in target order.
    std::vector<uint32_t> count(n, 0);
    for (const MorphTarget& t : face.morphTargets) {
        if (t.deltasMm.size() != t.vertices.size())
            return makeError(face.name + ": morph target '" + t.name +
                             "' has a displacement count unlike its vertices'");
        for (size_t k = 0; k < t.vertices.size(); ++k) {
            const uint32_t v = t.vertices[k];
            if (v >= n || (k > 0 && v <= t.vertices[k - 1]))
                return makeError(face.name + ": morph target '" + t.name + "' moves vertex " + std::to_string(v) +
                                 " out of range or out of order (the mesh has " + std::to_string(n) + ")");
            ++count[v];
        }
    }
    std::vector<gpu::TranslationInfluence> merged;
    std::vector<uint32_t> offsets(n + 1, 0);
    merged.reserve(rig.translations.size() + std::accumulate(count.begin(), count.end(), size_t(0)));
    std::vector<uint32_t> cursor(face.morphTargets.size(), 0);  // next entry of each target
    for (uint32_t v = 0; v < n; ++v) {
        offsets[v] = uint32_t(merged.size());
        merged.insert(merged.end(), rig.translations.begin() + rig.translationOffsets[v],
                      rig.translations.begin() + rig.translationOffsets[v + 1]);
        for (size_t t = 0; t < face.morphTargets.size(); ++t) {
            const MorphTarget& target = face.morphTargets[t];
            uint32_t& k = cursor[t];
            if (k >= target.vertices.size() || target.vertices[k] != v) continue;
            const Vec3 d = target.deltasMm[k++];
            if (d.x != 0.f || d.y != 0.f || d.z != 0.f) merged.push_back({gpu::kFapSlots + uint32_t(t), d.x, d.y, d.z});
        }
    }
    offsets[n] = uint32_t(merged.size());
    rig.translations = std::move(merged);
    rig.translationOffsets = std::move(offsets);
    return {};
}

gpu::FrameData makeFrameData(const DeformRig& rig, const FapFrame& frame) {
    gpu::FrameData data{};
    static_assert(gpu::kMorphTargetSlots == kMaxMorphTargets);
    for (uint32_t i = 0; i < uint32_t(kFapCount); ++i) {
        const float value = frame.values[i];
        data.values[i / 4][i % 4] = value;
        const uint32_t positive = gpu::kPositiveHalfSlots + i, negative = gpu::kNegativeHalfSlots + i;
        data.values[positive / 4][positive % 4] = value > 0.f ? value : 0.f;
        data.values[negative / 4][negative % 4] = value < 0.f ? value : 0.f;
    }
    for (uint32_t t = 0; t < gpu::kMorphTargetSlots; ++t) {
        const uint32_t slot = gpu::kFapSlots + t;
        data.values[slot / 4][slot % 4] = frame.morphWeights[t];
    }
    data.channelCount = static_cast<uint32_t>(rig.channels.size());
    for (size_t c = 0; c < rig.channels.size(); ++c) {
        const RotationChannelDef& def = rig.channels[c];
        const float value = frame[def.fapNumber];
        double angle = 0.0, glideY = 0.0;
        if (value == 0.f) {
            // At rest, exactly: the solve below gives an angle of a rounding error (1e-16 rad),
            // which would move a vertex that lies on the pivot's plane by a bit.
        } else if (def.solveFromFeaturePoint) {
            // Rotation about +x: a point at (dy, dz) from the pivot, i.e. rho (sin b, cos b),
            // goes to rho sin(b - angle) in y. Choose the angle that moves y by value x unit; past
            // maxAngleRad (or past the circle's reach) the rest is a vertical glide.
            const double dy = def.featurePoint.y - def.pivot.y,
                         sy = dy + double(value) * def.featurePointShiftPerUnit.y,
                         sz = def.featurePoint.z - def.pivot.z + double(value) * def.featurePointShiftPerUnit.z;
            const double rho = std::sqrt(sy * sy + sz * sz);
            const double beta = std::atan2(sy, sz);
            const double wanted = dy + double(value) * def.signedUnitMm;
            // The point follows `share` of the rotation and of the glide: the rigid motion it
            // needs for `wanted` is 1 / share of its own (share 1: wanted itself).
            const double share = double(def.featurePointShare);
            const double target = sy + (wanted - sy) / share;
            angle = beta - std::asin(std::clamp(target / rho, -1.0, 1.0));
            angle = std::clamp(angle, -double(def.maxAngleRad), double(def.maxAngleRad));
            glideY = target - rho * std::sin(beta - angle);
            if (std::fabs(glideY) < 1e-9) glideY = 0.0;
        } else {
            angle = double(value) * double(kAngleUnitRad);
        }
        // D = R - I, computed in double: cos - 1 = -2 sin^2(a/2) keeps small angles accurate.
        const double s0 = std::sin(angle), h = std::sin(0.5 * angle);
        const float c1 = static_cast<float>(-2.0 * h * h), s1 = static_cast<float>(s0);
        gpu::RotationChannel& ch = data.channels[c];
        // Right-handed rotations by +angle about the axis.
        if (def.axis == 0) {
            ch.row0 = {0.f, 0.f, 0.f, 0.f};
            ch.row1 = {0.f, c1, -s1, 0.f};
            ch.row2 = {0.f, s1, c1, 0.f};
        } else if (def.axis == 1) {
            ch.row0 = {c1, 0.f, s1, 0.f};
            ch.row1 = {0.f, 0.f, 0.f, 0.f};
            ch.row2 = {-s1, 0.f, c1, 0.f};
        } else {
            ch.row0 = {c1, -s1, 0.f, 0.f};
            ch.row1 = {s1, c1, 0.f, 0.f};
            ch.row2 = {0.f, 0.f, 0.f, 0.f};
        }
        ch.row1.w = static_cast<float>(glideY);
        ch.pivot = {def.pivot.x, def.pivot.y, def.pivot.z, angle != 0.0 || glideY != 0.0 ? 1.f : 0.f};
    }
    return data;
}

namespace {

// Weighted rotations about their pivots, plus the glide: p += w ((R - I)(p - c) + t), in channel
// order (shaders/rotations.glsl mirrors it operation for operation).
Vec3 rotated(const DeformRig& rig, const gpu::FrameData& frame, uint32_t v, Vec3 p) {
    float px = p.x, py = p.y, pz = p.z;
    for (uint32_t k = rig.rotationOffsets[v]; k < rig.rotationOffsets[v + 1]; ++k) {
        const gpu::RotationInfluence& r = rig.rotations[k];
        const gpu::RotationChannel& c = frame.channels[r.channel];
        if (c.pivot.w == 0.f) continue;  // idle channel: R - I = 0
        const float qx = px - c.pivot.x, qy = py - c.pivot.y, qz = pz - c.pivot.z;
        const float dx = c.row0.x * qx + c.row0.y * qy + c.row0.z * qz + c.row0.w;
        const float dy = c.row1.x * qx + c.row1.y * qy + c.row1.z * qz + c.row1.w;
        const float dz = c.row2.x * qx + c.row2.y * qy + c.row2.z * qz + c.row2.w;
        px = px + r.weight * dx;
        py = py + r.weight * dy;
        pz = pz + r.weight * dz;
    }
    return {px, py, pz};
}

}  // namespace

// The per-vertex arithmetic below is mirrored operation for operation in shaders/deform.comp.
void deformPositions(const DeformRig& rig, const gpu::FrameData& frame, std::span<Vec3> positions, uint32_t begin,
                     uint32_t end) {
    // The FAP values and morph weights as one flat array (FrameData packs them four to a vec4 for std140).
    float values[gpu::kValueSlots];
    static_assert(sizeof(values) == sizeof(frame.values));
    std::memcpy(values, frame.values, sizeof(values));
    for (uint32_t v = begin; v < end; ++v) {
        float px = rig.restPositions[v * 3], py = rig.restPositions[v * 3 + 1], pz = rig.restPositions[v * 3 + 2];
        // Equations (1) and (2): sum of value x (precomputed displacement per unit).
        for (uint32_t k = rig.translationOffsets[v]; k < rig.translationOffsets[v + 1]; ++k) {
            const gpu::TranslationInfluence& t = rig.translations[k];
            const float value = values[t.slot];
            if (value == 0.f) continue;  // most FAPs rest in most frames (the shader skips too)
            px = px + value * t.dx;
            py = py + value * t.dy;
            pz = pz + value * t.dz;
        }
        positions[v] = rotated(rig, frame, v, {px, py, pz});
    }
}

void rotatePositions(const DeformRig& rig, const gpu::FrameData& frame, std::span<Vec3> positions, uint32_t begin,
                     uint32_t end) {
    for (uint32_t v = begin; v < end; ++v) positions[v] = rotated(rig, frame, v, positions[v]);
}

void computeFaceNormals(const DeformRig& rig, std::span<const Vec3> positions, std::span<Vec3> faceNormals,
                        uint32_t begin, uint32_t end) {
    for (uint32_t t = begin; t < end; ++t) {
        const Vec3 a = positions[rig.triangles[t * 3]];
        const Vec3 b = positions[rig.triangles[t * 3 + 1]];
        const Vec3 c = positions[rig.triangles[t * 3 + 2]];
        const float e1x = b.x - a.x, e1y = b.y - a.y, e1z = b.z - a.z;
        const float e2x = c.x - a.x, e2y = c.y - a.y, e2z = c.z - a.z;
        faceNormals[t] = {e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x};
    }
}

void gatherVertexNormals(const DeformRig& rig, std::span<const Vec3> faceNormals, std::span<Vec3> normals,
                         uint32_t begin, uint32_t end) {
    for (uint32_t v = begin; v < end; ++v) {
        const uint32_t k0 = rig.adjacencyOffsets[v], k1 = rig.adjacencyOffsets[v + 1];
        if (k0 == k1) {
            normals[v] = {0.f, 0.f, 1.f};
            continue;
        }
        // Start from the first term, not from 0 (x + 0.0 is folded on GPUs).
        Vec3 first = faceNormals[rig.adjacentTriangles[k0]];
        float nx = first.x, ny = first.y, nz = first.z;
        for (uint32_t k = k0 + 1; k < k1; ++k) {
            const Vec3 f = faceNormals[rig.adjacentTriangles[k]];
            nx = nx + f.x;
            ny = ny + f.y;
            nz = nz + f.z;
        }
        const float len2 = nx * nx + ny * ny + nz * nz;
        if (len2 > 0.f) {
            const float len = std::sqrt(len2);
            normals[v] = {nx / len, ny / len, nz / len};
        } else {
            normals[v] = {0.f, 0.f, 1.f};
        }
    }
}

namespace {

template <class Fn>
void parallelRanges(int threads, uint32_t count, Fn&& fn) {
    if (threads <= 1 || count < 4096) {
        fn(0u, count);
        return;
    }
    std::vector<std::thread> pool;
    const uint32_t chunk = (count + uint32_t(threads) - 1) / uint32_t(threads);
    for (int t = 1; t < threads; ++t) {
        const uint32_t b = std::min(count, chunk * uint32_t(t));
        const uint32_t e = std::min(count, b + chunk);
        pool.emplace_back([&fn, b, e] { fn(b, e); });
    }
    fn(0u, std::min(count, chunk));
    for (auto& th : pool) th.join();
}

}  // namespace

void computeNormals(const DeformRig& rig, std::span<const Vec3> positions, std::vector<Vec3>& normals,
                    const DeformOptions& options) {
    const auto triangleCount = static_cast<uint32_t>(rig.triangles.size() / 3);
    std::vector<Vec3> faces(triangleCount);
    normals.resize(rig.vertexCount);
    const int threads = std::max(1, options.threads);
    parallelRanges(threads, triangleCount,
                   [&](uint32_t b, uint32_t e) { computeFaceNormals(rig, positions, faces, b, e); });
    parallelRanges(threads, rig.vertexCount,
                   [&](uint32_t b, uint32_t e) { gatherVertexNormals(rig, faces, normals, b, e); });
}

void deform(const DeformRig& rig, const FapFrame& frame, std::vector<Vec3>& positions, std::vector<Vec3>& normals,
            const DeformOptions& options) {
    positions.resize(rig.vertexCount);
    const gpu::FrameData data = makeFrameData(rig, frame);
    const int threads = std::max(1, options.threads);
    parallelRanges(threads, rig.vertexCount,
                   [&](uint32_t b, uint32_t e) { deformPositions(rig, data, positions, b, e); });
    computeNormals(rig, positions, normals, options);
}

}  // namespace labbra
