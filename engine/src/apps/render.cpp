#include "labbra/apps/render.h"

#include <optional>

#include "labbra/bridge/high_level_faps.h"
#include "util/options.h"

namespace labbra {

bool RenderFileOptions::isValid(std::string* why) const {
    if (animationPath.empty() == (demoSeconds == 0))
        return invalid(why, "give an animation file (.json or .fap) or --demo SECONDS");
    if (!(demoSeconds >= 0 && demoSeconds <= 3600))
        return invalid(why, "--demo expects a duration in seconds (0, 3600]");
    if (!(fps == 0 || (fps > 0 && fps <= 1000))) return invalid(why, "--fps expects a frame rate in (0, 1000]");
    return true;
}

Result<AnimationRenderSummary> renderAnimationFile(const RenderFileOptions& o) {
    std::string why;
    if (!o.isValid(&why)) return makeError("render: " + why);
    AnimationRenderOptions video = o.video;
    FaceSource source = o.face;
    if (source.zonesPath.empty()) source.zonesPath = video.zonesPath;
    const bool ownShapes = drivesOwnShapes(o.drive);
    auto faceRenderer = makeFaceRenderer(source, video.validation, ownShapes);
    if (!faceRenderer) return faceRenderer.error();
    std::optional<BlendshapeDrive> drive;
    if (ownShapes) {
        BlendshapeDriveOptions shapes;
        shapes.drive = o.drive;
        auto made = BlendshapeDrive::make(faceRenderer->face, shapes);
        if (!made) return made.error();
        drive = std::move(made.value());
    }
    if (o.demoSeconds > 0) {
        video.animation = demoAnimation(o.demoSeconds);
    } else {
        // A .fap stream's visemes and expressions resolve on the face it plays on.
        auto animation = loadAnimationFile(o.animationPath, faceRenderer->face, faceRenderer->rig);
        if (!animation) return animation.error();
        // An expression the stream's FAP 2 shows through the head's own shapes needs them in the rig.
        if (animation->drivesOwnShapes())
            if (auto st = ensureMorphTargets(faceRenderer.value()); !st) return st.error();
        video.animation = std::move(animation.value());
    }
    if (o.fps > 0) video.animation.fps = o.fps;
    video.faceRenderer = &faceRenderer.value();
    if (drive) {
        const FaceRenderer& r = faceRenderer.value();
        video.frames = [&](double t) { return drive->retarget(r.face, r.rig, video.animation.evaluate(t)); };
    }
    return renderAnimation(video);
}

}  // namespace labbra
