// The aligner: a recording and its transcript -> phones on the recording's clock. Checked on
// speech whose boundaries are known (Festival's lp voice retimed inside its synthesis, aligned
// with pc's rendition), against the linear baseline, across sample formats, and on what it must
// refuse; the resampler and the boundary comparison on their own; `labbra align`, `say --audio`
// and `evaluate alignment` as a user runs them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "labbra/apps/align.h"
#include "labbra/speech/aligner.h"
#include "labbra/speech/festival.h"
#include "labbra/speech/speech.h"
#include "labbra/util/files.h"
#include "speech/audio_features.h"
#include "speech_support.h"

namespace {

namespace fs = std::filesystem;
using labbra::Alignment;
using labbra::Audio;
using labbra::test::runCli;
using labbra::test::slurp;

labbra::Festival& femaleVoice() {
    static std::unique_ptr<labbra::Festival> f = [] {
        labbra::FestivalOptions o;
        o.voice = "lp";
        auto started = labbra::Festival::start(o);
        if (!started) {
            ADD_FAILURE() << started.error().message;
            std::abort();
        }
        return std::move(started.value());
    }();
    return *f;
}

// A speaker who is not Festival pc: the lp voice, each phone 0.7-1.3 times its duration
// (a fixed pattern), 15 % faster, a 0.4 s pause after the second word, and silence around it.
struct Recording {
    Audio audio;
    Alignment truth;
};
Recording otherSpeaker(const std::string& text) {
    auto plain = femaleVoice().say(text);
    EXPECT_TRUE(plain) << plain.error().message;
    labbra::Retiming t;
    t.durationStretch = 1 / 1.15;
    int n = 0;
    for (const auto& p : plain->alignment.phones)
        if (p.phone != "#") t.phoneFactors.push_back(1.0 + 0.3 * std::sin(1.7 * n++));
    t.pauseAfterWordS.assign(plain->alignment.words.size(), 0.0);
    t.pauseAfterWordS[1] = 0.4;
    auto spoken = femaleVoice().sayRetimed(text, t);
    EXPECT_TRUE(spoken) << spoken.error().message;
    Recording r;
    r.audio = spoken->audio;
    r.truth = spoken->alignment;
    // Half a second of room silence before, a quarter after.
    const size_t lead = size_t(0.5 * r.audio.sampleRate);
    r.audio.samples.insert(r.audio.samples.begin(), lead, 0);
    r.audio.samples.insert(r.audio.samples.end(), size_t(0.25 * r.audio.sampleRate), 0);
    for (auto& p : r.truth.phones) p.startS += 0.5, p.endS += 0.5;
    for (auto& w : r.truth.words) w.startS += 0.5, w.endS += 0.5;
    r.truth.phones.front().startS = 0;
    r.truth.phones.back().endS = r.audio.durationS();
    return r;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 1e9 : v[v.size() / 2];
}
double quantile90(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 1e9 : v[v.size() * 9 / 10];
}

const char* const kSentences[] = {"Il gatto dorme sul divano della nonna.",
                                  "Domani mattina andiamo al mare con gli amici di Marco."};

TEST(Aligner, FindsAnotherSpeakersBoundariesAndBeatsTheLinearBaseline) {
    std::vector<double> errors, baseline;
    for (const char* text : kSentences) {
        const Recording r = otherSpeaker(text);
        auto aligned = labbra::alignTranscript(r.audio, text, labbra::test::festival(), {}, "recording");
        ASSERT_TRUE(aligned) << aligned.error().message;
        const auto c = labbra::compareBoundaries(r.truth, aligned->alignment);
        EXPECT_EQ(c.matchedPhones, c.referencePhones) << text;  // the same phones, all of them found
        errors.insert(errors.end(), c.errorsS.begin(), c.errorsS.end());
        auto rendition = labbra::test::festival().say(text);
        ASSERT_TRUE(rendition);
        const auto b = labbra::compareBoundaries(r.truth, labbra::linearAlignment(r.audio, *rendition));
        baseline.insert(baseline.end(), b.errorsS.begin(), b.errorsS.end());
        // The speaker's pause after the second word is found as a pause, where it was.
        const auto& words = aligned->alignment.words;
        ASSERT_EQ(words.size(), r.truth.words.size());
        bool pause = false;
        for (const auto& p : aligned->alignment.phones)
            pause = pause ||
                    (p.phone == "#" && p.endS - p.startS > 0.3 && std::abs(p.startS - r.truth.words[1].endS) < 0.04);
        EXPECT_TRUE(pause) << text;
        for (size_t w = 0; w < words.size(); ++w) {
            EXPECT_EQ(words[w].word, r.truth.words[w].word);
            EXPECT_NEAR(words[w].startS, r.truth.words[w].startS, 0.06) << words[w].word;
        }
        // One confidence per phone; the right transcript is a clear match.
        EXPECT_EQ(aligned->phoneConfidence.size(), aligned->alignment.phones.size());
        EXPECT_GT(aligned->match, 0.5) << text;
        // Festival's voice is male, the speaker female: the fitted filter-bank warp reads it lower.
        EXPECT_LT(aligned->frequencyWarp, 1.0);
        // Contiguous phones over the whole recording.
        EXPECT_DOUBLE_EQ(aligned->alignment.phones.front().startS, 0.0);
        EXPECT_NEAR(aligned->alignment.phones.back().endS, r.audio.durationS(), 1e-9);
        for (size_t k = 1; k < aligned->alignment.phones.size(); ++k)
            EXPECT_DOUBLE_EQ(aligned->alignment.phones[k].startS, aligned->alignment.phones[k - 1].endS);
    }
    // The issue's targets for a clean recording by another speaker, and 30 % better than the baseline.
    EXPECT_LT(median(errors), 0.020);
    EXPECT_LT(quantile90(errors), 0.050);
    EXPECT_LT(median(errors), 0.7 * median(baseline));
}

// The recording as a 44.1 kHz stereo float WAV: the same phones within a few milliseconds.
TEST(Aligner, AnySampleRateAndChannelCount) {
    const Recording r = otherSpeaker(kSentences[0]);
    const std::vector<float> up = labbra::features::resample(r.audio.samples, r.audio.sampleRate, 44100);
    std::string data;
    for (float v : up)
        for (int channel = 0; channel < 2; ++channel) {
            const float x = v / 32768.0f;
            uint32_t u;
            std::memcpy(&u, &x, 4);
            for (int k = 0; k < 4; ++k) data += char((u >> (8 * k)) & 0xFF);
        }
    std::string wav = "RIFF";
    auto put = [&](uint32_t v, int bytes) {
        for (int k = 0; k < bytes; ++k) wav += char((v >> (8 * k)) & 0xFF);
    };
    put(uint32_t(36 + data.size()), 4);
    wav += "WAVEfmt ";
    put(16, 4), put(3, 2), put(2, 2), put(44100, 4), put(44100 * 8, 4), put(8, 2), put(32, 2);
    wav += "data";
    put(uint32_t(data.size()), 4);
    auto audio = labbra::parseWav(wav + data, "stereo.wav");
    ASSERT_TRUE(audio) << audio.error().message;
    EXPECT_EQ(audio->sampleRate, 44100);
    auto at16 = labbra::alignTranscript(r.audio, kSentences[0], labbra::test::festival(), {}, "16k");
    auto at44 = labbra::alignTranscript(*audio, kSentences[0], labbra::test::festival(), {}, "44k");
    ASSERT_TRUE(at16 && at44);
    const auto c = labbra::compareBoundaries(at16->alignment, at44->alignment);
    EXPECT_EQ(c.matchedPhones, c.referencePhones);
    EXPECT_LT(median(c.errorsS), 0.006);
}

TEST(Aligner, RefusesEmptySilentAndMismatchedRecordings) {
    labbra::Festival& f = labbra::test::festival();
    Audio empty;
    auto e = labbra::alignTranscript(empty, "Ciao.", f, {}, "empty.wav");
    ASSERT_FALSE(e);
    EXPECT_NE(e.error().message.find("empty.wav: the recording is empty"), std::string::npos) << e.error().message;
    Audio silent;
    silent.samples.assign(32000, 0);
    auto s = labbra::alignTranscript(silent, "Ciao.", f, {}, "silent.wav");
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("silent.wav: the recording is silent"), std::string::npos) << s.error().message;
    // A recording of one sentence with the transcript of a quite different one.
    const Recording r = otherSpeaker(kSentences[1]);
    auto wrong =
        labbra::alignTranscript(r.audio, "Chi ha lasciato la finestra aperta? Non lo so proprio.", f, {}, "other.wav");
    ASSERT_FALSE(wrong);
    EXPECT_NE(wrong.error().message.find("other.wav: the recording does not match the text"), std::string::npos)
        << wrong.error().message;
    // Text Festival cannot say names the character.
    auto unsayable = labbra::alignTranscript(r.audio, "Ciao \xF0\x9F\x98\x80", f, {}, "rec.wav", "transcript.txt");
    ASSERT_FALSE(unsayable);
    EXPECT_NE(unsayable.error().message.find("transcript.txt"), std::string::npos) << unsayable.error().message;
    // Options out of range are errors, not crashes.
    labbra::AlignerOptions bad;
    bad.hopS = 0;
    EXPECT_FALSE(labbra::alignTranscript(r.audio, kSentences[1], f, bad, "rec.wav"));
}

