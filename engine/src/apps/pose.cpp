#include "labbra/apps/pose.h"

#include "labbra/face/deform.h"
#include "labbra/interop/face_source.h"
#include "labbra/util/files.h"
#include "util/options.h"

namespace labbra {

bool PoseOptions::isValid(std::string* why) const {
    if (outputPath.empty()) return invalid(why, "an output path (-o FILE.png) is required");
    return render.isValid(why);
}

std::string PoseSummary::briefReport() const {
    return "wrote " + output + " (" + std::to_string(width) + "x" + std::to_string(height) + ", " +
           std::string(toString(view)) + " view, " + std::to_string(triangleCount) + " triangles, " + deviceName + ")";
}

Result<PoseSummary> renderPose(const PoseOptions& options) {
    std::string why;
    if (!options.isValid(&why)) return makeError(why);
    removeStaleTemporaries(options.outputPath);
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
    summary.output = options.outputPath;
    summary.width = options.render.width;
    summary.height = options.render.height;
    summary.view = options.render.view;
    return summary;
}

}  // namespace labbra
