// A game avatar as assets ship (avatar_support.h): its morph targets come in by name, merged
// across its meshes and carried to where the head stands; it speaks through its own ARKit
// blendshapes with the lips following the lip model within a millimetre, closing for /p b m/ and
// touching the teeth for /f v/; and the command line drives it, writing its weights by its own
// names.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "avatar_support.h"
#include "cli_support.h"
#include "labbra/bridge/articulation_faps.h"
#include "labbra/bridge/blendshape_drive.h"
#include "labbra/bridge/speech_faps.h"
#include "labbra/face/deform.h"
#include "labbra/interop/gltf.h"
#include "speech_support.h"

using labbra::Articulator;
using labbra::Vec3;
namespace fs = std::filesystem;

namespace {

struct LoadedAvatar {
    labbra::test::TestAvatar files;
    labbra::Face face;
    labbra::DeformRig rig;
    labbra::GltfFaceSummary summary;
};
const LoadedAvatar& avatar() {
    static const LoadedAvatar loaded = [] {
        LoadedAvatar a;
        a.files = labbra::test::writeTestAvatar(labbra::test::testDir("avatar"), "avatar");
        labbra::GltfFaceOptions o;
        o.gltfPath = a.files.glb;
        o.descriptionPath = a.files.description;
        auto face = labbra::loadGltfFace(o, &a.summary);
        if (!face) {
            ADD_FAILURE() << face.error().message;
            std::abort();
        }
        a.face = std::move(face.value());
        auto rig = labbra::buildRig(a.face);
        EXPECT_TRUE(rig.ok()) << (rig.ok() ? "" : rig.error().message);
        a.rig = std::move(rig.value());
        EXPECT_TRUE(labbra::addMorphTargets(a.rig, a.face).ok());
        return a;
    }();
    return loaded;
}

const labbra::MorphTarget* target(const labbra::Face& face, const std::string& name) {
    for (const auto& t : face.morphTargets)
        if (t.name == name) return &t;
    return nullptr;
}

TEST(AvatarImport, MorphTargetsMergeByNameAcrossMeshesWhereTheHeadStands) {
    const LoadedAvatar& a = avatar();
    const labbra::Face& source = a.files.source;
    ASSERT_EQ(a.face.mesh.vertexCount(), a.files.headVertices + a.files.teethVertices);
    // The kit's 57 shapes under shipped names, and two visemes; ARKit's first.
    EXPECT_EQ(a.face.morphTargets.size(), 59u);
    for (const char* name : {"jawOpen", "eyeBlinkLeft", "mouthSmileRight", "viseme_aa", "viseme_PP"})
        EXPECT_TRUE(target(a.face, name)) << name;
    EXPECT_FALSE(target(a.face, "eyeBlink_L"));
    bool said = false;
    for (const std::string& line : a.summary.derived)
        if (line.find("morph targets: 59") != std::string::npos) said = true;
    EXPECT_TRUE(said);
    // jawOpen moves the head's lower lip and the teeth mesh's lower incisors, as one target, by
    // the source's millimetres (the armature's centimetres and the skin undone).
    const labbra::MorphTarget* jaw = target(a.face, "jawOpen");
    const labbra::MorphTarget* sourceJaw = target(source, "jawOpen");
    ASSERT_TRUE(jaw && sourceJaw);
    EXPECT_EQ(jaw->vertices.size(), sourceJaw->vertices.size());
    size_t inTeeth = 0;
    double worst = 0;
    for (size_t k = 0; k < sourceJaw->vertices.size(); ++k) {
        const uint32_t v = sourceJaw->vertices[k];
        const uint32_t head = a.files.headVertexOf[v];
        if (head == UINT32_MAX) {
            ++inTeeth;
            continue;
        }
        auto it = std::lower_bound(jaw->vertices.begin(), jaw->vertices.end(), head);
        ASSERT_TRUE(it != jaw->vertices.end() && *it == head);
        worst =
            std::max(worst, double(length(jaw->deltasMm[size_t(it - jaw->vertices.begin())] - sourceJaw->deltasMm[k])));
    }
    EXPECT_GT(inTeeth, 1000u);
    EXPECT_LT(worst, 1e-3);
    EXPECT_GE(jaw->vertices.back(), a.files.headVertices);  // it reaches into the teeth mesh
    // The head stands 1.6 m up.
    const Vec3 chin = a.face.featurePoint(labbra::FeaturePointId{2, 1});
    EXPECT_NEAR(chin.y, source.featurePoint(labbra::FeaturePointId{2, 1}).y + 1600.f, 0.01f);
}

TEST(AvatarDrive, TheAvatarSpeaksThroughItsOwnBlendshapes) {
    const LoadedAvatar& a = avatar();
    labbra::BlendshapeDriveSummary summary;
    auto drive = labbra::BlendshapeDrive::make(a.face, {}, &summary);
    ASSERT_TRUE(drive.ok()) << drive.error().message;
    EXPECT_EQ(summary.lipControls.size(), 15u);
    for (const char* ignored : {"viseme_aa", "viseme_PP"})
        EXPECT_NE(std::find(summary.ignoredTargets.begin(), summary.ignoredTargets.end(), ignored),
                  summary.ignoredTargets.end());
    auto said = labbra::test::festival().say("Il papà beve un caffè forte, e poi mangia la frutta.");
    ASSERT_TRUE(said.ok());
    auto tr = labbra::coarticulate(said->alignment, labbra::test::table(), labbra::test::model());
    ASSERT_TRUE(tr.ok());
    auto frames = labbra::speechFrames(a.face, a.rig, *tr, nullptr, 50.0, tr->durationS(), &*drive);
    ASSERT_TRUE(frames.ok()) << frames.error().message;
    std::vector<std::vector<Vec3>> positions;
    double sum[6] = {}, count = 0;
    for (size_t i = 0; i < frames->faps.size(); ++i) {
        std::vector<Vec3> p, n;
        labbra::deform(a.rig, frames->faps[i], p, n, {.threads = 2});
        const auto m = labbra::measureArticulation(a.face, p);
        const auto& want = frames->articulation[i];
        if (labbra::labiodentalWeight(want) == 0.f) {
            int k = 0;
            for (Articulator x :
                 {Articulator::LH, Articulator::LW, Articulator::UP, Articulator::LP, Articulator::UL, Articulator::LL})
                sum[k++] += double(m[x] - want[x]) * double(m[x] - want[x]);
            ++count;
        }
        positions.push_back(std::move(p));
    }
    for (double s : sum) EXPECT_LT(std::sqrt(s / count), 1.0);
    // The mouth opens at the stressed /a/ of papà, closes at /p/ and /m/, touches the teeth at /f v/.
    const auto vertex = [&](int g, int i) {
        return size_t(
            a.face.description.featurePointVertex[labbra::FeaturePointId{uint8_t(g), uint8_t(i)}.denseIndex()]);
    };
    const size_t upper = vertex(2, 2), lower = vertex(2, 3), incisor = vertex(9, 10);
    const float restGap = a.face.mesh.positions[upper].y - a.face.mesh.positions[lower].y;
    double widest = 0;
    for (const auto& g : tr->gestures()) {
        const auto first = size_t(std::max(0.0, std::floor(g.startS * 50))),
                   last = std::min(positions.size() - 1, size_t(std::ceil(g.endS * 50)));
        double gap = 1e9, open = 0, nearest = 1e9;
        for (size_t i = first; i <= last; ++i) {
            const double d = positions[i][upper].y - positions[i][lower].y;
            gap = std::min(gap, d);
            open = std::max(open, d);
            nearest = std::min(nearest, double(length(positions[i][lower] - positions[i][incisor])));
        }
        if (g.phone->lipPlace == labbra::LipPlace::Bilabial) {
            EXPECT_LT(gap, restGap + 0.3) << g.label;
        }
        if (g.phone->lipPlace == labbra::LipPlace::Labiodental) {
            EXPECT_LT(nearest, 3.0) << g.label;
        }
        if (g.label == "a1") widest = std::max(widest, open);
    }
    EXPECT_GT(widest, restGap + 8.0);
}

TEST(AvatarDrive, TheCommandLineSaysItWithTheAvatarsOwnWeights) {
    const LoadedAvatar& a = avatar();
    const fs::path dir = labbra::test::testDir("avatar_cli", true);
    const std::string face = " --face '" + a.files.glb + "' '" + a.files.description + "'";
    auto run = labbra::test::runCli(
        dir, "say 'Ciao mamma.' --still --size 96x96 --drive arkit --weights w.csv -o frames" + face);
    ASSERT_EQ(run.code, 0) << run.err;
    EXPECT_TRUE(fs::exists(dir / "frames" / "frame_00000.png"));
    const std::string csv = labbra::test::slurp(dir / "w.csv");
    EXPECT_EQ(csv.rfind("time_s,frame,jawOpen,", 0), 0u) << csv.substr(0, 200);
    EXPECT_NE(csv.find("mouthSmileLeft"), std::string::npos);
    // A weights file needs the blendshape drive; a head without ARKit shapes is refused by name.
    run = labbra::test::runCli(dir, "say 'Ciao.' --weights w2.csv -o x.mp4" + face);
    EXPECT_NE(run.code, 0);
    EXPECT_NE(run.err.find("needs --drive arkit"), std::string::npos) << run.err;
    EXPECT_FALSE(fs::exists(dir / "w2.csv"));
    run = labbra::test::runCli(dir, "say 'Ciao.' --drive arkit --weights w3.txt -o x.mp4" + face);
    EXPECT_NE(run.code, 0);
    EXPECT_NE(run.err.find("expected a .json or .csv"), std::string::npos) << run.err;
}

}  // namespace
