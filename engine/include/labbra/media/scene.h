// Scene files (scenes/*.json): camera, lights, view, layout and head for rendering. The default
// scene (scenes/default.json, embedded) is what the CLI uses without options.
#pragma once

#include <string>
#include <string_view>

#include "labbra/gpu/render.h"
#include "labbra/util/result.h"

namespace labbra {

// How the views of a frame are arranged.
enum class Layout : uint8_t {
    Single,      // the RenderOptions view
    SideBySide,  // front and profile next to each other (each RenderOptions' size)
};

struct Scene {
    RenderOptions render;  // view, size, anti-aliasing, background, camera, lights
    Layout layout = Layout::Single;
    std::string zonesPath;  // the head's zones ("" = the default head's own)
};

// {"format": "labbra-scene", "version": 1, "view": "front", "layout": "single",
//  "size": [512, 512], "supersample": 1.5, "background_srgb": [219, 224, 229],
//  "camera": {"zoom": 1, "look_at_mm": [0, -12, 40]},
//  "lights": {"key": {"direction": [-0.55, 0.55, 0.75], "intensity": 1},
//             "fill": {"direction": [0.7, 0.05, 0.55], "intensity": 1}},
//  "head": {"zones": "path/to/zones.json"}}
Result<Scene> parseScene(std::string_view json, std::string_view sourceName);
std::string_view defaultSceneJson();

}  // namespace labbra
