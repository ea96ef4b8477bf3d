// The rig drawn (`labbra rig --sheet`, gltf.h): regions, feature points and pivots, FAP zones.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>

#include <glm/mat4x4.hpp>
#include <glm/vec4.hpp>

#include "gpu/camera.h"
#include "labbra/face/deform.h"
#include "labbra/interop/gltf.h"
#include "media/image_draw.h"
#include "util/glm_bridge.h"
#include "util/options.h"

namespace labbra {

bool RigSheetOptions::isValid(std::string* why) const {
    if (panelSize < 128 || panelSize > 2048) return invalid(why, "the sheet's panels must be 128-2048 pixels");
    if (faps.size() > 8) return invalid(why, "at most 8 FAPs on a sheet");
    for (int f : faps)
        if (f < kFirstLowLevelFap || f > kFapCount)
            return invalid(why, "FAP " + std::to_string(f) + " is not a low-level FAP (3-68)");
    return true;
}

namespace {

// Distinct colours for the regions (linear RGB), in turn.
Vec3 regionColour(size_t i) {
    static const Vec3 palette[] = {{0.80f, 0.25f, 0.20f}, {0.20f, 0.55f, 0.85f}, {0.25f, 0.70f, 0.30f},
                                   {0.90f, 0.70f, 0.15f}, {0.60f, 0.30f, 0.75f}, {0.15f, 0.75f, 0.75f},
                                   {0.90f, 0.45f, 0.60f}, {0.55f, 0.55f, 0.20f}, {0.35f, 0.35f, 0.90f},
                                   {0.85f, 0.55f, 0.30f}, {0.40f, 0.80f, 0.55f}, {0.75f, 0.20f, 0.50f}};
    constexpr size_t count = sizeof palette / sizeof palette[0];
    const Vec3 c = palette[i % count];
    // A second round of the palette, darker, so 26 regions stay apart.
    return i / count % 2 == 0 ? c : c * 0.55f;
}

// Blue (still) to red (moves most) through yellow.
Vec3 heat(float t) {
    t = std::clamp(t, 0.f, 1.f);
    if (t < 0.5f) return Vec3{0.1f, 0.2f, 0.8f} * (1.f - 2.f * t) + Vec3{0.95f, 0.85f, 0.1f} * (2.f * t);
    return Vec3{0.95f, 0.85f, 0.1f} * (2.f - 2.f * t) + Vec3{0.85f, 0.1f, 0.1f} * (2.f * t - 1.f);
}

// A FAP's typical large value in its unit, as the GPU check uses (labbra check gpu).
float typicalValue(int fap) {
    const FapInfo& f = fapInfo(fap);
    if (f.unit == FapUnit::AU) return f.number == 47 ? 300.f : 30000.f;
    return f.number == 3 ? 800.f : 400.f;
}

void blit(Image& sheet, const Image& panel, int x0, int y0) {
    for (int y = 0; y < panel.height && y0 + y < sheet.height; ++y)
        std::copy_n(&panel.rgba[size_t(y) * size_t(panel.width) * 4], size_t(panel.width) * 4,
                    &sheet.rgba[(size_t(y0 + y) * size_t(sheet.width) + size_t(x0)) * 4]);
}

}  // namespace

Result<Image> drawRigSheet(const Face& face, const RigSheetOptions& o) {
    std::string why;
    if (!o.isValid(&why)) return makeError("rig sheet: " + why);
    auto rig = buildRig(face);
    if (!rig) return makeError(face.name + ": " + rig.error().message);
    RendererOptions ro;
    ro.validation = o.validation;
    auto renderer = Renderer::create(ro);
    if (!renderer) return renderer.error();
    Renderer& r = *renderer.value();
    r.setFraming(framingOf(face));
    std::vector<Vec3> rest, normals;
    deform(*rig, FapFrame{}, rest, normals);
    const int size = o.panelSize, title = std::max(16, size / 16);
    const std::vector<View> views = {View::Front, View::Profile};
    const int columns = 2 + int(o.faps.size());
    Image sheet;
    sheet.width = columns * size;
    sheet.height = int(views.size()) * (size + title) + title;
    sheet.rgba.assign(size_t(sheet.width) * size_t(sheet.height) * 4, 255);
    const int scale = std::max(1, size / 192);
    // One panel: the face with these colours (plain skin: no hair, brow or material patterns, so
    // the colours read as they are), from each view.
    auto drawPanel = [&](const FaceMesh& mesh, int column, const std::string& caption,
                         const std::function<void(Image&, View)>& over) -> Status {
        if (auto st = r.setMesh(mesh); !st) return st;
        for (size_t v = 0; v < views.size(); ++v) {
            RenderOptions options;
            options.width = options.height = size;
            options.view = views[v];
            options.background = {1.f, 1.f, 1.f};
            auto image = r.render(rest, normals, options);
            if (!image) return image.error();
            if (over) over(*image, views[v]);
            blit(sheet, *image, column * size, title + int(v) * (size + title));
        }
        drawText(sheet, column * size + 6, 2, caption, {20, 20, 20}, scale);
        return {};
    };
    auto plain = [&](const std::vector<Vec3>& colours) {
        FaceMesh m = face.mesh;
        for (size_t v = 0; v < m.colors.size(); ++v)
            m.colors[v] = Vec4(colours[v].x, colours[v].y, colours[v].z, 0.15f);
        m.details.assign(m.positions.size(), Vec4(-100.f, 0.f, 10.f, 0.f));
        m.surface.clear();
        return m;
    };
    // 1. The regions.
    std::vector<Vec3> colours(face.mesh.vertexCount());
    for (size_t v = 0; v < colours.size(); ++v) colours[v] = regionColour(face.description.vertexRegion[v]);
    if (auto st = drawPanel(plain(colours), 0, "regions", {}); !st) return st.error();
    // 2. Feature points and pivots, projected by the renderer's own camera.
    auto project = [&](View view, Vec3 p, int& x, int& y) {
        const gpu::CameraSetup camera = gpu::makeCamera(view, 1.f, 1.f, RenderOptions{}.lookAtMm, framingOf(face));
        const glm::vec4 clip = camera.viewProjection * glm::vec4(toGlm(p), 1.f);
        if (clip.w <= 0.f) return false;
        x = int(std::lround((clip.x / clip.w * 0.5f + 0.5f) * float(size)));
        y = int(std::lround((clip.y / clip.w * 0.5f + 0.5f) * float(size)));  // Vulkan: y down
        return true;
    };
    const int dot = std::max(2, size / 128);
    auto marks = [&](Image& image, View view) {
        for (int i = 0; i < kFeaturePointCount; ++i) {
            const int32_t v = face.description.featurePointVertex[size_t(i)];
            int x = 0, y = 0;
            if (v < 0 || !project(view, rest[size_t(v)], x, y)) continue;
            fillRect(image, x - dot, y - dot, x + dot + 1, y + dot + 1, {10, 160, 40});
        }
        for (const auto& [name, p] : face.description.pivots) {
            int x = 0, y = 0;
            if (!project(view, p, x, y)) continue;
            fillRect(image, x - 3 * dot, y - dot / 2, x + 3 * dot + 1, y + dot / 2 + 1, {200, 20, 20});
            fillRect(image, x - dot / 2, y - 3 * dot, x + dot / 2 + 1, y + 3 * dot + 1, {200, 20, 20});
        }
    };
    if (auto st = drawPanel(face.mesh, 1, "feature points, pivots", marks); !st) return st.error();
    // 3. Each FAP's reach: how far each vertex moves at a typical value.
    for (size_t k = 0; k < o.faps.size(); ++k) {
        const int fap = o.faps[k];
        FapFrame frame;
        frame[fap] = typicalValue(fap);
        std::vector<Vec3> moved, movedNormals;
        deform(*rig, frame, moved, movedNormals);
        float most = 0.f;
        std::vector<float> distance(moved.size());
        for (size_t v = 0; v < moved.size(); ++v) most = std::max(most, distance[v] = length(moved[v] - rest[v]));
        for (size_t v = 0; v < colours.size(); ++v)
            colours[v] = distance[v] > 1e-4f ? heat(distance[v] / std::max(most, 1e-6f)) : Vec3{0.6f, 0.6f, 0.6f};
        char caption[96];
        std::snprintf(caption, sizeof caption, "%d %s: %.1f mm", fap, std::string(fapInfo(fap).name).c_str(),
                      double(most));
        if (auto st = drawPanel(plain(colours), 2 + int(k), caption, {}); !st) return st.error();
    }
    drawText(sheet, 6, sheet.height - title + 2,
             face.name +
                 ": green dots feature points, red crosses pivots; heat: grey still, blue to red the most a "
                 "vertex moves at the FAP's typical value",
             {20, 20, 20}, scale);
    for (const std::string& m : r.validationMessages()) return makeError("validation: " + m);
    return sheet;
}

}  // namespace labbra
