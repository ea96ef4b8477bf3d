// Italian speech: the phone set, alignment readers, text for Festival, WAV, the FAP stream,
// Festival itself, and the coarticulation guarantees on many utterances (issue 5).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include <sys/resource.h>

#include "labbra/apps/speak.h"
#include "labbra/face/deform.h"
#include "labbra/face/head.h"
#include "labbra/mpeg4/fap_stream.h"
#include "labbra/speech/coarticulation.h"
#include "labbra/speech/festival.h"
#include "labbra/speech/speech.h"

using labbra::Vec3;
namespace {

using labbra::Alignment;
using labbra::AlignmentFormat;
using labbra::Articulator;
using labbra::ArticulatoryTrajectory;
using labbra::CoarticulationModel;
using labbra::LipPlace;

labbra::Festival& festival() {
    static std::unique_ptr<labbra::Festival> f = [] {
        auto started = labbra::Festival::start({});
        if (!started) {
            ADD_FAILURE() << started.error().message;
            std::abort();
        }
        return std::move(started.value());
    }();
    return *f;
}

const std::vector<labbra::PhoneTarget>& table() {
    static const auto t = labbra::italianTargets().value();
    return t;
}
const labbra::LipModel& model() {
    static const auto m = [] {
        auto r = labbra::italianLipModel();
        if (!r) {
            ADD_FAILURE() << r.error().message;
            std::abort();
        }
        return r.value();
    }();
    return m;
}

std::vector<std::string> phonesOf(const Alignment& a) {
    std::vector<std::string> out;
    for (const auto& p : a.phones)
        if (p.phone != "#") out.push_back(p.phone);
    return out;
}
std::string joined(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& p : v) s += (s.empty() ? "" : " ") + p;
    return s;
}

// ---------------------------------------------------------------- phones and alignments

TEST(Phones, EveryFestivalPhoneAndItsSampaAndIpaSpellings) {
    EXPECT_EQ(labbra::italianPhones().size(), 41u);
    for (const labbra::PhoneInfo& p : labbra::italianPhones()) {
        auto c = labbra::canonicalPhone(p.festival);
        ASSERT_TRUE(c) << p.festival;
        EXPECT_EQ(c->info, &p);
        if (p.phoneClass != labbra::PhoneClass::Pause) {
            EXPECT_NE(labbra::findTarget(table(), p.target), nullptr)
                << p.festival << " has no target row " << p.target;
        }
    }
    auto name = [](const char* n) {
        auto c = labbra::canonicalPhone(n);
        return c ? std::string(c->info->festival) : std::string("?");
    };
    EXPECT_EQ(name("ɛ"), "E");
    EXPECT_EQ(name("ˈɛ"), "E1");
    EXPECT_EQ(name("\"E"), "E1");
    EXPECT_EQ(name("ˈa"), "a1");
    EXPECT_EQ(name("t͡ʃ"), "tS");
    EXPECT_EQ(name("tʃ"), "tS");
    EXPECT_EQ(name("t_S"), "tS");
    EXPECT_EQ(name("dʒ"), "dZ");
    EXPECT_EQ(name("ɲ"), "J");
    EXPECT_EQ(name("ʎ"), "L");
    EXPECT_EQ(name("ŋ"), "ng");
    EXPECT_EQ(name("ɱ"), "nf");
    EXPECT_EQ(name("ɡ"), "g");
    EXPECT_EQ(name("ɾ"), "r");
    for (const char* pause : {"#", "_", "sil", "sp", "pau", "<p:>", ""}) EXPECT_EQ(name(pause), "#") << pause;
    auto longP = labbra::canonicalPhone("pː");
    ASSERT_TRUE(longP);
    EXPECT_TRUE(longP->long_);
    EXPECT_EQ(longP->info->festival, "p");
    for (const char* bad : {"x", "θ", "ˈp", "aa", "1"}) EXPECT_FALSE(labbra::canonicalPhone(bad)) << bad;
}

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

// ---------------------------------------------------------------- text, WAV, FAP stream

