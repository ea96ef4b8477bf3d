// Rendering one pose of a face to a PNG: the operation behind `labbra pose`.
#pragma once

#include <string>

#include "labbra/face/deform.h"
#include "labbra/gpu/render.h"
#include "labbra/interop/face_source.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/result.h"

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
    std::string output;
    int width = 0, height = 0;
    View view = View::Front;
    std::string briefReport() const;  // one line
};

Result<PoseSummary> renderPose(const PoseOptions& options);

}  // namespace labbra
