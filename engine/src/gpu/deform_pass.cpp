#include "gpu/deform_pass.h"

#include <algorithm>
#include <cstring>

#include "deform_comp_spv.h"
#include "face_normals_comp_spv.h"
#include "normals_comp_spv.h"

namespace labbra::gpu {

Status createComputePipeline(const VulkanContext& context, const uint32_t* code, size_t bytes, VkPipelineLayout layout,
                             VkPipeline& out) {
    VkShaderModule module = VK_NULL_HANDLE;
    if (auto st = createShaderModule(context, code, bytes, module); !st) return st;
    VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    ci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    ci.stage.module = module;
    ci.stage.pName = "main";
    ci.layout = layout;
    const VkResult r = vkCreateComputePipelines(context.device, VK_NULL_HANDLE, 1, &ci, nullptr, &out);
    // The pipeline keeps what it needs of the module.
    vkDestroyShaderModule(context.device, module, nullptr);
    if (r != VK_SUCCESS) return makeError(vkErr("vkCreateComputePipelines", r));
    return {};
}

VkDescriptorType computeBindingType(uint32_t binding) {
    switch (binding) {
        case kFrameBinding: return VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER_DYNAMIC;
        case kVertexBinding:
        case kFaceNormalsBinding: return VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER;
        case kMorphDeltasBinding: return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        default: return VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
    }
}

Status createComputeSet(const VulkanContext& context, VkDescriptorSetLayout layout, VkDescriptorPool& pool,
                        VkDescriptorSet& set) {
    uint32_t texels = 0, storageTexels = 0, storage = 0;
    for (uint32_t b = 0; b < kComputeBindings; ++b) {
        const VkDescriptorType type = computeBindingType(b);
        texels += type == VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
        storageTexels += type == VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER;
        storage += type == VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    }
    VkDescriptorPoolSize sizes[4] = {{VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, texels},
                                     {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, storageTexels},
                                     {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, storage},
                                     {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER_DYNAMIC, 1}};
    VkDescriptorPoolCreateInfo dp{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dp.maxSets = 1;
    dp.poolSizeCount = 4;
    dp.pPoolSizes = sizes;
    LABBRA_VK(vkCreateDescriptorPool(context.device, &dp, nullptr, &pool), "vkCreateDescriptorPool");
    VkDescriptorSetAllocateInfo da{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    da.descriptorPool = pool;
    da.descriptorSetCount = 1;
    da.pSetLayouts = &layout;
    LABBRA_VK(vkAllocateDescriptorSets(context.device, &da, &set), "vkAllocateDescriptorSets");
    return {};
}

void writeComputeSet(VkDevice device, VkDescriptorSet set, std::span<const ComputeSetEntry> entries) {
    VkDescriptorBufferInfo infos[kComputeBindings];
    VkWriteDescriptorSet writes[kComputeBindings];
    const auto count = static_cast<uint32_t>(std::min<size_t>(entries.size(), kComputeBindings));
    for (uint32_t i = 0; i < count; ++i) {
        const ComputeSetEntry& e = entries[i];
        const VkDescriptorType type = computeBindingType(e.binding);
        writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
        writes[i].dstSet = set;
        writes[i].dstBinding = e.binding;
        writes[i].descriptorCount = 1;
        writes[i].descriptorType = type;
        if (type == VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER || type == VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER) {
            writes[i].pTexelBufferView = &e.buffer->texelView;
        } else {
            const bool frameBinding = e.binding == kFrameBinding;
            infos[i] = {e.buffer->buffer, 0, frameBinding ? VkDeviceSize(sizeof(FrameData)) : VK_WHOLE_SIZE};
            writes[i].pBufferInfo = &infos[i];
        }
    }
    vkUpdateDescriptorSets(device, count, writes, 0, nullptr);
}

void dispatchAll(VkCommandBuffer cmd, VkPipelineLayout layout, VkPipeline pipeline, uint32_t total) {
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
    for (uint32_t first = 0; first < total; first += kGroupSize * kMaxGroups) {
        const uint32_t count = std::min(total - first, kGroupSize * kMaxGroups);
        const uint32_t push[2] = {total, first};
        vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(push), push);
        vkCmdDispatch(cmd, (count + kGroupSize - 1) / kGroupSize, 1, 1);
    }
}

Status DeformPass::create(const VulkanContext& context) {
    device_ = context.device;
    VkDescriptorSetLayoutBinding bindings[kComputeBindings]{};
    for (uint32_t i = 0; i < kComputeBindings; ++i)
        bindings[i] = {i, computeBindingType(i), 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    VkDescriptorSetLayoutCreateInfo dl{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    dl.bindingCount = kComputeBindings;
    dl.pBindings = bindings;
    LABBRA_VK(vkCreateDescriptorSetLayout(device_, &dl, nullptr, &setLayout_), "vkCreateDescriptorSetLayout");
    VkPushConstantRange pc{VK_SHADER_STAGE_COMPUTE_BIT, 0, 2 * sizeof(uint32_t)};  // count, first (dispatchAll)
    VkPipelineLayoutCreateInfo pl{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    pl.setLayoutCount = 1;
    pl.pSetLayouts = &setLayout_;
    pl.pushConstantRangeCount = 1;
    pl.pPushConstantRanges = &pc;
    LABBRA_VK(vkCreatePipelineLayout(device_, &pl, nullptr, &pipelineLayout_), "vkCreatePipelineLayout");
    if (auto st =
            createComputePipeline(context, deform_comp_spv, sizeof(deform_comp_spv), pipelineLayout_, deformPipeline_);
        !st)
        return st;
    if (auto st = createComputePipeline(context, face_normals_comp_spv, sizeof(face_normals_comp_spv), pipelineLayout_,
                                        faceNormalsPipeline_);
        !st)
        return st;
    if (auto st = createComputePipeline(context, normals_comp_spv, sizeof(normals_comp_spv), pipelineLayout_,
                                        normalsPipeline_);
        !st)
        return st;
    return createComputeSet(context, setLayout_, descriptorPool_, set_);
}

void DeformPass::destroy() {
    resetRig();
    if (device_) {
        for (VkPipeline p : {deformPipeline_, faceNormalsPipeline_, normalsPipeline_})
            if (p) vkDestroyPipeline(device_, p, nullptr);
        if (pipelineLayout_) vkDestroyPipelineLayout(device_, pipelineLayout_, nullptr);
        if (descriptorPool_) vkDestroyDescriptorPool(device_, descriptorPool_, nullptr);  // frees the set
        if (setLayout_) vkDestroyDescriptorSetLayout(device_, setLayout_, nullptr);
    }
    deformPipeline_ = faceNormalsPipeline_ = normalsPipeline_ = VK_NULL_HANDLE;
    pipelineLayout_ = VK_NULL_HANDLE;
    descriptorPool_ = VK_NULL_HANDLE;
    set_ = VK_NULL_HANDLE;
    setLayout_ = VK_NULL_HANDLE;
}

void DeformPass::resetRig() {
    for (Buffer* b : {&rest_, &translationOffsets_, &translations_, &rotationOffsets_, &rotations_, &frameData_,
                      &triangles_, &adjacencyOffsets_, &adjacentTriangles_, &faceNormals_})
        b->reset();
    rigChannels_ = {};
    rigVertexCount_ = rigTriangleCount_ = 0;
}

Status DeformPass::setRig(const VulkanContext& context, const DeformRig& rig, const Buffer& vertices) {
    resetRig();
    struct Upload {
        Buffer& buffer;
        VkFormat format;
        uint32_t texelBytes;
        const char* what;
    };
    static_assert(sizeof(TranslationInfluence) == 16 && sizeof(RotationInfluence) == 8);
    auto upload = [&](const auto& data, const Upload& u) -> Status {
        if (auto st = u.buffer.upload(context, data); !st) return st;
        return u.buffer.createTexelView(context, u.format, u.texelBytes, u.what);
    };
    if (auto st = upload(rig.restPositions, {rest_, VK_FORMAT_R32_SFLOAT, 4, "the rest positions"}); !st) return st;
    if (auto st = upload(rig.translationOffsets, {translationOffsets_, VK_FORMAT_R32_UINT, 4, "the zones' offsets"});
        !st)
        return st;
    if (auto st = upload(rig.translations, {translations_, VK_FORMAT_R32G32B32A32_UINT, 16, "the zones' influences"});
        !st)
        return st;
    if (auto st = upload(rig.rotationOffsets, {rotationOffsets_, VK_FORMAT_R32_UINT, 4, "the rotations' offsets"}); !st)
        return st;
    if (auto st = upload(rig.rotations, {rotations_, VK_FORMAT_R32G32_UINT, 8, "the rotations' influences"}); !st)
        return st;
    if (auto st = upload(rig.triangles, {triangles_, VK_FORMAT_R32_UINT, 4, "the triangles"}); !st) return st;
    if (auto st = upload(rig.adjacencyOffsets, {adjacencyOffsets_, VK_FORMAT_R32_UINT, 4, "the adjacency offsets"});
        !st)
        return st;
    if (auto st = upload(rig.adjacentTriangles, {adjacentTriangles_, VK_FORMAT_R32_UINT, 4, "the adjacent triangles"});
        !st)
        return st;
    const VkDeviceSize alignment = context.minUniformAlignment;
    frameStride_ = (sizeof(FrameData) + alignment - 1) / alignment * alignment;
    if (auto st = frameData_.create(context, frameStride_ * kMaxBatch, VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT); !st)
        return st;
    rigTriangleCount_ = static_cast<uint32_t>(rig.triangles.size() / 3);
    if (auto st =
            faceNormals_.create(context, VkDeviceSize(rigTriangleCount_) * 16,
                                VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT);
        !st)
        return st;
    // xyz and a pad: one texel a triangle, written and read whole.
    if (auto st = faceNormals_.createTexelView(context, VK_FORMAT_R32G32B32A32_SFLOAT, 16, "the face normals"); !st)
        return st;
    if (vertices.texelView == VK_NULL_HANDLE)
        return makeError("DeformPass::setRig: the vertex buffer has no texel view");
    const ComputeSetEntry entries[] = {
        {kRestBinding, &rest_},
        {kTranslationOffsetsBinding, &translationOffsets_},
        {kTranslationsBinding, &translations_},
        {kRotationOffsetsBinding, &rotationOffsets_},
        {kRotationsBinding, &rotations_},
        {kFrameBinding, &frameData_},
        {kVertexBinding, &vertices},
        {kTrianglesBinding, &triangles_},
        {kAdjacencyOffsetsBinding, &adjacencyOffsets_},
        {kAdjacentTrianglesBinding, &adjacentTriangles_},
        {kFaceNormalsBinding, &faceNormals_},
        {kVertexTexelsBinding, &vertices},
        {kFaceNormalTexelsBinding, &faceNormals_},
    };
    writeComputeSet(device_, set_, entries);
    rigChannels_.channels = rig.channels;
    rigVertexCount_ = rig.vertexCount;
    return {};
}

void DeformPass::writeFrameData(uint32_t slot, const FapFrame& frame) {
    const FrameData data = makeFrameData(rigChannels_, frame);
    std::memcpy(static_cast<uint8_t*>(frameData_.mapped) + slot * frameStride_, &data, sizeof(data));
}

void DeformPass::recordFrame(VkCommandBuffer cmd, uint32_t slot, VkBuffer vertices, VkAccessFlags dstAccess,
                             VkPipelineStageFlags dstStage) const {
    // The previous frame's vertex fetch (or the host's read) must be done before the buffer is
    // rewritten (WAR).
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_VERTEX_INPUT_BIT | VK_PIPELINE_STAGE_HOST_BIT,
                         VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0, nullptr, 0, nullptr);
    const uint32_t offset = static_cast<uint32_t>(slot * frameStride_);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipelineLayout_, 0, 1, &set_, 1, &offset);
    // Each pass reads what the one before wrote.
    auto computeBarrier = [&](VkBuffer buffer) {
        bufferBarrier(cmd, buffer, VK_ACCESS_SHADER_WRITE_BIT, VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT);
    };
    dispatchAll(cmd, pipelineLayout_, deformPipeline_, rigVertexCount_);  // positions
    computeBarrier(vertices);
    dispatchAll(cmd, pipelineLayout_, faceNormalsPipeline_, rigTriangleCount_);  // face normals
    computeBarrier(faceNormals_.buffer);
    dispatchAll(cmd, pipelineLayout_, normalsPipeline_, rigVertexCount_);  // vertex normals
    bufferBarrier(cmd, vertices, VK_ACCESS_SHADER_WRITE_BIT, dstAccess, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, dstStage);
}

Status DeformPass::computeFrame(VulkanContext& context, VkBuffer vertices, const FapFrame& frame,
                                VkAccessFlags dstAccess, VkPipelineStageFlags dstStage, const char* caller) {
    if (rigVertexCount_ == 0) return makeError(std::string(caller) + ": no rig set (Renderer::setRig)");
    writeFrameData(0, frame);
    if (auto st = context.beginCommands(); !st) return st;
    recordFrame(context.commandBuffer, 0, vertices, dstAccess, dstStage);
    return context.submitAndWait();
}

}  // namespace labbra::gpu
