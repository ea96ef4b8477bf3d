// A face compiled into its rig and uploaded to a renderer: what every operation that draws a face
// frame by frame keeps (Renderer::renderFrame deforms on the GPU and rasterises).
#pragma once

#include <functional>
#include <memory>

#include "labbra/face/deform.h"
#include "labbra/face/face.h"
#include "labbra/gpu/render.h"
#include "labbra/util/result.h"

namespace labbra {

struct FaceRenderer {
    Face face;
    DeformRig rig;
    std::unique_ptr<Renderer> renderer;
    bool morphTargets = false;  // the rig carries the face's own morph targets (addMorphTargets)
};

// Builds the rig of `face` and a renderer holding its mesh and rig; with `morphTargets`, the
// rig carries the face's own blendshapes too (a head driven through them: blendshape_drive.h).
Result<FaceRenderer> makeFaceRenderer(Face face, bool validation, bool morphTargets = false);
// Adds the face's morph targets to a face renderer's rig and uploads it, once (a batch's renderer,
// built for FAPs, when an item drives the head through its blendshapes).
Status ensureMorphTargets(FaceRenderer& faceRenderer);

// The caller's face renderer when given (a batch or a host keeps one), else one built from the
// face `makeFace` returns into `own`, which must outlive its use.
Result<FaceRenderer*> givenOrOwnFaceRenderer(FaceRenderer* given, FaceRenderer& own,
                                             const std::function<Result<Face>()>& makeFace, bool validation,
                                             bool morphTargets = false);

}  // namespace labbra
