// Which face an operation uses: the default head (optionally with another zones file) or a glTF
// face with its description (labbra/interop/gltf.h).
#pragma once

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
};
Result<Face> loadFace(const FaceSource& source);

// loadFace, then makeFaceRenderer (labbra/gpu/face_renderer.h).
Result<FaceRenderer> makeFaceRenderer(const FaceSource& source, bool validation);
Result<FaceRenderer*> givenOrOwnFaceRenderer(FaceRenderer* given, FaceRenderer& own, const FaceSource& source,
                                             bool validation);

}  // namespace labbra
