// The kit's other speakers (docs/default_head.md, "Speakers"): identities drawn from a seed or read
// from a file, applied before the rig is derived, so that the rig, the GPU path and speech follow
// the face. CI runs two identities; benchmarks/ may run many.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "face/packed_mesh.h"
#include "labbra/bridge/speech_faps.h"
#include "labbra/face/deform.h"
#include "labbra/face/head.h"
#include "labbra/face/scanned_head.h"
#include "labbra/gpu/check.h"
#include "labbra/interop/face_source.h"
#include "labbra/speech/coarticulation.h"
#include "speech_support.h"
#include "test_support.h"

namespace {

using labbra::Vec3;
using labbra::test::defaultHead;

#ifdef LABBRA_SANITIZED
const std::vector<uint64_t> kSeeds = labbra::test::identitySeeds({1});
#else
const std::vector<uint64_t> kSeeds = labbra::test::identitySeeds({1, 2});
#endif

std::string temporaryFile(const std::string& name, const std::string& text) {
    const std::string path = std::string(LABBRA_BINARY_DIR) + "/test-output/" + name;
    std::filesystem::create_directories(std::string(LABBRA_BINARY_DIR) + "/test-output");
    std::ofstream(path) << text;
    return path;
}

}  // namespace

TEST(Identity, SeedsAreDeterministicClampedAndDistinct) {
    const auto a = labbra::randomIdentity(7), b = labbra::randomIdentity(7), c = labbra::randomIdentity(8);
    ASSERT_EQ(a.size(), 100u);
    EXPECT_EQ(a, b);
    EXPECT_NE(a, c);
    double sum = 0, squares = 0;
    for (uint64_t seed = 1; seed <= 20; ++seed)
        for (float v : labbra::randomIdentity(seed)) {
            EXPECT_LE(std::fabs(v), labbra::kRandomIdentityClamp);
            sum += v;
            squares += double(v) * v;
        }
    // Standard normal draws (clamped at 2.5): mean near 0, spread near 1, over 2,000 of them.
    EXPECT_NEAR(sum / 2000, 0.0, 0.1);
    EXPECT_NEAR(std::sqrt(squares / 2000), 1.0, 0.1);
}

TEST(Identity, CoefficientFilesParseOrNameTheirMistake) {
    auto ok = labbra::parseIdentityCoefficients(R"({"identity_coefficients": [0.5, -1.25, 2], "x": 1})", "c.json");
    ASSERT_TRUE(ok) << ok.error().message;
    EXPECT_EQ(*ok, (std::vector<float>{0.5f, -1.25f, 2.f}));
    const std::pair<const char*, const char*> bad[] = {
        {R"({"identity_coefficients": [0.5, 9]})", "identity_coefficients[1]"},
        {R"({"identity_coefficients": [0.5, "a"]})", "identity_coefficients[1]"},
        {R"({"identity_coefficients": []})", "identity_coefficients"},
        {R"({"coefficients": [1]})", "identity_coefficients: missing"},
        {"{\n\"identity_coefficients\": [1,\n", "c.json:"},
    };
    for (const auto& [text, expected] : bad) {
        auto r = labbra::parseIdentityCoefficients(text, "c.json");
        ASSERT_FALSE(r) << text;
        EXPECT_NE(r.error().message.find("c.json"), std::string::npos) << r.error().message;
        EXPECT_NE(r.error().message.find(expected), std::string::npos) << r.error().message;
    }
}

TEST(Identity, DenseShapesRoundTripAndRefuseDamage) {
    labbra::DenseShape shape;
    shape.stepMm = 0.01f;
    for (int v = 0; v < 500; ++v)
        shape.deltas.push_back({int16_t(v * 7 - 1500), int16_t((v * v) % 30000 - 15000), int16_t(-v)});
    const std::string bytes = labbra::encodeDenseShape(shape);
    auto back = labbra::decodeDenseShape(bytes, "mode.bin", 500);
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->deltas, shape.deltas);
    EXPECT_FALSE(labbra::decodeDenseShape(bytes, "mode.bin", 499)) << "another mesh";
    EXPECT_FALSE(labbra::decodeDenseShape(bytes.substr(0, bytes.size() - 3), "mode.bin", 500)) << "truncated";
    std::string damaged = bytes;
    damaged[24] = char(damaged[24] ^ 0x5a);
    auto corrupt = labbra::decodeDenseShape(damaged, "mode.bin", 500);
    // A flipped byte in the stream is refused by name, or (deflate has no checksum of its own
    // here) decodes to other numbers: never to more or fewer than the mesh's.
    if (!corrupt) {
        EXPECT_NE(corrupt.error().message.find("mode.bin"), std::string::npos);
    } else {
        EXPECT_EQ(corrupt->deltas.size(), 500u);
    }
}