TEST(FestivalText, KeepsAccentsReplacesTypographyAndRefusesTheUnsayable) {
    auto t = labbra::toFestivalText("Perché il caffè è \u201Cbuono\u201D \u2014 l\u2019acqua\u2026 PIÙ!", "t");
    ASSERT_TRUE(t) << t.error().message;
    EXPECT_EQ(t->latin1, "Perch\xE9 il caff\xE8 \xE8 \"buono\" - l'acqua... PI\xD9!");
    EXPECT_EQ(t->warnings.size(), 5u);
    EXPECT_NE(t->warnings[0].find("t:1:19: '“' (U+201C) replaced with '\"'"), std::string::npos) << t->warnings[0];
    // Guillemets abort Festival: replaced, with a warning.
    auto g = labbra::toFestivalText("\u00ABCiao\u00BB", "t");
    ASSERT_TRUE(g);
    EXPECT_EQ(g->latin1, "\"Ciao\"");
    EXPECT_EQ(g->warnings.size(), 2u);
    auto emoji = labbra::toFestivalText("Ciao\nbella \xF0\x9F\x98\x80", "msg.txt");
    ASSERT_FALSE(emoji);
    EXPECT_NE(emoji.error().message.find("msg.txt:2:7: '\xF0\x9F\x98\x80' (U+1F600) cannot be spoken"),
              std::string::npos)
        << emoji.error().message;
    auto cyrillic = labbra::toFestivalText("да", "t");
    ASSERT_FALSE(cyrillic);
    EXPECT_NE(cyrillic.error().message.find("U+0434"), std::string::npos);
    for (const char* empty : {"", "   \n\t ", "...!?"}) {
        auto e = labbra::toFestivalText(empty, "t");
        ASSERT_FALSE(e) << empty;
        EXPECT_NE(e.error().message.find("empty"), std::string::npos) << e.error().message;
    }
    auto invalid = labbra::toFestivalText("ca\xC3", "t");
    ASSERT_FALSE(invalid);
    EXPECT_NE(invalid.error().message.find("invalid UTF-8"), std::string::npos);
    EXPECT_EQ(labbra::latin1ToUtf8("perch\xE9"), "perché");
}

TEST(FestivalText, SplitsLongTextIntoUtterances) {
    auto u = labbra::splitUtterances("Ciao. Come stai? Bene!\n\nNuovo paragrafo senza punto\nfine; ultima", 300);
    ASSERT_EQ(u.size(), 5u);
    EXPECT_EQ(u[0], "Ciao.");
    EXPECT_EQ(u[3], "Nuovo paragrafo senza punto fine;");
    EXPECT_EQ(u[4], "ultima");
    std::string longSentence;
    for (int i = 0; i < 60; ++i) longSentence += "parola, ";
    longSentence += "fine.";
    auto parts = labbra::splitUtterances(longSentence, 100);
    EXPECT_GT(parts.size(), 4u);
    size_t words = 0;
    for (const auto& p : parts) {
        EXPECT_LE(p.size(), 100u);
        std::istringstream in(p);
        std::string w;
        while (in >> w) ++words;
    }
    EXPECT_EQ(words, 61u);  // nothing dropped
}

TEST(Wav, RoundTripsAndRejectsWhatItCannotRead) {
    labbra::Audio a;
    a.sampleRate = 16000;
    for (int i = 0; i < 1000; ++i) a.samples.push_back(static_cast<int16_t>(i * 37 - 16000));
    auto back = labbra::parseWav(labbra::wavBytes(a), "a.wav");
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->samples, a.samples);
    EXPECT_EQ(back->sampleRate, 16000);
    EXPECT_NEAR(back->durationS(), 1000.0 / 16000.0, 1e-12);
    EXPECT_NE(labbra::parseWav("not a wav", "b.wav").error().message.find("b.wav: not a RIFF/WAVE file"),
              std::string::npos);
    std::string eightBit = labbra::wavBytes(a);
    eightBit[34] = 8;  // bits per sample
    EXPECT_NE(labbra::parseWav(eightBit, "c.wav").error().message.find("only 16-bit PCM"), std::string::npos);
}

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
    // The mpeg4.md example: FAP 1 with 4 tokens, CRLF, a changing mask; Greta's 69-token mask.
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

// ---------------------------------------------------------------- coarticulation guarantees

