#include "labbra/pose.h"

#include "atomic_file.h"
#include "labbra/deform.h"
#include "labbra/gltf.h"

namespace labbra {

bool PoseOptions::isValid(std::string* why) const {
    if (outputPath.empty()) {
        if (why) *why = "an output path (-o FILE.png) is required";
        return false;
    }
    return render.isValid(why);
}

Result<Face> loadFace(const FaceSource& source) {
    const std::string& zonesPath = source.zonesPath;
    if (!source.gltfPath.empty()) {
        GltfFaceOptions o;
        o.gltfPath = source.gltfPath;
        o.descriptionPath = source.descriptionPath;
        o.zonesPath = zonesPath;
        return loadGltfFace(o);
    }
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

Result<FaceRenderer*> givenOrOwnFaceRenderer(FaceRenderer* given, FaceRenderer& own, const FaceSource& source,
                                             bool validation) {
    if (given) return given;
    auto made = makeFaceRenderer(source, validation);
    if (!made) return made.error();
    own = std::move(made.value());
    return &own;
}

Result<FaceRenderer> makeFaceRenderer(const FaceSource& source, bool validation) {
    auto face = loadFace(source);
    if (!face) return face.error();
    auto rig = buildRig(face.value());
    if (!rig) return rig.error();
    RendererOptions ro;
    ro.validation = validation;
    auto renderer = Renderer::create(ro);
    if (!renderer) return renderer.error();
    if (auto st = renderer.value()->setMesh(face->mesh); !st) return st.error();
    // The deformation runs in compute shaders and feeds the raster pass directly.
    if (auto st = renderer.value()->setRig(rig.value()); !st) return st.error();
    return FaceRenderer{std::move(face.value()), std::move(rig.value()), std::move(renderer.value())};
}

Result<PoseSummary> renderPose(const PoseOptions& options) {
    std::string why;
    if (!options.isValid(&why)) return makeError(why);
    auto setup = makeFaceRenderer(FaceSource{options.zonesPath, options.gltfFacePath, options.faceDescriptionPath},
                                  options.validation);
    if (!setup) return setup.error();
    auto& face = setup->face;
    auto& renderer = setup->renderer;
    auto image = renderer->renderFrame(options.faps, options.render);
    if (!image) return image.error();
    if (auto st = writePng(image.value(), options.outputPath); !st) return st.error();
    PoseSummary summary;
    summary.deviceName = renderer->deviceName();
    summary.vertexCount = face.mesh.vertexCount();
    summary.triangleCount = face.mesh.triangleCount();
    summary.validationMessages = renderer->validationMessages();
    return summary;
}

}  // namespace labbra
