// Festival itself: Italian synthesis with phone times on the audio clock, accents and numbers,
// both voices, words given by their syllables, retimed synthesis (the test speakers of the
// alignment evaluation), what to install, and the coarticulation guarantees on real sentences
// and on 2,000 words in bounded memory.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <sys/resource.h>

#include "labbra/speech/articulation.h"
#include "labbra/speech/coarticulation.h"
#include "labbra/speech/festival.h"
#include "labbra/speech/speech.h"
#include "speech_support.h"

namespace {

using labbra::Articulator;
using labbra::CoarticulationModel;
using labbra::LipPlace;
using labbra::test::festival;
using labbra::test::joined;
using labbra::test::model;
using labbra::test::phonesOf;
using labbra::test::table;
using labbra::test::violations;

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
        {"però", "p e r O1"},
        {"città", "tS i t t a1"},
        {"l'acqua", "l a1 k k w a"},
        {"23", "v e n t i t r E1"},
        {"ROMA", "r o1 m a"},
        {"Ciao, come stai?", "tS a1 o k o1 m e s t a1 i"},
        // Punctuation standing alone is punctuation, not a word ("punto", "virgola", "meno"), but
        // a dash between numbers is read.
        {"ciao ... mamma", "tS a1 o m a1 m m a"},
        {"ciao , mamma", "tS a1 o m a1 m m a"},
        {"ciao - mamma", "tS a1 o m a1 m m a"},
        {"( ciao )", "tS a1 o"},
        {"tre - due", "t r E1 d u1 e"},
        {"3 - 2", "t r E1 m e1 n o d u1 e"},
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

// ---- Retimed synthesis: the alignment must be the audio's ground truth ----

std::vector<const labbra::PhoneSegment*> spokenPhones(const labbra::Alignment& a) {
    std::vector<const labbra::PhoneSegment*> out;
    for (const auto& p : a.phones)
        if (p.phone != "#") out.push_back(&p);
    return out;
}

double rms(const labbra::Audio& a, double t0S, double t1S) {
    const size_t i0 = size_t(std::max(0.0, t0S) * a.sampleRate);
    const size_t i1 = std::min(a.samples.size(), size_t(std::max(0.0, t1S) * a.sampleRate));
    double e = 0;
    for (size_t i = i0; i < i1; ++i) e += double(a.samples[i]) * a.samples[i];
    return i1 > i0 ? std::sqrt(e / double(i1 - i0)) : 0.0;
}

// How far apart two renditions of the same phones sound when each is read at its own
// alignment: the mean |level difference| (dB, 10 ms windows) at 10 %, 20 %, ... 90 % of every
// phone. Small when the audio follows the alignment; large when it does not.
double levelMismatchDb(const labbra::SpokenText& a, const labbra::SpokenText& b, const labbra::Alignment& bTiming) {
    const auto pa = spokenPhones(a.alignment), pb = spokenPhones(bTiming);
    auto db = [](const labbra::Audio& audio, double t) {
        return 20 * std::log10(rms(audio, t - 0.005, t + 0.005) + 1);
    };
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < std::min(pa.size(), pb.size()); ++i)
        for (int k = 1; k < 10; ++k) {
            const double f = k / 10.0;
            sum += std::fabs(db(a.audio, pa[i]->startS + f * (pa[i]->endS - pa[i]->startS)) -
                             db(b.audio, pb[i]->startS + f * (pb[i]->endS - pb[i]->startS)));
            ++n;
        }
    return n ? sum / n : 1e9;
}

constexpr const char* kRetimeText = "La pappa col pomodoro. Il gatto dorme sul divano, vicino alla finestra.";

TEST(Festival, RetimedWithoutChangesIsSay) {
    auto said = festival().say(kRetimeText);
    ASSERT_TRUE(said) << said.error().message;
    labbra::Retiming unchanged;
    unchanged.phoneFactors.assign(10, 1.0);
    unchanged.pauseAfterWordS.assign(5, 0.0);
    auto retimed = festival().sayRetimed(kRetimeText, unchanged);
    ASSERT_TRUE(retimed) << retimed.error().message;
    EXPECT_EQ(retimed->utterances, 2);
    ASSERT_EQ(retimed->alignment.phones.size(), said->alignment.phones.size());
    for (size_t i = 0; i < said->alignment.phones.size(); ++i) {
        EXPECT_EQ(retimed->alignment.phones[i].phone, said->alignment.phones[i].phone) << i;
        EXPECT_NEAR(retimed->alignment.phones[i].startS, said->alignment.phones[i].startS, 0.001) << i;
        EXPECT_NEAR(retimed->alignment.phones[i].endS, said->alignment.phones[i].endS, 0.001) << i;
    }
    ASSERT_EQ(retimed->alignment.words.size(), said->alignment.words.size());
    EXPECT_NEAR(retimed->audio.durationS(), said->audio.durationS(), 0.001);
}

