// The dense morph-target baseline that benchmarks/labbra_bench.cpp measures the sparse rig
// against: full-mesh blend shapes (one per FAP 3..68, or one per half of a FAP whose motion
// depends on its sign) that every vertex reads where their value is not 0, then the rig's rotations (as bones would
// turn them), positions only. Only the benchmark has a use for it, so it stays out of the public Renderer
// (labbra/gpu/render.h); it runs on the renderer's device, rig and vertex buffer.
#pragma once

#include <vector>

#include <vulkan/vulkan.h>

#include "labbra/gpu/render.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/result.h"

namespace labbra::gpu {

// The shapes: the value slot each one scales (gpu_shared.h), and their displacements, each
// vertexCount x 3 floats in mm per unit of its value.
struct DenseShapes {
    std::vector<uint32_t> slots;
    std::vector<float> deltas;
};

// Needs the rig (its rest positions); Renderer::setMesh and Renderer::setRig drop the targets.
Status setMorphTargets(Renderer& renderer, const DenseShapes& shapes);
// Writes rest + sum of value x shape, turned by the rig's rotations, into the vertex buffer's
// positions and waits; the result is visible to vertex input, as after Renderer::runDeformation.
Status runMorphTargets(Renderer& renderer, const FapFrame& frame);
// What runMorphTargets submits, recorded into `cmd` (begun, on the renderer's queue) for the
// caller to submit: the GPU timer (gpu/timing.h) brackets it with timestamps.
Status recordMorphTargets(Renderer& renderer, const FapFrame& frame, VkCommandBuffer cmd);
// Runs the morph pass and reads the positions back (for checking against the CPU).
Status morphTargetsOnGpu(Renderer& renderer, const FapFrame& frame, std::vector<Vec3>& positions);

}  // namespace labbra::gpu
