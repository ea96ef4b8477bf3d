// Checks the engine's FAP and feature point tables against an independent transcription of the
// MPEG-4 tables (tests/data/mpeg4_tables.md).
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "labbra/mpeg4/mpeg4.h"

namespace {

std::vector<std::string> cells(const std::string& line) {
    std::vector<std::string> out;
    std::stringstream ss(line);
    std::string cell;
    std::getline(ss, cell, '|');  // before the first bar
    while (std::getline(ss, cell, '|')) {
        const auto b = cell.find_first_not_of(' '), e = cell.find_last_not_of(' ');
        out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
    }
    if (!out.empty() && out.back().empty()) out.pop_back();
    return out;
}

std::vector<std::string> referenceLines() {
    std::ifstream in(std::string(LABBRA_SOURCE_DIR) + "/tests/data/mpeg4_tables.md");
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    return lines;
}

}  // namespace

TEST(FapTable, MatchesTheMpeg4Reference) {
    int rows = 0;
    for (const std::string& line : referenceLines()) {
        auto c = cells(line);
        if (c.size() != 9 || c[0].empty() || !std::isdigit(static_cast<unsigned char>(c[0][0]))) continue;
        const int number = std::stoi(c[0]);
        const labbra::FapInfo& f = labbra::fapInfo(number);
        SCOPED_TRACE("FAP " + c[0] + " " + c[1]);
        EXPECT_EQ(f.name, c[1]);
        if (number <= 2) {
            EXPECT_EQ(f.unit, labbra::FapUnit::None);
        } else {
            EXPECT_EQ(labbra::toString(f.unit), c[3]);
            EXPECT_EQ(f.bidirectional, c[4] == "B");
            EXPECT_EQ(labbra::toString(f.direction), c[5]);
            // "6.3, 6.4" for tongue_roll: the first one is the table's feature point.
            EXPECT_EQ(f.featurePoint.toString(), c[6].substr(0, c[6].find(',')));
        }
        EXPECT_EQ(f.quantiserStep, std::stoi(c[7]));
        ++rows;
    }
    EXPECT_EQ(rows, labbra::kFapCount);
}

TEST(FapTable, GroupsFollowTheBitstreamMasks) {
    // visage-enc mask_index {0,2,18,30,38,42,47,50,60,64,68}: group g holds FAPs (m[g-1], m[g]].
    const int bounds[] = {0, 2, 18, 30, 38, 42, 47, 50, 60, 64, 68};
    for (int g = 1; g <= 10; ++g)
        for (int n = bounds[g - 1] + 1; n <= bounds[g]; ++n) EXPECT_EQ(labbra::fapInfo(n).group, g) << "FAP " << n;
}

TEST(FapTable, NameLookupAcceptsNumbersNamesAndBifsSpellings) {
    EXPECT_EQ(labbra::findFap("3")->number, 3);
    EXPECT_EQ(labbra::findFap("open_jaw")->number, 3);
    EXPECT_EQ(labbra::findFap("stretch_l_corner")->number, 6);
    EXPECT_EQ(labbra::findFap("lower_b_lip_lm")->number, 10);
    EXPECT_EQ(labbra::findFap("lower_b_lip_rm")->number, 11);
    // The BIFS name of 53 is the standard name of 6: the standard name wins.
    EXPECT_EQ(labbra::findFap("stretch_l_cornerlip")->number, 6);
    EXPECT_EQ(labbra::findFap("stretch_l_cornerlip_o")->number, 53);
    EXPECT_EQ(labbra::findFap("69"), nullptr);
    EXPECT_EQ(labbra::findFap("0"), nullptr);
    EXPECT_EQ(labbra::findFap("open_jaws"), nullptr);
    EXPECT_EQ(labbra::findFap(""), nullptr);
}

TEST(FeaturePoints, MatchTheMpeg4Reference) {
    std::map<std::string, std::string> reference;
    for (const std::string& line : referenceLines()) {
        auto c = cells(line);
        if (c.size() < 2 || c.size() > 4) continue;
        for (size_t k = 0; k + 1 < c.size(); k += 2)
            if (labbra::FeaturePointId::parse(c[k])) reference[c[k]] = c[k + 1];
    }
    ASSERT_EQ(reference.size(), 84u);
    int dense = 0;
    for (const auto& fp : labbra::featurePointTable()) {
        EXPECT_EQ(fp.id.denseIndex(), dense++);
        ASSERT_TRUE(reference.count(fp.id.toString())) << fp.id.toString();
        EXPECT_EQ(fp.meaning, reference[fp.id.toString()]);
    }
    EXPECT_FALSE(labbra::FeaturePointId::parse("2.15"));
    EXPECT_FALSE(labbra::FeaturePointId::parse("7.2"));
    EXPECT_FALSE(labbra::FeaturePointId::parse("12.1"));
    EXPECT_FALSE(labbra::FeaturePointId::parse("2."));
    EXPECT_FALSE(labbra::FeaturePointId::parse("2.1x"));
}

TEST(FapAssignment, ParsesAndRejectsWithClearErrors) {
    labbra::FapFrame frame;
    EXPECT_TRUE(labbra::parseFapAssignment("open_jaw=600", frame).ok());
    EXPECT_EQ(frame[3], 600.f);
    EXPECT_TRUE(labbra::parseFapAssignment("4=-120.5", frame).ok());
    EXPECT_EQ(frame[4], -120.5f);
    auto err = [&](const char* text) {
        auto st = labbra::parseFapAssignment(text, frame);
        EXPECT_FALSE(st.ok()) << text;
        return st.ok() ? std::string() : st.error().message;
    };
    EXPECT_NE(err("nope=1").find("unknown FAP 'nope'"), std::string::npos);
    EXPECT_NE(err("open_jaw=abc").find("not a number"), std::string::npos);
    EXPECT_NE(err("open_jaw=nan").find("finite"), std::string::npos);
    EXPECT_NE(err("open_jaw=inf").find("finite"), std::string::npos);
    EXPECT_NE(err("open_jaw=-3").find("unidirectional"), std::string::npos);
    EXPECT_NE(err("raise_b_midlip=1e9").find("out of range"), std::string::npos);
    EXPECT_NE(err("viseme=3").find("high-level"), std::string::npos);
    EXPECT_NE(err("open_jaw").find("NAME_OR_NUMBER=VALUE"), std::string::npos);
    EXPECT_NE(err("open_jaw=").find("missing value"), std::string::npos);
}
