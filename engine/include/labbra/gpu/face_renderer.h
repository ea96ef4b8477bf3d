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
};

// Builds the rig of `face` and a renderer holding its mesh and rig.
Result<FaceRenderer> makeFaceRenderer(Face face, bool validation);

// The caller's face renderer when given (a batch or a host keeps one), else one built from the
// face `makeFace` returns into `own`, which must outlive its use.
Result<FaceRenderer*> givenOrOwnFaceRenderer(FaceRenderer* given, FaceRenderer& own,
                                             const std::function<Result<Face>()>& makeFace, bool validation);

}  // namespace labbra
