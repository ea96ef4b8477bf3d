// The expression match (docs/expressions.md): FAPs fitted to the scanned head's expression shapes.
// CI fits three shapes (one under the sanitizers); benchmarks/expressions.sh runs them all and
// commits the table. The bounds below are what the rig reaches now: a change to the zones, the
// weights or the deformer that takes it further from the scans fails here.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "labbra/fitting/expressions.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/files.h"

namespace {

namespace fit = labbra::fit;

std::string outputDirectory(const std::string& name) {
    const std::string dir = std::string(LABBRA_BINARY_DIR) + "/test-output/" + name;
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir;
}

const fit::ExpressionReport& ciReport() {
    static const fit::ExpressionReport report = [] {
        fit::ExpressionFitOptions options;
#ifdef LABBRA_SANITIZED
        options.shapes = {"mouthSmile_L"};
#else
        options.shapes = {"jawOpen", "mouthSmile_L", "eyeBlink_R"};
#endif
        options.threads = 2;
        auto r = fit::evaluateExpressions(options);
        if (!r) {
            ADD_FAILURE() << r.error().message;
            std::abort();
        }
        return std::move(r.value());
    }();
    return report;
}

const fit::ExpressionFitResult* find(const fit::ExpressionReport& report, const std::string& shape) {
    for (const auto& s : report.shapes)
        if (s.shape == shape) return &s;
    return nullptr;
}

}  // namespace

TEST(Expressions, TheCommittedLipRegionIsItsRulesOutput) {
    // fitting/data/ict_lip_region.json is written by --write-lip-region; the rule and the file
    // may not drift apart (a change to the head or the rig that moves it must rewrite it).
    auto derived = fit::deriveLipRegion();
    ASSERT_TRUE(derived) << derived.error().message;
    auto text = labbra::readFile(std::string(LABBRA_SOURCE_DIR) + "/fitting/data/ict_lip_region.json");
    ASSERT_TRUE(text) << text.error().message;
    auto committed = fit::parseLipRegion(*text, "ict_lip_region.json", 26719);
    ASSERT_TRUE(committed) << committed.error().message;
    EXPECT_EQ(*committed, *derived);
    // The lips and the skin about them, not the face: between the two sizes a 15 mm band can have.
    EXPECT_GT(derived->size(), 1000u);
    EXPECT_LT(derived->size(), 4000u);
}

TEST(Expressions, LipRegionFilesParseOrNameTheirMistake) {
    auto ok = fit::parseLipRegion(R"({"format": "labbra-vertex-set", "vertices": [1, 5, 9]})", "r.json", 10);
    ASSERT_TRUE(ok) << ok.error().message;
    EXPECT_EQ(*ok, (std::vector<uint32_t>{1, 5, 9}));
    struct Bad {
        const char* text;
        const char* says;
    };
    for (const Bad& bad :
         {Bad{"[1, 2]", "r.json: not a JSON object"}, Bad{R"({"format": "x", "vertices": [1]})", "r.json: format"},
          Bad{R"({"format": [0, 3], "vertices": [1]})", "r.json: format"},  // found by the fuzzer
          Bad{R"({"format": "labbra-vertex-set"})", "r.json: vertices"},
          Bad{R"({"format": "labbra-vertex-set", "vertices": [1, 10]})", "r.json: vertices[1]"},
          Bad{R"({"format": "labbra-vertex-set", "vertices": [3, 2]})", "vertices[1]: not ascending"},
          Bad{R"({"format": "labbra-vertex-set", "vertices": [-1]})", "r.json: vertices[0]"},
          Bad{R"({"format": "labbra-vertex-set", "vertices": [1.5]})", "r.json: vertices[0]"}}) {
        auto r = fit::parseLipRegion(bad.text, "r.json", 10);
        ASSERT_FALSE(r) << bad.text;
        EXPECT_NE(r.error().message.find(bad.says), std::string::npos) << r.error().message;
    }
}

TEST(Expressions, RefusalsNameTheShape) {
    fit::ExpressionFitOptions options;
    options.shapes = {"mouthClose"};
    auto alone = fit::evaluateExpressions(options);
    ASSERT_FALSE(alone);
    EXPECT_NE(alone.error().message.find("jawOpen+mouthClose"), std::string::npos) << alone.error().message;
    options.shapes = {"jawOpen+mouthSmirk"};
    auto unknown = fit::evaluateExpressions(options);
    ASSERT_FALSE(unknown);
    EXPECT_NE(unknown.error().message.find("'mouthSmirk'"), std::string::npos) << unknown.error().message;
    options.shapes = {"jawOpen"};
    options.lipRegionPath = "/nonexistent/region.json";
    auto missing = fit::evaluateExpressions(options);
    ASSERT_FALSE(missing);
    EXPECT_NE(missing.error().message.find("/nonexistent/region.json"), std::string::npos);
}

