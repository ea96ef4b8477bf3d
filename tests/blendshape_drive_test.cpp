// A head driven through its own ARKit blendshapes (bridge/blendshape_drive.h): the names of every
// convention, the lip measurement following the lip model over a sentence on the default head
// (whose 53 expression shapes are ARKit-named), closures and /f v/ contact, weights that move
// smoothly and respect ARKit's conventions, the weights files, and the errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "labbra/bridge/articulation_faps.h"
#include "labbra/bridge/blendshape_drive.h"
#include "labbra/bridge/speech_faps.h"
#include "labbra/face/deform.h"
#include "labbra/speech/coarticulation.h"
#include "speech_support.h"
#include "test_support.h"

using labbra::Articulator;
using labbra::ArticulatoryState;
using labbra::Vec3;

namespace {

TEST(ArkitNames, EveryConventionNamesOneShape) {
    struct Case {
        const char* name;
        const char* control;
        int side;
    };
    for (const Case& c :
         {Case{"eyeBlinkLeft", "eyeBlink", 1}, Case{"eyeBlink_L", "eyeBlink", 1}, Case{"EyeBlink_l", "eyeBlink", 1},
          Case{"eyeBlink.L", "eyeBlink", 1}, Case{"blendShape1.eyeBlinkRight", "eyeBlink", -1},
          Case{"ARKit_jawOpen", "jawOpen", 0}, Case{"jawOpen", "jawOpen", 0}, Case{"mouthLeft", "mouthLeft", 0},
          Case{"jawRight", "jawRight", 0}, Case{"browInnerUp", "browInnerUp", 0},
          Case{"browInnerUp_R", "browInnerUp", -1}, Case{"cheekPuff_L", "cheekPuff", 1},
          Case{"mouth_smile_left", "mouthSmile", 1}, Case{"MouthSmile_R", "mouthSmile", -1},
          Case{"tongueOut", "tongueOut", 0}}) {
        const auto parsed = labbra::parseArkitTargetName(c.name);
        ASSERT_TRUE(parsed) << c.name;
        EXPECT_EQ(parsed->control, c.control) << c.name;
        EXPECT_EQ(parsed->side, c.side) << c.name;
    }
    for (const char* other : {"viseme_PP", "cheekRaiser_L", "PupilDilate_L", "", "_L", "Key 1", "mouth"})
        EXPECT_FALSE(labbra::parseArkitTargetName(other)) << other;
    EXPECT_EQ(labbra::arkitShapeNames().size(), 52u);
    for (std::string_view n : labbra::arkitShapeNames()) EXPECT_TRUE(labbra::parseArkitTargetName(n)) << n;
}

// Oculus' visemes under every convention: Ready Player Me's viseme_PP, others' visemePP, v_PP.
TEST(BlendshapeDrive, VisemeNamesParseInEveryConvention) {
    for (auto [name, viseme] : {std::pair{"viseme_PP", "PP"},
                                {"viseme_aa", "aa"},
                                {"visemeSil", "sil"},
                                {"VISEME_KK", "kk"},
                                {"v_U", "U"},
                                {"Armature.viseme_E", "E"},
                                {"viseme_nn", "nn"}}) {
        const auto parsed = labbra::parseVisemeTargetName(name);
        ASSERT_TRUE(parsed) << name;
        EXPECT_EQ(*parsed, viseme) << name;
    }
    for (const char* other : {"jawOpen", "viseme_", "viseme_X", "v_", "visible", "PP", "eyeBlink_L"})
        EXPECT_FALSE(labbra::parseVisemeTargetName(other)) << other;
    EXPECT_EQ(labbra::parseFaceDrive("visemes"), labbra::FaceDrive::Visemes);
    EXPECT_FALSE(labbra::parseFaceDrive("viseme"));
    // A head without visemes is refused by name for the viseme drive.
    labbra::BlendshapeDriveOptions options;
    options.drive = labbra::FaceDrive::Visemes;
    auto refused = labbra::BlendshapeDrive::make(labbra::test::defaultHead().face, options);
    ASSERT_FALSE(refused.ok());
    EXPECT_NE(refused.error().message.find("0 viseme morph targets"), std::string::npos) << refused.error().message;
}

// The default head with its rig carrying its morph targets, and its drive.
struct DrivenHead {
    const labbra::Face& face = labbra::test::defaultHead().face;
    labbra::DeformRig rig;
    labbra::BlendshapeDrive drive;
    labbra::BlendshapeDriveSummary summary;
};
const DrivenHead& drivenHead() {
    static const DrivenHead head = [] {
        DrivenHead h;
        h.rig = labbra::test::defaultHead().rig;
        EXPECT_TRUE(labbra::addMorphTargets(h.rig, h.face).ok());
        auto drive = labbra::BlendshapeDrive::make(h.face, {}, &h.summary);
        EXPECT_TRUE(drive.ok()) << (drive.ok() ? "" : drive.error().message);
        if (drive.ok()) h.drive = std::move(drive.value());
        return h;
    }();
    return head;
}

TEST(BlendshapeDrive, FindsTheDefaultHeadsArkitShapesAndPairsTheirHalvesByGeometry) {
    const DrivenHead& h = drivenHead();
    std::vector<std::string> controls;
    for (const auto& c : h.summary.lipControls) controls.push_back(c.name);
    for (const char* expected : {"jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthSmile", "mouthStretch",
                                 "mouthLowerDown", "mouthUpperUp", "mouthRollLower", "mouthRollUpper", "mouthPress"})
        EXPECT_NE(std::find(controls.begin(), controls.end(), expected), controls.end()) << expected;
    for (const auto& c : h.summary.lipControls) {
        if (c.targets.size() != 2) continue;
        // The kit's _L moves the face's left (+x), its _R the right: the names agree with the geometry.
        for (size_t k = 0; k < 2; ++k) {
            const int named = labbra::parseArkitTargetName(c.targetNames[k])->side;
            EXPECT_EQ(c.geometricSides[k], named) << c.targetNames[k];
        }
    }
    EXPECT_TRUE(h.summary.warnings.empty());
    EXPECT_EQ(h.summary.blinkTargets.size(), 2u);
}

// One sentence with /p b m/ and /f v/, spoken by Festival and coarticulated; the frames with the
// drive at 50 fps, the measurement through the real deformer (the CPU reference, all vertices).
struct DrivenSentence {
    labbra::Alignment alignment;
    labbra::ArticulatoryTrajectory trajectory;
    labbra::SpeechFrames frames;
    std::vector<ArticulatoryState> measured;
    std::vector<std::vector<Vec3>> positions;
};
const DrivenSentence& drivenSentence() {
    static const DrivenSentence sentence = [] {
        const DrivenHead& h = drivenHead();
        DrivenSentence s;
        auto said = labbra::test::festival().say("Il papà beve un caffè forte, e poi mangia la frutta.");
        EXPECT_TRUE(said.ok());
        s.alignment = said->alignment;
        auto tr = labbra::coarticulate(said->alignment, labbra::test::table(), labbra::test::model());
        EXPECT_TRUE(tr.ok());
        s.trajectory = std::move(tr.value());
        auto frames =
            labbra::speechFrames(h.face, h.rig, s.trajectory, nullptr, 50.0, s.trajectory.durationS(), &h.drive);
        EXPECT_TRUE(frames.ok()) << (frames.ok() ? "" : frames.error().message);
        s.frames = std::move(frames.value());
        for (const labbra::FapFrame& f : s.frames.faps) {
            std::vector<Vec3> p, n;
            labbra::deform(h.rig, f, p, n, {.threads = 2});
            s.measured.push_back(labbra::measureArticulation(h.face, p));
            s.positions.push_back(std::move(p));
        }
        return s;
    }();
    return sentence;
}

bool labiodentalAt(const DrivenSentence& s, size_t i) {
    return labbra::labiodentalWeight(s.frames.articulation[i]) > 0.f;
}

TEST(BlendshapeDrive, TheLipsFollowTheLipModelWithinAMillimetre) {
    const DrivenSentence& s = drivenSentence();
    ASSERT_GT(s.frames.faps.size(), 100u);
    // /f v/ place the lower lip by its contact with the teeth, not by the marker data (as the FAP
    // drive does); the lower lip's two measures are scored on the other frames.
    for (Articulator a :
         {Articulator::LH, Articulator::LW, Articulator::UP, Articulator::LP, Articulator::UL, Articulator::LL}) {
        const bool lower = a == Articulator::LL || a == Articulator::LP || a == Articulator::LH;
        double sum = 0, worst = 0;
        size_t n = 0;
        for (size_t i = 0; i < s.measured.size(); ++i) {
            if (lower && labiodentalAt(s, i)) continue;
            const double e = s.measured[i][a] - s.frames.articulation[i][a];
            sum += e * e;
            worst = std::max(worst, std::fabs(e));
            ++n;
        }
        const double rms = std::sqrt(sum / double(n));
        EXPECT_LT(rms, 1.0) << labbra::toString(a) << " rms " << rms << " worst " << worst;
    }
}

TEST(BlendshapeDrive, BilabialsCloseAndLabiodentalsTouchTheTeeth) {
    const DrivenHead& h = drivenHead();
    const DrivenSentence& s = drivenSentence();
    const size_t innerUpper = labbra::test::featurePointVertex(h.face, 2, 2),
                 innerLower = labbra::test::featurePointVertex(h.face, 2, 3),
                 incisor = labbra::test::featurePointVertex(h.face, 9, 10);
    const float restGap = h.face.mesh.positions[innerUpper].y - h.face.mesh.positions[innerLower].y;
    int bilabials = 0, labiodentals = 0;
    for (const auto& g : s.trajectory.gestures()) {
        const auto first = size_t(std::max(0.0, std::floor(g.startS * 50))),
                   last = std::min(s.positions.size() - 1, size_t(std::ceil(g.endS * 50)));
        if (g.phone->lipPlace == labbra::LipPlace::Bilabial) {
            ++bilabials;
            double gap = 1e9;
            for (size_t i = first; i <= last; ++i)
                gap = std::min(gap, double(s.positions[i][innerUpper].y - s.positions[i][innerLower].y));
            // The inner lips meet as at rest (within 0.3 mm) and do not pass through each other.
            EXPECT_LT(gap, restGap + 0.3) << g.label << " at " << g.startS;
            EXPECT_GT(gap, restGap - 1.0) << g.label << " at " << g.startS;
        }
        if (g.phone->lipPlace == labbra::LipPlace::Labiodental) {
            ++labiodentals;
            double nearest = 1e9;
            for (size_t i = first; i <= last; ++i)
                nearest = std::min(nearest, double(length(s.positions[i][innerLower] - s.positions[i][incisor])));
            EXPECT_LT(nearest, 3.0) << g.label << " at " << g.startS;
        }
    }
    EXPECT_EQ(bilabials, 5);     // p, p (papà), b (beve), p (poi), m (mangia)
    EXPECT_EQ(labiodentals, 4);  // v (beve), f (caffè), f (forte), f (frutta)
}

TEST(BlendshapeDrive, WeightsAreBoundedSmoothAndFollowArkitsConventions) {
    const DrivenHead& h = drivenHead();
    const DrivenSentence& s = drivenSentence();
    const auto& controls = h.drive.lipControls();
    const auto index = [&](const char* name) {
        for (size_t c = 0; c < controls.size(); ++c)
            if (controls[c].name == name) return c;
        ADD_FAILURE() << name;
        return size_t(0);
    };
    const size_t jaw = index("jawOpen"), close = index("mouthClose");
    // No weight jumps: the solve is continuous in the target (strictly convex, the same start),
    // so from one frame to the next a weight moves no more than the target's millimetres move it.
    std::vector<float> previous;
    double worstRatio = 0;
    for (size_t i = 0; i < s.frames.faps.size(); ++i) {
        const labbra::FapFrame& f = s.frames.faps[i];
        const std::vector<float> w = h.drive.controlWeights(f);
        for (float x : w) {
            EXPECT_GE(x, 0.f);
            EXPECT_LE(x, 1.f);
        }
        EXPECT_LE(w[close], w[jaw] + 1e-6f);  // mouthClose closes what jawOpen opened
        // Both halves of a symmetric control weigh the same.
        for (size_t c = 0; c < controls.size(); ++c)
            for (uint32_t t : controls[c].targets) EXPECT_EQ(f.morphWeights[t], w[c]);
        if (!previous.empty()) {
            double targetStep = 0, weightStep = 0;
            for (Articulator a : {Articulator::UL, Articulator::LL, Articulator::LW, Articulator::UP, Articulator::LP})
                targetStep = std::max(targetStep,
                                      double(std::fabs(s.frames.articulation[i][a] - s.frames.articulation[i - 1][a])));
            for (size_t c = 0; c < w.size(); ++c)
                weightStep = std::max(weightStep, double(std::fabs(w[c] - previous[c])));
            const double ratio = weightStep / (targetStep + 0.05);
            worstRatio = std::max(worstRatio, ratio);
        }
        previous = w;
    }
    // Per mm: 0.30 on this sentence, at the /f v/ frames, where the contact's own target (the
    // incisal edge) moves the lower lip faster than the marker data's millimetres say.
    EXPECT_LT(worstRatio, 0.4);
    // A pure function of time: an instant recomputed alone is the same frame, bit for bit.
    const double t = 37.0 / 50.0;
    auto again = labbra::speechFapsAt(h.face, h.rig, s.trajectory, nullptr, t, &h.drive);
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(again->morphWeights, s.frames.faps[37].morphWeights);
    EXPECT_EQ(again->values, s.frames.faps[37].values);
}

TEST(BlendshapeDrive, BlinksThroughTheEyeBlinkTargetsAndTheHeadStillTurnsByFaps) {
    const DrivenHead& h = drivenHead();
    const DrivenSentence& s = drivenSentence();
    labbra::LivelinessOptions lo;
    const auto lively = labbra::Liveliness::make(10.0, lo);
    const double t = lively.blinkTimes()[0] + 0.1;  // the lids held closed
    auto f =
        labbra::speechFapsAt(h.face, h.rig, s.trajectory, &lively, std::min(t, s.trajectory.durationS()), &h.drive);
    ASSERT_TRUE(f.ok());
    for (const std::string& name : h.summary.blinkTargets) {
        size_t k = 0;
        while (h.face.morphTargets[k].name != name) ++k;
        EXPECT_EQ(f->morphWeights[k], 1.f) << name;
    }
    for (int n : {19, 20, 21, 22}) EXPECT_EQ((*f)[n], 0.f);  // not the FAP lids as well
    EXPECT_NE((*f)[48], 0.f);                                // the head moves by its FAPs
}

// Speech's gaze and brows on a head driven by its own shapes: the eyes turn by their FAPs, the
// lids and skin around them by eyeLook*, the brows' raises by browInnerUp and browOuterUp.
TEST(BlendshapeDrive, SpeechLooksAndRaisesTheBrowsThroughTheHeadsOwnShapes) {
    const DrivenHead& h = drivenHead();
    const DrivenSentence& s = drivenSentence();
    auto weight = [&](const labbra::FapFrame& f, std::string_view prefix) {
        float w = 0.f;
        for (size_t t = 0; t < h.face.morphTargets.size(); ++t)
            if (h.face.morphTargets[t].name.starts_with(prefix)) w = std::max(w, f.morphWeights[t]);
        return w;
    };
    int looked = 0, raised = 0;
    for (uint32_t seed = 1; seed <= 4; ++seed) {
        labbra::LivelinessOptions lo;
        lo.seed = seed;
        lo.blinks = false;
        const auto lively = labbra::Liveliness::make(s.trajectory.durationS(), lo, &s.alignment);
        for (const auto& saccade : lively.saccades()) {
            const double t = saccade.startS + saccade.durationS + 0.05;
            if (std::fabs(saccade.to.yaw) < 6.0 * M_PI / 180.0 || t >= s.trajectory.durationS()) continue;
            auto f = labbra::speechFapsAt(h.face, h.rig, s.trajectory, &lively, t, &h.drive);
            ASSERT_TRUE(f.ok());
            EXPECT_NE((*f)[23], 0.f);  // the eyeballs turn by their FAPs
            EXPECT_GT(weight(*f, saccade.to.yaw > 0 ? "eyeLookOut_L" : "eyeLookIn_L"), 0.1f) << t;
            EXPECT_EQ(weight(*f, saccade.to.yaw > 0 ? "eyeLookIn_L" : "eyeLookOut_L"), 0.f) << t;
            ++looked;
        }
        for (const auto& b : lively.browRaises()) {
            if (b.peakS >= s.trajectory.durationS()) continue;
            auto f = labbra::speechFapsAt(h.face, h.rig, s.trajectory, &lively, b.peakS, &h.drive);
            ASSERT_TRUE(f.ok());
            EXPECT_GT(weight(*f, "browInnerUp"), 0.1f) << b.peakS;
            EXPECT_EQ(weight(*f, "browDown"), 0.f) << b.peakS;
            for (int n = 31; n <= 38; ++n) EXPECT_EQ((*f)[n], 0.f) << n;  // not the FAP brows as well
            ++raised;
        }
    }
    EXPECT_GT(looked, 0);
    EXPECT_GT(raised, 0);
}

TEST(BlendshapeDrive, WeightsFilesNameTheTargetsAndHoldEveryFrame) {
    const DrivenHead& h = drivenHead();
    const DrivenSentence& s = drivenSentence();
    const auto json = nlohmann::json::parse(labbra::morphWeightsJson(h.face, s.frames.faps, 50.0));
    EXPECT_EQ(json["fps"].get<double>(), 50.0);
    ASSERT_EQ(json["frames"].size(), s.frames.faps.size());
    const auto& targets = json["targets"];
    EXPECT_NE(std::find(targets.begin(), targets.end(), "jawOpen"), targets.end());
    EXPECT_EQ(std::find(targets.begin(), targets.end(), "browDown_L"), targets.end());  // never moved
    for (const auto& frame : json["frames"]) ASSERT_EQ(frame.size(), targets.size());
    const std::string csv = labbra::morphWeightsCsv(h.face, s.frames.faps, 50.0);
    EXPECT_EQ(csv.rfind("time_s,frame,", 0), 0u);
    EXPECT_EQ(size_t(std::count(csv.begin(), csv.end(), '\n')), s.frames.faps.size() + 1);
}

// A FAP animation played through the head's own blendshapes: the lips the FAPs make on the head,
// reached by its ARKit shapes; the lids' closure as eyeBlink; the head's turn kept as FAPs.
TEST(BlendshapeDrive, AFapFrameRetargetsOntoTheHeadsOwnShapes) {
    const DrivenHead& h = drivenHead();
    for (const char* phone : {"a1", "u1", "p", "i", "JJ"}) {
        const labbra::PhoneTarget* t = labbra::findTarget(labbra::test::table(), phone);
        ASSERT_TRUE(t) << phone;
        auto faps =
            labbra::articulationToFaps(h.face, labbra::test::defaultHead().rig, t->target, {}, labbra::jawTargetOf(*t));
        ASSERT_TRUE(faps.ok()) << faps.error().message;
        (*faps)[19] = (*faps)[20] = 512.f;  // the lids half closed
        (*faps)[49] = 3000.f;               // the head turned
        const auto byFaps = labbra::measureArticulation(h.face, labbra::test::deformed(h.rig, *faps));
        const labbra::FapFrame own = h.drive.retarget(h.face, h.rig, *faps);
        for (int n : {3, 4, 5, 16, 17, 19, 20, 51, 52}) EXPECT_EQ(own[n], 0.f) << n;
        EXPECT_EQ(own[49], 3000.f);
        labbra::FapFrame lipsOnly = own;
        lipsOnly[49] = 0.f;
        labbra::FapFrame fapLipsOnly = *faps;
        fapLipsOnly[49] = 0.f;
        const auto want = labbra::measureArticulation(h.face, labbra::test::deformed(h.rig, fapLipsOnly));
        const auto got = labbra::measureArticulation(h.face, labbra::test::deformed(h.rig, lipsOnly));
        for (Articulator a : {Articulator::UL, Articulator::LL, Articulator::LW, Articulator::UP, Articulator::LP})
            EXPECT_NEAR(got[a], want[a], 1.0) << phone << " " << labbra::toString(a);
        (void)byFaps;
        // The jaw as the FAPs hold it: through the shapes the lower incisors drop no further than
        // the FAPs took them (/ɲ/'s closest speaking space), within the solve's trade.
        const size_t incisor = labbra::test::featurePointVertex(h.face, 9, 11);
        const float restY = h.face.mesh.positions[incisor].y;
        const float fapDrop = restY - labbra::test::deformed(h.rig, fapLipsOnly)[incisor].y,
                    shapeDrop = restY - labbra::test::deformed(h.rig, lipsOnly)[incisor].y;
        EXPECT_LT(shapeDrop, fapDrop + 0.2f) << phone;
        std::printf("%s: incisors %.2f mm down by the FAPs, %.2f through the shapes\n", phone, fapDrop, shapeDrop);
        for (const std::string& name : h.summary.blinkTargets) {
            size_t k = 0;
            while (h.face.morphTargets[k].name != name) ++k;
            EXPECT_EQ(own.morphWeights[k], 0.5f);
        }
    }
}

TEST(BlendshapeDrive, TheSibilantsAndPalatalsJawHoldsThroughTheHeadsOwnShapes) {
    const DrivenHead& h = drivenHead();
    const size_t incisor = labbra::test::featurePointVertex(h.face, 9, 11);
    const float restY = h.face.mesh.positions[incisor].y;
    for (const char* phone : {"JJ", "LL"}) {
        SCOPED_TRACE(phone);
        const labbra::PhoneTarget* t = labbra::findTarget(labbra::test::table(), phone);
        ASSERT_TRUE(t);
        labbra::FapFrame free, held;
        h.drive.applyLips(t->target, free);
        h.drive.applyLips(t->target, held, labbra::jawTargetOf(*t));
        const auto freePositions = labbra::test::deformed(h.rig, free),
                   heldPositions = labbra::test::deformed(h.rig, held);
        const float freeDrop = restY - freePositions[incisor].y, heldDrop = restY - heldPositions[incisor].y;
        std::printf("%s through the shapes: lower incisors %.2f mm down, %.2f with the jaw held\n", phone, freeDrop,
                    heldDrop);
        EXPECT_GT(freeDrop, 3.0f);
        EXPECT_LT(heldDrop, 2.5f + 0.2f);  // a least-squares trade, not a hard bound (2.53 measured)
        // The lips keep their opening: mouthLowerDown takes what the jaw no longer carries.
        const auto measured = labbra::measureArticulation(h.face, heldPositions);
        for (Articulator a : {Articulator::UL, Articulator::LL, Articulator::LW})
            EXPECT_NEAR(measured[a], t->target[a], 1.0) << labbra::toString(a);
    }
}

// A FAP stream's gaze and brows go through the head's eyeLook* and brow* targets: the brows'
// points land across and up where the FAP rig would put them, and the brow FAPs are left at 0;
// the eyeballs keep turning by their FAPs while the lids follow through eyeLook*, in the
// direction of the gaze and by its angle.
TEST(BlendshapeDrive, GazeAndBrowsRetargetOntoTheEyeLookAndBrowTargets) {
    const DrivenHead& h = drivenHead();
    EXPECT_EQ(h.summary.gazeAndBrowTargets.size(), 14u);  // eight eyeLook, six brow halves
    const labbra::Face& face = h.face;
    auto vertexOf = [&](int g, int i) {
        return size_t(face.description.featurePointVertex[labbra::FeaturePointId{uint8_t(g), uint8_t(i)}.denseIndex()]);
    };
    auto weight = [&](const labbra::FapFrame& f, const std::string& name) {
        for (size_t t = 0; t < face.morphTargets.size(); ++t)
            if (face.morphTargets[t].name == name) return f.morphWeights[t];
        ADD_FAILURE() << name;
        return 0.f;
    };
    // Brows raised inside and out, or lowered (ENS). (Drawn together, FAPs 37 and 38, they have no
    // ARKit shape of their own: browDown draws them in a little as it lowers them.)
    for (const auto& brows :
         {std::vector<std::pair<int, float>>{{31, 120.f}, {32, 120.f}, {33, 80.f}, {34, 80.f}, {35, 60.f}, {36, 60.f}},
          std::vector<std::pair<int, float>>{
              {31, -80.f}, {32, -80.f}, {33, -60.f}, {34, -60.f}, {35, -30.f}, {36, -30.f}}}) {
        labbra::FapFrame faps;
        for (auto [n, v] : brows) faps[n] = v;
        const labbra::FapFrame own = h.drive.retarget(face, h.rig, faps);
        for (int n = 31; n <= 38; ++n) EXPECT_EQ(own[n], 0.f) << n;
        const auto want = labbra::test::deformed(h.rig, faps);
        const auto got = labbra::test::deformed(h.rig, own);
        const auto rest = labbra::test::deformed(h.rig, labbra::FapFrame{});
        double moved = 0, worstHeight = 0, worstWidth = 0;
        for (auto [g, i] : {std::pair{4, 1}, {4, 2}, {4, 3}, {4, 4}, {4, 5}, {4, 6}}) {
            const size_t v = vertexOf(g, i);
            const labbra::Vec3 w = want[v] - rest[v], o = got[v] - rest[v];
            moved = std::max(moved, std::fabs(double(w.y)));
            EXPECT_GT(o.y * w.y, 0.f) << g << "." << i << ": the brow moves the other way";
            worstHeight = std::max(worstHeight, std::fabs(double(o.y - w.y)));
            worstWidth = std::max(worstWidth, std::fabs(double(o.x - w.x)));
        }
        EXPECT_GT(moved, 2.5);  // the FAPs move the brows visibly
        // Raised, within 0.6 mm in height (by the raising shapes alone: browDown would fit the
        // points a little closer, 0.5 mm, as the brows of worry); lowered, within 1.7 mm, and drawn
        // in by up to 4.4 mm: the kit's browDown lowers the brow's middle more than its inner end
        // and draws it towards the nose (the corrugator), where the FAPs lower it straight.
        const bool raised = brows.front().second > 0.f;
        EXPECT_LT(worstHeight, raised ? 0.6 : 1.8) << "brow FAP " << brows.front().second;
        EXPECT_LT(worstWidth, raised ? 0.8 : 4.5) << "brow FAP " << brows.front().second;
        EXPECT_EQ(weight(own, raised ? "browDown_L" : "browInnerUp_L"), 0.f);
    }
    // Drawn together alone (FAPs 37 and 38, no height asked): no target is left out as working
    // against the brows, and browDown, which draws them in, carries some of it.
    {
        labbra::FapFrame squeeze;
        squeeze[37] = squeeze[38] = 150.f;
        const labbra::FapFrame own = h.drive.retarget(face, h.rig, squeeze);
        EXPECT_GT(weight(own, "browDown_L"), 0.02f);
    }
    // Eyes turned to the face's left and up: the left eye looks out, the right in; both up; the
    // eyeballs still by their FAPs.
    labbra::FapFrame faps;
    const labbra::Vec3 pupil = face.featurePoint(labbra::FeaturePointId{3, 5});
    const labbra::Vec3 moved = labbra::test::deformed(h.rig, [] {
        labbra::FapFrame f;
        f[23] = f[24] = 15000.f;
        return f;
    }())[vertexOf(3, 5)];
    const float towardLeft = moved.x > pupil.x ? 1.f : -1.f;  // the sign of yaw that turns the eyes to +x
    faps[23] = faps[24] = towardLeft * 15000.f;               // 8.6 degrees
    labbra::FapFrame up;
    up[25] = up[26] = 15000.f;
    const float towardUp = labbra::test::deformed(h.rig, up)[vertexOf(3, 5)].y > pupil.y ? 1.f : -1.f;
    faps[25] = faps[26] = towardUp * 10000.f;  // 5.7 degrees
    const labbra::FapFrame own = h.drive.retarget(face, h.rig, faps);
    for (int n = 23; n <= 26; ++n) EXPECT_EQ(own[n], faps[n]) << n;
    EXPECT_NEAR(weight(own, "eyeLookOut_L"), 8.6 / 30.0, 0.05);
    EXPECT_NEAR(weight(own, "eyeLookIn_R"), 8.6 / 30.0, 0.05);
    EXPECT_EQ(weight(own, "eyeLookIn_L"), 0.f);
    EXPECT_EQ(weight(own, "eyeLookOut_R"), 0.f);
    EXPECT_NEAR(weight(own, "eyeLookUp_L"), 5.7 / 25.0, 0.05);
    EXPECT_NEAR(weight(own, "eyeLookUp_R"), 5.7 / 25.0, 0.05);
    EXPECT_EQ(weight(own, "eyeLookDown_L"), 0.f);
}

TEST(BlendshapeDrive, AHeadWithoutArkitShapesIsRefusedByName) {
    labbra::Face face = labbra::test::proceduralHead().face;
    face.name = "mannequin";
    auto none = labbra::BlendshapeDrive::make(face);
    ASSERT_FALSE(none.ok());
    EXPECT_NE(none.error().message.find("mannequin: no jawOpen morph target"), std::string::npos)
        << none.error().message;
    face.morphTargets.push_back({"Key 1", {0}, {Vec3{1.f, 0.f, 0.f}}});
    auto other = labbra::BlendshapeDrive::make(face);
    ASSERT_FALSE(other.ok());
    EXPECT_NE(other.error().message.find("(Key 1)"), std::string::npos) << other.error().message;
    labbra::BlendshapeDriveOptions bad;
    bad.regularisationMm2 = 0.f;
    EXPECT_FALSE(labbra::BlendshapeDrive::make(drivenHead().face, bad).ok());
}

}  // namespace