TEST(Festival, APronunciationRetimedPhoneByPhone) {
    // A perception test's token: /'aʎʎa/ with each phone's duration changed inside Festival, so
    // the audio is as long as the phones say.
    const std::vector<labbra::Syllable> word = {{{"a1", "L"}, true}, {{"L", "a"}, false}};
    auto plain = festival().sayPronunciation(word);
    ASSERT_TRUE(plain) << plain.error().message;
    labbra::Retiming r;
    r.durationStretch = 1.1;
    r.phoneFactors = {1.3, 0.8, 1.0, 1.6};
    auto retimed = festival().sayPronunciation(word, r);
    ASSERT_TRUE(retimed) << retimed.error().message;
    const auto base = spokenPhones(plain->alignment), changed = spokenPhones(retimed->alignment);
    ASSERT_EQ(changed.size(), 4u);
    for (size_t i = 0; i < 4; ++i)
        EXPECT_NEAR(changed[i]->endS - changed[i]->startS, 1.1 * r.phoneFactors[i] * (base[i]->endS - base[i]->startS),
                    0.003)
            << i;
    EXPECT_NEAR(retimed->alignment.durationS(), retimed->audio.durationS(), 1e-9);
    EXPECT_LT(levelMismatchDb(*plain, *retimed, retimed->alignment), 5.0);
    // More factors than phones, or a pause inside one word, are named.
    r.phoneFactors.push_back(1.2);
    auto tooMany = festival().sayPronunciation(word, r);
    ASSERT_FALSE(tooMany);
    EXPECT_NE(tooMany.error().message.find("phoneFactors[4]"), std::string::npos) << tooMany.error().message;
    labbra::Retiming paused;
    paused.pauseAfterWordS = {0, 0.2};
    EXPECT_FALSE(festival().sayPronunciation(word, paused));
}

TEST(Festival, RetimedPhonesLastTheirFactorTimesAndTheAudioFollows) {
    auto said = festival().say(kRetimeText);
    ASSERT_TRUE(said) << said.error().message;
    const auto base = spokenPhones(said->alignment);
    ASSERT_EQ(base.size(), 57u);
    labbra::Retiming r;
    for (size_t i = 0; i < base.size(); ++i) r.phoneFactors.push_back(0.5 + double(i * 37 % 11) / 5.0);  // 0.5-2.5
    auto retimed = festival().sayRetimed(kRetimeText, r);
    ASSERT_TRUE(retimed) << retimed.error().message;
    const auto changed = spokenPhones(retimed->alignment);
    ASSERT_EQ(changed.size(), base.size());
    // Across both utterances: the n-th phone of the text got the n-th factor.
    for (size_t i = 0; i < base.size(); ++i) {
        EXPECT_EQ(changed[i]->phone, base[i]->phone);
        EXPECT_NEAR(changed[i]->endS - changed[i]->startS, r.phoneFactors[i] * (base[i]->endS - base[i]->startS), 0.001)
            << i << " " << base[i]->phone;
    }
    for (size_t i = 1; i < retimed->alignment.phones.size(); ++i)
        EXPECT_NEAR(retimed->alignment.phones[i].startS, retimed->alignment.phones[i - 1].endS, 1e-6);
    EXPECT_NEAR(retimed->alignment.durationS(), retimed->audio.durationS(), 1e-9);
    // The waveform has the new durations: read at the new alignment it sounds like say()'s audio
    // at say()'s (measured 2.3 dB apart); read at say()'s times it does not (23 dB).
    const double followed = levelMismatchDb(*said, *retimed, retimed->alignment);
    const double ignored = levelMismatchDb(*said, *retimed, said->alignment);
    EXPECT_LT(followed, 5.0);
    EXPECT_GT(ignored, 3 * followed);

    // A word spoken at twice its length lasts twice as long in the audio (from the first to the
    // last loud 10 ms window; measured 1.92: the release of the last vowel is not stretched).
    auto audibleSpan = [](const labbra::Audio& a) {
        double peak = 0, first = -1, last = -1;
        for (double t = 0; t + 0.01 < a.durationS(); t += 0.005) peak = std::max(peak, rms(a, t, t + 0.01));
        for (double t = 0; t + 0.01 < a.durationS(); t += 0.005)
            if (rms(a, t, t + 0.01) > 0.05 * peak) {
                if (first < 0) first = t;
                last = t + 0.01;
            }
        return last - first;
    };
    auto once = festival().say("Pappa.");
    labbra::Retiming twice;
    twice.phoneFactors.assign(5, 2.0);
    auto slow = festival().sayRetimed("Pappa.", twice);
    ASSERT_TRUE(once && slow) << (slow ? "" : slow.error().message);
    EXPECT_NEAR(audibleSpan(slow->audio) / audibleSpan(once->audio), 2.0, 0.15);

    // The stretch applies first, then the factors.
    r.durationStretch = 1.5;
    auto stretched = festival().sayRetimed(kRetimeText, r);
    ASSERT_TRUE(stretched) << stretched.error().message;
    const auto both = spokenPhones(stretched->alignment);
    ASSERT_EQ(both.size(), base.size());
    double total = 0, expected = 0;
    for (size_t i = 0; i < base.size(); ++i) {
        total += both[i]->endS - both[i]->startS;
        expected += 1.5 * r.phoneFactors[i] * (base[i]->endS - base[i]->startS);
    }
    EXPECT_NEAR(total / expected, 1.0, 0.03);
    EXPECT_LT(levelMismatchDb(*said, *stretched, stretched->alignment), 5.0);
}

