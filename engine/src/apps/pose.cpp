#include "labbra/apps/pose.h"

#include "labbra/bridge/articulation_faps.h"
#include "labbra/face/deform.h"
#include "labbra/interop/face_source.h"
#include "labbra/speech/articulation.h"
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
    auto setup = makeFaceRenderer(options.face, options.validation);
    if (!setup) return setup.error();
    auto& face = setup->face;
    auto& renderer = setup->renderer;
    FapFrame frame = options.faps;
    if (!options.phone.empty()) {
        auto targets = italianTargets();
        if (!targets) return targets.error();
        const PhoneTarget* target = findTarget(*targets, options.phone);
        if (!target) {
            std::string names;
            for (const PhoneTarget& t : *targets) names += (names.empty() ? "" : " ") + t.phone;
            return makeError("--phone " + options.phone +
                             ": not an Italian phone of the target table (one of: " + names + ")");
        }
        auto lips = articulationToFaps(face, setup->rig, target->target, {}, jawTargetOf(*target));
        if (!lips) return lips.error();
        auto withContact = withLabiodentalContact(face, setup->rig, *lips, labiodentalWeight(target->target));
        if (!withContact) return withContact.error();
        for (int n = 1; n <= kFapCount; ++n)
            if ((*withContact)[n] != 0.f) frame[n] += (*withContact)[n];
    }
    auto image = renderer->renderFrame(frame, options.render);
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