TEST(Resample, KeepsTheBandAndRemovesWhatCannotBeKept) {
    // 1 kHz and 7 kHz at 44.1 kHz, taken to 16 kHz: the first stays (level and frequency), the
    // second is above the new Nyquist frequency and must not fold back as an alias at 9 kHz.
    auto tone = [](double hz, int rate, size_t n) {
        std::vector<int16_t> s(n);
        for (size_t k = 0; k < n; ++k)
            s[k] = int16_t(std::lround(10000 * std::sin(2 * std::numbers::pi * hz * k / rate)));
        return s;
    };
    auto rms = [](const std::vector<float>& x) {
        double e = 0;
        for (size_t k = 200; k + 200 < x.size(); ++k) e += double(x[k]) * x[k];
        return std::sqrt(e / double(x.size() - 400));
    };
    const std::vector<float> low = labbra::features::resample(tone(1000, 44100, 44100), 44100, 16000);
    EXPECT_EQ(low.size(), 16000u);
    EXPECT_NEAR(rms(low), 10000 / std::sqrt(2.0), 10000 / std::sqrt(2.0) * 0.01);
    int crossings = 0;
    for (size_t k = 1; k < low.size(); ++k) crossings += (low[k - 1] < 0) != (low[k] < 0);
    EXPECT_NEAR(crossings, 2000, 2);
    const std::vector<float> high = labbra::features::resample(tone(9500, 44100, 44100), 44100, 16000);
    EXPECT_LT(rms(high), 10000 / std::sqrt(2.0) * 0.01);
    // Upsampling keeps the tone too.
    const std::vector<float> up = labbra::features::resample(tone(1000, 8000, 8000), 8000, 16000);
    EXPECT_EQ(up.size(), 16000u);
    EXPECT_NEAR(rms(up), 10000 / std::sqrt(2.0), 10000 / std::sqrt(2.0) * 0.01);
}

