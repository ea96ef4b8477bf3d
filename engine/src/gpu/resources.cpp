#include "gpu/resources.h"

#include <algorithm>
#include <string>

namespace labbra::gpu {

namespace {

// Memory for `req` of memory type `type`; `what` names the type wanted when there is none.
Status allocate(const VulkanContext& context, const VkMemoryRequirements& req, std::optional<uint32_t> type,
                const char* what, VkDeviceMemory& out) {
    if (!type) return makeError(std::string("no ") + what);
    VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    alloc.allocationSize = req.size;
    alloc.memoryTypeIndex = *type;
    LABBRA_VK(vkAllocateMemory(context.device, &alloc, nullptr, &out), "vkAllocateMemory");
    return {};
}

}  // namespace

std::optional<uint32_t> findMemoryType(const VulkanContext& context, uint32_t bits, VkMemoryPropertyFlags flags) {
    const VkPhysicalDeviceMemoryProperties& props = context.memoryProperties;
    for (uint32_t i = 0; i < props.memoryTypeCount; ++i)
        if ((bits & (1u << i)) && (props.memoryTypes[i].propertyFlags & flags) == flags) return i;
    return std::nullopt;
}

Buffer& Buffer::operator=(Buffer&& other) noexcept {
    if (this != &other) {
        reset();
        buffer = std::exchange(other.buffer, VK_NULL_HANDLE);
        size = std::exchange(other.size, 0);
        mapped = std::exchange(other.mapped, nullptr);
        texelView = std::exchange(other.texelView, VK_NULL_HANDLE);
        device_ = std::exchange(other.device_, VK_NULL_HANDLE);
        memory_ = std::exchange(other.memory_, VK_NULL_HANDLE);
    }
    return *this;
}

Status Buffer::create(const VulkanContext& context, VkDeviceSize bytes, VkBufferUsageFlags usage) {
    reset();
    device_ = context.device;
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = std::max<VkDeviceSize>(bytes, 16);
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    LABBRA_VK(vkCreateBuffer(device_, &info, nullptr, &buffer), "vkCreateBuffer");
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(device_, buffer, &req);
    const auto type = findMemoryType(context, req.memoryTypeBits,
                                     VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
    if (auto st = allocate(context, req, type, "host-visible coherent memory type", memory_); !st) return st;
    LABBRA_VK(vkBindBufferMemory(device_, buffer, memory_, 0), "vkBindBufferMemory");
    LABBRA_VK(vkMapMemory(device_, memory_, 0, VK_WHOLE_SIZE, 0, &mapped), "vkMapMemory");
    size = info.size;
    return {};
}

Status Buffer::createTexelView(const VulkanContext& context, VkFormat format, uint32_t texelBytes, const char* what) {
    if (texelView) vkDestroyBufferView(device_, texelView, nullptr);
    texelView = VK_NULL_HANDLE;
    if (size / texelBytes > context.maxTexelBufferElements)
        return makeError(std::string(what) + ": " + std::to_string(size / texelBytes) +
                         " texels exceed this device's maxTexelBufferElements (" +
                         std::to_string(context.maxTexelBufferElements) + ")");
    VkBufferViewCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
    info.buffer = buffer;
    info.format = format;
    info.offset = 0;
    info.range = size / texelBytes * texelBytes;
    LABBRA_VK(vkCreateBufferView(device_, &info, nullptr, &texelView), "vkCreateBufferView");
    return {};
}

void Buffer::reset() {
    // Freeing mapped memory unmaps it.
    if (texelView) vkDestroyBufferView(device_, texelView, nullptr);
    if (buffer) vkDestroyBuffer(device_, buffer, nullptr);
    if (memory_) vkFreeMemory(device_, memory_, nullptr);
    buffer = VK_NULL_HANDLE;
    size = 0;
    mapped = nullptr;
    texelView = VK_NULL_HANDLE;
    device_ = VK_NULL_HANDLE;
    memory_ = VK_NULL_HANDLE;
}

Status ImageResource::create(const VulkanContext& context, uint32_t width, uint32_t height, VkFormat format,
                             VkImageUsageFlags usage, VkSampleCountFlagBits samples, VkImageAspectFlags aspect) {
    reset();
    device_ = context.device;
    VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    info.imageType = VK_IMAGE_TYPE_2D;
    info.format = format;
    info.extent = {width, height, 1};
    info.mipLevels = 1;
    info.arrayLayers = 1;
    info.samples = samples;
    info.tiling = VK_IMAGE_TILING_OPTIMAL;
    info.usage = usage;
    info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    LABBRA_VK(vkCreateImage(device_, &info, nullptr, &image), "vkCreateImage");
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(device_, image, &req);
    auto type = findMemoryType(context, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    if (!type) type = findMemoryType(context, req.memoryTypeBits, 0);
    if (auto st = allocate(context, req, type, "memory type for an image", memory_); !st) return st;
    LABBRA_VK(vkBindImageMemory(device_, image, memory_, 0), "vkBindImageMemory");
    VkImageViewCreateInfo viewInfo{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    viewInfo.image = image;
    viewInfo.viewType = VK_IMAGE_VIEW_TYPE_2D;
    viewInfo.format = format;
    viewInfo.subresourceRange = {aspect, 0, 1, 0, 1};
    LABBRA_VK(vkCreateImageView(device_, &viewInfo, nullptr, &view), "vkCreateImageView");
    return {};
}

void ImageResource::reset() {
    if (view) vkDestroyImageView(device_, view, nullptr);
    if (image) vkDestroyImage(device_, image, nullptr);
    if (memory_) vkFreeMemory(device_, memory_, nullptr);
    image = VK_NULL_HANDLE;
    view = VK_NULL_HANDLE;
    device_ = VK_NULL_HANDLE;
    memory_ = VK_NULL_HANDLE;
}

Status createShaderModule(const VulkanContext& context, const uint32_t* code, size_t bytes, VkShaderModule& out) {
    VkShaderModuleCreateInfo sm{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    sm.codeSize = bytes;
    sm.pCode = code;
    LABBRA_VK(vkCreateShaderModule(context.device, &sm, nullptr, &out), "vkCreateShaderModule");
    return {};
}

void bufferBarrier(VkCommandBuffer cmd, VkBuffer buffer, VkAccessFlags srcAccess, VkAccessFlags dstAccess,
                   VkPipelineStageFlags srcStage, VkPipelineStageFlags dstStage) {
    VkBufferMemoryBarrier b{VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER};
    b.srcAccessMask = srcAccess;
    b.dstAccessMask = dstAccess;
    b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.buffer = buffer;
    b.size = VK_WHOLE_SIZE;
    vkCmdPipelineBarrier(cmd, srcStage, dstStage, 0, 0, nullptr, 1, &b, 0, nullptr);
}

}  // namespace labbra::gpu
