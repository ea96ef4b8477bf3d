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
    FapFrame faps;                 // FAP values in FAP units
    RenderOptions render;
    std::string outputPath;        // PNG, written atomically
    std::string zonesPath;         // optional zones.json replacing the default head's
    bool validation = false;       // Vulkan validation + synchronization validation
    bool isValid(std::string* why) const;
};

struct PoseSummary {
    std::string deviceName;
    size_t vertexCount = 0;
    size_t triangleCount = 0;
    std::vector<std::string> validationMessages;
};

Result<PoseSummary> renderPose(const PoseOptions& options);

// The default head, optionally with another zones file (parsed against its region map).
Result<Face> loadFace(const std::string& zonesPath);

// The default head (see loadFace) compiled into a rig and uploaded to a new renderer, ready for
// Renderer::renderFrame.
struct FaceRenderer {
    Face face;
    DeformRig rig;
    std::unique_ptr<Renderer> renderer;
};
Result<FaceRenderer> makeFaceRenderer(const std::string& zonesPath, bool validation);

}  // namespace labbra
