// Parsers of the face data files: clear errors naming the file, line or field; the fuzz corpus
// and its regressions replayed.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "fuzz/parse_any.h"
#include "labbra/face/face.h"
#include "labbra/face/head.h"
#include "labbra/media/scene.h"
#include "test_support.h"

namespace {

std::string zonesError(const std::string& text) {
    auto r = labbra::parseZoneSet(text, "zones.json", labbra::test::defaultHead().face.description);
    EXPECT_FALSE(r.ok()) << text;
    return r.ok() ? "" : r.error().message;
}

const char* kHeader = R"({"format":"labbra-zones","version":1,"faps":)";

}  // namespace

TEST(ZonesFile, DefaultZonesParseAndCoverAllLowLevelFaps) {
    auto r =
        labbra::parseZoneSet(labbra::proceduralZonesJson(), "zones.json", labbra::test::defaultHead().face.description);
    ASSERT_TRUE(r.ok()) << r.error().message;
    for (int n = 3; n <= 68; ++n) EXPECT_TRUE(r->faps[n - 1].has_value()) << n;
}

TEST(ZonesFile, ErrorsNameTheLineOrTheField) {
    EXPECT_NE(zonesError("{\n\"format\": \"labbra-zones\",\n\"version\": 1,\n\"faps\": {,}\n}").find("zones.json:4"),
              std::string::npos);
    EXPECT_NE(zonesError(std::string(kHeader) + R"({"nope":{"zones":[]}}})").find("faps.nope: unknown FAP"),
              std::string::npos);
    EXPECT_NE(zonesError(std::string(kHeader) +
                         R"({"open_jaw":{"zones":[{"centre":"2.1","radii_mm":[1,1,1],"regions":{"mars":1}}]}}})")
                  .find("faps.open_jaw.zones[0].regions.mars: the face has no region 'mars'"),
              std::string::npos);
    EXPECT_NE(
        zonesError(std::string(kHeader) + R"({"4":{"zones":[{"centre":"2.99","radii_mm":[1,1,1],"regions":{}}]}}})")
            .find("zones[0].centre"),
        std::string::npos);
    EXPECT_NE(
        zonesError(std::string(kHeader) + R"({"4":{"zones":[{"centre":"2.2","radii_mm":[1,-1,1],"regions":{}}]}}})")
            .find("radii_mm[1]"),
        std::string::npos);
    EXPECT_NE(zonesError(std::string(kHeader) +
                         R"({"4":{"zones":[{"centre":"2.2","radii_mm":[1,1,1],"regions":{},"colour":3}]}}})")
                  .find("zones[0].colour: unknown field"),
              std::string::npos);
    EXPECT_NE(
        zonesError(
            std::string(kHeader) +
            R"({"6":{"motion":"rotate","pivot":"eyeball_l","zones":[{"centre":"2.4","radii_mm":[1,1,1],"regions":{}}]}}})")
            .find("cannot be a rotation"),
        std::string::npos);
    EXPECT_NE(
        zonesError(
            std::string(kHeader) +
            R"({"3":{"motion":"rotate","pivot":"elbow","zones":[{"centre":"2.1","radii_mm":[1,1,1],"regions":{}}]}}})")
            .find("pivot: 'elbow'"),
        std::string::npos);
    EXPECT_NE(zonesError(std::string(kHeader) + R"({"4":{"zones":[]}}})").find("non-empty"), std::string::npos);
    EXPECT_NE(
        zonesError(std::string(kHeader) +
                   R"({"4":{"zones":[{"centre":"2.2","radii_mm":[1,1,1],"regions":{"tongue":1},"rigid":["lips"]}]}}})")
            .find("rigid[0]"),
        std::string::npos);
    EXPECT_NE(zonesError(R"({"format":"labbra-zones","version":2,"faps":{}})").find("version"), std::string::npos);
    EXPECT_NE(zonesError(R"([1,2,3])").find("expected an object"), std::string::npos);
    // Regression (fuzzer): a number beyond double range threw out of the parser.
    EXPECT_NE(zonesError("77777777E7776").find("number overflow"), std::string::npos);
}

TEST(FaceDescriptionFile, RoundTripsAndRejectsInconsistentData) {
    const auto& face = labbra::test::defaultHead().face;
    const std::string text = labbra::writeFaceDescription(face.description);
    auto back = labbra::parseFaceDescription(text, "regions.json", face.mesh.vertexCount());
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_EQ(back->vertexRegion, face.description.vertexRegion);
    EXPECT_EQ(back->featurePointVertex, face.description.featurePointVertex);
    auto wrongCount = labbra::parseFaceDescription(text, "regions.json", face.mesh.vertexCount() + 1);
    ASSERT_FALSE(wrongCount.ok());
    EXPECT_NE(wrongCount.error().message.find("vertex_count"), std::string::npos);
    auto badFp = labbra::parseFaceDescription(
        R"({"format":"labbra-face-description","version":1,"vertex_count":2,"regions":["a"],"vertex_regions_rle":[[0,2]],"feature_points":{"2.1":7}})",
        "regions.json", 2);
    ASSERT_FALSE(badFp.ok());
    EXPECT_NE(badFp.error().message.find("feature_points.2.1"), std::string::npos);
    auto badRegion = labbra::parseFaceDescription(
        R"({"format":"labbra-face-description","version":1,"vertex_count":2,"regions":["a"],"vertex_regions_rle":[[1,2]],"feature_points":{}})",
        "regions.json", 2);
    ASSERT_FALSE(badRegion.ok());
    EXPECT_NE(badRegion.error().message.find("vertex_regions_rle[0][0]"), std::string::npos);
}

TEST(FuzzCorpus, EveryCorpusAndRegressionInputParsesWithoutCrashing) {
    // The fuzzer's own dispatch (tests/fuzz/parse_any.h) over every seed and regression input.
    size_t files = 0;
    for (const auto& entry :
         std::filesystem::directory_iterator(std::string(LABBRA_SOURCE_DIR) + "/tests/fuzz/corpus")) {
        std::ifstream in(entry.path(), std::ios::binary);
        std::stringstream ss;
        ss << in.rdbuf();
        const std::string bytes = ss.str();
        labbra::fuzz::parseAny(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
        ++files;
    }
    EXPECT_GE(files, 15u);
}
