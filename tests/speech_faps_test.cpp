// Speech on the face (bridge/speech_faps.h): liveliness (blinks and head motion), labiodentals
// bringing the lower lip to the upper teeth, and the tongue tip at the ridge for apicals.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "labbra/bridge/speech_faps.h"
#include "labbra/face/deform.h"
#include "labbra/face/head.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/speech/coarticulation.h"
#include "labbra/speech/speech.h"
#include "speech_support.h"

using labbra::Vec3;
namespace {

using labbra::Alignment;
using labbra::LipPlace;
using labbra::test::consecutivePhones;
using labbra::test::festival;
using labbra::test::model;
using labbra::test::table;

TEST(Liveliness, BlinksAtNaturalIntervalsSeededAndSwitchable) {
    labbra::LivelinessOptions o;
    const auto l = labbra::Liveliness::make(120.0, o);
    const auto& b = l.blinkTimes();
    ASSERT_GT(b.size(), 15u);
    ASSERT_LT(b.size(), 70u);
    for (size_t i = 1; i < b.size(); ++i) {
        EXPECT_GE(b[i] - b[i - 1], 1.2);
        EXPECT_LE(b[i] - b[i - 1], 10.5);
    }
    EXPECT_EQ(labbra::Liveliness::make(120.0, o).blinkTimes(), b);  // deterministic
    o.seed = 7;
    EXPECT_NE(labbra::Liveliness::make(120.0, o).blinkTimes(), b);
    labbra::FapFrame f;
    l.apply(b[0] + 0.1, f);
    EXPECT_GT(f[19], 1000.f);  // closed
    EXPECT_NE(f[48], 0.f);     // the head moves
    o.blinks = o.headMotion = false;
    labbra::FapFrame still;
    labbra::Liveliness::make(120.0, o).apply(b[0] + 0.1, still);
    for (int n = 1; n <= 68; ++n) EXPECT_EQ(still[n], 0.f);
}

TEST(SpeechOnTheFace, LabiodentalsBringTheLowerLipToTheUpperTeeth) {
    auto face = labbra::makeDefaultHead();
    ASSERT_TRUE(face) << face.error().message;
    auto rig = labbra::buildRig(*face);
    ASSERT_TRUE(rig) << rig.error().message;
    auto spoken = labbra::test::speakOnFace("La fava e il vino.", *face, *rig);
    ASSERT_TRUE(spoken) << spoken.error().message;
    const auto& tr = spoken->trajectory;
    const auto& frames = spoken->frames;
    const size_t innerLower = labbra::test::featurePointVertex(*face, 2, 3),
                 upperTeeth = labbra::test::featurePointVertex(*face, 9, 10);
    int labiodentals = 0;
    for (const auto& g : tr.gestures()) {
        if (g.phone->lipPlace != LipPlace::Labiodental) continue;
        ++labiodentals;
        double nearest = 1e9;
        for (int n = int(std::floor(g.startS * 25)); n <= int(std::ceil(g.endS * 25)); ++n) {
            std::vector<Vec3> positions, normals;
            labbra::deform(*rig, frames.faps[size_t(n)], positions, normals);
            const Vec3 lip = positions[innerLower], teeth = positions[upperTeeth];
            nearest = std::min(nearest, double(length(lip - teeth)));
        }
        // The inner lower lip within 3 mm of the upper incisors' edge.
        EXPECT_LT(nearest, 3.0) << g.label << " at " << g.startS;
    }
    EXPECT_EQ(labiodentals, 3);  // f, v (fava), v (vino)
}

TEST(SpeechOnTheFace, TheTongueTipReachesTheRidgeForApicalsAndRestsForBilabials) {
    auto face = labbra::makeDefaultHead();
    ASSERT_TRUE(face) << face.error().message;
    auto rig = labbra::buildRig(*face);
    ASSERT_TRUE(rig) << rig.error().message;
    // /'ala/ then /'apa/: the same vowels around a tongue consonant and a lip consonant.
    const Alignment a = consecutivePhones({{"#", 0.3},
                                           {"a1", 0.14},
                                           {"l", 0.08},
                                           {"a", 0.12},
                                           {"#", 0.25},
                                           {"a1", 0.14},
                                           {"p", 0.09},
                                           {"a", 0.12},
                                           {"#", 0.3}});
    auto tr = labbra::coarticulate(a, table(), model());
    ASSERT_TRUE(tr) << tr.error().message;
    const auto& fpv = face->description.featurePointVertex;
    const auto idx = [&](int g, int i) {
        return size_t(fpv[labbra::FeaturePointId{uint8_t(g), uint8_t(i)}.denseIndex()]);
    };
    const Vec3 incisor = face->mesh.positions[idx(9, 10)];
    const float mns = face->fapu.unitSize(labbra::FapUnit::MNS) * 1024.f;
    const float ridgeY = incisor.y + 0.42f * mns, ridgeZ = incisor.z - 0.28f * mns;
    // The tip (6.1) and the lower incisors (9.11, carried by the jaw) at an instant.
    const auto at = [&](double when) {
        auto faps = labbra::speechFapsAt(*face, *rig, *tr, nullptr, when);
        EXPECT_TRUE(faps) << faps.error().message;
        std::vector<Vec3> positions, normals;
        labbra::deform(*rig, *faps, positions, normals);
        return std::make_pair(positions[idx(6, 1)], positions[idx(9, 11)]);
    };
    const auto& gs = tr->gestures();
    ASSERT_EQ(gs[2].label, "l");
    ASSERT_EQ(gs[6].label, "p");
    const auto [tipL, jawL] = at(gs[2].targetS);
    // Within 1.5 mm: coarticulation keeps the tip a few per cent short of its target, and the
    // scanned head's tip rests 11 mm below the ridge.
    EXPECT_NEAR(tipL.y, ridgeY, 1.5f) << "the /l/ tip is not on the alveolar ridge";
    EXPECT_NEAR(tipL.z, ridgeZ, 1.5f);
    EXPECT_GT(tipL.y - jawL.y, 0.3f * mns) << "the /l/ tip did not leave the lower teeth";
    // At /p/ the tongue goes where the vowels around it keep it: low, riding on the jaw.
    const auto [tipP, jawP] = at(gs[6].targetS);
    const Vec3 restTip = face->mesh.positions[idx(6, 1)], restJaw = face->mesh.positions[idx(9, 11)];
    EXPECT_NEAR((tipP.y - jawP.y) - (restTip.y - restJaw.y), 0.f, 1.0f) << "the /p/ tongue left the jaw";
    // A pure function of time.
    const auto again = at(gs[2].targetS);
    EXPECT_EQ(again.first, tipL);
    // Through the open mouth the raised tip is seen from the front: at the /a/ after /l/ the tip is
    // still on its way down (coarticulation), above where it is at the /a/ after /p/.
    const double lTransition = 0.5 * (gs[2].targetS + gs[3].targetS),
                 pTransition = 0.5 * (gs[6].targetS + gs[7].targetS);
    EXPECT_GT(at(lTransition).first.y - at(lTransition).second.y,
              at(pTransition).first.y - at(pTransition).second.y + 2.f);
}

}  // namespace
