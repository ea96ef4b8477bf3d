// The lip-reading evaluation: the pixel reader on rendered poses, the scoring of confusion
// matrices, a reduced evaluation (the bilabial and labiodental detection docs/lipreading.md reports),
// determinism, and `labbra evaluate lipreading` with bad input.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "labbra/apps/human_test.h"
#include "labbra/apps/lipreading.h"
#include "labbra/apps/pose.h"
#include "labbra/bridge/articulation_faps.h"
#include "labbra/speech/articulation.h"

namespace fs = std::filesystem;

namespace {

using labbra::FapFrame;
using labbra::Image;
using labbra::ReaderView;

fs::path workDir() {
    static const fs::path dir = labbra::test::testDir("lipreading", true);
    return dir;
}

// One renderer with the default head for the reader tests, validation on.
labbra::FaceRenderer& faceRenderer() {
    static labbra::FaceRenderer setup = [] {
        auto s = labbra::makeFaceRenderer(labbra::FaceSource{}, true);
        if (!s) {
            ADD_FAILURE() << s.error().message;
            std::abort();
        }
        return std::move(s.value());
    }();
    return setup;
}

Image render(const FapFrame& frame, labbra::View view) {
    labbra::RenderOptions o;
    o.view = view;
    auto image = faceRenderer().renderer->renderFrame(frame, o);
    EXPECT_TRUE(image) << (image ? "" : image.error().message);
    return image ? std::move(image.value()) : Image{};
}

float feature(const std::vector<float>& f, std::span<const std::string_view> names, std::string_view name) {
    for (size_t i = 0; i < names.size(); ++i)
        if (names[i] == name) return f[i];
    ADD_FAILURE() << "no feature " << name;
    return 0;
}

TEST(LipReader, SeesTheMouthOpenCloseAndTheTeeth) {
    const Image neutral = render({}, labbra::View::Front);
    auto ref = labbra::locateMouth(neutral, ReaderView::Front);
    ASSERT_TRUE(ref) << ref.error().message;
    // The default head's lips are ~50 mm wide: at 512x512 whole-head framing, tens of pixels.
    EXPECT_GT(ref->scalePx, 40.f);
    EXPECT_LT(ref->scalePx, 160.f);
    EXPECT_NEAR(ref->centreX, 256.f, 12.f);

    // A wide /a/ (stressed), as speech poses it: the jaw alone (jawOpen, which the rig's jaw
    // follows) leaves the upper lip on the teeth, and the tongue between the lips is as red as
    // they are to this colour reader.
    auto targets = labbra::italianTargets();
    ASSERT_TRUE(targets) << targets.error().message;
    const labbra::PhoneTarget* a = labbra::findTarget(*targets, "a1");
    ASSERT_NE(a, nullptr);
    auto lips =
        labbra::articulationToFaps(faceRenderer().face, faceRenderer().rig, a->target, {}, labbra::jawTargetOf(*a));
    ASSERT_TRUE(lips) << lips.error().message;
    const FapFrame open = *lips;
    FapFrame pressed;
    pressed[4] = 150, pressed[5] = -150;  // lower_t_midlip down, raise_b_midlip up: lips pressed together
    const auto atRest = labbra::readMouth(neutral, *ref);
    const auto opened = labbra::readMouth(render(open, labbra::View::Front), *ref);
    const auto closed = labbra::readMouth(render(pressed, labbra::View::Front), *ref);
    const auto names = std::span<const std::string_view>(labbra::kFrontFeatureNames);
    EXPECT_NEAR(feature(atRest, names, "lip_width"), 1.f, 0.05f);
    EXPECT_GT(feature(opened, names, "opening_height"), 0.2f);
    EXPECT_GT(feature(opened, names, "opening_height"), 4 * feature(atRest, names, "opening_height") + 0.05f);
    EXPECT_GT(feature(opened, names, "upper_teeth") + feature(opened, names, "lower_teeth"), 0.01f);
    EXPECT_GT(feature(opened, names, "lip_height"), feature(atRest, names, "lip_height"));
    EXPECT_LT(feature(closed, names, "opening_height"), 0.01f);
    EXPECT_LT(feature(closed, names, "upper_teeth"), 0.002f);
    EXPECT_TRUE(faceRenderer().renderer->validationMessages().empty());
}

TEST(LipReader, SeesProtrusionInProfile) {
    const Image neutral = render({}, labbra::View::Profile);
    auto ref = labbra::locateMouth(neutral, ReaderView::Profile, {0.f, 0.35f, 1.f, 0.85f});
    ASSERT_TRUE(ref) << ref.error().message;
    FapFrame rounded;
    rounded[16] = 250, rounded[17] = 250;  // push_b_lip, push_t_lip
    const auto names = std::span<const std::string_view>(labbra::kProfileFeatureNames);
    const auto atRest = labbra::readMouth(neutral, *ref);
    const auto pushed = labbra::readMouth(render(rounded, labbra::View::Profile), *ref);
    EXPECT_GT(feature(pushed, names, "upper_lip_protrusion"), feature(atRest, names, "upper_lip_protrusion") + 0.03f);
    EXPECT_GT(feature(pushed, names, "lower_lip_protrusion"), feature(atRest, names, "lower_lip_protrusion") + 0.03f);
}

TEST(LipReader, NamesWhatItCannotFind) {
    Image blank;
    blank.width = blank.height = 64;
    blank.rgba.assign(64 * 64 * 4, 230);
    auto ref = labbra::locateMouth(blank, ReaderView::Front);
    ASSERT_FALSE(ref);
    EXPECT_NE(ref.error().message.find("no lips"), std::string::npos) << ref.error().message;
    EXPECT_FALSE(labbra::locateMouth(Image{}, ReaderView::Front));
    EXPECT_FALSE(labbra::locateMouth(blank, ReaderView::Front, {0.5f, 0.5f, 0.4f, 0.9f}));
}

TEST(LipreadingScores, FromAKnownConfusionMatrix) {
    // p b m confused among themselves, f v perfect, t mistaken for l once in four.
    const std::vector<std::string> c = {"p", "b", "m", "f", "v", "t", "l"};
    const std::vector<std::vector<int>> m = {{2, 1, 1, 0, 0, 0, 0}, {1, 2, 1, 0, 0, 0, 0}, {1, 1, 2, 0, 0, 0, 0},
                                             {0, 0, 0, 4, 0, 0, 0}, {0, 0, 0, 0, 4, 0, 0}, {0, 0, 0, 0, 0, 3, 1},
                                             {0, 0, 0, 0, 0, 0, 4}};
    auto s = labbra::scoreConfusions(m, c);
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_NEAR(s->accuracy, 21.0 / 28.0, 1e-12);
    EXPECT_NEAR(s->chance, 1.0 / 7.0, 1e-12);
    EXPECT_EQ(s->errors, 7);
    EXPECT_NEAR(s->errorsWithinGroups, 6.0 / 7.0, 1e-12);  // only t -> l leaves its group
    EXPECT_NEAR(s->bilabialVsRest.accuracy, 1.0, 1e-12);
    EXPECT_NEAR(s->bilabialVsRest.chance, 16.0 / 28.0, 1e-12);
    EXPECT_NEAR(s->labiodentalVsRest.accuracy, 1.0, 1e-12);
    EXPECT_NEAR(s->groupAccuracy, 27.0 / 28.0, 1e-12);
    // The clusters: {p b m} (mutual confusion 25 %), {t l} (25 % one way: 12.5 % symmetric, over
    // the 10 % threshold), f and v alone.
    ASSERT_EQ(s->clusters.size(), 4u);
    EXPECT_EQ(s->clusters[0], (std::vector<std::string>{"p", "b", "m"}));
    EXPECT_EQ(s->clusters[3], (std::vector<std::string>{"t", "l"}));
    // With f v split and t l together the clusters differ from the reference groups: ARI below 1.
    EXPECT_LT(s->adjustedRandIndex, 1.0);
    EXPECT_GT(s->adjustedRandIndex, 0.3);
    // A matrix that confuses exactly within the groups recovers them: ARI 1.
    const std::vector<std::vector<int>> grouped = {{2, 1, 1, 0, 0, 0, 0}, {1, 2, 1, 0, 0, 0, 0}, {1, 1, 2, 0, 0, 0, 0},
                                                   {0, 0, 0, 2, 2, 0, 0}, {0, 0, 0, 2, 2, 0, 0}, {0, 0, 0, 0, 0, 4, 0},
                                                   {0, 0, 0, 0, 0, 0, 4}};
    auto g = labbra::scoreConfusions(grouped, c);
    ASSERT_TRUE(g);
    EXPECT_NEAR(g->adjustedRandIndex, 1.0, 1e-12);
    EXPECT_NEAR(g->errorsWithinGroups, 1.0, 1e-12);

    auto bad = labbra::scoreConfusions({{1, 0}, {0}}, {"p", "f"});
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().message.find("row 2 (f)"), std::string::npos) << bad.error().message;
    EXPECT_FALSE(labbra::scoreConfusions({{1, 0}, {0, 1}}, {"p", "x"}));
    EXPECT_FALSE(labbra::scoreConfusions({{1, -1}, {0, 1}}, {"p", "f"}));
}

