#include "gpu/morph_baseline.h"

#include <cstring>
#include <string>

#include "gpu/renderer_impl.h"
#include "morph_comp_spv.h"

namespace labbra::gpu {

// The morph pipeline (on the deformation's layout), its descriptor set and the targets.
struct MorphBaseline {
    VkDevice device = VK_NULL_HANDLE;
    VkPipeline pipeline = VK_NULL_HANDLE;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    VkDescriptorSet set = VK_NULL_HANDLE;
    Buffer deltas;

    ~MorphBaseline() {
        if (pipeline) vkDestroyPipeline(device, pipeline, nullptr);
        if (pool) vkDestroyDescriptorPool(device, pool, nullptr);  // frees the set
    }
};

void MorphBaselineDeleter::operator()(MorphBaseline* baseline) const { delete baseline; }

Status setMorphTargets(Renderer& renderer, const DenseShapes& shapes) {
    Renderer::Impl& m = RendererAccess::impl(renderer);
    const uint32_t vertexCount = m.deform.rigVertexCount();
    if (vertexCount == 0) return makeError("setMorphTargets: set the rig first (rest positions)");
    if (shapes.slots.size() > kMaxDenseShapes)
        return makeError("setMorphTargets: " + std::to_string(shapes.slots.size()) + " shapes, at most " +
                         std::to_string(kMaxDenseShapes));
    for (uint32_t slot : shapes.slots)
        if (slot >= kValueSlots) return makeError("setMorphTargets: slot " + std::to_string(slot) + " out of range");
    if (shapes.deltas.size() != shapes.slots.size() * vertexCount * 3)
        return makeError("setMorphTargets: expected " + std::to_string(shapes.slots.size()) + " shapes of " +
                         std::to_string(vertexCount) + " x 3 floats");
    // The buffer as morph.comp reads it: the table, then the displacements.
    DenseShapeTable table{};
    table.shapeCount = uint32_t(shapes.slots.size());
    std::copy(shapes.slots.begin(), shapes.slots.end(), table.shapeSlots);
    static_assert(sizeof(DenseShapeTable) % sizeof(float) == 0);
    std::vector<float> contents(sizeof(DenseShapeTable) / sizeof(float) + shapes.deltas.size());
    std::memcpy(contents.data(), &table, sizeof(table));
    std::copy(shapes.deltas.begin(), shapes.deltas.end(), contents.begin() + sizeof(DenseShapeTable) / sizeof(float));
    vkDeviceWaitIdle(m.context.device);
    if (!m.morph) {
        // Built on first use: nothing but the benchmark pays for compiling the pipeline.
        std::unique_ptr<MorphBaseline, MorphBaselineDeleter> made(new MorphBaseline);
        made->device = m.context.device;
        if (auto st = createComputePipeline(m.context, morph_comp_spv, sizeof(morph_comp_spv),
                                            m.deform.pipelineLayout(), made->pipeline);
            !st)
            return st;
        if (auto st = createComputeSet(m.context, m.deform.setLayout(), made->pool, made->set); !st) return st;
        m.morph = std::move(made);
    }
    MorphBaseline& b = *m.morph;
    if (auto st = b.deltas.upload(m.context, contents); !st) return st;
    const ComputeSetEntry entries[] = {
        {kRestBinding, &m.deform.restPositions()},  {kRotationOffsetsBinding, &m.deform.rotationOffsets()},
        {kRotationsBinding, &m.deform.rotations()}, {kMorphDeltasBinding, &b.deltas},
        {kFrameBinding, &m.deform.frameData()},     {kVertexBinding, &m.mesh.vertices}};
    writeComputeSet(m.context.device, b.set, entries);
    return {};
}

namespace {

// The morph pass for `frame`, then a barrier making the vertex buffer's positions visible to
// `dstAccess` in `dstStage`.
Status recordMorph(Renderer::Impl& m, const FapFrame& frame, VkCommandBuffer cmd, VkAccessFlags dstAccess,
                   VkPipelineStageFlags dstStage) {
    if (!m.morph || m.morph->deltas.buffer == VK_NULL_HANDLE) return makeError("runMorphTargets: no morph targets set");
    m.deform.writeFrameData(0, frame);
    // Whatever read or wrote the vertex buffer before (a draw, the host, a compute pass) is done
    // before it is rewritten.
    vkCmdPipelineBarrier(
        cmd, VK_PIPELINE_STAGE_VERTEX_INPUT_BIT | VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
        VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0, nullptr, 0, nullptr);
    const uint32_t zeroOffset = 0;
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, m.deform.pipelineLayout(), 0, 1, &m.morph->set, 1,
                            &zeroOffset);
    dispatchAll(cmd, m.deform.pipelineLayout(), m.morph->pipeline, m.deform.rigVertexCount());
    bufferBarrier(cmd, m.mesh.vertices.buffer, VK_ACCESS_SHADER_WRITE_BIT, dstAccess,
                  VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, dstStage);
    return {};
}

Status submitMorph(Renderer::Impl& m, const FapFrame& frame, VkAccessFlags dstAccess, VkPipelineStageFlags dstStage) {
    // Refused before anything is recorded.
    if (!m.morph || m.morph->deltas.buffer == VK_NULL_HANDLE) return makeError("runMorphTargets: no morph targets set");
    if (auto st = m.context.beginCommands(); !st) return st;
    if (auto st = recordMorph(m, frame, m.context.commandBuffer, dstAccess, dstStage); !st) return st;
    return m.context.submitAndWait();
}

}  // namespace

Status recordMorphTargets(Renderer& renderer, const FapFrame& frame, VkCommandBuffer cmd) {
    return recordMorph(RendererAccess::impl(renderer), frame, cmd, VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT,
                       VK_PIPELINE_STAGE_VERTEX_INPUT_BIT);
}

Status runMorphTargets(Renderer& renderer, const FapFrame& frame) {
    return submitMorph(RendererAccess::impl(renderer), frame, VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT,
                       VK_PIPELINE_STAGE_VERTEX_INPUT_BIT);
}

Status morphTargetsOnGpu(Renderer& renderer, const FapFrame& frame, std::vector<Vec3>& positions) {
    Renderer::Impl& m = RendererAccess::impl(renderer);
    if (auto st = submitMorph(m, frame, VK_ACCESS_HOST_READ_BIT, VK_PIPELINE_STAGE_HOST_BIT); !st) return st;
    std::vector<Vec3> normals;  // the vertex buffer's normals: whatever was there before
    m.mesh.readVertices(positions, normals);
    return {};
}

}  // namespace labbra::gpu
