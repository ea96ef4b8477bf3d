#include "labbra/apps/pose.h"

#include <algorithm>

#include "labbra/bridge/articulation_faps.h"
#include "labbra/bridge/blendshape_drive.h"
#include "labbra/bridge/high_level_faps.h"
#include "labbra/face/deform.h"
#include "labbra/interop/face_source.h"
#include "labbra/speech/articulation.h"
#include "labbra/util/files.h"
#include "util/options.h"

namespace labbra {

bool PoseOptions::isValid(std::string* why) const {
    if (outputPath.empty()) return invalid(why, "an output path (-o FILE.png) is required");
    if (expressionIntensity < 0 || expressionIntensity > 63)
        return invalid(why, "--expression: the intensity must be in 0..63 (MPEG-4's FAP 2)");
    for (const auto& [name, weight] : ownShapes)
        if (!(weight >= 0.f && weight <= 1.f))
            return invalid(why, "--shape " + name + ": the weight must be in [0, 1]");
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
    if (!options.expression.empty()) {
        auto highLevel = defaultHighLevelFaps(face, setup->rig);
        if (!highLevel) return highLevel.error();
        const auto& names = highLevel->expressionNames;
        const auto it = std::find(names.begin() + 1, names.end(), options.expression);
        if (it == names.end()) {
            std::string known;
            for (size_t e = 1; e < names.size(); ++e) known += (e > 1 ? ", " : "") + names[e];
            return makeError("--expression " + options.expression + ": not one of the face's expressions (" + known +
                             ")");
        }
        FapStreamFrame stream;
        stream.mask.set(1);
        stream.expression = {int(it - names.begin()), options.expressionIntensity, 0, 0, 0, 0};
        const FapFrame expression = highLevel->resolve(stream);
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) frame[n] += expression[n];
        for (size_t t = 0; t < frame.morphWeights.size(); ++t) frame.morphWeights[t] += expression.morphWeights[t];
    }
    for (const auto& [name, weight] : options.ownShapes) {
        const auto target = findMorphTarget(face, name);
        if (!target) {
            std::string known;
            for (size_t t = 0; t < face.morphTargets.size(); ++t) known += (t ? " " : "") + face.morphTargets[t].name;
            return makeError("--shape " + name + ": " + face.name + " has no such shape (" +
                             (known.empty() ? std::string("it has none") : "it has: " + known) + ")");
        }
        frame.morphWeights[*target] += weight;
    }
    // The head's own shapes move only where the rig carries them (a FAP-only rig leaves them out).
    if (std::any_of(frame.morphWeights.begin(), frame.morphWeights.end(), [](float w) { return w != 0.f; }))
        if (auto st = ensureMorphTargets(*setup); !st) return st.error();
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
