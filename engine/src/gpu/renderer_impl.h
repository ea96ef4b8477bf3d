// Renderer::Impl: the renderer's parts, each owning and destroying its own Vulkan objects.
// Shared by gpu/renderer.cpp (the public Renderer) and gpu/morph_baseline.cpp.
#pragma once

#include <memory>

#include <vulkan/vulkan.h>

#include "gpu/deform_pass.h"
#include "gpu/raster_pass.h"
#include "gpu/vulkan_context.h"
#include "labbra/gpu/render.h"

namespace labbra {

namespace gpu {
struct MorphBaseline;  // gpu/morph_baseline.cpp
struct MorphBaselineDeleter {
    void operator()(MorphBaseline* baseline) const;
};
}  // namespace gpu

struct Renderer::Impl {
    // Built in this order and destroyed in reverse, the context last: every part's objects belong
    // to its device.
    gpu::VulkanContext context;
    gpu::MeshBuffers mesh;
    gpu::RasterPass raster;
    gpu::DeformPass deform;
    // Made by gpu::setMorphTargets, dropped with the rig it refers to.
    std::unique_ptr<gpu::MorphBaseline, gpu::MorphBaselineDeleter> morph;

    // Nothing may be in flight when the parts destroy their objects.
    ~Impl() {
        if (context.device) vkDeviceWaitIdle(context.device);
    }
};

// How code inside the library reaches a Renderer's parts (a friend of Renderer).
struct RendererAccess {
    static Renderer::Impl& impl(Renderer& renderer) { return *renderer.impl_; }
};

}  // namespace labbra