// Checks the guarantees of coarticulation.h on one utterance; returns a description of the
// first violation, or "".
std::string violations(const ArticulatoryTrajectory& tr, double fps, double phase) {
    const auto& gs = tr.gestures();
    const double end = tr.durationS();
    std::vector<double> times;
    for (double t = phase; t < end; t += 1.0 / fps) times.push_back(t);
    char buf[256];
    for (const labbra::Gesture& g : gs) {
        const double window = 0.5 / fps;
        if (g.phone->lipPlace == LipPlace::Bilabial) {
            bool closed = false;
            for (double t : times)
                if (t >= g.startS - window && t <= g.endS + window && tr.evaluate(t)[Articulator::LH] <= 0.f)
                    closed = true;
            if (!closed) {
                std::snprintf(buf, sizeof buf, "/%s/ at %.3f-%.3f never closes at %.0f fps (phase %.3f)",
                              g.label.c_str(), g.startS, g.endS, fps, phase);
                return buf;
            }
        }
        if (g.phone->lipPlace == LipPlace::Labiodental) {
            bool contact = false;
            for (double t : times) {
                if (t < g.startS - window || t > g.endS + window) continue;
                const auto s = tr.evaluate(t);
                // The lower lip up under the upper teeth: hardly open, and drawn back.
                if (s[Articulator::LL] <= 1.0f && s[Articulator::LP] <= -1.5f) contact = true;
            }
            if (!contact) {
                std::snprintf(buf, sizeof buf, "/%s/ at %.3f-%.3f never reaches the teeth", g.label.c_str(), g.startS,
                              g.endS);
                return buf;
            }
        }
        if (g.phone->phoneClass == labbra::PhoneClass::Consonant) {
            const double f = (g.targetS - g.startS) / (g.endS - g.startS);
            if (f < 0.2 - 1e-9 || f > 0.45 + 1e-9) {
                std::snprintf(buf, sizeof buf, "/%s/ target at %.0f %% of its segment", g.label.c_str(), 100 * f);
                return buf;
            }
        }
    }
    // Speeds, sampled at 1 kHz: bounded everywhere, pauses included (no jumps).
    labbra::ArticulatoryState previous = tr.evaluate(0.0);
    for (double t = 0.001; t < end; t += 0.001) {
        const auto s = tr.evaluate(t);
        for (Articulator a : labbra::kArticulators) {
            if (a == Articulator::JAW) continue;
            const double speed = std::fabs(s[a] - previous[a]) / 0.001;
            if (speed > 1.03 * labbra::kMaxSpeedMmPerS[size_t(a)]) {
                std::snprintf(buf, sizeof buf, "%s moves at %.0f mm/s at %.3f s (bound %.0f)",
                              std::string(toString(a)).c_str(), speed, t, double(labbra::kMaxSpeedMmPerS[size_t(a)]));
                return buf;
            }
        }
        previous = s;
    }
    return "";
}

// Random Italian-like utterances with Festival's duration ranges (italian.md section 7):
// syllables CV, CCV, CVC with geminates, homorganic clusters, and pauses.
// Phones back to back from their durations (s).
Alignment consecutivePhones(const std::vector<std::pair<const char*, double>>& phones) {
    Alignment a;
    double t = 0;
    for (auto [p, d] : phones) {
        a.phones.push_back({p, t, t + d});
        t += d;
    }
    return a;
}

Alignment randomUtterance(std::mt19937& rng) {
    std::vector<std::string> consonants, vowels;
    for (const auto& p : labbra::italianPhones()) {
        if (p.phoneClass == labbra::PhoneClass::Consonant && p.festival != "ng" && p.festival != "nf" &&
            p.festival != "Z")
            consonants.emplace_back(p.festival);
        if (p.phoneClass == labbra::PhoneClass::Vowel) vowels.emplace_back(p.festival);
    }
    auto pick = [&](const std::vector<std::string>& v) { return v[rng() % v.size()]; };
    auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * double(rng() % 10000) / 10000.0; };
    Alignment a;
    double t = 0;
    auto add = [&](const std::string& p, double d) {
        a.phones.push_back({p, t, t + d});
        t += d;
    };
    add("#", uniform(0.2, 0.4));
    const int syllables = 6 + int(rng() % 14);
    for (int s = 0; s < syllables; ++s) {
        const int shape = int(rng() % 6);
        const std::string c = pick(consonants);
        if (shape == 0) {  // geminate
            add(c, uniform(0.033, 0.09));
            add(c, uniform(0.033, 0.09));
        } else if (shape == 1) {  // homorganic nasal + stop/fricative
            const bool labio = rng() % 2;
            add(labio ? "nf" : "m", uniform(0.033, 0.07));
            add(labio ? "f" : (rng() % 2 ? "p" : "b"), uniform(0.04, 0.1));
        } else if (shape == 2) {
            add("s", uniform(0.04, 0.1));
            add(c, uniform(0.033, 0.1));
        } else {
            add(c, uniform(0.033, 0.126));
        }
        add(pick(vowels), uniform(0.039, 0.144));
        if (rng() % 9 == 0) add("#", uniform(0.1, 0.4));
    }
    add("#", uniform(0.3, 0.4));
    return a;
}

