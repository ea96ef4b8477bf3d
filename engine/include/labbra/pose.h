// Rendering one pose of a face to a PNG: the operation behind `labbra pose`.
#pragma once

#include <string>

#include "labbra/deform.h"
#include "labbra/head.h"
#include "labbra/mpeg4.h"
#include "labbra/render.h"
#include "labbra/result.h"

namespace labbra {

struct PoseOptions {
    FapFrame faps;  // FAP values in FAP units
    RenderOptions render;
    std::string outputPath;           // PNG, written atomically
    std::string zonesPath;            // optional zones.json replacing the default head's
    std::string gltfFacePath;         // optional: a glTF face instead of the default head...
    std::string faceDescriptionPath;  // ...with its description
    bool validation = false;          // Vulkan validation + synchronization validation
    bool isValid(std::string* why) const;
};

struct PoseSummary {
    std::string deviceName;
    size_t vertexCount = 0;
    size_t triangleCount = 0;
    std::vector<std::string> validationMessages;
};

Result<PoseSummary> renderPose(const PoseOptions& options);

// Which face: the default head, or a glTF face with its description; optionally another zones
// file (parsed against the face's region map).
struct FaceSource {
    std::string zonesPath;
    std::string gltfPath;         // empty: the default head
    std::string descriptionPath;  // with gltfPath: feature points and regions (gltf.h)
};
Result<Face> loadFace(const FaceSource& source);
inline Result<Face> loadFace(const std::string& zonesPath) { return loadFace(FaceSource{zonesPath, "", ""}); }

// The default head (see loadFace) compiled into a rig and uploaded to a new renderer, ready for
// Renderer::renderFrame.
struct FaceRenderer {
    Face face;
    DeformRig rig;
    std::unique_ptr<Renderer> renderer;
};
Result<FaceRenderer> makeFaceRenderer(const FaceSource& source, bool validation);
inline Result<FaceRenderer> makeFaceRenderer(const std::string& zonesPath, bool validation) {
    return makeFaceRenderer(FaceSource{zonesPath, "", ""}, validation);
}
// The caller's face renderer when given (a batch or a host keeps one), else one built from
// `source` into `own`, which must outlive its use.
Result<FaceRenderer*> givenOrOwnFaceRenderer(FaceRenderer* given, FaceRenderer& own, const FaceSource& source,
                                             bool validation);

}  // namespace labbra
