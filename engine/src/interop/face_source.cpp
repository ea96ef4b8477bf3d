#include "labbra/interop/face_source.h"

#include "labbra/face/head.h"
#include "labbra/interop/gltf.h"

namespace labbra {

Result<Face> loadFace(const FaceSource& source) {
    if (!source.gltfPath.empty()) {
        GltfFaceOptions o;
        o.gltfPath = source.gltfPath;
        o.descriptionPath = source.descriptionPath;
        o.zonesPath = source.zonesPath;
        o.meshes = source.meshes;
        return loadGltfFace(o);
    }
    return loadDefaultHead(source.zonesPath);
}

Result<FaceRenderer> makeFaceRenderer(const FaceSource& source, bool validation) {
    auto face = loadFace(source);
    if (!face) return face.error();
    return makeFaceRenderer(std::move(face.value()), validation);
}

Result<FaceRenderer*> givenOrOwnFaceRenderer(FaceRenderer* given, FaceRenderer& own, const FaceSource& source,
                                             bool validation) {
    return givenOrOwnFaceRenderer(
        given, own, [&] { return loadFace(source); }, validation);
}

}  // namespace labbra
