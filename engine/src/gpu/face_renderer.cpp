#include "labbra/gpu/face_renderer.h"

namespace labbra {

Result<FaceRenderer> makeFaceRenderer(Face face, bool validation) {
    auto rig = buildRig(face);
    if (!rig) return rig.error();
    RendererOptions ro;
    ro.validation = validation;
    auto renderer = Renderer::create(ro);
    if (!renderer) return renderer.error();
    if (auto st = renderer.value()->setMesh(face.mesh); !st) return st.error();
    renderer.value()->setFraming(framingOf(face));
    // The deformation runs in compute shaders and feeds the raster pass directly.
    if (auto st = renderer.value()->setRig(rig.value()); !st) return st.error();
    return FaceRenderer{std::move(face), std::move(rig.value()), std::move(renderer.value())};
}

Result<FaceRenderer*> givenOrOwnFaceRenderer(FaceRenderer* given, FaceRenderer& own,
                                             const std::function<Result<Face>()>& makeFace, bool validation) {
    if (given) return given;
    auto face = makeFace();
    if (!face) return face.error();
    auto made = makeFaceRenderer(std::move(face.value()), validation);
    if (!made) return made.error();
    own = std::move(made.value());
    return &own;
}

}  // namespace labbra