TEST(Identity, OtherSpeakersGetTheirOwnRigAndSpeakWithClosures) {
    const auto& base = defaultHead();
    for (uint64_t seed : kSeeds) {
        SCOPED_TRACE("identity " + std::to_string(seed));
        labbra::FaceSource source;
        source.identitySeed = seed;
        auto face = labbra::loadFace(source);
        ASSERT_TRUE(face) << face.error().message;
        auto rig = labbra::buildRig(*face);
        ASSERT_TRUE(rig) << rig.error().message;
        // The kit's vertices keep their order (the hair shells after them follow the scalp).
        ASSERT_GT(face->mesh.vertexCount(), 26719u);
        // Another face: the skin moved by millimetres, and the FAPU measured on it.
        double squares = 0;
        for (size_t v = 0; v < 9409; ++v) {
            const Vec3 d = face->mesh.positions[v] - base.face.mesh.positions[v];
            squares += double(dot(d, d));
        }
        EXPECT_GT(std::sqrt(squares / 9409), 1.0);
        EXPECT_NE(face->fapu.mnsMm, base.face.fapu.mnsMm);
        EXPECT_NE(face->fapu.mwMm, base.face.fapu.mwMm);
        // The GPU deformation stays the CPU reference's, bit for bit.
        labbra::GpuCheckOptions check;
        check.randomFrames = 40;
        check.validation = true;
        auto gpu = labbra::checkGpuDeformation(*face, *rig, check);
        ASSERT_TRUE(gpu) << gpu.error().message;
        EXPECT_EQ(gpu->mismatchingFloats, 0u) << gpu->verdict();
        for (const auto& m : gpu->validationMessages) ADD_FAILURE() << "validation: " << m;
        // Speech at 25 fps: every /p b m/ brings the inner lips into contact, every /f v/ the
        // lower lip's inner midpoint (2.3) within 3 mm of the upper teeth's surface.
        auto spoken = labbra::test::speakOnFace("Papà, mamma e babbo vanno a Firenze.", *face, *rig);
        ASSERT_TRUE(spoken) << spoken.error().message;
        const auto& tr = spoken->trajectory;
        const auto& frames = spoken->frames;
        const auto idx = [&](int g, int i) { return labbra::test::featurePointVertex(*face, g, i); };
        // The upper teeth's vertices: the lower lip's contact is with their surface (a speaker's
        // lip midpoint may meet the incisors millimetres beside the incisal point 9.10).
        std::vector<uint32_t> upperTeeth;
        const int upperTeethRegion = face->description.findRegion("upper_teeth");
        for (uint32_t v = 0; v < face->mesh.vertexCount(); ++v)
            if (int(face->description.vertexRegion[v]) == upperTeethRegion) upperTeeth.push_back(v);
        ASSERT_FALSE(upperTeeth.empty());
        int bilabials = 0, labiodentals = 0;
        for (const auto& g : tr.gestures()) {
            const bool bilabial = g.phone->lipPlace == labbra::LipPlace::Bilabial;
            if (!bilabial && g.phone->lipPlace != labbra::LipPlace::Labiodental) continue;
            (bilabial ? bilabials : labiodentals)++;
            double nearest = 1e9;
            for (int n = int(std::floor(g.startS * 25)); n <= int(std::ceil(g.endS * 25)); ++n) {
                std::vector<Vec3> p, nrm;
                labbra::deform(*rig, frames.faps[size_t(n)], p, nrm);
                if (bilabial) {
                    nearest = std::min(nearest, double(p[idx(2, 2)].y - p[idx(2, 3)].y));
                } else {
                    for (uint32_t t : upperTeeth) nearest = std::min(nearest, double(length(p[idx(2, 3)] - p[t])));
                }
            }
            if (bilabial)
                EXPECT_LE(nearest, 0.0) << g.label << " at " << g.startS << ": the inner lips do not meet";
            else
                EXPECT_LT(nearest, 3.0) << g.label << " at " << g.startS;
        }
        EXPECT_GE(bilabials, 6);  // p, p, m, mm, b, bb
        EXPECT_GE(labiodentals, 2);
    }
}

TEST(Identity, ASourceNamesOneSpeakerOnly) {
    labbra::FaceSource both;
    both.identitySeed = 3;
    both.identityCoefficientsPath = temporaryFile("ids.json", R"({"identity_coefficients": [1]})");
    EXPECT_FALSE(labbra::loadFace(both));
    labbra::FaceSource gltf;
    gltf.gltfPath = "head.glb";
    gltf.descriptionPath = "head.face.json";
    gltf.identitySeed = 3;
    auto refused = labbra::loadFace(gltf);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.error().message.find("head.glb"), std::string::npos);
    labbra::FaceSource file;
    file.identityCoefficientsPath = temporaryFile("bad_ids.json", R"({"identity_coefficients": [1, 70]})");
    auto bad = labbra::loadFace(file);
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().message.find("bad_ids.json: identity_coefficients[1]"), std::string::npos)
        << bad.error().message;
    // The file and the same coefficients in the library give the same face.
    file.identityCoefficientsPath = temporaryFile("ids.json", R"({"identity_coefficients": [1.5, -0.5]})");
    auto fromFile = labbra::loadFace(file);
    ASSERT_TRUE(fromFile) << fromFile.error().message;
    labbra::ScannedHeadOptions options;
    options.identity = {1.5f, -0.5f};
    auto direct = labbra::makeScannedHead(options);
    ASSERT_TRUE(direct);
    EXPECT_EQ(fromFile->mesh.positions, direct->mesh.positions);
}