TEST(CompareBoundaries, PairsPhonesAcrossNamingsAndMergesGeminates) {
    // The reference writes the geminate once and an open /ɛ/; the hypothesis twice and a close /e/.
    Alignment ref, hyp;
    ref.phones = {{"#", 0, 0.1},   {"p", 0.1, 0.3}, {"E1", 0.3, 0.4}, {"t", 0.4, 0.5},
                  {"#", 0.5, 0.8}, {"m", 0.8, 0.9}, {"a", 0.9, 1.0}};
    hyp.phones = {{"#", 0, 0.11},   {"p", 0.11, 0.2}, {"p", 0.2, 0.32}, {"e1", 0.32, 0.4},
                  {"t", 0.4, 0.47}, {"#", 0.47, 0.8}, {"m", 0.8, 0.84}, {"a", 0.84, 1.0}};
    const labbra::BoundaryComparison c = labbra::compareBoundaries(ref, hyp);
    EXPECT_EQ(c.referencePhones, 5);
    EXPECT_EQ(c.matchedPhones, 5);
    // Starts of p E t m a, and the end of t before the pause.
    ASSERT_EQ(c.errorsS.size(), 6u);
    const std::vector<double> expected = {0.01, 0.02, 0.0, 0.03, 0.0, 0.06};
    for (size_t k = 0; k < expected.size(); ++k) EXPECT_NEAR(c.errorsS[k], expected[k], 1e-9) << k;
    // Bilabials: p (middle 0.215, inside 0.1-0.3) and m (middle 0.82, inside 0.8-0.9).
    EXPECT_EQ(c.bilabials, 2);
    EXPECT_EQ(c.bilabialsInside, 2);
}

