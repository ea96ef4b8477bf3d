// Alignment readers: Festival segments, MBROLA .pho, HTK labels and Praat TextGrid, and their
// errors with the line.
#include <gtest/gtest.h>

#include <string>

#include "labbra/speech/speech.h"
#include "speech_support.h"

namespace {

using labbra::AlignmentFormat;
using labbra::test::joined;
using labbra::test::phonesOf;

TEST(Alignment, ReadsTheFourFormats) {
    auto segs = labbra::parseAlignment("#\n0.3000 100 #\n0.3936 100 tS\n0.4730 100 a1\n0.5451 100 o\n0.9 100 #\n",
                                       "x.segs", AlignmentFormat::FestivalSegs);
    ASSERT_TRUE(segs) << segs.error().message;
    EXPECT_EQ(joined(phonesOf(*segs)), "tS a1 o");
    EXPECT_DOUBLE_EQ(segs->phones[1].startS, 0.3);
    EXPECT_DOUBLE_EQ(segs->phones[1].endS, 0.3936);

    auto pho = labbra::parseAlignment("; MBROLA\n_ 300\ntS 94 50 120\na1 79\no 72 0 110 100 100\n_ 355\n", "x.pho",
                                      AlignmentFormat::MbrolaPho);
    ASSERT_TRUE(pho) << pho.error().message;
    EXPECT_EQ(joined(phonesOf(*pho)), "tS a1 o");
    EXPECT_NEAR(pho->phones[2].startS, 0.394, 1e-9);
    EXPECT_NEAR(pho->durationS(), 0.9, 1e-9);

    auto htk = labbra::parseAlignment("0 3000000 sil\n3000000 3936000 tS\n3936000 4730000 a1\n4730000 5451000 o\n.\n",
                                      "x.lab", AlignmentFormat::HtkLab);
    ASSERT_TRUE(htk) << htk.error().message;
    EXPECT_EQ(joined(phonesOf(*htk)), "tS a1 o");
    EXPECT_NEAR(htk->phones[1].startS, 0.3, 1e-9);
    auto seconds = labbra::parseAlignment("0.3 0.39 t͡ʃ\n0.39 0.47 ˈa\n0.47 0.55 o\n", "x.lab", AlignmentFormat::HtkLab);
    ASSERT_TRUE(seconds) << seconds.error().message;
    EXPECT_EQ(joined(phonesOf(*seconds)), "tS a1 o");
    EXPECT_EQ(seconds->phones.front().phone, "#");  // the silence before the first label

    const std::string longGrid = R"(File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 0.9
tiers? <exists>
size = 2
item []:
    item [1]:
        class = "IntervalTier"
        name = "words"
        xmin = 0
        xmax = 0.9
        intervals: size = 3
        intervals [1]:
            xmin = 0
            xmax = 0.3
            text = ""
        intervals [2]:
            xmin = 0.3
            xmax = 0.55
            text = "ciao"
        intervals [3]:
            xmin = 0.55
            xmax = 0.9
            text = ""
    item [2]:
        class = "IntervalTier"
        name = "phones"
        xmin = 0
        xmax = 0.9
        intervals: size = 5
        intervals [1]:
            xmin = 0
            xmax = 0.3
            text = ""
        intervals [2]:
            xmin = 0.3
            xmax = 0.39
            text = "tʃ"
        intervals [3]:
            xmin = 0.39
            xmax = 0.47
            text = "ˈa"
        intervals [4]:
            xmin = 0.47
            xmax = 0.55
            text = "o"
        intervals [5]:
            xmin = 0.55
            xmax = 0.9
            text = "sil"
)";
    auto grid = labbra::parseAlignment(longGrid, "x.TextGrid", AlignmentFormat::TextGrid);
    ASSERT_TRUE(grid) << grid.error().message;
    EXPECT_EQ(joined(phonesOf(*grid)), "tS a1 o");
    ASSERT_EQ(grid->words.size(), 1u);
    EXPECT_EQ(grid->words[0].word, "ciao");
    const std::string shortGrid =
        "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n0.9\n<exists>\n1\n\"IntervalTier\"\n"
        "\"phones\"\n0\n0.9\n3\n0\n0.3\n\"\"\n0.3\n0.6\n\"p\"\n0.6\n0.9\n\"a\"\n";
    auto shortParsed = labbra::parseAlignment(shortGrid, "s.TextGrid", AlignmentFormat::TextGrid);
    ASSERT_TRUE(shortParsed) << shortParsed.error().message;
    EXPECT_EQ(joined(phonesOf(*shortParsed)), "p a");
    EXPECT_EQ(labbra::alignmentFormatFromPath("a/b.TextGrid"), AlignmentFormat::TextGrid);
    EXPECT_EQ(labbra::alignmentFormatFromPath("b.segs"), AlignmentFormat::FestivalSegs);
    EXPECT_FALSE(labbra::alignmentFormatFromPath("b.txt"));
}

TEST(Alignment, MalformedFilesNameTheLine) {
    struct Case {
        const char* text;
        AlignmentFormat format;
        const char* expected;
    };
    const Case cases[] = {
        {"0.3 100 #\n", AlignmentFormat::FestivalSegs, "x:1: expected the header line '#'"},
        {"#\n0.3 100 #\n0.2 100 a\n", AlignmentFormat::FestivalSegs, "x:3: the segment ends before it starts"},
        {"#\n0.3 100 #\n0.5 100 x\n", AlignmentFormat::FestivalSegs, "x:3: unknown phone 'x'"},
        {"#\n0.3 100\n", AlignmentFormat::FestivalSegs, "x:2: expected 'END_S 100 PHONE'"},
        {"#\nabc 100 a\n", AlignmentFormat::FestivalSegs, "x:2: end time 'abc' is not a number"},
        {"a 80\np -5\n", AlignmentFormat::MbrolaPho, "x:2: duration '-5'"},
        {"a 80 50\n", AlignmentFormat::MbrolaPho, "x:1: expected 'PHONE DURATION_MS"},
        {"0 100 a\n50 200 p\n", AlignmentFormat::HtkLab, "x:2: the segment starts before the previous one ends"},
        {"0 100\n", AlignmentFormat::HtkLab, "x:1: expected 'START END LABEL'"},
        {"File type = \"ooTextFile\"\nObject class = \"Pitch\"\n", AlignmentFormat::TextGrid, "x:1: not a TextGrid"},
        {"File type = \"ooTextFile\"\nObject class = "
         "\"TextGrid\"\n0\n1\n<exists>\n1\n\"IntervalTier\"\n\"p\"\n0\n1\n2\n0\n0.5\n\"a\"\n",
         AlignmentFormat::TextGrid, "x:14: expected interval xmin"},
        {"File type = \"ooTextFile\"\nObject class = "
         "\"TextGrid\"\n0\n1\n<exists>\n1\n\"IntervalTier\"\n\"p\"\n0\n1\n1\n0\n1\n\"q\"\n",
         AlignmentFormat::TextGrid, "x:14: unknown phone 'q'"},
        {"#\n0.3 100 #\n", AlignmentFormat::FestivalSegs, "x: no phones"},
    };
    for (const Case& c : cases) {
        auto r = labbra::parseAlignment(c.text, "x", c.format);
        ASSERT_FALSE(r) << c.text;
        EXPECT_NE(r.error().message.find(c.expected), std::string::npos)
            << r.error().message << "\n  expected: " << c.expected;
    }
}

}  // namespace
