// The compute deformation: the flat rig on the GPU, the per-frame data (one slot per frame of a
// batch), and three passes (positions by the seed paper's equations (1) and (2) and the weighted
// rotations, then face normals, then vertex normals) writing the vertex buffer the raster pass
// reads. The shaders match the CPU reference bit for bit on lavapipe (docs/bit_exactness.md).
#pragma once

#include <cstdint>
#include <span>

#include <vulkan/vulkan.h>

#include "gpu/resources.h"
#include "gpu/vulkan_context.h"
#include "labbra/face/deform.h"
#include "labbra/util/result.h"

namespace labbra::gpu {

// The descriptor set layout every compute shader shares; a shader leaves the bindings it does not
// declare unused. What the shaders only read is a uniform texel buffer, or for the per-frame data a
// uniform buffer: lavapipe reads a storage buffer lane by lane, one bounds-checked float at a time,
// and a texel buffer with one gather (benchmarks/results/2026-12-21-compute-texel-2vcpu.md). What a
// pass writes is a storage texel buffer (imageStore), read by the next pass through the same view.
enum ComputeBinding : uint32_t {
    kRestBinding = 0,                // R32_SFLOAT: x, y, z per vertex (deform.comp, morph.comp)
    kTranslationOffsetsBinding = 1,  // R32_UINT
    kTranslationsBinding = 2,        // R32G32B32A32_UINT: a TranslationInfluence per texel
    kRotationOffsetsBinding = 3,     // R32_UINT
    kRotationsBinding = 4,           // R32G32_UINT: a RotationInfluence per texel
    kFrameBinding = 5,               // uniform buffer: FrameData, a dynamic offset per batch slot
    kVertexBinding = 6,              // storage texel, R32_SFLOAT: the vertex buffer the passes write
    kTrianglesBinding = 7,           // R32_UINT
    kAdjacencyOffsetsBinding = 8,    // R32_UINT
    kAdjacentTrianglesBinding = 9,   // R32_UINT
    kFaceNormalsBinding = 10,        // storage texel, R32G32B32A32_SFLOAT: written by face_normals.comp
    kVertexTexelsBinding = 11,       // R32_SFLOAT view of kVertexBinding, read by face_normals.comp
    kFaceNormalTexelsBinding = 12,   // R32G32B32A32_SFLOAT view of kFaceNormalsBinding, read by normals.comp
    kMorphDeltasBinding = 13,        // storage: the dense baseline's deltas (morph.comp)
    kComputeBindings = 14,
};
VkDescriptorType computeBindingType(uint32_t binding);
inline constexpr uint32_t kGroupSize = 64;     // local_size_x of the compute shaders
inline constexpr uint32_t kMaxGroups = 65535;  // maxComputeWorkGroupCount[0] guaranteed minimum

// A compute pipeline on `layout` from SPIR-V; the module is not kept.
Status createComputePipeline(const VulkanContext& context, const uint32_t* code, size_t bytes, VkPipelineLayout layout,
                             VkPipeline& out);
// A pool holding exactly one set of the shared layout, and that set.
Status createComputeSet(const VulkanContext& context, VkDescriptorSetLayout layout, VkDescriptorPool& pool,
                        VkDescriptorSet& set);
// One binding of a compute set: the buffer, or for a texel binding the buffer's texelView.
struct ComputeSetEntry {
    uint32_t binding;
    const Buffer* buffer;
};
// Points each entry's binding of `set` at the whole of its buffer (the frame binding at one
// FrameData, moved per slot by its dynamic offset; a texel binding at the buffer's texelView).
void writeComputeSet(VkDevice device, VkDescriptorSet set, std::span<const ComputeSetEntry> entries);
// Binds `pipeline` and covers `total` invocations in dispatches of at most kMaxGroups groups;
// the push constants tell each invocation the total and its first index.
void dispatchAll(VkCommandBuffer cmd, VkPipelineLayout layout, VkPipeline pipeline, uint32_t total);

class DeformPass {
public:
    DeformPass() = default;
    ~DeformPass() { destroy(); }
    DeformPass(const DeformPass&) = delete;
    DeformPass& operator=(const DeformPass&) = delete;

    // The layouts, the three pipelines and the descriptor set; the rig comes with setRig.
    Status create(const VulkanContext& context);
    void destroy();

    // Uploads the rig and points the descriptor set at it and at `vertices` (the mesh's vertex
    // buffer, which the rig must match). The device must be idle.
    Status setRig(const VulkanContext& context, const DeformRig& rig, const Buffer& vertices);
    // Frees the rig (the device must be idle); rigVertexCount() is then 0.
    void resetRig();
    uint32_t rigVertexCount() const { return rigVertexCount_; }

    // The frame's FAP values and rotations into per-frame slot `slot` (< kMaxBatch).
    void writeFrameData(uint32_t slot, const FapFrame& frame);
    // Records the three passes for slot `slot`, then a barrier making the vertex buffer's new
    // contents visible to `dstAccess` in `dstStage`.
    void recordFrame(VkCommandBuffer cmd, uint32_t slot, VkBuffer vertices, VkAccessFlags dstAccess,
                     VkPipelineStageFlags dstStage) const;
    // Writes slot 0, records the frame alone, submits and waits.
    Status computeFrame(VulkanContext& context, VkBuffer vertices, const FapFrame& frame, VkAccessFlags dstAccess,
                        VkPipelineStageFlags dstStage, const char* caller);

    // For the dense morph-target baseline (gpu/morph_baseline.cpp), which runs on the same layout
    // and per-frame data.
    VkDescriptorSetLayout setLayout() const { return setLayout_; }
    VkPipelineLayout pipelineLayout() const { return pipelineLayout_; }
    const Buffer& restPositions() const { return rest_; }
    const Buffer& frameData() const { return frameData_; }
    const Buffer& rotationOffsets() const { return rotationOffsets_; }
    const Buffer& rotations() const { return rotations_; }

private:
    VkDevice device_ = VK_NULL_HANDLE;
    VkDescriptorSetLayout setLayout_ = VK_NULL_HANDLE;
    VkPipelineLayout pipelineLayout_ = VK_NULL_HANDLE;
    VkPipeline deformPipeline_ = VK_NULL_HANDLE, faceNormalsPipeline_ = VK_NULL_HANDLE,
               normalsPipeline_ = VK_NULL_HANDLE;
    VkDescriptorPool descriptorPool_ = VK_NULL_HANDLE;
    VkDescriptorSet set_ = VK_NULL_HANDLE;
    // The rig, in binding order (shaders/deform.comp, shaders/face_normals.comp,
    // shaders/normals.comp).
    Buffer rest_, translationOffsets_, translations_, rotationOffsets_, rotations_, frameData_, triangles_,
        adjacencyOffsets_, adjacentTriangles_, faceNormals_;
    DeformRig rigChannels_;  // only the rotation channel definitions (for makeFrameData)
    uint32_t rigVertexCount_ = 0;
    uint32_t rigTriangleCount_ = 0;
    VkDeviceSize frameStride_ = 0;  // FrameData size rounded up to the dynamic-offset alignment
};

}  // namespace labbra::gpu