// The reduced evaluation of CI: the bilabials and labiodentals against tongue consonants of every
// group, all three vowels, five repetitions, front view at the default resolution.
TEST(LipreadingEvaluation, BilabialsAndLabiodentalsAreUnmistakable) {
    labbra::LipreadingOptions o;
#if LABBRA_SANITIZED
    o.consonants = {"p", "m", "f", "v", "t"};
    o.vowels = {"a", "u"};
#else
    o.consonants = {"p", "m", "f", "v", "t", "S"};
#endif
    o.conditions = {"front"};
    auto r = labbra::evaluateLipreading(o, &faceRenderer());
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->conditions.size(), 1u);
    const labbra::LipreadingCondition& front = r->conditions[0];
    EXPECT_EQ(r->stimuli, int(o.consonants.size() * o.vowels.size()) * 5);
    int total = 0;
    for (const auto& row : front.confusion)
        for (int v : row) total += v;
    EXPECT_EQ(total, r->stimuli);  // every item tested exactly once (held out)
    EXPECT_GE(front.bilabialVsRest.accuracy, 0.95);
    EXPECT_GE(front.labiodentalVsRest.accuracy, 0.95);
    EXPECT_GE(front.bilabialVsRest.balancedAccuracy, 0.95);
    EXPECT_GE(front.labiodentalVsRest.balancedAccuracy, 0.95);
    EXPECT_GT(front.accuracy, 3 * front.chance);
    if (front.errors > 0) {
        EXPECT_GT(front.errorsWithinGroups, front.errorsWithinGroupsChance);
    }
    EXPECT_GT(r->keyFrames.width, 0);
    EXPECT_TRUE(faceRenderer().renderer->validationMessages().empty());
}