TEST(Coarticulation, GuaranteesHoldOnManyUtterancesForBothModels) {
    std::mt19937 rng(2001);
    int checked = 0;
    for (int u = 0; u < 120; ++u) {
        const Alignment a = randomUtterance(rng);
        for (CoarticulationModel m : {CoarticulationModel::Rbf, CoarticulationModel::CohenMassaro}) {
            labbra::CoarticulationOptions o;
            o.model = m;
            auto tr = labbra::coarticulate(a, table(), model(), o);
            ASSERT_TRUE(tr) << tr.error().message;
            for (double phase : {0.0, 0.013, 0.027}) {
                const std::string v = violations(*tr, 25.0, phase);
                ASSERT_EQ(v, "") << "utterance " << u << (m == CoarticulationModel::Rbf ? " (rbf)" : " (cohen-massaro)")
                                 << ": " << [&] {
                                        std::string s;
                                        for (auto& p : a.phones) s += p.phone + " ";
                                        return s;
                                    }();
            }
            ++checked;
        }
    }
    EXPECT_EQ(checked, 240);
}

TEST(Coarticulation, GeminatesAreOneGestureAndRoundingAnticipates) {
    const Alignment a = consecutivePhones({{"#", 0.3},
                                           {"a1", 0.1},
                                           {"p", 0.07},
                                           {"p", 0.07},
                                           {"a", 0.08},
                                           {"s", 0.07},
                                           {"t", 0.06},
                                           {"u1", 0.1},
                                           {"#", 0.3}});
    auto tr = labbra::coarticulate(a, table(), model());
    ASSERT_TRUE(tr) << tr.error().message;
    std::vector<std::string> labels;
    for (const auto& g : tr->gestures()) labels.push_back(g.label);
    EXPECT_EQ(joined(labels), "# a1 p p a s t u1 #");
    // /s t/ leave the lips to /u/: the protrusion is already on its way at the /s/.
    const auto& gs = tr->gestures();
    const double sTime = gs[4].targetS, aTime = gs[3].targetS, uTime = gs[6].targetS;
    const float upA = tr->evaluate(aTime)[Articulator::UP], upS = tr->evaluate(sTime)[Articulator::UP],
                upU = tr->evaluate(uTime)[Articulator::UP];
    EXPECT_GT(upU - upA, 1.0f);
    EXPECT_GT(upS - upA, 0.25f * (upU - upA)) << "no anticipation of rounding across /s t/";
    // Evaluation is a pure function of time.
    for (double q : {0.1, 0.45, 0.61, 0.8})
        for (Articulator x : labbra::kArticulators) EXPECT_EQ(tr->evaluate(q)[x], tr->evaluate(q)[x]);
    EXPECT_EQ(tr->phoneAt(0.35), "a1");
    EXPECT_EQ(tr->phoneAt(10.0), "#");
}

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

// ---------------------------------------------------------------- Festival

TEST(Festival, SynthesisesItalianWithPhoneTimesOnTheAudioClock) {
    auto s = festival().say("La pappa col pomodoro.");
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_EQ(joined(phonesOf(s->alignment)), "l a1 p a1 p p a k o1 l p o m o d O1 r o");
    EXPECT_EQ(s->audio.sampleRate, 16000);
    EXPECT_NEAR(s->alignment.durationS(), s->audio.durationS(), 1e-9);
    ASSERT_EQ(s->alignment.words.size(), 4u);
    EXPECT_EQ(s->alignment.words[1].word, "pappa");
    for (size_t i = 1; i < s->alignment.phones.size(); ++i)
        EXPECT_NEAR(s->alignment.phones[i].startS, s->alignment.phones[i - 1].endS, 1e-6);
    // Audio is there (not silence).
    int loud = 0;
    for (int16_t v : s->audio.samples) loud += std::abs(v) > 2000;
    EXPECT_GT(loud, 1000);
}

