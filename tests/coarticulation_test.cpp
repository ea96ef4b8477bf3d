// Coarticulation: the guarantees of coarticulation.h on many random utterances for both models
//, geminates and anticipated rounding.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "labbra/speech/articulation.h"
#include "labbra/speech/coarticulation.h"
#include "labbra/speech/speech.h"
#include "speech_support.h"

namespace {

using labbra::Alignment;
using labbra::Articulator;
using labbra::CoarticulationModel;
using labbra::test::consecutivePhones;
using labbra::test::joined;
using labbra::test::model;
using labbra::test::table;
using labbra::test::violations;

// Random Italian-like utterances with Festival's duration ranges (docs/reference/italian.md section 7):
// syllables CV, CCV, CVC with geminates, homorganic clusters, and pauses.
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

TEST(Coarticulation, SibilantsAndPalatalsRaiseTheJawOverTheirMiddle) {
    const Alignment a = consecutivePhones(
        {{"#", 0.3}, {"a1", 0.12}, {"J", 0.08}, {"J", 0.08}, {"a", 0.1}, {"t", 0.07}, {"a", 0.1}, {"#", 0.3}});
    auto tr = labbra::coarticulate(a, table(), model());
    ASSERT_TRUE(tr) << tr.error().message;
    // The geminate /ɲɲ/ from 0.42 to 0.58 s: fully held over its middle half.
    for (double t : {0.46, 0.5, 0.54}) {
        const labbra::JawTarget jaw = labbra::jawAt(tr.value(), t);
        EXPECT_EQ(jaw.raise, 1.f) << t;
        EXPECT_EQ(jaw.incisorDropMm, 2.5f);
    }
    // Free in the middle of the stressed vowel before it and of the /t/ after it.
    EXPECT_LT(labbra::jawAt(tr.value(), 0.36).raise, 0.05f);
    EXPECT_LT(labbra::jawAt(tr.value(), 0.715).raise, 1e-6f);
    // Smooth: no step of more than 0.15 over 5 ms, and a pure function of time.
    for (double t = 0.3; t < 0.8; t += 0.005) {
        EXPECT_LT(std::fabs(labbra::jawAt(tr.value(), t + 0.005).raise - labbra::jawAt(tr.value(), t).raise), 0.15f)
            << t;
        EXPECT_EQ(labbra::jawAt(tr.value(), t).raise, labbra::jawAt(tr.value(), t).raise);
    }
    // The Italian table's rows (engine/data/italian/targets.csv, incisors_mm).
    auto row = [](const char* name) { return labbra::jawTargetOf(*labbra::findTarget(table(), name)); };
    for (const char* held : {"s", "z", "ts", "dz", "SS", "tS", "dZ", "LL", "JJ"})
        EXPECT_EQ(row(held).raise, 1.f) << held;
    for (const char* free : {"t", "d", "n", "l", "r", "k", "p", "f", "j", "a1"})
        EXPECT_EQ(row(free).raise, 0.f) << free;
}

}  // namespace