fs::path workDir() { return labbra::test::testDir("aligner_test"); }
labbra::test::CliRun run(const std::string& args) { return runCli(workDir(), args); }

TEST(AlignCli, WritesATextGridAndRefusesBadInput) {
    const Recording r = otherSpeaker(kSentences[0]);
    ASSERT_TRUE(labbra::writeFileAtomically((workDir() / "voice.wav").string(), labbra::wavBytes(r.audio)));
    const auto ok = run(std::string("align voice.wav --text \"") + kSentences[0] + "\" --textgrid voice.TextGrid");
    ASSERT_EQ(ok.code, 0) << ok.err;
    EXPECT_NE(ok.out.find("wrote voice.TextGrid"), std::string::npos) << ok.out;
    const std::string grid = slurp(workDir() / "voice.TextGrid");
    for (const char* tier : {"\"phones\"", "\"words\"", "\"confidence\""})
        EXPECT_NE(grid.find(tier), std::string::npos);
    auto back = labbra::parseAlignment(grid, "voice.TextGrid", labbra::AlignmentFormat::TextGrid);
    ASSERT_TRUE(back) << back.error().message;
    const auto c = labbra::compareBoundaries(r.truth, *back);
    EXPECT_EQ(c.matchedPhones, c.referencePhones);
    EXPECT_LT(median(c.errorsS), 0.02);
    // Not a WAV, silence, the wrong text: an error naming the file, and no TextGrid.
    for (const char* name : {"a", "b", "c", "d", "e", "f"}) fs::remove(workDir() / (std::string(name) + ".TextGrid"));
    std::ofstream(workDir() / "notes.wav") << "these are notes, not audio";
    Audio silent;
    silent.samples.assign(16000, 0);
    ASSERT_TRUE(labbra::writeFileAtomically((workDir() / "quiet.wav").string(), labbra::wavBytes(silent)));
    struct Case {
        std::string args, message;
    };
    for (const Case& bad :
         {Case{"align notes.wav --text Ciao --textgrid a.TextGrid", "notes.wav: not a RIFF/WAVE file"},
          Case{"align quiet.wav --text Ciao --textgrid b.TextGrid", "quiet.wav: the recording is silent"},
          Case{"align missing.wav --text Ciao --textgrid c.TextGrid", "missing.wav"},
          Case{"align voice.wav --text \"Mamma compra il pane e il latte.\" --textgrid d.TextGrid",
               "voice.wav: the recording does not match the text (match"},
          Case{"align voice.wav --text \"Quanto costa questo libro di storia? Vorrei prenotare una camera doppia per "
               "tre notti, grazie mille.\" --textgrid f.TextGrid",
               "voice.wav: the recording does not match the text (it has"},
          Case{"align voice.wav --text \"  \" --textgrid e.TextGrid", "the text is empty"}}) {
        const auto failed = run(bad.args);
        EXPECT_NE(failed.code, 0) << bad.args;
        EXPECT_NE(failed.err.find(bad.message), std::string::npos) << bad.args << "\n" << failed.err;
    }
    for (const char* name : {"a", "b", "c", "d", "e", "f"})
        EXPECT_FALSE(fs::exists(workDir() / (std::string(name) + ".TextGrid")));
}

TEST(AlignCli, SayWithYourOwnRecordingAndItsText) {
    const Recording r = otherSpeaker("Ciao mamma, come stai?");
    ASSERT_TRUE(labbra::writeFileAtomically((workDir() / "mamma.wav").string(), labbra::wavBytes(r.audio)));
    const auto said =
        run("say --audio mamma.wav --text \"Ciao mamma, come stai?\" --size 64x64 --supersample 1 --still "
            "-o mamma.mp4 --textgrid mamma.TextGrid --tracks mamma.csv");
    ASSERT_EQ(said.code, 0) << said.err;
    EXPECT_NE(said.out.find("aligned the recording with its text"), std::string::npos) << said.out;
    EXPECT_TRUE(fs::exists(workDir() / "mamma.mp4"));
    auto grid = labbra::parseAlignment(slurp(workDir() / "mamma.TextGrid"), "mamma.TextGrid",
                                       labbra::AlignmentFormat::TextGrid);
    ASSERT_TRUE(grid);
    // The video runs on the recording's clock: its phones are the aligned ones.
    EXPECT_NEAR(grid->durationS(), r.audio.durationS(), 1e-6);
    const auto c = labbra::compareBoundaries(r.truth, *grid);
    EXPECT_LT(median(c.errorsS), 0.02);
    // --audio needs the text, and goes with neither --align nor a text it does not match.
    const auto noText = run("say --audio mamma.wav -o x.mp4");
    EXPECT_NE(noText.code, 0);
    EXPECT_NE(noText.err.find("needs its transcript"), std::string::npos) << noText.err;
    EXPECT_FALSE(fs::exists(workDir() / "x.mp4"));
}