TEST(Festival, AccentsApostrophesNumbersPunctuationAndUpperCase) {
    struct Case {
        const char* text;
        const char* phones;
    };
    const Case cases[] = {
        {"caffè", "k a f f E1"},   // the Latin-1 grave keeps the open vowel
        {"perché", "p e r k e1"},  // the acute the closed one
        {"però", "p e r O1"},       {"città", "tS i t t a1"}, {"l'acqua", "l a1 k k w a"},
        {"23", "v e n t i t r E1"}, {"ROMA", "r o1 m a"},     {"Ciao, come stai?", "tS a1 o k o1 m e s t a1 i"},
    };
    for (const Case& c : cases) {
        auto s = festival().say(c.text);
        ASSERT_TRUE(s) << c.text << ": " << s.error().message;
        EXPECT_EQ(joined(phonesOf(s->alignment)), c.phones) << c.text;
    }
    // The comma makes a pause inside the utterance.
    auto comma = festival().say("Ciao, come stai?");
    int pauses = 0;
    for (const auto& p : comma->alignment.phones) pauses += p.phone == "#";
    EXPECT_GE(pauses, 3);
    // Typography is replaced with a warning, never dropped silently.
    auto quoted = festival().say("\u00ABCiao\u00BB");
    ASSERT_TRUE(quoted) << quoted.error().message;
    EXPECT_EQ(quoted->warnings.size(), 2u);
    EXPECT_EQ(joined(phonesOf(quoted->alignment)), "tS a1 o");
    // Empty text and characters outside Latin-1 are errors that say why.
    auto empty = festival().say("  ", "input.txt");
    ASSERT_FALSE(empty);
    EXPECT_NE(empty.error().message.find("input.txt: the text is empty"), std::string::npos) << empty.error().message;
    auto greek = festival().say("Ciao \u03B1", "input.txt");
    ASSERT_FALSE(greek);
    EXPECT_NE(greek.error().message.find("input.txt:1:6: '\u03B1' (U+03B1) cannot be spoken"), std::string::npos)
        << greek.error().message;
    // The same process keeps serving after an error.
    EXPECT_TRUE(festival().say("ancora"));
}

TEST(Festival, TheFemaleVoiceGivesTheSamePhones) {
    labbra::FestivalOptions o;
    o.voice = "lp";
    auto lp = labbra::Festival::start(o);
    ASSERT_TRUE(lp) << lp.error().message;
    auto a = (*lp)->say("Buongiorno a tutti");
    auto b = festival().say("Buongiorno a tutti");
    ASSERT_TRUE(a && b);
    EXPECT_EQ(joined(phonesOf(a->alignment)), joined(phonesOf(b->alignment)));
}

TEST(Festival, SaysAWordGivenByItsSyllablesAtAStretch) {
    // /'aʎʎa/: Festival's spelling rules would read "aglia" as /aʎ'ʎia/; the pronunciation is exact.
    const std::vector<labbra::Syllable> word = {{{"a1", "L"}, true}, {{"L", "a"}, false}};
    auto normal = festival().sayPronunciation(word);
    ASSERT_TRUE(normal) << normal.error().message;
    EXPECT_EQ(joined(phonesOf(normal->alignment)), "a1 L L a");
    ASSERT_EQ(normal->alignment.phones.front().phone, "#");
    auto slow = festival().sayPronunciation(word, 1.2);
    ASSERT_TRUE(slow) << slow.error().message;
    ASSERT_EQ(slow->alignment.phones.size(), normal->alignment.phones.size());
    for (size_t i = 1; i + 1 < slow->alignment.phones.size(); ++i) {
        const auto& a = normal->alignment.phones[i];
        const auto& b = slow->alignment.phones[i];
        EXPECT_NEAR((b.endS - b.startS) / (a.endS - a.startS), 1.2, 0.02) << a.phone;
    }
    // The stretch does not stay behind: ordinary text afterwards is spoken at Festival's own rate.
    auto after = festival().sayPronunciation(word);
    ASSERT_TRUE(after);
    EXPECT_NEAR(after->alignment.phones[1].endS - after->alignment.phones[1].startS,
                normal->alignment.phones[1].endS - normal->alignment.phones[1].startS, 1e-6);

    auto unknown = festival().sayPronunciation(std::vector<labbra::Syllable>{{{"a1", "x"}, true}});
    ASSERT_FALSE(unknown);
    EXPECT_NE(unknown.error().message.find("'x'"), std::string::npos) << unknown.error().message;
    EXPECT_FALSE(
        festival().sayPronunciation(std::vector<labbra::Syllable>{{{"a1"}, true}, {{"a1"}, true}}));  // two stresses
    EXPECT_FALSE(festival().sayPronunciation(std::vector<labbra::Syllable>{{{"#"}, true}}));  // a pause is no phone
    EXPECT_FALSE(festival().sayPronunciation(word, 10.0));
    EXPECT_FALSE(festival().sayPronunciation({}));
}

