// The Vulkan raster pass on lavapipe with validation and synchronization validation: no
// messages, deterministic frames, and golden images of a handful of poses.
//
// Golden images live in tests/golden/. On a mismatch the test writes the actual image and a
// diff to build/test-output/; to approve a new golden image after looking at it, run
// tests/approve_golden.sh (docs/testing.md).
#include <filesystem>

#include <stb/stb_image.h>

#include "labbra/gpu/render.h"
#include "test_support.h"

using labbra::Vec3;
using labbra::test::defaultHead;

namespace {

labbra::Renderer& renderer() {
    static std::unique_ptr<labbra::Renderer> r = [] {
        labbra::RendererOptions o;
        o.validation = true;
        auto created = labbra::Renderer::create(o);
        if (!created) {
            ADD_FAILURE() << created.error().message;
            std::abort();
        }
        auto st = created.value()->setMesh(defaultHead().face.mesh);
        EXPECT_TRUE(st.ok());
        return std::move(created.value());
    }();
    return *r;
}

labbra::Image renderPose(const labbra::FapFrame& frame, labbra::View view, int size = 256) {
    std::vector<Vec3> n;
    const auto p = labbra::test::deformed(defaultHead().rig, frame, &n);
    labbra::RenderOptions o;
    o.width = o.height = size;
    o.view = view;
    auto image = renderer().render(p, n, o);
    EXPECT_TRUE(image.ok()) << (image.ok() ? "" : image.error().message);
    return image.ok() ? image.value() : labbra::Image{};
}

void expectNoValidationMessages() {
    for (const auto& m : renderer().validationMessages()) ADD_FAILURE() << "validation: " << m;
}

void compareWithGolden(const std::string& name, const labbra::Image& actual) {
    const std::string golden = std::string(LABBRA_SOURCE_DIR) + "/tests/golden/" + name + ".png";
    const std::string outDir = std::string(LABBRA_BINARY_DIR) + "/test-output";
    std::filesystem::create_directories(outDir);
    int w = 0, h = 0, c = 0;
    unsigned char* g = stbi_load(golden.c_str(), &w, &h, &c, 4);
    if (!g) {
        ASSERT_TRUE(labbra::writePng(actual, outDir + "/" + name + "-actual.png").ok());
        FAIL() << "no golden image " << golden << "; look at " << outDir << "/" << name
               << "-actual.png and approve it with tests/approve_golden.sh";
    }
    ASSERT_EQ(w, actual.width);
    ASSERT_EQ(h, actual.height);
    labbra::Image diff{w, h, std::vector<uint8_t>(actual.rgba.size())};
    size_t differing = 0;
    int worst = 0;
    for (size_t i = 0; i < actual.rgba.size(); i += 4) {
        int d = 0;
        for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(int(actual.rgba[i + k]) - int(g[i + k])));
        worst = std::max(worst, d);
        if (d > 6) ++differing;
        const uint8_t v = static_cast<uint8_t>(std::min(255, d * 8));
        diff.rgba[i] = v;
        diff.rgba[i + 1] = v;
        diff.rgba[i + 2] = v;
        diff.rgba[i + 3] = 255;
    }
    stbi_image_free(g);
    const double fraction = double(differing) / (double(w) * h);
    if (fraction > 0.002) {
        EXPECT_TRUE(labbra::writePng(actual, outDir + "/" + name + "-actual.png").ok());
        EXPECT_TRUE(labbra::writePng(diff, outDir + "/" + name + "-diff.png").ok());
        ADD_FAILURE() << name << ": " << fraction * 100 << " % of pixels differ (worst " << worst
                      << "); actual and diff in " << outDir;
    }
}

}  // namespace

TEST(Render, ValidationCleanAndDeterministic) {
    const auto a = renderPose({}, labbra::View::Front, 128);
    const auto b = renderPose({}, labbra::View::Front, 128);
    ASSERT_EQ(a.rgba.size(), 128u * 128u * 4u);
    EXPECT_EQ(a.rgba, b.rgba);
    // The face covers a good part of the frame: many pixels differ from the background corner.
    size_t face = 0;
    for (size_t i = 0; i < a.rgba.size(); i += 4)
        if (std::abs(int(a.rgba[i]) - int(a.rgba[0])) > 20) ++face;
    EXPECT_GT(face, 128u * 128u / 8);
    expectNoValidationMessages();
}

TEST(Render, GoldenNeutralFront) {
    compareWithGolden("neutral_front", renderPose({}, labbra::View::Front));
    expectNoValidationMessages();
}

TEST(Render, GoldenNeutralProfile) {
    compareWithGolden("neutral_profile", renderPose({}, labbra::View::Profile));
    expectNoValidationMessages();
}

TEST(Render, GoldenOpenJaw) {
    labbra::FapFrame f;
    f[3] = 600.f;
    compareWithGolden("open_jaw_front", renderPose(f, labbra::View::Front));
    expectNoValidationMessages();
}

TEST(Render, GoldenSmile) {
    labbra::FapFrame f;
    f[6] = f[7] = 300.f;
    f[41] = f[42] = 300.f;
    compareWithGolden("smile_front", renderPose(f, labbra::View::Front));
    expectNoValidationMessages();
}

TEST(Render, GoldenClosedEyes) {
    labbra::FapFrame f;
    f[19] = f[20] = 1024.f;  // one IRISD: the upper lid margin meets the lower lid
    compareWithGolden("closed_eyes_front", renderPose(f, labbra::View::Front));
    expectNoValidationMessages();
}

TEST(Render, RejectsBadOptions) {
    std::vector<Vec3> p(3), n(3);
    labbra::RenderOptions o;
    o.width = 3;
    EXPECT_FALSE(renderer().render(p, n, o).ok());
    o = {};
    EXPECT_FALSE(renderer().render(p, n, o).ok()) << "wrong vertex count must be refused";
}
