// The public Renderer (labbra/gpu/render.h, labbra/gpu/vulkan_interop.h): checks its arguments and
// drives the parts in gpu/renderer_impl.h (the Vulkan context, the mesh buffers, the raster pass
// and the compute deformation), which own their Vulkan objects.
#include "labbra/gpu/render.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "gpu/renderer_impl.h"
#include "labbra/gpu/vulkan_interop.h"
#include "util/options.h"

namespace labbra {

bool RenderOptions::isValid(std::string* why) const {
    if (width < 16 || height < 16 || width > 8192 || height > 8192)
        return invalid(why, "size must be between 16x16 and 8192x8192, got " + std::to_string(width) + "x" +
                                std::to_string(height));
    if (samples != 1 && samples != 2 && samples != 4 && samples != 8)
        return invalid(why, "samples must be 1, 2, 4 or 8");
    if (!(zoom >= 0.25f && zoom <= 50.f)) return invalid(why, "zoom must be in [0.25, 50]");
    if (supersample != 1.f && supersample != 1.5f && supersample != 2.f && supersample != 3.f && supersample != 4.f)
        return invalid(why, "supersample must be 1, 1.5, 2, 3 or 4");
    for (Vec3 d : {keyLightDirection, fillLightDirection})
        if (!(std::fabs(d.x) + std::fabs(d.y) + std::fabs(d.z) > 1e-3f))
            return invalid(why, "light directions must be non-zero");
    if (!(keyLightIntensity >= 0.f && keyLightIntensity <= 10.f && fillLightIntensity >= 0.f &&
          fillLightIntensity <= 10.f))
        return invalid(why, "light intensities must be in [0, 10]");
    if (!(shadowStrength >= 0.f && shadowStrength <= 1.f)) return invalid(why, "shadowStrength must be in [0, 1]");
    if (float(width) * supersample > 8192.f || float(height) * supersample > 8192.f)
        return invalid(why, "size x supersample exceeds 8192");
    return true;
}

namespace {

// Everything after the context exists, on a device of our own or the host's.
Status createParts(Renderer::Impl& m) {
    if (auto st = m.raster.create(m.context); !st) return st;
    return m.deform.create(m.context);
}

}  // namespace

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {}
Renderer::~Renderer() = default;

std::unique_ptr<Renderer> Renderer::createEmpty() { return std::unique_ptr<Renderer>(new Renderer()); }

Result<std::unique_ptr<Renderer>> Renderer::create(const RendererOptions& options) {
    auto renderer = createEmpty();
    Impl& m = *renderer->impl_;
    if (auto st = m.context.create(options); !st) return st.error();
    if (auto st = createParts(m); !st) return st.error();
    return renderer;
}

Result<std::unique_ptr<Renderer>> createRendererOnHostDevice(const HostVulkanDevice& host) {
    auto renderer = Renderer::createEmpty();
    Renderer::Impl& m = *renderer->impl_;
    if (auto st = m.context.adopt(host); !st) return st.error();
    if (auto st = createParts(m); !st) return st.error();
    return renderer;
}

DeformedVertexBuffer deformedVertexBuffer(const Renderer& renderer) {
    const Renderer::Impl& m = *renderer.impl_;
    DeformedVertexBuffer out;
    out.buffer = m.mesh.vertices.buffer;
    out.size = m.mesh.vertices.size;
    return out;
}

std::string Renderer::deviceName() const { return impl_->context.deviceName; }

std::vector<std::string> Renderer::validationMessages() const { return impl_->context.validationMessages(); }

Status Renderer::setMesh(const FaceMesh& mesh) {
    Impl& m = *impl_;
    if (mesh.positions.empty() || mesh.indices.empty()) return makeError("setMesh: the mesh is empty");
    if (mesh.colors.size() != mesh.positions.size() || mesh.details.size() != mesh.positions.size())
        return makeError("setMesh: one colour and one detail per vertex expected");
    if (!mesh.surface.empty() && mesh.surface.size() != mesh.positions.size())
        return makeError("setMesh: one surface per vertex expected (or none)");
    vkDeviceWaitIdle(m.context.device);
    // The rig and the morph targets are bound to the old vertex buffer.
    m.morph.reset();
    m.deform.resetRig();
    return m.mesh.upload(m.context, mesh);
}

void Renderer::setFraming(const FaceFraming& framing) { impl_->raster.setFraming(framing); }

Result<Image> Renderer::render(std::span<const Vec3> positions, std::span<const Vec3> normals,
                               const RenderOptions& options, RenderSummary* summary) {
    Impl& m = *impl_;
    std::string why;
    if (!options.isValid(&why)) return makeError("RenderOptions: " + why);
    if (m.mesh.vertexCount == 0) return makeError("render: no mesh set");
    if (positions.size() != m.mesh.vertexCount || normals.size() != m.mesh.vertexCount)
        return makeError("render: expected " + std::to_string(m.mesh.vertexCount) + " positions and normals");
    m.mesh.writeVertices(positions, normals);
    auto images = m.raster.drawFrames(m.context, m.mesh, std::span<const RenderOptions>(&options, 1), 1, summary,
                                      [](VkCommandBuffer, uint32_t) {});
    if (!images) return images.error();
    return std::move(images.value().front());
}

Status Renderer::setRig(const DeformRig& rig) {
    Impl& m = *impl_;
    if (m.mesh.vertexCount == 0) return makeError("setRig: set the mesh first");
    if (rig.vertexCount != m.mesh.vertexCount)
        return makeError("setRig: the rig has " + std::to_string(rig.vertexCount) + " vertices, the mesh " +
                         std::to_string(m.mesh.vertexCount));
    vkDeviceWaitIdle(m.context.device);
    m.morph.reset();  // its descriptors point at the old rest positions and per-frame data
    return m.deform.setRig(m.context, rig, m.mesh.vertices);
}

Result<Image> Renderer::renderFrame(const FapFrame& frame, const RenderOptions& options, RenderSummary* summary) {
    auto images = renderFrames(std::span<const FapFrame>(&frame, 1), options, summary);
    if (!images) return images.error();
    return std::move(images.value().front());
}

Result<std::vector<Image>> Renderer::renderFrames(std::span<const FapFrame> frames, const RenderOptions& options,
                                                  RenderSummary* summary) {
    return renderFrameViews(frames, std::span<const RenderOptions>(&options, 1), summary);
}

Result<std::vector<Image>> Renderer::renderFrameViews(std::span<const FapFrame> frames,
                                                      std::span<const RenderOptions> views, RenderSummary* summary) {
    Impl& m = *impl_;
    std::string why;
    if (views.empty()) return makeError("renderFrameViews: no view");
    for (const RenderOptions& view : views)
        if (!view.isValid(&why)) return makeError("RenderOptions: " + why);
    if (m.deform.rigVertexCount() == 0) return makeError("renderFrames: no rig set (Renderer::setRig)");
    // The views drawn together: the first and every one that shares its target (the rest go in
    // turn below).
    if (auto st = m.raster.prepare(m.context, views.front()); !st) return st.error();
    std::vector<RenderOptions> together;
    std::vector<size_t> togetherIndex, apart;
    for (size_t v = 0; v < views.size(); ++v)
        if (v == 0 || m.raster.sharesTarget(views.front(), views[v])) {
            together.push_back(views[v]);
            togetherIndex.push_back(v);
        } else {
            apart.push_back(v);
        }
    // A batch holds whole frames of every view; a target too large for two images at once draws
    // its views one at a time.
    while (together.size() > 1 && m.raster.batchCapacity() < together.size()) {
        apart.insert(apart.begin(), togetherIndex.back());
        together.pop_back();
        togetherIndex.pop_back();
    }
    std::sort(apart.begin(), apart.end());
    std::vector<Image> out(frames.size() * views.size());
    const auto viewCount = static_cast<uint32_t>(together.size());
    for (size_t first = 0; first < frames.size();) {
        // The target decides how many frames a batch may hold.
        if (auto st = m.raster.prepare(m.context, together.front()); !st) return st.error();
        const auto count =
            static_cast<uint32_t>(std::min<size_t>(frames.size() - first, m.raster.batchCapacity() / viewCount));
        for (uint32_t slot = 0; slot < count; ++slot) m.deform.writeFrameData(slot, frames[first + slot]);
        const VkBuffer vertices = m.mesh.vertices.buffer;
        auto images =
            m.raster.drawFrames(m.context, m.mesh, together, count, summary, [&](VkCommandBuffer cmd, uint32_t slot) {
                m.deform.recordFrame(cmd, slot, vertices, VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT,
                                     VK_PIPELINE_STAGE_VERTEX_INPUT_BIT);
            });
        if (!images) return images.error();
        for (uint32_t f = 0; f < count; ++f)
            for (uint32_t v = 0; v < viewCount; ++v)
                out[(first + f) * views.size() + togetherIndex[v]] = std::move(images.value()[f * viewCount + v]);
        first += count;
    }
    for (size_t v : apart) {
        auto images = renderFrameViews(frames, views.subspan(v, 1), summary);
        if (!images) return images.error();
        for (size_t f = 0; f < frames.size(); ++f) out[f * views.size() + v] = std::move(images.value()[f]);
    }
    return out;
}

Status Renderer::runDeformation(const FapFrame& frame) {
    Impl& m = *impl_;
    return m.deform.computeFrame(m.context, m.mesh.vertices.buffer, frame, VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT,
                                 VK_PIPELINE_STAGE_VERTEX_INPUT_BIT, "runDeformation");
}

Status Renderer::deformOnGpu(const FapFrame& frame, std::vector<Vec3>& positions, std::vector<Vec3>& normals) {
    Impl& m = *impl_;
    if (auto st = m.deform.computeFrame(m.context, m.mesh.vertices.buffer, frame, VK_ACCESS_HOST_READ_BIT,
                                        VK_PIPELINE_STAGE_HOST_BIT, "deformOnGpu");
        !st)
        return st;
    m.mesh.readVertices(positions, normals);
    return {};
}

}  // namespace labbra
