// The STREAM triad on the Vulkan device (benchmarks/triad.comp), timed with GPU timestamps: the
// device's memory bandwidth, measured in the same run as the deformation kernels, in the two
// kinds of memory that matter: device-local memory (the device's own bandwidth) and the memory
// the renderer's buffers are allocated from (host-visible, coherent: gpu/resources.h), which on a
// discrete GPU is usually system memory across PCIe.
#pragma once

#include <cstddef>
#include <string>

#include "gpu/timing.h"
#include "labbra/gpu/render.h"
#include "labbra/util/result.h"

namespace labbra::bench {

struct GpuTriadResult {
    std::string memory;        // which memory type, in words
    size_t bytesPerArray = 0;  // each of a, b and c
    double gbps = 0.0;         // 3 x bytesPerArray / median GPU time
    double ms = 0.0;           // median GPU time of one triad
};

// `deviceLocal`: the first device-local memory type that is not host-visible (else any
// device-local one); otherwise the renderer's buffer memory. `bytesPerArray` is clamped to the
// device's storage-binding and allocation limits. Median of `runs` after one warm-up.
Result<GpuTriadResult> measureGpuTriad(Renderer& renderer, gpu::GpuTimer& timer, bool deviceLocal, size_t bytesPerArray,
                                       int runs);

}  // namespace labbra::bench