TEST(Festival, MissingFestivalOrVoiceSaysWhatToInstall) {
    labbra::FestivalOptions o;
    o.festivalPath = "/nonexistent/festival";
    auto missing = labbra::Festival::start(o);
    ASSERT_FALSE(missing);
    EXPECT_NE(missing.error().message.find("apt-get install festival festvox-itapc16k festvox-italp16k"),
              std::string::npos)
        << missing.error().message;
    // A Festival without the Italian voice: a stand-in that answers every request with Festival's
    // own error for an unknown voice.
    const std::string fake = std::string(LABBRA_BINARY_DIR) + "/fake_festival_novoice.sh";
    {
        std::ofstream f(fake);
        f << "#!/bin/sh\nwhile IFS= read -r line; do\n  case \"$line\" in\n    *LABBRA-END-*)\n"
             "      echo 'SIOD ERROR: unbound variable : voice_pc_diphone'\n"
             "      echo \"$line\" | sed -n 's/.*\\(LABBRA-END-[0-9]*\\).*/\\1/p' ;;\n  esac\ndone\n";
    }
    std::filesystem::permissions(fake, std::filesystem::perms::owner_all);
    o.festivalPath = fake;
    auto noVoice = labbra::Festival::start(o);
    ASSERT_FALSE(noVoice);
    EXPECT_NE(noVoice.error().message.find("apt-get install festvox-itapc16k"), std::string::npos)
        << noVoice.error().message;
    o.voice = "xx";
    EXPECT_FALSE(labbra::Festival::start(o));
}

TEST(Festival, PapClosuresFallWithinAFrameOfTheirSegments) {
    auto s = festival().say("La pappa col pomodoro.");
    ASSERT_TRUE(s);
    auto tr = labbra::coarticulate(s->alignment, table(), model());
    ASSERT_TRUE(tr) << tr.error().message;
    const double fps = 25.0;
    int closures = 0;
    const auto& gs = tr->gestures();
    for (size_t i = 1; i + 1 < gs.size(); ++i) {
        const auto& g = gs[i];
        if (g.phone->lipPlace != LipPlace::Bilabial) continue;
        // The closure frame: the most closed frame between the neighbouring phones' targets.
        int best = -1;
        float lowest = 1e9f;
        for (int n = int(std::ceil(gs[i - 1].targetS * fps)); n <= int(std::floor(gs[i + 1].targetS * fps)); ++n) {
            const float lh = tr->evaluate(n / fps)[Articulator::LH];
            if (lh < lowest) {
                lowest = lh;
                best = n;
            }
        }
        EXPECT_LE(lowest, 0.f) << g.label;
        EXPECT_GE(best / fps, g.startS - 1.0 / fps) << g.label;
        EXPECT_LE(best / fps, g.endS + 1.0 / fps) << g.label;
        ++closures;
    }
    EXPECT_EQ(closures, 4);  // p, pp, p, m (pomodoro)
}

TEST(Festival, GuaranteesHoldOnRealItalianSentences) {
    const char* sentences[] = {
        "Nel mezzo del cammin di nostra vita mi ritrovai per una selva oscura.",
        "Il babbo mangia una mela, la mamma beve un bicchiere di vino.",
        "Uno sfuggente scoiattolo si nascose tra i rami del faggio.",
        "Figlio mio, la montagna è bellissima in autunno.",
        "Vorrei un caffè e una brioche, per favore.",
        "Quattro gnocchi e un piatto di spaghetti alla carbonara.",
        "Ventitré persone, anzi ventiquattro, hanno visto l'eclissi.",
        "Ho sempre voluto visitare Venezia, Firenze e Palermo.",
    };
    for (const char* text : sentences) {
        auto s = festival().say(text);
        ASSERT_TRUE(s) << text << ": " << s.error().message;
        for (CoarticulationModel m : {CoarticulationModel::Rbf, CoarticulationModel::CohenMassaro}) {
            labbra::CoarticulationOptions o;
            o.model = m;
            auto tr = labbra::coarticulate(s->alignment, table(), model(), o);
            ASSERT_TRUE(tr) << tr.error().message;
            EXPECT_EQ(violations(*tr, 25.0, 0.0), "") << text;
        }
    }
}

