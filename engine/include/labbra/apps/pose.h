// Rendering one pose of a face to a PNG: the operation behind `labbra pose`.
#pragma once

#include <string>
#include <vector>

#include "labbra/face/deform.h"
#include "labbra/gpu/render.h"
#include "labbra/interop/face_source.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/result.h"

namespace labbra {

struct PoseOptions {
    FapFrame faps;  // FAP values in FAP units
    // Optional: an Italian phone (engine/data/italian/targets.csv, e.g. "a1", "p", "f", "u1")
    // whose lip target is posed, converted to FAPs on this face as speech does (with the
    // labiodental contact); `faps` are added on top.
    std::string phone;
    // Optional: one of the face's six expressions (FAP 2, its high-level shapes: joy, sadness,
    // anger, fear, disgust, surprise) at an intensity of 0..63, as a .fap stream's FAP 2 poses it.
    std::string expression;
    int expressionIntensity = 63;
    // The face's own morph targets by name (the default head's 53 scanned expression shapes, an
    // avatar's ARKit shapes), weight 0..1, added on top.
    std::vector<std::pair<std::string, float>> ownShapes;
    RenderOptions render;
    std::string outputPath;  // PNG, written atomically
    // The face: the default head (another zones.json, another of its speakers) or a glTF head.
    FaceSource face;
    bool validation = false;  // Vulkan validation + synchronization validation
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
