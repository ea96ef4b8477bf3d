// espeak-ng, the alignment evaluation's third speaker: phones in Festival's names covering the
// audio, stops starting at their closure (espeak reports them at the burst), words as the text
// writes them, stress from espeak's own transcription, and the errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include "labbra/speech/espeak.h"
#include "labbra/speech/speech.h"

namespace {

std::unique_ptr<labbra::Espeak> startEspeak() {
    auto e = labbra::Espeak::start();
    if (!e) {
        ADD_FAILURE() << e.error().message;
        return nullptr;
    }
    return std::move(e.value());
}

std::string spoken(const labbra::Alignment& a) {
    std::string s;
    for (const auto& p : a.phones)
        if (p.phone != "#") s += (s.empty() ? "" : " ") + p.phone;
    return s;
}

// Mean square level (dB re 1 LSB) of the audio over [t0, t1).
double levelDb(const labbra::Audio& a, double t0S, double t1S) {
    // Rounded: a phone's time is a sample index over the rate, and truncating it could take in
    // the sample before.
    const size_t i0 = size_t(std::lround(std::max(0.0, t0S) * a.sampleRate));
    const size_t i1 = std::min(a.samples.size(), size_t(std::lround(std::max(0.0, t1S) * a.sampleRate)));
    double e = 0;
    for (size_t i = i0; i < i1; ++i) e += double(a.samples[i]) * a.samples[i];
    return 10 * std::log10((i1 > i0 ? e / double(i1 - i0) : 0.0) + 1e-3);
}

double peakDb(const labbra::Audio& a, double t0S, double t1S) {
    double peak = -30;
    for (double t = t0S; t + 0.005 <= t1S; t += 0.001) peak = std::max(peak, levelDb(a, t, t + 0.005));
    return peak;
}

TEST(Espeak, PhonesAreFestivalsAndCoverTheAudio) {
    auto e = startEspeak();
    ASSERT_TRUE(e);
    auto s = e->say("La pappa col pomodoro, il gatto dorme sul divano. Ventitré persone hanno visto l'eclissi!");
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_TRUE(s->warnings.empty()) << s->warnings.front();
    EXPECT_EQ(s->audio.sampleRate, 22050);
    EXPECT_GT(s->audio.durationS(), 3.0);
    const auto& phones = s->alignment.phones;
    ASSERT_GT(phones.size(), 40u);
    EXPECT_EQ(phones.front().startS, 0.0);
    EXPECT_NEAR(phones.back().endS, s->audio.durationS(), 1e-9);
    for (size_t i = 0; i < phones.size(); ++i) {
        EXPECT_NE(labbra::findPhone(phones[i].phone), nullptr) << "'" << phones[i].phone << "' is not Festival's";
        EXPECT_GT(phones[i].endS, phones[i].startS) << i;
        if (i == 0) continue;
        EXPECT_DOUBLE_EQ(phones[i].startS, phones[i - 1].endS) << i;
        EXPECT_FALSE(phones[i].phone == "#" && phones[i - 1].phone == "#") << i;
    }
    // The mapping on a known sentence: stress from espeak's transcription (col and la unstressed,
    // as espeak says them), a geminate stop as one long phone, the trill as r.
    auto pappa = e->say("La pappa col pomodoro.");
    ASSERT_TRUE(pappa) << pappa.error().message;
    EXPECT_EQ(spoken(pappa->alignment), "l a p a1 p a k o l p o m o d O1 r o");
    auto more = e->say("Città, gnocchi, aglio, zucchero, tra, fango, zio.");
    ASSERT_TRUE(more) << more.error().message;
    // n^ -> J, l^ -> L, ts2 and dz, the tap "*" with its onset "@-" -> r, N -> ng, the glide ";"
    // after /i/ part of the /i/.
    EXPECT_EQ(spoken(more->alignment), "tS i t a1 J o1 k i a1 L o dz u1 k e r o t r a1 f a1 ng g o dz i1 o");
}

TEST(Espeak, StopsStartAtTheirClosure) {
    auto e = startEspeak();
    ASSERT_TRUE(e);
    auto s = e->say(
        "Pappa, tetto, bocca, babbo, freddo, campo, anche, dado, gatto, ciao, pizza, mezzo, la casa, "
        "un topo, sempre, dieci, acqua, spesso.");
    ASSERT_TRUE(s) << s.error().message;
    const auto& phones = s->alignment.phones;
    const double wholePeak = peakDb(s->audio, 0, s->audio.durationS());
    int voiceless = 0, voiced = 0;
    for (size_t i = 0; i < phones.size(); ++i) {
        const std::string& p = phones[i].phone;
        const bool isVoiceless = p == "p" || p == "t" || p == "k" || p == "ts" || p == "tS";
        const bool isVoiced = p == "b" || p == "d" || p == "g" || p == "dz" || p == "dZ";
        if (!isVoiceless && !isVoiced) continue;
        // The loudest 5 ms of the last sound before the stop (the whole text's before the first).
        double reference = wholePeak;
        size_t j = i;
        while (j > 0 && phones[j - 1].phone == "#") --j;
        if (j > 0) reference = peakDb(s->audio, phones[j - 1].startS, phones[j - 1].endS);
        const double first10ms = levelDb(s->audio, phones[i].startS, phones[i].startS + 0.010);
        if (isVoiceless) {
            // Silence: espeak's event (the burst) would put the release in these 10 ms, ~25 dB
            // below the vowel; measured at least 41 dB below over 40 runs.
            EXPECT_LT(first10ms, reference - 30) << p << " at " << phones[i].startS;
            ++voiceless;
        } else {
            // A voice bar at most (measured 13.5-30 dB below the vowel, over 40 runs) or silence.
            EXPECT_LT(first10ms, reference - 10) << p << " at " << phones[i].startS;
            ++voiced;
        }
        // And not later than the closure onset: right before the start the previous phone still
        // sounds (measured at most 27 dB below its peak; silence is 100 dB below), unless a pause
        // precedes.
        if (i > 0 && phones[i - 1].phone != "#") {
            EXPECT_GT(levelDb(s->audio, phones[i].startS - 0.005, phones[i].startS), reference - 35)
                << p << " at " << phones[i].startS;
        }
    }
    EXPECT_GE(voiceless, 15);
    EXPECT_GE(voiced, 8);
    // The closure is the stop's: the geminate /p/ of "Pappa" (one phone) lasts its ~130 ms of
    // silence and its release.
    const auto second = std::find_if(phones.begin() + 1, phones.end(), [](const auto& p) { return p.phone == "p"; });
    ASSERT_NE(second, phones.end());
    EXPECT_GT(second->endS - second->startS, 0.12);
}

TEST(Espeak, WordsAreTheTextsWords) {
    auto e = startEspeak();
    ASSERT_TRUE(e);
    struct Case {
        const char* text;
        std::vector<std::string> words;
    };
    const Case cases[] = {
        {"La pappa col pomodoro, il gatto dorme.", {"La", "pappa", "col", "pomodoro", "il", "gatto", "dorme"}},
        // Elision, a number read as three words, accents, a line break.
        {"L'acqua costa 3,50 euro;\nperché è così?", {"L'acqua", "costa", "3,50", "euro", "perché", "è", "così"}},
    };
    for (const Case& c : cases) {
        auto s = e->say(c.text);
        ASSERT_TRUE(s) << s.error().message;
        std::vector<std::string> words;
        for (const auto& w : s->alignment.words) words.push_back(w.word);
        EXPECT_EQ(words, c.words) << c.text;
        // Each word spans whole phones, in order, none overlapping.
        const auto& phones = s->alignment.phones;
        double previousEnd = 0;
        for (const auto& w : s->alignment.words) {
            EXPECT_GE(w.startS, previousEnd) << w.word;
            EXPECT_GT(w.endS, w.startS) << w.word;
            EXPECT_TRUE(std::any_of(phones.begin(), phones.end(), [&](const auto& p) { return p.startS == w.startS; }))
                << w.word;
            EXPECT_TRUE(std::any_of(phones.begin(), phones.end(), [&](const auto& p) { return p.endS == w.endS; }))
                << w.word;
            previousEnd = w.endS;
        }
    }
}

TEST(Espeak, ErrorsSayWhy) {
    auto e = startEspeak();
    ASSERT_TRUE(e);
    struct Case {
        std::string text, message;
    };
    const Case cases[] = {
        {"", "input.txt: the text is empty"},
        {" \n\t ", "input.txt: the text is empty"},
        {"Ciao \xC3(", "input.txt:1:6: invalid UTF-8"},
        {"Ciao\n\x01", "input.txt:2:1: the control character U+0001"},
        // A loanword espeak reads in German: its /x/ has no Italian name.
        {"Schumacher", "espeak-ng's phoneme 'x' in 'Schumacher' has no Festival name"},
    };
    for (const Case& c : cases) {
        auto s = e->say(c.text, "input.txt");
        ASSERT_FALSE(s) << c.message;
        EXPECT_NE(s.error().message.find(c.message), std::string::npos) << s.error().message;
    }
    EXPECT_TRUE(e->say("ancora"));  // still speaking after errors

    // One at a time in a process; another may start once it is gone.
    auto second = labbra::Espeak::start();
    ASSERT_FALSE(second);
    EXPECT_NE(second.error().message.find("another Espeak is alive"), std::string::npos) << second.error().message;
    e.reset();
    labbra::EspeakOptions female;
    female.voice = "it+f3";
    female.wordsPerMinute = 200;
    auto again = labbra::Espeak::start(female);
    ASSERT_TRUE(again) << again.error().message;
    EXPECT_TRUE((*again)->say("di nuovo"));

    for (auto [voice, wpm, pitch, message] :
         {std::tuple{"en", 160, 50, "voice must be 'it'"}, std::tuple{"it+", 160, 50, "voice must be 'it'"},
          std::tuple{"it+f3;x", 160, 50, "may hold only"}, std::tuple{"it", 30, 50, "wordsPerMinute"},
          std::tuple{"it", 160, 101, "pitch"}}) {
        labbra::EspeakOptions o;
        o.voice = voice;
        o.wordsPerMinute = wpm;
        o.pitch = pitch;
        std::string why;
        EXPECT_FALSE(o.isValid(&why)) << voice;
        EXPECT_NE(why.find(message), std::string::npos) << why;
    }
    EXPECT_TRUE(labbra::EspeakOptions{}.isValid(nullptr));
}

}  // namespace
