// Which face an operation uses: the default head (optionally another of its speakers, or with
// another zones file) or a glTF face with its description (labbra/interop/gltf.h).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "labbra/face/face.h"
#include "labbra/gpu/face_renderer.h"
#include "labbra/util/result.h"

namespace labbra {

struct FaceSource {
    std::string zonesPath;            // optional zones.json, parsed against the face's region map
    std::string gltfPath;             // empty: the default head
    std::string descriptionPath;      // with gltfPath: feature points and regions (gltf.h)
    std::vector<std::string> meshes;  // with gltfPath: the meshes by name (GltfFaceOptions::meshes)
    // Another of the default head's speakers (scanned_head.h): drawn from a seed, or the
    // coefficients of a JSON file ({"identity_coefficients": [...]}). Not with gltfPath.
    std::optional<uint64_t> identitySeed;
    std::string identityCoefficientsPath;
    bool hasIdentity() const { return identitySeed.has_value() || !identityCoefficientsPath.empty(); }
};
Result<Face> loadFace(const FaceSource& source);
// The default head's identity coefficients the source names (empty: the mean face).
Result<std::vector<float>> identityOf(const FaceSource& source);

// loadFace, then makeFaceRenderer (labbra/gpu/face_renderer.h).
Result<FaceRenderer> makeFaceRenderer(const FaceSource& source, bool validation, bool morphTargets = false);
Result<FaceRenderer*> givenOrOwnFaceRenderer(FaceRenderer* given, FaceRenderer& own, const FaceSource& source,
                                             bool validation, bool morphTargets = false);

}  // namespace labbra
