#include "labbra/pose.h"

#include "atomic_file.h"
#include "labbra/deform.h"

namespace labbra {

bool PoseOptions::isValid(std::string* why) const {
    if (outputPath.empty()) {
        if (why) *why = "an output path (-o FILE.png) is required";
        return false;
    }
    return render.isValid(why);
}

Result<Face> loadFace(const std::string& zonesPath) {
    auto face = makeDefaultHead();
    if (!face) return face.error();
    if (!zonesPath.empty()) {
        auto text = readFile(zonesPath);
        if (!text) return text.error();
        auto zones = parseZoneSet(text.value(), zonesPath, face->description);
        if (!zones) return zones.error();
        face->zones = std::move(zones.value());
        if (auto st = validateFace(face.value()); !st) return st.error();
    }
    return face;
}

Result<PoseSummary> renderPose(const PoseOptions& options) {
    std::string why;
    if (!options.isValid(&why)) return makeError(why);
    auto face = loadFace(options.zonesPath);
    if (!face) return face.error();
    auto rig = buildRig(face.value());
    if (!rig) return rig.error();
    RendererOptions ro;
    ro.validation = options.validation;
    auto renderer = Renderer::create(ro);
    if (!renderer) return renderer.error();
    if (auto st = renderer.value()->setMesh(face->mesh); !st) return st.error();
    // The deformation runs in compute shaders and feeds the raster pass directly.
    if (auto st = renderer.value()->setRig(rig.value()); !st) return st.error();
    auto image = renderer.value()->renderFrame(options.faps, options.render);
    if (!image) return image.error();
    if (auto st = writePng(image.value(), options.outputPath); !st) return st.error();
    PoseSummary summary;
    summary.deviceName = renderer.value()->deviceName();
    summary.vertexCount = face->mesh.vertexCount();
    summary.triangleCount = face->mesh.triangleCount();
    summary.validationMessages = renderer.value()->validationMessages();
    return summary;
}

}  // namespace labbra
