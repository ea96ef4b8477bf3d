#include "labbra/media/scene.h"

#include <cmath>

#include "embedded_data.h"
#include "util/json_reader.h"

namespace labbra {

std::string_view defaultSceneJson() { return embedded::default_scene_json(); }

Result<Scene> parseScene(std::string_view text, std::string_view source) {
    auto parsed = json::parseText(text, source);
    if (!parsed) return parsed.error();
    const json::Json& root = parsed.value();
    try {
        json::onlyKeys(root, "",
                       {"format", "version", "comment", "view", "layout", "size", "supersample", "shadow_strength", "samples",
                        "background_srgb", "camera", "lights", "head"});
        if (json::string(json::member(root, "format", ""), "format") != "labbra-scene")
            throw json::FieldError{"format: expected \"labbra-scene\""};
        json::integer(json::member(root, "version", ""), "version", 1, 1);
        Scene scene;
        RenderOptions& r = scene.render;
        if (root.contains("view")) {
            auto v = parseView(json::string(root["view"], "view"));
            if (!v) throw json::FieldError{"view: expected front, profile or three-quarter"};
            r.view = *v;
        }
        if (root.contains("layout")) {
            const std::string l = json::string(root["layout"], "layout");
            if (l == "single")
                scene.layout = Layout::Single;
            else if (l == "side-by-side")
                scene.layout = Layout::SideBySide;
            else
                throw json::FieldError{"layout: expected single or side-by-side"};
        }
        if (root.contains("size")) {
            const json::Json& s = root["size"];
            if (!s.is_array() || s.size() != 2) throw json::FieldError{"size: expected [width, height]"};
            r.width = static_cast<int>(json::integer(s[0], "size[0]", 16, 8192));
            r.height = static_cast<int>(json::integer(s[1], "size[1]", 16, 8192));
        }
        if (root.contains("supersample")) {
            const double ss = json::numberIn(root["supersample"], "supersample", 1, 4);
            if (ss != 1 && ss != 1.5 && ss != 2 && ss != 3 && ss != 4)
                throw json::FieldError{"supersample: expected 1, 1.5, 2, 3 or 4"};
            r.supersample = static_cast<float>(ss);
        }
        if (root.contains("shadow_strength"))
            r.shadowStrength = static_cast<float>(json::numberIn(root["shadow_strength"], "shadow_strength", 0, 1));
        if (root.contains("samples")) r.samples = static_cast<int>(json::integer(root["samples"], "samples", 1, 8));
        if (root.contains("background_srgb")) {
            const Vec3 c = json::vec3(root["background_srgb"], "background_srgb", 0, 255);
            auto lin = [](float v) {
                v /= 255.f;
                return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
            };
            r.background = {lin(c.x), lin(c.y), lin(c.z)};
        }
        if (root.contains("camera")) {
            const json::Json& c = root["camera"];
            json::onlyKeys(c, "camera", {"zoom", "look_at_mm"});
            if (c.contains("zoom")) r.zoom = static_cast<float>(json::numberIn(c["zoom"], "camera.zoom", 0.25, 50));
            if (c.contains("look_at_mm")) r.lookAtMm = json::vec3(c["look_at_mm"], "camera.look_at_mm", -1000, 1000);
        }
        if (root.contains("lights")) {
            const json::Json& l = root["lights"];
            json::onlyKeys(l, "lights", {"key", "fill"});
            for (const char* name : {"key", "fill"}) {
                if (!l.contains(name)) continue;
                const std::string p = std::string("lights.") + name;
                const json::Json& light = l[name];
                json::onlyKeys(light, p, {"direction", "intensity"});
                Vec3& dir = std::string(name) == "key" ? r.keyLightDirection : r.fillLightDirection;
                float& intensity = std::string(name) == "key" ? r.keyLightIntensity : r.fillLightIntensity;
                if (light.contains("direction")) dir = json::vec3(light["direction"], p + ".direction", -1, 1);
                if (light.contains("intensity"))
                    intensity = static_cast<float>(json::numberIn(light["intensity"], p + ".intensity", 0, 10));
            }
        }
        if (root.contains("head")) {
            const json::Json& h = root["head"];
            json::onlyKeys(h, "head", {"zones"});
            if (h.contains("zones")) scene.zonesPath = json::string(h["zones"], "head.zones");
        }
        std::string why;
        if (!r.isValid(&why)) throw json::FieldError{why};
        return scene;
    } catch (const json::FieldError& e) {
        return makeError(std::string(source) + ": " + e.message);
    }
}

}  // namespace labbra
