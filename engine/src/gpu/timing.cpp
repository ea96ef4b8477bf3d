#include "gpu/timing.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "gpu/morph_baseline.h"
#include "gpu/renderer_impl.h"

namespace labbra::gpu {

namespace {

std::string deviceTypeName(VkPhysicalDeviceType type) {
    switch (type) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete GPU";
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated GPU";
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual GPU";
        case VK_PHYSICAL_DEVICE_TYPE_CPU: return "CPU";
        default: return "other";
    }
}

std::string gib(uint64_t bytes) {
    char text[32];
    std::snprintf(text, sizeof text, "%.1f GiB", double(bytes) / double(1ull << 30));
    return text;
}

uint32_t timestampBits(const VulkanContext& context) {
    uint32_t count = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(context.physical, &count, nullptr);
    std::vector<VkQueueFamilyProperties> families(count);
    vkGetPhysicalDeviceQueueFamilyProperties(context.physical, &count, families.data());
    return context.queueFamily < count ? families[context.queueFamily].timestampValidBits : 0;
}

}  // namespace

DeviceFacts deviceFacts(Renderer& renderer) {
    const VulkanContext& context = RendererAccess::impl(renderer).context;
    DeviceFacts f;
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(context.physical, &props);
    f.name = props.deviceName;
    f.type = deviceTypeName(props.deviceType);
    f.apiVersion = props.apiVersion;
    f.timestampPeriodNs = props.limits.timestampPeriod;
    f.timestampValidBits = timestampBits(context);
    f.maxStorageBufferRange = props.limits.maxStorageBufferRange;
    // Both structs are core in Vulkan 1.2, which the renderer's instance asks for.
    VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
    VkPhysicalDeviceMaintenance3Properties maintenance3{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
    maintenance3.pNext = &driver;
    VkPhysicalDeviceProperties2 props2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    props2.pNext = &maintenance3;
    if (props.apiVersion >= VK_API_VERSION_1_2) {
        vkGetPhysicalDeviceProperties2(context.physical, &props2);
        f.driver = std::string(driver.driverName) + " " + driver.driverInfo;
        f.maxMemoryAllocationSize = maintenance3.maxMemoryAllocationSize;
    }
    // The memory type Buffer::create would choose for a storage buffer (gpu/resources.cpp).
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = 16;
    info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_VERTEX_BUFFER_BIT;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    VkBuffer probe = VK_NULL_HANDLE;
    const VkPhysicalDeviceMemoryProperties& memory = context.memoryProperties;
    for (uint32_t h = 0; h < memory.memoryHeapCount; ++h)
        if (memory.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
            f.largestDeviceLocalHeapBytes =
                std::max<uint64_t>(f.largestDeviceLocalHeapBytes, memory.memoryHeaps[h].size);
    if (vkCreateBuffer(context.device, &info, nullptr, &probe) == VK_SUCCESS) {
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(context.device, probe, &req);
        vkDestroyBuffer(context.device, probe, nullptr);
        const auto type = findMemoryType(context, req.memoryTypeBits,
                                         VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
        if (type) {
            const VkMemoryType& t = memory.memoryTypes[*type];
            f.bufferMemoryType = *type;
            f.buffersDeviceLocal = (t.propertyFlags & VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT) != 0;
            f.bufferHeapBytes = memory.memoryHeaps[t.heapIndex].size;
            f.bufferMemory = "memory type " + std::to_string(*type) + " (host-visible, coherent" +
                             (t.propertyFlags & VK_MEMORY_PROPERTY_HOST_CACHED_BIT ? ", cached" : "") +
                             (f.buffersDeviceLocal ? ", device-local" : ", NOT device-local") + ") on heap " +
                             std::to_string(t.heapIndex) + " (" + gib(f.bufferHeapBytes) + ")";
        }
    }
    if (f.bufferMemory.empty()) f.bufferMemory = "unknown";
    return f;
}

Result<std::unique_ptr<GpuTimer>> GpuTimer::create(Renderer& renderer) {
    const VulkanContext& context = RendererAccess::impl(renderer).context;
    const uint32_t bits = timestampBits(context);
    if (bits == 0) return makeError("GpuTimer: the queue family of " + context.deviceName + " writes no timestamps");
    std::unique_ptr<GpuTimer> timer(new GpuTimer);
    timer->renderer_ = &renderer;
    timer->device_ = context.device;
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(context.physical, &props);
    timer->periodNs_ = props.limits.timestampPeriod;
    timer->mask_ = bits >= 64 ? ~uint64_t(0) : (uint64_t(1) << bits) - 1;
    VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    info.queryCount = 2;
    LABBRA_VK(vkCreateQueryPool(context.device, &info, nullptr, &timer->pool_), "vkCreateQueryPool");
    return timer;
}

GpuTimer::~GpuTimer() {
    if (pool_) vkDestroyQueryPool(device_, pool_, nullptr);
}

Result<TimedSubmission> GpuTimer::timeCommands(const std::function<Status(VkCommandBuffer)>& record) {
    using Clock = std::chrono::steady_clock;
    VulkanContext& context = RendererAccess::impl(*renderer_).context;
    const auto start = Clock::now();
    if (auto st = context.beginCommands(); !st) return st.error();
    VkCommandBuffer cmd = context.commandBuffer;
    vkCmdResetQueryPool(cmd, pool_, 0, 2);
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, pool_, 0);
    const Status recorded = record(cmd);
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool_, 1);
    // Submitted even when recording failed: the command buffer is not left begun.
    const Status submitted = context.submitAndWait();
    const auto end = Clock::now();
    if (!recorded) return recorded.error();
    if (!submitted) return submitted.error();
    uint64_t stamps[2] = {0, 0};
    LABBRA_VK(vkGetQueryPoolResults(device_, pool_, 0, 2, sizeof stamps, stamps, sizeof(uint64_t),
                                    VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
              "vkGetQueryPoolResults");
    TimedSubmission t;
    t.gpuMs = double((stamps[1] - stamps[0]) & mask_) * periodNs_ * 1e-6;
    t.wallMs = std::chrono::duration<double, std::milli>(end - start).count();
    return t;
}

Result<TimedSubmission> GpuTimer::timeDeformation(const FapFrame& frame) {
    Renderer::Impl& m = RendererAccess::impl(*renderer_);
    if (m.deform.rigVertexCount() == 0) return makeError("timeDeformation: no rig set (Renderer::setRig)");
    return timeCommands([&](VkCommandBuffer cmd) -> Status {
        // As Renderer::runDeformation: slot 0, the result visible to vertex input.
        m.deform.writeFrameData(0, frame);
        m.deform.recordFrame(cmd, 0, m.mesh.vertices.buffer, VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT,
                             VK_PIPELINE_STAGE_VERTEX_INPUT_BIT);
        return {};
    });
}

Result<TimedSubmission> GpuTimer::timeMorphTargets(const FapFrame& frame) {
    return timeCommands([&](VkCommandBuffer cmd) { return recordMorphTargets(*renderer_, frame, cmd); });
}

}  // namespace labbra::gpu
