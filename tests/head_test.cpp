// The generated default head: determinism, reproducibility of the committed region map, vertex
// budget, feature points, the MPEG-4 neutral face and human proportions.
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "labbra/face/head.h"
#include "test_support.h"

using labbra::Vec3;
using labbra::test::proceduralHead;
using labbra::test::fp;

TEST(Head, GenerationIsDeterministic) {
    auto a = labbra::generateHeadGeometry();
    auto b = labbra::generateHeadGeometry();
    ASSERT_TRUE(a.ok() && b.ok());
    ASSERT_EQ(a->mesh.positions.size(), b->mesh.positions.size());
    EXPECT_EQ(0, std::memcmp(a->mesh.positions.data(), b->mesh.positions.data(), a->mesh.positions.size() * 12));
    EXPECT_EQ(a->mesh.indices, b->mesh.indices);
    EXPECT_EQ(0, std::memcmp(a->mesh.colors.data(), b->mesh.colors.data(), a->mesh.colors.size() * 16));
}

std::string committedFile(const std::string& relative) {
    std::ifstream in(std::string(LABBRA_SOURCE_DIR) + "/" + relative, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

TEST(Head, CommittedFilesAreWhatTheGeneratorWrites) {
    auto head = labbra::generateHeadGeometry();
    ASSERT_TRUE(head.ok());
    EXPECT_EQ(committedFile("engine/data/default_head/regions.json"), labbra::writeFaceDescription(head->description))
        << "engine/data/default_head/regions.json is stale: run "
           "build/labbra generate-head --regions engine/data/default_head/regions.json";
    // The rig template every head load uses instead of generating this head.
    EXPECT_TRUE(committedFile("engine/data/default_head/template.bin") == labbra::encodeRigTemplate(head->mesh))
        << "engine/data/default_head/template.bin is stale: run "
           "build/labbra generate-head --template engine/data/default_head/template.bin";
    auto rigTemplate = labbra::loadRigTemplate();
    ASSERT_TRUE(rigTemplate.ok()) << rigTemplate.error().message;
    const auto& generated = proceduralHead().face;
    ASSERT_EQ(rigTemplate->mesh.vertexCount(), generated.mesh.vertexCount());
    for (size_t v = 0; v < generated.mesh.vertexCount(); ++v) {
        const Vec3 a = rigTemplate->mesh.positions[v], b = generated.mesh.positions[v];
        ASSERT_LE(std::fabs(a.x - b.x) + std::fabs(a.y - b.y) + std::fabs(a.z - b.z), 0.016f) << "vertex " << v;
    }
    EXPECT_NEAR(rigTemplate->fapu.mnsMm, generated.fapu.mnsMm, 1e-4f);
    EXPECT_NEAR(rigTemplate->fapu.mwMm, generated.fapu.mwMm, 1e-4f);
}

TEST(Head, VertexBudgetAndLipDensity) {
    auto head = labbra::generateHeadGeometry();
    ASSERT_TRUE(head.ok());
    EXPECT_GE(head->summary.innerLipContourVertices, 64u);
    EXPECT_GE(head->summary.outerLipContourVertices, 64u);
    // docs/reference/engineering.md: lavapipe rasterises ~0.6 us per triangle; the budget keeps a frame cheap.
    EXPECT_LE(head->summary.triangleCount, 30500u);
    EXPECT_GT(head->summary.triangleCount, 15000u);
}

TEST(Head, AllFeaturePointsExist) {
    const auto& face = proceduralHead().face;
    for (const auto& info : labbra::featurePointTable())
        EXPECT_TRUE(face.hasFeaturePoint(info.id)) << info.id.toString() << " " << info.meaning;
    for (const char* pivot : {"jaw_hinge", "eyeball_l", "eyeball_r", "head"})
        EXPECT_TRUE(face.description.pivots.count(pivot)) << pivot;
}

TEST(Head, NeutralFaceAsMpeg4DefinesIt) {
    const auto& face = proceduralHead().face;
    // Lips in contact: the inner lip midpoints coincide.
    EXPECT_LT(length(face.featurePoint(fp(2, 2)) - face.featurePoint(fp(2, 3))), 0.05f);
    // Teeth touching: the upper incisal edge (9.10) reaches below the lower one (9.11): overbite.
    EXPECT_LE(face.featurePoint(fp(9, 10)).y, face.featurePoint(fp(9, 11)).y);
    EXPECT_GT(face.featurePoint(fp(9, 10)).y, face.featurePoint(fp(9, 11)).y - 4.f);
    // Eyelids tangent to the iris (radius 5.85 mm).
    for (int s = 0; s < 2; ++s) {
        const Vec3 pupil = face.featurePoint(fp(3, 5 + s));
        EXPECT_NEAR(face.featurePoint(fp(3, 1 + s)).y - pupil.y, 5.85f, 0.6f);
        EXPECT_NEAR(pupil.y - face.featurePoint(fp(3, 3 + s)).y, 5.85f, 0.6f);
    }
    // Left is the face's own left: +x.
    EXPECT_GT(face.featurePoint(fp(3, 5)).x, 0.f);
    EXPECT_GT(face.featurePoint(fp(2, 4)).x, 0.f);
    EXPECT_GT(face.featurePoint(fp(10, 1)).x, 0.f);
}

TEST(Head, HumanProportions) {
    const auto& face = proceduralHead().face;
    auto P = [&](int g, int i) { return face.featurePoint(fp(g, i)); };
    const float hairline = P(11, 1).y, brow = 0.5f * (P(4, 1).y + P(4, 2).y), noseBase = P(9, 15).y, chin = P(2, 1).y,
                top = P(11, 4).y;
    const float total = hairline - chin;
    // Thirds (Farkas: 34 : 28 : 37 % in men; the canon says equal).
    for (float third : {hairline - brow, brow - noseBase, noseBase - chin}) {
        EXPECT_GT(third / total, 0.26f);
        EXPECT_LT(third / total, 0.40f);
    }
    // Eyes at about half the head's height.
    const float eyeLevel = (P(3, 5).y - chin) / (top - chin);
    EXPECT_GT(eyeLevel, 0.44f);
    EXPECT_LT(eyeLevel, 0.56f);
    // One eye-width apart: intercanthal / fissure length about 1 (Farkas 1.04-1.06).
    const float intercanthal = P(3, 11).x - P(3, 8).x, fissure = P(3, 7).x - P(3, 11).x;
    EXPECT_NEAR(intercanthal / fissure, 1.07f, 0.15f);
    // The nose about as wide as the space between the eyes.
    EXPECT_NEAR((P(9, 1).x - P(9, 2).x) / intercanthal, 1.0f, 0.15f);
    // Mouth corners below the irises (the medial limbus, Wilkinson 2003).
    const float irisR = 5.85f;
    EXPECT_GT(P(2, 4).x, P(3, 5).x - irisR - 2.5f);
    EXPECT_LT(P(2, 4).x, P(3, 5).x + irisR);
    // Ears between the brow line and the nose-base line.
    EXPECT_LT(P(10, 1).y, brow + 12.f);
    EXPECT_GT(P(10, 5).y, noseBase - 12.f);
    // Face height n-gn about 121 mm (Farkas NAW men), head width within ANSUR II.
    EXPECT_NEAR(brow - chin, 130.f, 15.f);
}

TEST(Head, SkinNormalsPointOutward) {
    const auto& head = proceduralHead();
    std::vector<Vec3> n;
    const auto p = labbra::test::deformed(head.rig, {}, &n);
    int skin = 0, outward = 0;
    const int scalp = head.face.description.findRegion("scalp"), neck = head.face.description.findRegion("neck");
    for (size_t v = 0; v < p.size(); ++v) {
        const int r = head.face.description.vertexRegion[v];
        if (r != scalp && r != neck) continue;
        ++skin;
        const Vec3 axis{0.f, p[v].y, -8.f};
        if (dot(n[v], p[v] - axis) > 0.f) ++outward;
    }
    ASSERT_GT(skin, 1000);
    EXPECT_GT(double(outward) / skin, 0.97);
}
