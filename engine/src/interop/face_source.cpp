#include "labbra/interop/face_source.h"

#include "labbra/face/head.h"
#include "labbra/face/scanned_head.h"
#include "labbra/interop/gltf.h"
#include "labbra/util/files.h"

namespace labbra {

Result<Face> loadFace(const FaceSource& source) {
    if (source.identitySeed && !source.identityCoefficientsPath.empty())
        return makeError("an identity is a seed or a coefficients file, not both");
    if (!source.gltfPath.empty() && source.hasIdentity())
        return makeError(source.gltfPath +
                         ": an identity chooses one of the default head's speakers; a glTF head is "
                         "its own");
    if (!source.gltfPath.empty()) {
        GltfFaceOptions o;
        o.gltfPath = source.gltfPath;
        o.descriptionPath = source.descriptionPath;
        o.zonesPath = source.zonesPath;
        o.meshes = source.meshes;
        return loadGltfFace(o);
    }
    auto identity = identityOf(source);
    if (!identity) return identity.error();
    return loadDefaultHead(source.zonesPath, *identity);
}

Result<std::vector<float>> identityOf(const FaceSource& source) {
    if (source.identitySeed && !source.identityCoefficientsPath.empty())
        return makeError("an identity is a seed or a coefficients file, not both");
    if (source.identitySeed) return randomIdentity(*source.identitySeed);
    if (source.identityCoefficientsPath.empty()) return std::vector<float>{};
    auto text = readFile(source.identityCoefficientsPath);
    if (!text) return text.error();
    return parseIdentityCoefficients(*text, source.identityCoefficientsPath);
}

Result<FaceRenderer> makeFaceRenderer(const FaceSource& source, bool validation, bool morphTargets) {
    auto face = loadFace(source);
    if (!face) return face.error();
    return makeFaceRenderer(std::move(face.value()), validation, morphTargets);
}

Result<FaceRenderer*> givenOrOwnFaceRenderer(FaceRenderer* given, FaceRenderer& own, const FaceSource& source,
                                             bool validation, bool morphTargets) {
    return givenOrOwnFaceRenderer(
        given, own, [&] { return loadFace(source); }, validation, morphTargets);
}

}  // namespace labbra