TEST(Festival, RetimedPausesAreSilentAndWhereAsked) {
    auto said = festival().say(kRetimeText);
    ASSERT_TRUE(said) << said.error().message;
    // Words: la pappa col pomodoro | il gatto dorme sul divano, vicino alla finestra.
    labbra::Retiming r;
    r.pauseAfterWordS = {0, 0.5, 0, 0, 0, 0.3, 0, 0, 0.2 /* before the comma's own pause: none added */};
    auto retimed = festival().sayRetimed(kRetimeText, r);
    ASSERT_TRUE(retimed) << retimed.error().message;
    const auto& words = retimed->alignment.words;
    ASSERT_EQ(words.size(), said->alignment.words.size());
    ASSERT_EQ(words.size(), 12u);
    const double speech = rms(retimed->audio, words[0].startS, words[3].endS);
    int inserted = 0;
    for (size_t w : {size_t(1), size_t(5)}) {
        // The pause lies between the word and the next, exactly as long as asked.
        auto it =
            std::find_if(retimed->alignment.phones.begin(), retimed->alignment.phones.end(),
                         [&](const labbra::PhoneSegment& p) { return std::fabs(p.startS - words[w].endS) < 1e-6; });
        ASSERT_NE(it, retimed->alignment.phones.end()) << words[w].word;
        EXPECT_EQ(it->phone, "#") << words[w].word;
        EXPECT_NEAR(it->endS - it->startS, r.pauseAfterWordS[w], 0.001) << words[w].word;
        EXPECT_NEAR(words[w + 1].startS, it->endS, 1e-6);
        // And it is silent in the audio (measured: 7.4 and 103 against ~8,000 for speech).
        const double quiet =
            rms(retimed->audio, it->startS + 0.25 * (it->endS - it->startS), it->endS - 0.25 * (it->endS - it->startS));
        EXPECT_LT(quiet, 0.03 * speech) << words[w].word;
        ++inserted;
    }
    EXPECT_EQ(inserted, 2);
    // Two pauses more than say() gave (none after "divano", where the comma made one), and the
    // text 0.8 s longer; the phones are the same.
    int pausesSaid = 0, pausesRetimed = 0;
    for (const auto& p : said->alignment.phones) pausesSaid += p.phone == "#";
    for (const auto& p : retimed->alignment.phones) pausesRetimed += p.phone == "#";
    EXPECT_EQ(pausesRetimed, pausesSaid + 2);
    EXPECT_EQ(joined(phonesOf(retimed->alignment)), joined(phonesOf(said->alignment)));
    EXPECT_NEAR(retimed->audio.durationS() - said->audio.durationS(), 0.8, 0.02);
}

TEST(Festival, RetimingOutOfRangeIsAnErrorNamingTheEntry) {
    struct Case {
        labbra::Retiming retiming;
        const char* message;
    };
    const double nan = std::nan("");
    const Case cases[] = {
        {{0.1, {}, {}}, "durationStretch must be within 0.25-4"},
        {{1.0, {1.0, 0.1}, {}}, "retiming.phoneFactors[1] is 0.1: a factor must be within 0.2-5"},
        {{1.0, {6.0}, {}}, "retiming.phoneFactors[0] is 6"},
        {{1.0, {nan}, {}}, "retiming.phoneFactors[0] is nan"},
        {{1.0, {}, {0, -0.5}}, "retiming.pauseAfterWordS[1] is -0.5: a pause must be within 0-3 s"},
        {{1.0, {}, {HUGE_VAL}}, "retiming.pauseAfterWordS[0] is inf"},
        // More than the text has ("Ciao a tutti": 9 phones, 3 words).
        {{1.0, {1, 1, 1, 1, 1, 1, 1, 1, 1, 2}, {}}, "phoneFactors[9] is 2, but the text has only 9 non-pause segments"},
        {{1.0, {}, {0, 0, 0, 0.1}}, "pauseAfterWordS[3] is 0.1, but the text has only 3 words"},
    };
    for (const Case& c : cases) {
        auto s = festival().sayRetimed("Ciao a tutti", c.retiming);
        ASSERT_FALSE(s) << c.message;
        EXPECT_NE(s.error().message.find(c.message), std::string::npos) << s.error().message;
    }
    // Neutral entries past the end change nothing and are no error.
    labbra::Retiming neutral;
    neutral.phoneFactors.assign(40, 1.0);
    neutral.pauseAfterWordS.assign(40, 0.0);
    EXPECT_TRUE(festival().sayRetimed("Ciao a tutti", neutral));
    EXPECT_FALSE(festival().sayRetimed("  ", neutral));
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

}  // namespace
