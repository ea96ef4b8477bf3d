// The Vulkan compute deformation equals the CPU reference bit for bit on lavapipe: every FAP at
// several values, all FAPs together and 1,000 random frames; validation and synchronization
// validation report nothing; and a frame rendered from the compute output is the same image as
// one rendered from the CPU reference.
#include <array>
#include <cstring>

#include "labbra/gpu/check.h"
#include "labbra/gpu/render.h"
#include "test_support.h"

using labbra::Vec3;
using labbra::test::defaultHead;

namespace {

// A validating renderer with the default head's mesh and rig uploaded.
std::unique_ptr<labbra::Renderer> riggedRenderer() {
    const auto& head = defaultHead();
    labbra::RendererOptions ro;
    ro.validation = true;
    auto renderer = labbra::Renderer::create(ro);
    EXPECT_TRUE(renderer.ok()) << (renderer.ok() ? "" : renderer.error().message);
    if (!renderer.ok()) return nullptr;
    EXPECT_TRUE(renderer.value()->setMesh(head.face.mesh).ok());
    EXPECT_TRUE(renderer.value()->setRig(head.rig).ok());
    return std::move(renderer.value());
}

}  // namespace

TEST(GpuDeform, BitExactWithTheCpuReference) {
    const auto& head = defaultHead();
    labbra::GpuCheckOptions options;
    options.randomFrames = 1000;
    options.validation = true;
    auto summary = labbra::checkGpuDeformation(head.face, head.rig, options);
    ASSERT_TRUE(summary.ok()) << summary.error().message;
    EXPECT_GT(summary->frames, 1000u + 66u * 3u);
    EXPECT_EQ(summary->mismatchingFloats, 0u) << summary->verdict() << "\n" << summary->firstMismatch;
    for (const auto& m : summary->validationMessages) ADD_FAILURE() << "validation: " << m;
}

// The head driven through its own blendshapes (--drive arkit): the morph targets are
// translation influences of the same shader, so each target alone, all together, and random
// weights with random FAPs (the head turning what the targets moved) stay bit-exact.
TEST(GpuDeform, BlendshapesBitExactWithTheCpuReference) {
    const auto& head = defaultHead();
    ASSERT_EQ(head.face.morphTargets.size(), 57u);  // the kit's expression shapes
    labbra::DeformRig rig = head.rig;
    ASSERT_TRUE(labbra::addMorphTargets(rig, head.face).ok());
    EXPECT_GT(rig.translations.size(), head.rig.translations.size() + 300000u);
    labbra::GpuCheckOptions options;
    options.randomFrames = 200;
    options.validation = true;
    auto summary = labbra::checkGpuDeformation(head.face, rig, options);
    ASSERT_TRUE(summary.ok()) << summary.error().message;
    EXPECT_EQ(summary->frames, labbra::gpuCheckFrames(options, 57).size());
    EXPECT_EQ(summary->frames, labbra::gpuCheckFrames(options).size() + 57u * 2u + 1u);
    EXPECT_EQ(summary->mismatchingFloats, 0u) << summary->verdict() << "\n" << summary->firstMismatch;
    for (const auto& m : summary->validationMessages) ADD_FAILURE() << "validation: " << m;
}

TEST(GpuDeform, RenderedFromTheComputeBufferEqualsTheCpuPath) {
    const auto& head = defaultHead();
    auto renderer = riggedRenderer();
    ASSERT_TRUE(renderer);
    labbra::FapFrame frame;
    frame[3] = 500.f;
    frame[12] = frame[13] = 120.f;
    frame[19] = 300.f;
    frame[49] = 9000.f;
    labbra::RenderOptions o;
    o.width = o.height = 160;
    for (labbra::View view : {labbra::View::Front, labbra::View::Profile}) {
        o.view = view;
        auto gpu = renderer->renderFrame(frame, o);
        ASSERT_TRUE(gpu.ok()) << gpu.error().message;
        std::vector<Vec3> p, n;
        labbra::deform(head.rig, frame, p, n);
        auto cpu = renderer->render(p, n, o);
        ASSERT_TRUE(cpu.ok());
        EXPECT_EQ(gpu->rgba, cpu->rgba);
        // Frames are identical run after run.
        auto again = renderer->renderFrame(frame, o);
        ASSERT_TRUE(again.ok());
        EXPECT_EQ(again->rgba, gpu->rgba);
    }
    for (const auto& m : renderer->validationMessages()) ADD_FAILURE() << "validation: " << m;
}