TEST(Festival, TwoThousandWordsInBoundedMemory) {
    const char* sentences[] = {"La pappa col pomodoro è buona.", "Il gatto dorme sul divano, vicino alla finestra.",
                               "Domani andremo al mare con gli amici di Francesca.",
                               "Perché non vieni a cena da noi stasera?",
                               "Ventitré persone hanno visto la partita allo stadio."};
    std::string text;
    int words = 0;
    for (int i = 0; words < 2000; ++i) {
        std::istringstream in(sentences[i % 5]);
        std::string w;
        while (in >> w && words < 2000) {
            text += w + " ";
            ++words;
        }
    }
    rusage before{};
    getrusage(RUSAGE_SELF, &before);
    auto s = festival().say(text, "chapter");
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_GT(s->utterances, 150);
    EXPECT_GT(s->audio.durationS(), 600.0);  // ~13 minutes of speech
    auto tr = labbra::coarticulate(s->alignment, table(), model());
    ASSERT_TRUE(tr) << tr.error().message;
    double maxLh = 0;
    for (double t = 0; t < tr->durationS(); t += 0.04)
        maxLh = std::max(maxLh, double(tr->evaluate(t)[Articulator::LH]));
    EXPECT_GT(maxLh, 8.0);
    rusage after{};
    getrusage(RUSAGE_SELF, &after);
    // ~25 MB of 16 kHz audio and the alignment: the peak grows by far less than the text's
    // 13 minutes of 512x512 RGBA frames would take (~14 GB); video frames are never all held.
#if defined(__SANITIZE_ADDRESS__)
    const long boundKb = 400 * 1024;  // AddressSanitizer's shadow and quarantine roughly double it
#else
    const long boundKb = 120 * 1024;  // measured: ~35 MB
#endif
    EXPECT_LT(after.ru_maxrss - before.ru_maxrss, boundKb) << "kB";
    std::printf("2,000 words: %.0f s of speech, peak RSS grew by %ld MB\n", s->audio.durationS(),
                (after.ru_maxrss - before.ru_maxrss) / 1024);
}

// ---------------------------------------------------------------- on the face

TEST(SpeechOnTheFace, LabiodentalsBringTheLowerLipToTheUpperTeeth) {
    auto face = labbra::makeDefaultHead();
    ASSERT_TRUE(face) << face.error().message;
    auto rig = labbra::buildRig(*face);
    ASSERT_TRUE(rig) << rig.error().message;
    auto s = festival().say("La fava e il vino.");
    ASSERT_TRUE(s);
    auto tr = labbra::coarticulate(s->alignment, table(), model());
    ASSERT_TRUE(tr);
    auto frames = labbra::speechFrames(*face, *rig, *tr, nullptr, 25.0, tr->durationS());
    ASSERT_TRUE(frames) << frames.error().message;
    const auto& fpv = face->description.featurePointVertex;
    const auto idx = [&](int g, int i) {
        return size_t(fpv[labbra::FeaturePointId{uint8_t(g), uint8_t(i)}.denseIndex()]);
    };
    const size_t innerLower = idx(2, 3), upperTeeth = idx(9, 10);
    int labiodentals = 0;
    for (const auto& g : tr->gestures()) {
        if (g.phone->lipPlace != LipPlace::Labiodental) continue;
        ++labiodentals;
        double nearest = 1e9;
        for (int n = int(std::floor(g.startS * 25)); n <= int(std::ceil(g.endS * 25)); ++n) {
            std::vector<Vec3> positions, normals;
            labbra::deform(*rig, frames->faps[size_t(n)], positions, normals);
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
    EXPECT_NEAR(tipL.y, ridgeY, 1.0f) << "the /l/ tip is not on the alveolar ridge";
    EXPECT_NEAR(tipL.z, ridgeZ, 1.0f);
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