TEST(LipreadingEvaluation, SameSeedSameMatrixOtherSeedOtherStimuli) {
    labbra::LipreadingOptions o;
    o.consonants = {"p", "f", "t"};
    o.vowels = {"a"};
    o.repetitions = 2;
    o.conditions = {"front", "mouth-small"};
    auto a = labbra::evaluateLipreading(o, &faceRenderer());
    auto b = labbra::evaluateLipreading(o, &faceRenderer());
    ASSERT_TRUE(a) << a.error().message;
    ASSERT_TRUE(b) << b.error().message;
    for (size_t c = 0; c < a->conditions.size(); ++c) EXPECT_EQ(a->conditions[c].confusion, b->conditions[c].confusion);
    EXPECT_EQ(a->keyFrames.rgba, b->keyFrames.rgba);  // the very same pixels
    o.seed = 7;
    auto other = labbra::evaluateLipreading(o, &faceRenderer());
    ASSERT_TRUE(other) << other.error().message;
    EXPECT_NE(a->keyFrames.rgba, other->keyFrames.rgba);  // other timings, head motion and lights
}

TEST(LipreadingEvaluation, RefusesBadOptions) {
    labbra::LipreadingOptions o;
    std::string why;
    o.consonants = {"p", "x"};
    EXPECT_FALSE(o.isValid(&why));
    EXPECT_NE(why.find("'x'"), std::string::npos) << why;
    o = {};
    o.vowels = {"a1"};
    EXPECT_FALSE(o.isValid(&why));
    o = {};
    o.repetitions = 1;
    EXPECT_FALSE(o.isValid(&why));
    o = {};
    o.conditions = {"side"};
    EXPECT_FALSE(o.isValid(&why));
    EXPECT_NE(why.find("'side'"), std::string::npos) << why;
    EXPECT_TRUE(labbra::LipreadingOptions{}.isValid(&why)) << why;
}

