#include "gpu_triad.h"

#include <algorithm>
#include <vector>

#include "gpu/deform_pass.h"
#include "gpu/renderer_impl.h"
#include "triad_comp_spv.h"

namespace labbra::bench {

namespace {

constexpr uint32_t kTriadGroupSize = 256;  // local_size_x of benchmarks/triad.comp
constexpr uint32_t kTriadMaxGroups = 65535;

// The triad's Vulkan objects, each freed on the way out.
struct TriadObjects {
    VkDevice device = VK_NULL_HANDLE;
    VkBuffer buffers[3] = {VK_NULL_HANDLE, VK_NULL_HANDLE, VK_NULL_HANDLE};
    VkDeviceMemory memory[3] = {VK_NULL_HANDLE, VK_NULL_HANDLE, VK_NULL_HANDLE};
    VkDescriptorSetLayout setLayout = VK_NULL_HANDLE;
    VkPipelineLayout pipelineLayout = VK_NULL_HANDLE;
    VkPipeline pipeline = VK_NULL_HANDLE;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    VkDescriptorSet set = VK_NULL_HANDLE;

    ~TriadObjects() {
        if (!device) return;
        vkDeviceWaitIdle(device);
        if (pipeline) vkDestroyPipeline(device, pipeline, nullptr);
        if (pipelineLayout) vkDestroyPipelineLayout(device, pipelineLayout, nullptr);
        if (pool) vkDestroyDescriptorPool(device, pool, nullptr);
        if (setLayout) vkDestroyDescriptorSetLayout(device, setLayout, nullptr);
        for (int i = 0; i < 3; ++i) {
            if (buffers[i]) vkDestroyBuffer(device, buffers[i], nullptr);
            if (memory[i]) vkFreeMemory(device, memory[i], nullptr);
        }
    }
};

// The memory type the triad's arrays live in.
std::optional<uint32_t> chooseType(const gpu::VulkanContext& context, uint32_t bits, bool deviceLocal) {
    const VkPhysicalDeviceMemoryProperties& props = context.memoryProperties;
    if (!deviceLocal)
        return gpu::findMemoryType(context, bits,
                                   VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
    for (uint32_t i = 0; i < props.memoryTypeCount; ++i) {
        const VkMemoryPropertyFlags f = props.memoryTypes[i].propertyFlags;
        if ((bits & (1u << i)) && (f & VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT) &&
            !(f & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT))
            return i;
    }
    return gpu::findMemoryType(context, bits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
}

std::string describeType(const gpu::VulkanContext& context, uint32_t type) {
    const VkMemoryType& t = context.memoryProperties.memoryTypes[type];
    std::string flags;
    auto add = [&](VkMemoryPropertyFlags bit, const char* name) {
        if (t.propertyFlags & bit) flags += (flags.empty() ? "" : ", ") + std::string(name);
    };
    add(VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, "device-local");
    add(VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT, "host-visible");
    add(VK_MEMORY_PROPERTY_HOST_COHERENT_BIT, "coherent");
    add(VK_MEMORY_PROPERTY_HOST_CACHED_BIT, "cached");
    return "memory type " + std::to_string(type) + " (" + (flags.empty() ? "no flags" : flags) + ", heap " +
           std::to_string(t.heapIndex) + ")";
}

}  // namespace

Result<GpuTriadResult> measureGpuTriad(Renderer& renderer, gpu::GpuTimer& timer, bool deviceLocal, size_t bytesPerArray,
                                       int runs) {
    const gpu::VulkanContext& context = RendererAccess::impl(renderer).context;
    const gpu::DeviceFacts facts = gpu::deviceFacts(renderer);
    uint64_t limit = facts.maxStorageBufferRange;
    if (facts.maxMemoryAllocationSize) limit = std::min<uint64_t>(limit, facts.maxMemoryAllocationSize);
    // A vec4 per invocation, and the element count fits the shader's uint.
    limit = std::min<uint64_t>(limit, uint64_t(UINT32_MAX) * 16);
    const VkDeviceSize bytes = std::max<uint64_t>(16, std::min<uint64_t>(bytesPerArray, limit)) / 16 * 16;
    const auto count = static_cast<uint32_t>(bytes / 16);

    TriadObjects o;
    o.device = context.device;
    GpuTriadResult result;
    result.bytesPerArray = bytes;
    for (int i = 0; i < 3; ++i) {
        VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        info.size = bytes;
        info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
        info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
        LABBRA_VK(vkCreateBuffer(o.device, &info, nullptr, &o.buffers[i]), "vkCreateBuffer (triad)");
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(o.device, o.buffers[i], &req);
        const auto type = chooseType(context, req.memoryTypeBits, deviceLocal);
        if (!type)
            return makeError(std::string("triad: no ") + (deviceLocal ? "device-local" : "host-visible") +
                             " memory type for a storage buffer");
        result.memory = std::string(deviceLocal ? "device-local: " : "the renderer's buffer memory: ") +
                        describeType(context, *type);
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = req.size;
        alloc.memoryTypeIndex = *type;
        LABBRA_VK(vkAllocateMemory(o.device, &alloc, nullptr, &o.memory[i]), "vkAllocateMemory (triad)");
        LABBRA_VK(vkBindBufferMemory(o.device, o.buffers[i], o.memory[i], 0), "vkBindBufferMemory (triad)");
    }
    VkDescriptorSetLayoutBinding bindings[3];
    for (uint32_t i = 0; i < 3; ++i)
        bindings[i] = {i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    VkDescriptorSetLayoutCreateInfo dl{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    dl.bindingCount = 3;
    dl.pBindings = bindings;
    LABBRA_VK(vkCreateDescriptorSetLayout(o.device, &dl, nullptr, &o.setLayout), "vkCreateDescriptorSetLayout");
    const VkPushConstantRange pc{VK_SHADER_STAGE_COMPUTE_BIT, 0, 3 * 4};  // count, first, scalar
    VkPipelineLayoutCreateInfo pl{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    pl.setLayoutCount = 1;
    pl.pSetLayouts = &o.setLayout;
    pl.pushConstantRangeCount = 1;
    pl.pPushConstantRanges = &pc;
    LABBRA_VK(vkCreatePipelineLayout(o.device, &pl, nullptr, &o.pipelineLayout), "vkCreatePipelineLayout");
    if (auto st =
            gpu::createComputePipeline(context, triad_comp_spv, sizeof(triad_comp_spv), o.pipelineLayout, o.pipeline);
        !st)
        return st.error();
    const VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 3};
    VkDescriptorPoolCreateInfo dp{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dp.maxSets = 1;
    dp.poolSizeCount = 1;
    dp.pPoolSizes = &size;
    LABBRA_VK(vkCreateDescriptorPool(o.device, &dp, nullptr, &o.pool), "vkCreateDescriptorPool");
    VkDescriptorSetAllocateInfo da{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    da.descriptorPool = o.pool;
    da.descriptorSetCount = 1;
    da.pSetLayouts = &o.setLayout;
    LABBRA_VK(vkAllocateDescriptorSets(o.device, &da, &o.set), "vkAllocateDescriptorSets");
    VkDescriptorBufferInfo infos[3];
    VkWriteDescriptorSet writes[3];
    for (uint32_t i = 0; i < 3; ++i) {
        infos[i] = {o.buffers[i], 0, VK_WHOLE_SIZE};
        writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
        writes[i].dstSet = o.set;
        writes[i].dstBinding = i;
        writes[i].descriptorCount = 1;
        writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        writes[i].pBufferInfo = &infos[i];
    }
    vkUpdateDescriptorSets(o.device, 3, writes, 0, nullptr);

    // b = 1, c = 2 (a is written); the fill is ordered before every later compute access.
    auto fill = timer.timeCommands([&](VkCommandBuffer cmd) -> Status {
        const uint32_t patterns[3] = {0u, 0x3f800000u, 0x40000000u};
        for (int i = 0; i < 3; ++i) vkCmdFillBuffer(cmd, o.buffers[i], 0, VK_WHOLE_SIZE, patterns[i]);
        VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        barrier.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &barrier,
                             0, nullptr, 0, nullptr);
        return {};
    });
    if (!fill) return fill.error();
    auto triad = [&](VkCommandBuffer cmd) -> Status {
        // The previous triad's writes of `a` come first (write after write).
        VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        barrier.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1,
                             &barrier, 0, nullptr, 0, nullptr);
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, o.pipeline);
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, o.pipelineLayout, 0, 1, &o.set, 0, nullptr);
        for (uint64_t first = 0; first < count; first += uint64_t(kTriadGroupSize) * kTriadMaxGroups) {
            const auto n =
                static_cast<uint32_t>(std::min<uint64_t>(count - first, uint64_t(kTriadGroupSize) * kTriadMaxGroups));
            struct {
                uint32_t count, first;
                float scalar;
            } push{count, static_cast<uint32_t>(first), 3.f};
            vkCmdPushConstants(cmd, o.pipelineLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof push, &push);
            vkCmdDispatch(cmd, (n + kTriadGroupSize - 1) / kTriadGroupSize, 1, 1);
        }
        return {};
    };
    std::vector<double> ms;
    for (int r = 0; r <= std::max(1, runs); ++r) {
        auto t = timer.timeCommands(triad);
        if (!t) return t.error();
        if (r > 0) ms.push_back(t->gpuMs);  // the first one warms up (and compiles, on lavapipe)
    }
    std::sort(ms.begin(), ms.end());
    result.ms = ms[ms.size() / 2];
    result.gbps = result.ms > 0 ? 3.0 * double(bytes) / (result.ms * 1e6) : 0.0;
    return result;
}

}  // namespace labbra::bench