TEST(GpuDeform, RefusesAMismatchedRig) {
    const auto& head = defaultHead();
    auto renderer = labbra::Renderer::create();
    ASSERT_TRUE(renderer.ok());
    labbra::FapFrame frame;
    std::vector<Vec3> p, n;
    EXPECT_FALSE(renderer.value()->deformOnGpu(frame, p, n).ok());
    EXPECT_FALSE(renderer.value()->setRig(head.rig).ok()) << "no mesh yet";
    labbra::DeformRig small;
    small.vertexCount = 3;
    ASSERT_TRUE(renderer.value()->setMesh(head.face.mesh).ok());
    EXPECT_FALSE(renderer.value()->setRig(small).ok());
}

TEST(GpuDeform, BatchedFramesEqualSingleFrames) {
    // Up to 8 frames share one submission; each must equal the frame rendered alone.
    auto renderer = riggedRenderer();
    ASSERT_TRUE(renderer);
    std::vector<labbra::FapFrame> frames(11);
    for (size_t i = 0; i < frames.size(); ++i) {
        frames[i][3] = 60.f * float(i);
        frames[i][49] = 1500.f * float(i);
        frames[i][19] = float(i % 3) * 400.f;
    }
    labbra::RenderOptions o;
    o.width = o.height = 96;
    auto batch = renderer->renderFrames(frames, o);
    ASSERT_TRUE(batch.ok()) << batch.error().message;
    ASSERT_EQ(batch->size(), frames.size());
    for (size_t i = 0; i < frames.size(); ++i) {
        auto single = renderer->renderFrame(frames[i], o);
        ASSERT_TRUE(single.ok());
        EXPECT_EQ(single->rgba, batch.value()[i].rgba) << "frame " << i;
    }
    EXPECT_NE(batch.value()[0].rgba, batch.value()[10].rgba);
    for (const auto& m : renderer->validationMessages()) ADD_FAILURE() << "validation: " << m;
}

TEST(GpuDeform, ViewsOfOneDeformationEqualEachViewAlone) {
    // A front and a profile share each frame's deformation; a third view of another size cannot
    // share the target and is drawn in turn. Each image must equal the view rendered alone.
    auto renderer = riggedRenderer();
    ASSERT_TRUE(renderer);
    std::vector<labbra::FapFrame> frames(7);
    for (size_t i = 0; i < frames.size(); ++i) {
        frames[i][3] = 90.f * float(i);
        frames[i][6] = frames[i][7] = 40.f * float(i);
        frames[i][49] = 1200.f * float(i);
    }
    std::array<labbra::RenderOptions, 3> views;
    views[0].width = views[0].height = 96;
    views[1] = views[0];
    views[1].view = labbra::View::Profile;
    views[2].width = views[2].height = 64;
    views[2].view = labbra::View::ThreeQuarter;
    auto all = renderer->renderFrameViews(frames, views);
    ASSERT_TRUE(all.ok()) << all.error().message;
    ASSERT_EQ(all->size(), frames.size() * views.size());
    for (size_t v = 0; v < views.size(); ++v) {
        auto alone = renderer->renderFrames(frames, views[v]);
        ASSERT_TRUE(alone.ok()) << alone.error().message;
        for (size_t f = 0; f < frames.size(); ++f) {
            const labbra::Image& image = all.value()[f * views.size() + v];
            EXPECT_EQ(image.width, views[v].width);
            EXPECT_EQ(image.rgba, alone.value()[f].rgba) << "frame " << f << ", view " << v;
        }
    }
    EXPECT_NE(all.value()[0].rgba, all.value()[1].rgba) << "the front and the profile differ";
    EXPECT_FALSE(renderer->renderFrameViews(frames, {}).ok()) << "no view";
    for (const auto& m : renderer->validationMessages()) ADD_FAILURE() << "validation: " << m;
}