TEST(LipreadingCli, WritesTheReportAndRefusesBadArguments) {
    const fs::path out = workDir() / "report";
    auto run = labbra::test::runCli(
        workDir(),
        "evaluate lipreading --consonants p,f,l --vowels a,i --repetitions 2 --conditions front,profile -o '" +
            out.string() + "'");
    ASSERT_EQ(run.code, 0) << run.err;
    for (const char* f : {"confusion_front.csv", "confusion_front.png", "confusion_profile.csv",
                          "confusion_profile.png", "key_frames.png", "report.json"})
        EXPECT_TRUE(fs::exists(out / f)) << f;
    const auto json = nlohmann::json::parse(labbra::test::slurp(out / "report.json"));
    for (const char* key : {"accuracy", "chance", "group_accuracy", "bilabial_vs_rest", "labiodental_vs_rest",
                            "errors_within_groups", "conditions"})
        EXPECT_TRUE(json.contains(key)) << key;
    EXPECT_EQ(json["condition"], "front");
    EXPECT_EQ(json["stimuli"], 12);
    EXPECT_TRUE(json["bilabial_vs_rest"].contains("chance"));
    EXPECT_TRUE(json["conditions"].contains("profile"));
    EXPECT_EQ(labbra::test::slurp(out / "confusion_front.csv").substr(0, 25), "presented\\answered,p,f,l\n");

    auto bad = labbra::test::runCli(workDir(), "evaluate lipreading --consonants p,q -o '" + out.string() + "'");
    EXPECT_NE(bad.code, 0);
    EXPECT_NE(bad.err.find("'q'"), std::string::npos) << bad.err;
    auto what = labbra::test::runCli(workDir(), "evaluate lipreeding");
    EXPECT_NE(what.code, 0);
    EXPECT_NE(what.err.find("lipreading"), std::string::npos) << what.err;
    auto reps = labbra::test::runCli(workDir(), "evaluate lipreading --repetitions 1");
    EXPECT_NE(reps.code, 0);
    EXPECT_NE(reps.err.find("--repetitions"), std::string::npos) << reps.err;
}

}  // namespace

