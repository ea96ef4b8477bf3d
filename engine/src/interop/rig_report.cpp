// The rig report of a face (gltf.h, `labbra rig`): what its rig derived and whether it works.
#include <cstdio>

#include <nlohmann/json.hpp>

#include "labbra/bridge/articulation_faps.h"
#include "labbra/face/deform.h"
#include "labbra/interop/gltf.h"

namespace labbra {

Result<RigReport> describeRig(const Face& face, const GltfFaceSummary& summary) {
    RigReport r;
    r.name = face.name;
    r.vertices = face.mesh.vertexCount();
    r.triangles = face.mesh.triangleCount();
    for (int32_t v : face.description.featurePointVertex) r.featurePoints += v >= 0;
    r.derived = summary.derived;
    std::vector<size_t> counts(face.description.regionNames.size(), 0);
    for (uint16_t region : face.description.vertexRegion)
        if (region < counts.size()) ++counts[region];
    for (size_t i = 0; i < counts.size(); ++i)
        r.regionVertices.emplace_back(face.description.regionNames[i], counts[i]);
    for (const auto& [name, p] : face.description.pivots) r.pivots.emplace_back(name, p);
    r.fapu = face.fapu;
    r.framing = framingOf(face);
    // What the jaw does to the lips: open_jaw alone at 500 MNS, measured as the lip model measures.
    auto rig = buildRig(face);
    if (!rig) return makeError(face.name + ": " + rig.error().message);
    std::vector<Vec3> rest, open, normals;
    deform(*rig, FapFrame{}, rest, normals);
    FapFrame jaw;
    jaw[3] = 500.f;
    deform(*rig, jaw, open, normals);
    r.jawOpeningLipsMm =
        measureArticulation(face, open)[Articulator::LH] - measureArticulation(face, rest)[Articulator::LH];
    // The warnings: what would make speech look wrong.
    for (const char* region : {"upper_lip", "lower_lip"}) {
        const int i = face.description.findRegion(region);
        if (i < 0 || counts[size_t(i)] == 0)
            r.warnings.push_back(std::string("no vertices in the region ") + region +
                                 ": the lips will not move as lips (label them with \"parts\")");
    }
    const float expected = 500.f * face.fapu.mnsMm;
    if (r.jawOpeningLipsMm < 0.3f * expected)
        r.warnings.push_back("open_jaw at 500 opens the lips by " + std::to_string(r.jawOpeningLipsMm) +
                             " mm, under a third of the jaw's " + std::to_string(expected) +
                             " mm: the lips stay together (label the lower lip and the jaw with \"parts\")");
    for (const char* pivot : {"jaw_hinge", "eyeball_l", "eyeball_r"})
        if (!face.description.pivots.count(pivot))
            r.warnings.push_back(std::string("no pivot '") + pivot + "': its rotations fall back to a feature point");
    if (r.featurePoints < 84)
        r.warnings.push_back(std::to_string(84 - r.featurePoints) + " of the 84 feature points are missing");
    return r;
}

std::string RigReport::text() const {
    char line[512];
    std::string out;
    std::snprintf(line, sizeof line, "%s: %zu vertices, %zu triangles, %d of 84 feature points\n", name.c_str(),
                  vertices, triangles, featurePoints);
    out += line;
    for (const std::string& d : derived) out += "  derived: " + d + "\n";
    out += "  regions:";
    for (const auto& [region, count] : regionVertices) out += " " + region + " " + std::to_string(count) + ",";
    out.back() = '\n';
    for (const auto& [pivot, p] : pivots) {
        std::snprintf(line, sizeof line, "  pivot %s at (%.1f, %.1f, %.1f) mm\n", pivot.c_str(), double(p.x),
                      double(p.y), double(p.z));
        out += line;
    }
    std::snprintf(line, sizeof line,
                  "  FAPU (mm per unit): ES %.4f, IRISD %.4f, ENS %.4f, MNS %.4f, MW %.4f\n"
                  "  framing: scale %.3f, offset (%.1f, %.1f, %.1f) mm from the default head\n"
                  "  open_jaw 500 opens the lips by %.1f mm\n",
                  double(fapu.esMm), double(fapu.irisdMm), double(fapu.ensMm), double(fapu.mnsMm), double(fapu.mwMm),
                  double(framing.scale), double(framing.offsetMm.x), double(framing.offsetMm.y),
                  double(framing.offsetMm.z), double(jawOpeningLipsMm));
    out += line;
    for (const std::string& w : warnings) out += "  warning: " + w + "\n";
    return out;
}

std::string RigReport::json() const {
    nlohmann::ordered_json j;
    j["format"] = "labbra-rig-report";
    j["version"] = 1;
    j["name"] = name;
    j["vertices"] = vertices;
    j["triangles"] = triangles;
    j["feature_points"] = featurePoints;
    j["derived"] = derived;
    nlohmann::ordered_json regions = nlohmann::ordered_json::object();
    for (const auto& [region, count] : regionVertices) regions[region] = count;
    j["region_vertices"] = regions;
    nlohmann::ordered_json pivotJson = nlohmann::ordered_json::object();
    for (const auto& [pivot, p] : pivots) pivotJson[pivot] = {p.x, p.y, p.z};
    j["pivots_mm"] = pivotJson;
    j["fapu_mm"] = {
        {"ES", fapu.esMm}, {"IRISD", fapu.irisdMm}, {"ENS", fapu.ensMm}, {"MNS", fapu.mnsMm}, {"MW", fapu.mwMm}};
    j["framing"] = {{"scale", framing.scale},
                    {"offset_mm", {framing.offsetMm.x, framing.offsetMm.y, framing.offsetMm.z}}};
    j["open_jaw_500_lip_opening_mm"] = jawOpeningLipsMm;
    j["warnings"] = warnings;
    return j.dump(1) + "\n";
}

}  // namespace labbra
