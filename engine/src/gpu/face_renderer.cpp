#include "labbra/gpu/face_renderer.h"

namespace labbra {

Result<FaceRenderer> makeFaceRenderer(Face face, bool validation, bool morphTargets) {
    auto rig = buildRig(face);
    if (!rig) return rig.error();
    if (morphTargets)
        if (auto st = addMorphTargets(rig.value(), face); !st) return st.error();
    RendererOptions ro;
    ro.validation = validation;
    auto renderer = Renderer::create(ro);
    if (!renderer) return renderer.error();
    if (auto st = renderer.value()->setMesh(face.mesh); !st) return st.error();
    renderer.value()->setFraming(framingOf(face));
    // The deformation runs in compute shaders and feeds the raster pass directly.
    if (auto st = renderer.value()->setRig(rig.value()); !st) return st.error();
    return FaceRenderer{std::move(face), std::move(rig.value()), std::move(renderer.value()), morphTargets};
}

Status ensureMorphTargets(FaceRenderer& r) {
    if (r.morphTargets) return {};
    DeformRig rig = r.rig;
    if (auto st = addMorphTargets(rig, r.face); !st) return st;
    if (auto st = r.renderer->setRig(rig); !st) return st;
    r.rig = std::move(rig);
    r.morphTargets = true;
    return {};
}

Result<FaceRenderer*> givenOrOwnFaceRenderer(FaceRenderer* given, FaceRenderer& own,
                                             const std::function<Result<Face>()>& makeFace, bool validation,
                                             bool morphTargets) {
    if (given) {
        if (morphTargets)
            if (auto st = ensureMorphTargets(*given); !st) return st.error();
        return given;
    }
    auto face = makeFace();
    if (!face) return face.error();
    auto made = makeFaceRenderer(std::move(face.value()), validation, morphTargets);
    if (!made) return made.error();
    own = std::move(made.value());
    return &own;
}

}  // namespace labbra
