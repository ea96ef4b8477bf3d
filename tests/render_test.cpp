// The Vulkan raster pass on lavapipe with validation and synchronization validation: no
// messages, deterministic frames, and golden images of a handful of poses.
//
// Golden images live in tests/golden/. On a mismatch the test writes the actual image and a
// diff to build/test-output/; to approve a new golden image after looking at it, run
// tests/approve_golden.sh (docs/testing.md).
#include <filesystem>

#include <stb/stb_image.h>

#include "labbra/gpu/face_renderer.h"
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

labbra::Image renderPose(const labbra::FapFrame& frame, labbra::View view, int size = 256, float shadowStrength = -1.f,
                         float zoom = 1.f) {
    std::vector<Vec3> n;
    const auto p = labbra::test::deformed(defaultHead().rig, frame, &n);
    labbra::RenderOptions o;
    o.width = o.height = size;
    o.view = view;
    o.zoom = zoom;
    if (shadowStrength >= 0.f) o.shadowStrength = shadowStrength;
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

// Mean luma of a box of pixels, in fractions of the frame.
double meanLuma(const labbra::Image& image, double x0, double y0, double x1, double y1) {
    double sum = 0.0;
    int count = 0;
    for (int y = int(y0 * image.height); y < int(y1 * image.height); ++y)
        for (int x = int(x0 * image.width); x < int(x1 * image.width); ++x) {
            const uint8_t* q = &image.rgba[(size_t(y) * size_t(image.width) + size_t(x)) * 4];
            sum += 0.299 * q[0] + 0.587 * q[1] + 0.114 * q[2];
            ++count;
        }
    return count ? sum / count : 0.0;
}

TEST(Render, TheKeyLightCastsShadows) {
    // The key comes from the face's right, above: the nose shades the cheek on its left (the
    // image's right of the nose) and the jaw shades the neck; the forehead and the lit cheek
    // stay as they are.
    const auto lit = renderPose({}, labbra::View::Front, 256, 0.f);
    const auto shaded = renderPose({}, labbra::View::Front, 256, 1.f);
    const std::string outDir = std::string(LABBRA_BINARY_DIR) + "/test-output";
    std::filesystem::create_directories(outDir);
    EXPECT_TRUE(labbra::writePng(lit, outDir + "/shadows-none.png").ok());
    EXPECT_TRUE(labbra::writePng(shaded, outDir + "/shadows-full.png").ok());
    const double besideNose = meanLuma(lit, 0.53, 0.47, 0.58, 0.51) - meanLuma(shaded, 0.53, 0.47, 0.58, 0.51);
    const double neck = meanLuma(lit, 0.55, 0.76, 0.66, 0.86) - meanLuma(shaded, 0.55, 0.76, 0.66, 0.86);
    EXPECT_GT(besideNose, 8.0);
    EXPECT_GT(neck, 15.0);
    EXPECT_LT(std::fabs(meanLuma(lit, 0.42, 0.2, 0.58, 0.26) - meanLuma(shaded, 0.42, 0.2, 0.58, 0.26)), 1.0);
    EXPECT_LT(std::fabs(meanLuma(lit, 0.3, 0.45, 0.4, 0.52) - meanLuma(shaded, 0.3, 0.45, 0.4, 0.52)), 1.5);
    expectNoValidationMessages();
}

TEST(Render, SkinTextureOnlyWherePixelsShowIt) {
    // The skin's mottle and pores are drawn where a pixel spans under 0.4 mm
    // (kSkinTextureCoarsestMm): at zoom 4 on 256x256 (0.21 mm), not at zoom 2 (0.42 mm). On the
    // same patch of cheek beside the nose (x -28..-20 mm, y -6..2 mm), the texture shows as
    // detail finer than the shading: second differences between neighbouring pixels.
    auto fineDetail = [](const labbra::Image& image, double u0, double v0, double u1, double v1) {
        double sum = 0.0;
        int count = 0;
        for (int y = int(v0 * image.height); y < int(v1 * image.height); ++y)
            for (int x = int(u0 * image.width); x < int(u1 * image.width); ++x) {
                auto g = [&](int px) {
                    return int(image.rgba[(size_t(y) * size_t(image.width) + size_t(px)) * 4 + 1]);
                };
                sum += std::abs(2 * g(x) - g(x - 1) - g(x + 1));
                ++count;
            }
        return sum / count;
    };
    const auto textured = renderPose({}, labbra::View::Front, 256, -1.f, 4.f);
    const auto plain = renderPose({}, labbra::View::Front, 256, -1.f, 2.f);
    const double withTexture = fineDetail(textured, 0.153, 0.327, 0.252, 0.426);
    const double without = fineDetail(plain, 0.327, 0.413, 0.376, 0.463);
    EXPECT_GT(withTexture, 2.0 * without + 0.2) << withTexture << " vs " << without;
    expectNoValidationMessages();
}

namespace {

// The mean absolute difference per channel (0-255) of two images of one size.
double meanDifference(const labbra::Image& a, const labbra::Image& b) {
    double sum = 0;
    for (size_t i = 0; i < a.rgba.size(); ++i)
        if (i % 4 != 3) sum += std::abs(int(a.rgba[i]) - int(b.rgba[i]));
    return sum / double(a.rgba.size() * 3 / 4);
}

labbra::Image renderWith(labbra::FaceRenderer& setup, const labbra::FapFrame& frame, labbra::View view) {
    labbra::RenderOptions o;
    o.width = o.height = 192;
    o.view = view;
    auto image = setup.renderer->renderFrame(frame, o);
    EXPECT_TRUE(image.ok()) << (image.ok() ? "" : image.error().message);
    return image.ok() ? image.value() : labbra::Image{};
}

}  // namespace

// Issue: a game avatar's head stood 1.6 m up in its full-body file and the camera, fixed on the
// default head, rendered an empty frame. The camera now follows the face's own feature points.
TEST(Render, AFaceAnywhereIsFramedAsTheDefaultHead) {
    const labbra::Face& head = defaultHead().face;
    EXPECT_TRUE(labbra::framingOf(head).isIdentity());
    // The same head standing 1.6 m up, 40 mm aside and 300 mm back; and 15 % larger.
    const Vec3 shift{40.f, 1600.f, -300.f};
    labbra::Face moved = head, grown = head;
    for (Vec3& p : moved.mesh.positions) p += shift;
    for (auto& [name, p] : moved.description.pivots) p += shift;
    const float k = 1.15f;
    for (Vec3& p : grown.mesh.positions) p *= k;
    for (auto& [name, p] : grown.description.pivots) p *= k;
    for (float* u : {&grown.fapu.esMm, &grown.fapu.irisdMm, &grown.fapu.ensMm, &grown.fapu.mnsMm, &grown.fapu.mwMm})
        *u *= k;
    const labbra::FaceFraming movedFraming = labbra::framingOf(moved), grownFraming = labbra::framingOf(grown);
    EXPECT_FLOAT_EQ(movedFraming.scale, 1.f);
    EXPECT_NEAR(movedFraming.offsetMm.y, 1600.f, 0.01f);
    EXPECT_NEAR(grownFraming.scale, k, 1e-4f);

    auto original = labbra::makeFaceRenderer(head, true);
    auto standing = labbra::makeFaceRenderer(moved, true);
    auto larger = labbra::makeFaceRenderer(grown, true);
    ASSERT_TRUE(original && standing && larger);
    labbra::FapFrame open;
    open[3] = 500.f;  // the jaw: the rig, built on the moved head, opens it as on the default one
    for (labbra::View view : {labbra::View::Front, labbra::View::Profile}) {
        const labbra::Image reference = renderWith(*original, open, view);
        const labbra::Image there = renderWith(*standing, open, view);
        EXPECT_LT(meanDifference(reference, there), 0.5) << labbra::toString(view);
        const labbra::Image bigger = renderWith(*larger, {}, view);
        EXPECT_LT(meanDifference(renderWith(*original, {}, view), bigger), 0.5) << labbra::toString(view);
    }
    // Without the framing, the camera looks at where the default head stands: nothing but the
    // background.
    standing->renderer->setFraming({});
    const labbra::Image empty = renderWith(*standing, {}, labbra::View::Front);
    size_t face = 0;
    for (size_t i = 0; i < empty.rgba.size(); i += 4)
        if (std::abs(int(empty.rgba[i]) - int(empty.rgba[0])) > 20) ++face;
    EXPECT_EQ(face, 0u);
    for (auto* setup : {&*original, &*standing, &*larger})
        for (const auto& m : setup->renderer->validationMessages()) ADD_FAILURE() << "validation: " << m;
}

TEST(Render, RejectsBadOptions) {
    std::vector<Vec3> p(3), n(3);
    labbra::RenderOptions o;
    o.width = 3;
    EXPECT_FALSE(renderer().render(p, n, o).ok());
    o = {};
    EXPECT_FALSE(renderer().render(p, n, o).ok()) << "wrong vertex count must be refused";
}
