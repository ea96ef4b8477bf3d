// MPEG-4 .fap streams: written and read back, the docs/reference/mpeg4.md example, and errors with the line.
// The variants of other writers, played on the default head, are in interop_test.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "labbra/mpeg4/fap_stream.h"

namespace {

TEST(FapStream, WritesAndReadsBackTheSameFramesAndReadsOtherWriters) {
    std::vector<labbra::FapFrame> frames(5);
    for (int i = 0; i < 5; ++i) {
        frames[size_t(i)][3] = 100.4f * float(i);
        frames[size_t(i)][19] = i == 2 ? 1024.f : 0.f;
        frames[size_t(i)][48] = -350.6f;
    }
    const auto stream = labbra::makeFapStream(frames, 25, "test clip");
    const std::string text = labbra::writeFapStream(stream);
    auto back = labbra::parseFapStream(text, "t.fap");
    ASSERT_TRUE(back) << back.error().message;
    ASSERT_EQ(back->frames.size(), 5u);
    EXPECT_EQ(back->fps, 25);
    for (int i = 0; i < 5; ++i) {
        EXPECT_EQ(back->frames[size_t(i)].number, i);
        for (int n = 3; n <= 68; ++n)
            EXPECT_EQ(back->frames[size_t(i)].values[n], std::round(frames[size_t(i)][n])) << n;
    }
    EXPECT_EQ(back->frames[0].mask.count(), 3u);
    // The docs/reference/mpeg4.md example: FAP 1 with 4 tokens, CRLF, a changing mask; Greta's 69-token mask.
    std::string example = "# example\r\n2.1 example_pa 25 2\r\n1 0 1 1 1";
    for (int i = 0; i < 63; ++i) example += " 0";
    example += "\r\n0 1 10 63 0 0 0 0\r\n0 0 1 1 1";
    for (int i = 0; i < 64; ++i) example += " 0";
    example += " \r\n1 150 -40 -60 \r\n";
    auto ex = labbra::parseFapStream(example, "ex.fap");
    ASSERT_TRUE(ex) << ex.error().message;
    EXPECT_EQ(ex->frames[0].viseme[1], 10);
    EXPECT_EQ(ex->frames[1].values[3], 150.f);
    EXPECT_EQ(ex->frames[1].values[5], -60.f);
    struct Case {
        std::string text;
        const char* expected;
    };
    std::string goodMask = "0 0 1";
    for (int i = 0; i < 65; ++i) goodMask += " 0";
    const Case cases[] = {
        {"2.1 x 25\n", "bad.fap:1: expected the header"},
        {"2.1 x 25 2\n" + goodMask + "\n0 5\n", "bad.fap:1: the header says 2 frames, the file has 1"},
        {"2.1 x 25 1\n0 0 1\n0 5\n", "bad.fap:2: a mask line needs 68 flags"},
        {"2.1 x 25 1\n" + goodMask + "\n0 5 6\n", "bad.fap:3: expected 2 values"},
        {"2.1 x 25 1\n" + goodMask + "\n0 abc\n", "bad.fap:3: open_jaw (FAP 3) value 'abc'"},
        {"2.1 x 25 1\n" + goodMask + "\n", "a mask line without its value line"},
        {"", "empty FAP file"},
    };
    for (const Case& c : cases) {
        auto r = labbra::parseFapStream(c.text, "bad.fap");
        ASSERT_FALSE(r) << c.text;
        EXPECT_NE(r.error().message.find(c.expected), std::string::npos)
            << r.error().message << "\n  expected: " << c.expected;
    }
}

}  // namespace
