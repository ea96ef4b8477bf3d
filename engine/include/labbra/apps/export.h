// `labbra export`: a face and its animation as glTF 2.0 and/or as a web player, the animation from
// Italian text (through Festival and the say path), an MPEG-4 .fap stream or an animation file,
// or none (the neutral face).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "labbra/apps/speak.h"
#include "labbra/interop/face_source.h"
#include "labbra/interop/gltf.h"
#include "labbra/util/result.h"

namespace labbra {

struct ExportOptions {
    // .glb to write (and, with sayText, the voice beside it as .wav). A glTF face said through its
    // own blendshapes (speech.drive Arkit) is written as its own asset plus the animation
    // (exportAssetAnimation); any other face as labbra's mesh and morph targets (exportGltf).
    std::string gltfPath;
    std::string descriptionPath;  // optional: the face description beside the .glb
    std::string webDirectory;     // a web player folder to write
    // What the face does: at most one of these; none is the neutral face.
    std::string sayText;        // Italian text, spoken with `speech` (festival, liveliness...)
    std::string animationPath;  // .fap stream or labbra animation JSON
    SayOptions speech;          // voice, still, fps for sayText (its outputs are not used)
    std::string audioPath;      // optional WAV for an animation file's web player
    double fps = 0;             // frames per second; 0: the animation's own (25 for speech)
    RenderOptions render;       // the web player's size, camera and lights
    FaceSource face;
    bool isValid(std::string* why) const;
};

struct ExportSummary {
    std::optional<GltfExportSummary> gltf;
    // A glTF head driven through its own blendshapes (--drive arkit): its asset, animated.
    std::optional<AssetAnimationSummary> asset;
    std::optional<WebPlayerSummary> web;
    double fps = 0;
    std::vector<std::string> warnings;  // characters replaced in the text
    std::vector<std::string> written;
    std::string briefReport() const;  // what was written, one line each
};

Result<ExportSummary> exportFace(const ExportOptions& options);

}  // namespace labbra
