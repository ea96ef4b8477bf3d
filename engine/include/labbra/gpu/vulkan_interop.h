// Running labbra on the host application's own Vulkan device (a game passes in its instance,
// physical device, device and queue), and reaching the deformed vertex buffer to draw the face in
// the host's own render pass. The only public header that includes Vulkan.
#pragma once

#include <memory>

#include <vulkan/vulkan.h>

#include "labbra/gpu/render.h"
#include "labbra/util/result.h"

namespace labbra {

struct HostVulkanDevice {
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physicalDevice = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;  // created with at least the queue below
    uint32_t queueFamilyIndex = 0;     // must support graphics and compute
    VkQueue queue = VK_NULL_HANDLE;    // used only inside labbra's calls, externally synchronised
};

// A renderer that uses the host's device; it never destroys the host's objects (the host keeps
// them alive longer than the renderer). Validation, if wanted, is the host's instance's business.
Result<std::unique_ptr<Renderer>> createRendererOnHostDevice(const HostVulkanDevice& host);

// The buffer the compute passes write and the raster pass reads: per vertex, position (3 floats,
// mm) then normal (3 floats), stride 24 bytes. Valid until the next setMesh().
struct DeformedVertexBuffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceSize size = 0;
    uint32_t strideBytes = 24;
    uint32_t positionOffsetBytes = 0;
    uint32_t normalOffsetBytes = 12;
};
DeformedVertexBuffer deformedVertexBuffer(const Renderer& renderer);

// After Renderer::runDeformation(frame) returns, the buffer holds the frame's positions and
// normals and is visible to vertex input; the host binds it as a vertex buffer.

}  // namespace labbra