TEST(EvaluateAlignment, MeasuresAUsersLabelledCorpus) {
    // Two labelled recordings: one with its text beside it, one whose text is its words tier.
    const fs::path corpus = workDir() / "corpus";
    fs::remove_all(corpus);
    fs::create_directories(corpus);
    for (int k = 0; k < 2; ++k) {
        const Recording r = otherSpeaker(kSentences[k]);
        const std::string name = "item" + std::to_string(k);
        ASSERT_TRUE(labbra::writeFileAtomically((corpus / (name + ".wav")).string(), labbra::wavBytes(r.audio)));
        ASSERT_TRUE(
            labbra::writeFileAtomically((corpus / (name + ".TextGrid")).string(), labbra::writeTextGrid(r.truth)));
        if (k == 0) std::ofstream(corpus / (name + ".txt")) << kSentences[k];
    }
    std::ofstream(corpus / "lonely.wav") << "no TextGrid beside it";
    const auto r = run("evaluate alignment --conditions corpus --corpus corpus --report corpus.json");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(slurp(workDir() / "corpus.json"));
    const auto& c = j["conditions"]["corpus"];
    EXPECT_EQ(c["items"].get<int>(), 2);
    EXPECT_LT(c["median_ms"].get<double>(), 20.0);
    EXPECT_NE(r.out.find("lonely.wav: no lonely.TextGrid beside it"), std::string::npos) << r.out;
    fs::create_directories(workDir() / "empty_corpus");
    const auto none = run("evaluate alignment --conditions corpus --corpus empty_corpus");
    EXPECT_NE(none.code, 0);
    EXPECT_NE(none.err.find("no NAME.wav + NAME.TextGrid pairs"), std::string::npos) << none.err;
}

TEST(Aligner, TheSameInputGivesTheSameAlignment) {
    const Recording r = otherSpeaker(kSentences[0]);
    auto a = labbra::alignTranscript(r.audio, kSentences[0], labbra::test::festival(), {}, "a");
    auto b = labbra::alignTranscript(r.audio, kSentences[0], labbra::test::festival(), {}, "b");
    ASSERT_TRUE(a && b);
    EXPECT_EQ(labbra::writeTextGrid(a->alignment, a->phoneConfidence),
              labbra::writeTextGrid(b->alignment, b->phoneConfidence));
    EXPECT_EQ(a->match, b->match);
}

TEST(EvaluateAlignment, ReportsEveryConditionWithItsBaseline) {
    const auto r =
        run("evaluate alignment --sentences 2 --conditions cross_speaker_clean,espeak_clean --report "
            "alignment.json");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(slurp(workDir() / "alignment.json"));
    EXPECT_TRUE(j["speakers_are_synthetic"].get<bool>());
    for (const char* name : {"cross_speaker_clean", "espeak_clean"}) {
        const auto& c = j["conditions"][name];
        EXPECT_EQ(c["items"].get<int>(), 2) << name;
        for (const char* key : {"median_ms", "p90_ms", "within_40ms", "baseline_median_ms"})
            EXPECT_TRUE(std::isfinite(c[key].get<double>())) << name << " " << key;
        EXPECT_LT(c["median_ms"].get<double>(), 0.7 * c["baseline_median_ms"].get<double>()) << name;
        EXPECT_GT(c["boundaries"].get<int>(), 40) << name;
    }
    EXPECT_NE(r.out.find("cross_speaker_clean"), std::string::npos);
    const auto bad = run("evaluate alignment --conditions studio");
    EXPECT_NE(bad.code, 0);
    EXPECT_NE(bad.err.find("unknown condition 'studio'"), std::string::npos) << bad.err;
}

}  // namespace