namespace {

// A key of two consonants in two presentations (audio-noise and audiovisual-noise at -6 dB), a
// clip each per consonant, as writeHumanTest writes it.
std::string smallKey(const std::string& test = "abc123") {
    nlohmann::ordered_json key = {{"format", "labbra-human-test-key"}, {"version", 1},   {"test", test}, {"seed", 1},
                                  {"consonants", {"p", "t"}},          {"vowels", {"a"}}};
    nlohmann::ordered_json clips = nlohmann::ordered_json::array();
    int n = 1;
    for (const char* p : {"audio-noise", "audiovisual-noise"})
        for (const char* c : {"p", "t"}) {
            char number[16];
            std::snprintf(number, sizeof number, "%04d", n++);
            clips.push_back({{"clip", number},
                             {"file", std::string("clips/") + number + ".wav"},
                             {"consonant", c},
                             {"vowel", "a"},
                             {"repetition", 0},
                             {"identity", "default"},
                             {"presentation", p},
                             {"snr_db", -6.0}});
        }
    key["clips"] = clips;
    return key.dump(1);
}

std::string answersFile(const std::string& listener, const std::vector<std::pair<std::string, std::string>>& answers,
                        const std::string& test = "abc123") {
    nlohmann::ordered_json j = {
        {"format", "labbra-human-test-answers"}, {"version", 1}, {"test", test}, {"listener", listener}};
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const auto& [clip, answer] : answers) list.push_back({{"clip", clip}, {"answer", answer}, {"plays", 1}});
    j["answers"] = list;
    return j.dump(1);
}

fs::path writeText(const std::string& name, const std::string& text) {
    const fs::path p = workDir() / name;
    std::ofstream(p) << text;
    return p;
}

}  // namespace

TEST(HumanResults, PoolsListenersIntoConfusionsGroupsAndTheAudiovisualBenefit) {
    const fs::path key = writeText("key.json", smallKey());
    // Clips 0001 p, 0002 t (audio in noise); 0003 p, 0004 t (with the face). Listener A hears
    // /p/ as /t/ without the face and gets everything with it; listener B answers 3 of 4 and
    // gets 0001 right.
    const fs::path a =
        writeText("a.json", answersFile("A", {{"0001", "t"}, {"0002", "t"}, {"0003", "p"}, {"0004", "t"}}));
    const fs::path b = writeText("b.json", answersFile("B", {{"0001", "p"}, {"0002", "p"}, {"0004", "t"}}));
    labbra::HumanResultsOptions o;
    o.inputs = {a.string(), key.string(), b.string()};  // the key anywhere among the files
    auto report = labbra::scoreHumanResults(o);
    ASSERT_TRUE(report) << report.error().message;
    ASSERT_EQ(report->conditions.size(), 2u);
    const labbra::HumanCondition& audio = report->conditions[0];
    const labbra::HumanCondition& av = report->conditions[1];
    EXPECT_EQ(audio.name, "audio-noise -6 dB");
    EXPECT_EQ(av.name, "audiovisual-noise -6 dB");
    EXPECT_EQ(audio.scores.confusion, (std::vector<std::vector<int>>{{1, 1}, {1, 1}}));
    EXPECT_EQ(av.scores.confusion, (std::vector<std::vector<int>>{{1, 0}, {0, 2}}));
    EXPECT_DOUBLE_EQ(audio.scores.accuracy, 0.5);
    EXPECT_DOUBLE_EQ(av.scores.accuracy, 1.0);
    ASSERT_EQ(report->benefits.size(), 1u);
    EXPECT_EQ(report->benefits[0].snrDb, -6.0);
    EXPECT_DOUBLE_EQ(report->benefits[0].benefit, 1.0);  // (1 - 0.5) / (1 - 0.5)
    ASSERT_EQ(report->listeners.size(), 2u);
    EXPECT_EQ(report->listeners[1].missing, 1);
    ASSERT_EQ(report->warnings.size(), 1u);
    EXPECT_NE(report->warnings[0].find("answered 3 of 4"), std::string::npos) << report->warnings[0];
    // The figures are the pixel reader's, from the same matrix.
    auto direct = labbra::scoreConfusions(av.scores.confusion, {"p", "t"});
    ASSERT_TRUE(direct);
    EXPECT_EQ(direct->groupAccuracy, av.scores.groupAccuracy);
    // Beside the pixel reader's report, whose matrices are scored again the same way.
    const fs::path pixel = writeText("pixel.json", R"({"format": "labbra-lipreading-report", "consonants": ["p", "t"],
        "conditions": {"front": {"description": "front", "confusion": [[3, 1], [0, 4]]}}})");
    o.pixelReportPath = pixel.string();
    report = labbra::scoreHumanResults(o);
    ASSERT_TRUE(report) << report.error().message;
    ASSERT_EQ(report->pixelReader.size(), 1u);
    EXPECT_DOUBLE_EQ(report->pixelReader[0].accuracy, 7.0 / 8.0);
    EXPECT_NE(report->briefReport().find("pixel reader: front"), std::string::npos) << report->briefReport();
    std::vector<std::string> consonants;
    auto ragged = labbra::parseLipreadingConfusions(
        R"({"format": "labbra-lipreading-report", "consonants": ["p", "t"], "conditions": {"front": {"confusion": [[3], [0, 4]]}}})",
        "ragged.json", consonants);
    ASSERT_FALSE(ragged);
    EXPECT_NE(ragged.error().message.find("ragged.json: conditions.front.confusion[0]: expected 2 counts"),
              std::string::npos)
        << ragged.error().message;
    auto written = labbra::writeHumanResults(*report, {(workDir() / "human").string(), ""});
    ASSERT_TRUE(written) << written.error().message;
    const auto json = nlohmann::json::parse(labbra::test::slurp(workDir() / "human" / "report.json"));
    EXPECT_EQ(json["audiovisual_benefit"][0]["benefit"], 1.0);
    EXPECT_EQ(json["pixel_reader"]["front"]["accuracy"], 0.875);
    EXPECT_TRUE(fs::exists(workDir() / "human" / "confusion_audio-noise_-6_dB.csv"));
}