TEST(Expressions, FitsComeCloserToTheScanThanTheNeutralFaceWithinTheirBounds) {
    const auto& report = ciReport();
    EXPECT_EQ(report.lipRegionVertices, 2045u);
    for (const auto& s : report.shapes) {
        SCOPED_TRACE(s.shape);
        ASSERT_EQ(s.faps.size(), s.bounds.size());
        for (size_t j = 0; j < s.faps.size(); ++j) {
            EXPECT_GE(s.faps[j], s.bounds[j].lower);
            EXPECT_LE(s.faps[j], s.bounds[j].upper);
        }
        // Doing nothing leaves the scan's own displacement as the error: the fit must beat it.
        EXPECT_LT(s.faceRmsMm, 0.8f * s.scanFaceRmsMm);
        EXPECT_GE(s.lipMaxMm, s.lipRmsMm);
        EXPECT_GE(s.faceMaxMm, s.faceRmsMm);
    }
    const auto* smile = find(report, "mouthSmile_L");
    ASSERT_NE(smile, nullptr);
    EXPECT_FALSE(smile->heldOut);
    EXPECT_LT(smile->lipRmsMm, 0.8f * smile->scanLipRmsMm);
    // Where the rig stands (docs/expressions.md): not to be lost.
    EXPECT_LT(smile->lipRmsMm, 4.3f);
#ifndef LABBRA_SANITIZED
    const auto* jaw = find(report, "jawOpen");
    ASSERT_NE(jaw, nullptr);
    // The jaw's weights measured from jawOpen (shareOfMeasuredRotation): 2.09 mm, from 7.08 with
    // the template's zone.
    EXPECT_LT(jaw->lipRmsMm, 2.3f);
    const auto* blink = find(report, "eyeBlink_R");
    ASSERT_NE(blink, nullptr);
    EXPECT_TRUE(blink->heldOut);
    // The lids close: most of what the scan does, the lid FAPs do.
    EXPECT_LT(blink->faceRmsMm, 0.7f);
    float lid = 0.f;
    for (size_t j = 0; j < blink->bounds.size(); ++j)
        if (blink->bounds[j].fap == 20) lid = blink->faps[j];  // close_t_r_eyelid
    EXPECT_GT(lid, 500.f);
#endif
}

#ifndef LABBRA_SANITIZED
TEST(Expressions, TheFitIsTheSameOnAnyNumberOfThreads) {
    fit::ExpressionFitOptions options;
    options.shapes = {"mouthSmile_L"};
    options.threads = 1;
    auto one = fit::evaluateExpressions(options);
    ASSERT_TRUE(one) << one.error().message;
    const auto* two = find(ciReport(), "mouthSmile_L");
    ASSERT_NE(two, nullptr);
    EXPECT_EQ(one->shapes[0].faps, two->faps);
    EXPECT_EQ(one->shapes[0].lipRmsMm, two->lipRmsMm);
}
#endif

TEST(Expressions, TheReportAndFiguresAreWritten) {
    const std::string dir = outputDirectory("expressions");
    fit::ExpressionFitOptions options;
    options.shapes = {"mouthSmile_L"};
    fit::ExpressionReport report = ciReport();
    report.shapes.erase(std::remove_if(report.shapes.begin(), report.shapes.end(),
                                       [](const auto& s) { return s.shape != "mouthSmile_L"; }),
                        report.shapes.end());
    fit::ExpressionOutputs outputs;
    outputs.directory = dir;
    outputs.figureSize = 96;
    outputs.validation = true;  // fails on any validation message
    auto written = fit::writeExpressionReport(report, options, outputs);
    ASSERT_TRUE(written) << written.error().message;
    EXPECT_EQ(written->size(), 2u);
    EXPECT_TRUE(std::filesystem::exists(dir + "/mouthSmile_L.png"));
    auto text = labbra::readFile(dir + "/report.json");
    ASSERT_TRUE(text);
    const auto json = nlohmann::json::parse(*text);
    const auto& s = json.at("shapes").at("mouthSmile_L");
    for (const char* key : {"lip_rms_mm", "lip_max_mm", "face_rms_mm", "face_max_mm"})
        EXPECT_TRUE(s.at(key).is_number()) << key;
    EXPECT_FALSE(s.at("held_out").get<bool>());
    EXPECT_TRUE(s.at("faps").contains("stretch_l_cornerlip"));
    EXPECT_EQ(s.at("faps").size(), s.at("fap_bounds").size());
    EXPECT_NEAR(s.at("lip_rms_mm").get<double>(), report.shapes[0].lipRmsMm, 1e-3);
    EXPECT_FALSE(s.contains("target_met") && s.at("target_met").get<bool>() != (report.shapes[0].lipRmsMm <= 1.f));
}
