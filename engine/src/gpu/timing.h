// GPU timestamps for the benchmarks (benchmarks/labbra_bench.cpp): one submission of the compute
// deformation or of the dense morph-target baseline between two vkCmdWriteTimestamp, converted
// with the device's timestampPeriod; and the facts about the device a benchmark needs to size its
// cases and to read its timings (limits, and the memory the renderer's buffers live in). Only the
// benchmark has a use for it, so it stays out of the public Renderer (labbra/gpu/render.h).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <vulkan/vulkan.h>

#include "labbra/gpu/render.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/result.h"

namespace labbra::gpu {

struct DeviceFacts {
    std::string name;
    std::string type;    // "discrete GPU", "integrated GPU", "CPU", ...
    std::string driver;  // driver name and version, as the driver reports them
    uint32_t apiVersion = 0;
    uint32_t timestampValidBits = 0;  // of the renderer's queue family; 0: no timestamps
    double timestampPeriodNs = 0.0;
    uint64_t maxStorageBufferRange = 0;  // the largest buffer one storage binding may cover
    uint64_t maxMemoryAllocationSize = 0;
    // The memory type the renderer's storage buffers (the rig, the per-frame data, the vertex
    // buffer) are allocated from (gpu/resources.h), and its heap.
    uint32_t bufferMemoryType = 0;
    bool buffersDeviceLocal = false;
    uint64_t bufferHeapBytes = 0;
    uint64_t largestDeviceLocalHeapBytes = 0;
    std::string bufferMemory;  // the above in words
};
DeviceFacts deviceFacts(Renderer& renderer);

struct TimedSubmission {
    double gpuMs = 0.0;   // between the two timestamps, on the device's clock
    double wallMs = 0.0;  // host: writing the frame data, recording, submitting, waiting
};

// A two-query timestamp pool on the renderer's device. Destroy it before the renderer.
class GpuTimer {
public:
    // Fails when the renderer's queue family writes no timestamps (timestampValidBits 0).
    static Result<std::unique_ptr<GpuTimer>> create(Renderer& renderer);
    ~GpuTimer();
    GpuTimer(const GpuTimer&) = delete;
    GpuTimer& operator=(const GpuTimer&) = delete;

    // Renderer::runDeformation (the three compute passes, writing the vertex buffer), timed.
    Result<TimedSubmission> timeDeformation(const FapFrame& frame);
    // gpu::runMorphTargets (gpu/morph_baseline.h), timed.
    Result<TimedSubmission> timeMorphTargets(const FapFrame& frame);
    // Any work on the renderer's queue: `record` fills the renderer's command buffer between the
    // two timestamps; then it is submitted and waited for.
    Result<TimedSubmission> timeCommands(const std::function<Status(VkCommandBuffer)>& record);

private:
    GpuTimer() = default;

    Renderer* renderer_ = nullptr;
    VkDevice device_ = VK_NULL_HANDLE;
    VkQueryPool pool_ = VK_NULL_HANDLE;
    double periodNs_ = 0.0;
    uint64_t mask_ = 0;  // timestampValidBits as a mask
};

}  // namespace labbra::gpu