TEST(HumanResults, NamesTheFileAndEntryOfEveryMistake) {
    const fs::path key = writeText("key.json", smallKey());
    auto fails = [&](const std::string& answers, const std::string& expected) {
        const fs::path f = writeText("bad.json", answers);
        labbra::HumanResultsOptions o;
        o.inputs = {key.string(), f.string()};
        auto r = labbra::scoreHumanResults(o);
        ASSERT_FALSE(r) << answers;
        EXPECT_NE(r.error().message.find(expected), std::string::npos) << r.error().message;
    };
    fails(answersFile("A", {{"0001", "t"}, {"0001", "p"}}), "bad.json: answers[1].clip: '0001' is answered twice");
    fails(answersFile("A", {{"0099", "t"}}), "answers[0].clip: '0099' is not a clip of the test");
    fails(answersFile("A", {{"0001", "k"}}), "answers[0].answer: 'k' is not one of the test's consonants");
    fails(answersFile("A", {{"0001", "t"}}, "other"), "bad.json: test: the answers are to test other");
    fails("{\"format\": \"labbra-human-test-answers\", \"version\": 1, \"test\": \"abc123\"}",
          "bad.json: answers: missing");
    fails("{\"format\": \"labbra-human-test-answers\",\n \"version\": 1, \"test\": }", "bad.json:2: invalid JSON");
    fails("{\"format\": \"something else\"}", "bad.json: format: expected");
    // Two keys of different tests; a key alone.
    const fs::path other = writeText("other_key.json", smallKey("zzz"));
    labbra::HumanResultsOptions two;
    two.inputs = {key.string(), other.string()};
    auto r = labbra::scoreHumanResults(two);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("a second key, of another test"), std::string::npos) << r.error().message;
    labbra::HumanResultsOptions alone;
    alone.inputs = {key.string()};
    EXPECT_FALSE(labbra::scoreHumanResults(alone));
    // A key with a consonant outside its list, named by its path.
    auto broken = labbra::parseHumanTestKey(
        std::string(smallKey()).replace(smallKey().find("\"consonant\": \"t\""), 16, "\"consonant\": \"k\""), "k.json");
    ASSERT_FALSE(broken);
    EXPECT_NE(broken.error().message.find("k.json: clips[1].consonant: 'k'"), std::string::npos)
        << broken.error().message;
}
