// The Vulkan context every part of the renderer works in: instance, physical device, device, one
// graphics+compute queue, one command buffer with its fence, and the validation messages. It is
// either created here (Renderer::create) or lent by the host (createRendererOnHostDevice, in
// labbra/gpu/vulkan_interop.h); a lent instance and device are never destroyed.
#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "labbra/gpu/render.h"
#include "labbra/gpu/vulkan_interop.h"
#include "labbra/util/result.h"

namespace labbra::gpu {

std::string vkErr(const char* what, VkResult r);

// Returns the error from the enclosing function (a Status or a Result) when `call` fails.
#define LABBRA_VK(call, what)                                                   \
    do {                                                                        \
        VkResult r_ = (call);                                                   \
        if (r_ != VK_SUCCESS) return makeError(::labbra::gpu::vkErr(what, r_)); \
    } while (0)

// Frames recorded into one submission by Renderer::renderFrames (deform, raster, copy each): a
// submit and wait per batch instead of per frame. The per-frame data and the readback buffer have
// a slot per frame of a batch.
inline constexpr uint32_t kMaxBatch = 8;

class VulkanContext {
public:
    VulkanContext() = default;
    // Destroys what this context created: the fence and the command pool, and the device, the
    // messenger and the instance unless they were lent. The parts built on it go first (the
    // renderer waits for the device before they do).
    ~VulkanContext();
    // The debug messenger holds a pointer to this object: it must stay where it is.
    VulkanContext(const VulkanContext&) = delete;
    VulkanContext& operator=(const VulkanContext&) = delete;

    // A headless instance and device of its own, with validation when asked.
    Status create(const RendererOptions& options);
    // The host's instance and device (checked to offer a graphics+compute queue family).
    Status adopt(const HostVulkanDevice& host);

    // The one command buffer: reset and begun for a single submission, then submitted and waited
    // for on the fence. Every renderer call records, submits and waits; nothing stays in flight.
    Status beginCommands();
    Status submitAndWait();

    // Validation and synchronization-validation messages received since creation.
    std::vector<std::string> validationMessages() const;

    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    uint32_t queueFamily = 0;
    VkQueue queue = VK_NULL_HANDLE;
    VkCommandBuffer commandBuffer = VK_NULL_HANDLE;
    VkPhysicalDeviceMemoryProperties memoryProperties{};
    std::string deviceName;
    VkDeviceSize minUniformAlignment = 16;    // of a dynamic uniform-buffer offset, at least 16
    uint32_t maxTexelBufferElements = 65536;  // the least the Vulkan specification allows

private:
    // What every context needs once the device exists, created or lent.
    void readDeviceProperties();
    Status createCommands();
    static VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                    VkDebugUtilsMessageTypeFlagsEXT,
                                                    const VkDebugUtilsMessengerCallbackDataEXT* data, void* user);

    bool ownsDevice_ = true;  // false when the host lent its instance and device
    VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
    VkCommandPool commandPool_ = VK_NULL_HANDLE;
    VkFence fence_ = VK_NULL_HANDLE;
    mutable std::mutex messageMutex_;
    std::vector<std::string> messages_;
};

}  // namespace labbra::gpu
