// `labbra render`: an animation file (an MPEG-4 .fap stream or the engine's JSON) or the built-in
// demo, rendered on a face to an MP4 or a PNG sequence (labbra/media/video.h).
#pragma once

#include <string>

#include "labbra/bridge/blendshape_drive.h"
#include "labbra/interop/face_source.h"
#include "labbra/media/video.h"
#include "labbra/util/result.h"

namespace labbra {

struct RenderFileOptions {
    std::string animationPath;  // .fap or .json...
    double demoSeconds = 0;     // ...or the built-in demo animation this long (seconds)
    double fps = 0;             // 0: the animation's own
    // Output, audio, view and layout; its animation and faceRenderer are filled in here.
    AnimationRenderOptions video;
    FaceSource face;  // its zones default to video.zonesPath
    // FAPs: as the animation says. Arkit: each frame's lips and lids retargeted onto the head's
    // own blendshapes (BlendshapeDrive::retarget), the other FAPs kept.
    FaceDrive drive = FaceDrive::Faps;
    bool isValid(std::string* why) const;
};

Result<AnimationRenderSummary> renderAnimationFile(const RenderFileOptions& options);

}  // namespace labbra
