// The procedural head: generated geometry + the committed region map and zones, both embedded at
// build time from engine/data/default_head/ (so a program linking labbra ships no data folder);
// and the default head, which is the scanned one.
#include "labbra/face/head.h"
#include "labbra/face/scanned_head.h"

#include <cmath>

#include "embedded_data.h"
#include "face/packed_mesh.h"
#include "labbra/util/files.h"
#include "util/embedded_files.h"

namespace labbra {

std::string HeadSummary::briefReport() const {
    return "default head: " + std::to_string(vertexCount) + " vertices, " + std::to_string(triangleCount) +
           " triangles, " + std::to_string(innerLipContourVertices) + " vertices on the inner lip contour";
}

std::string_view proceduralZonesJson() { return embedded::default_head_zones_json(); }

namespace {

// The procedural head's FAPUs, measured, and its committed zones: what makes its geometry and
// region map (generated or vendored) an animatable face.
Result<Face> withProceduralZones(Face face) {
    auto fapu = measureFapu(face.mesh, face.description);
    if (!fapu) return fapu.error();
    face.fapu = fapu.value();
    auto zones = parseZoneSet(proceduralZonesJson(), "engine/data/default_head/zones.json", face.description);
    if (!zones) return zones.error();
    face.zones = std::move(zones.value());
    if (auto st = validateFace(face); !st) return st.error();
    return face;
}

}  // namespace

Result<Face> makeProceduralHead(const HeadOptions& options) {
    auto generated = generateHeadGeometry(options);
    if (!generated) return generated.error();
    Face face;
    face.name = "default_head";
    face.mesh = std::move(generated->mesh);
    // The committed region map must describe exactly this geometry; with non-default options
    // the generator's own map is used (it is what the committed file was written from).
    const bool defaults = options == HeadOptions{};
    if (defaults) {
        auto description = parseFaceDescription(embedded::default_head_regions_json(),
                                                "engine/data/default_head/regions.json", face.mesh.vertexCount());
        if (!description) return description.error();
        face.description = std::move(description.value());
    } else {
        face.description = std::move(generated->description);
    }
    return withProceduralZones(std::move(face));
}

std::string encodeRigTemplate(const FaceMesh& mesh) {
    PackedMesh packed;
    packed.positions.reserve(mesh.vertexCount());
    for (const Vec3& p : mesh.positions)
        packed.positions.push_back({int16_t(std::lround(p.x / packed.positionStepMm)),
                                    int16_t(std::lround(p.y / packed.positionStepMm)),
                                    int16_t(std::lround(p.z / packed.positionStepMm))});
    packed.uvs.assign(mesh.vertexCount(), {0, 0});
    return encodePackedMesh(packed);
}

Result<Face> loadRigTemplate() {
    constexpr std::string_view kTemplateFile = "engine/data/default_head/template.bin";
    const auto bytes = embedded::dataFile("default_head/template.bin");
    if (!bytes) return makeError(std::string(kTemplateFile) + ": not embedded in this build");
    auto packed = decodePackedMesh(*bytes, kTemplateFile);
    if (!packed) return packed.error();
    Face face;
    face.name = "rig_template";
    face.mesh.positions.reserve(packed->vertexCount());
    for (size_t v = 0; v < packed->vertexCount(); ++v) face.mesh.positions.push_back(packed->positionMm(v));
    auto description = parseFaceDescription(embedded::default_head_regions_json(),
                                            "engine/data/default_head/regions.json", face.mesh.vertexCount());
    if (!description) return description.error();
    face.description = std::move(description.value());
    return withProceduralZones(std::move(face));
}

Result<Face> makeDefaultHead() { return makeScannedHead(); }

Result<Face> loadDefaultHead(const std::string& zonesPath) { return loadDefaultHead(zonesPath, {}); }

Result<Face> loadDefaultHead(const std::string& zonesPath, const std::vector<float>& identity) {
    ScannedHeadOptions options;
    options.identity = identity;
    auto face = makeScannedHead(options);
    if (!face || zonesPath.empty()) return face;
    auto text = readFile(zonesPath);
    if (!text) return text.error();
    auto zones = parseZoneSet(text.value(), zonesPath, face->description);
    if (!zones) return zones.error();
    face->zones = std::move(zones.value());
    if (auto st = validateFace(face.value()); !st) return st.error();
    return face;
}

}  // namespace labbra
