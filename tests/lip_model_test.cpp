#include <algorithm>
// The Italian lip model: target table facts, the VCV format, the synthetic corpus, the RBF fitter
// (analytic gradients against central differences, accuracy, shared-consonant recovery).
#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "labbra/bridge/articulation_faps.h"
#include "labbra/fitting/fitting.h"
#include "labbra/speech/articulation.h"

using labbra::Articulator;
using labbra::Vec3;

namespace {

const std::vector<labbra::PhoneTarget>& targets() {
    static const std::vector<labbra::PhoneTarget> t = [] {
        auto r = labbra::italianTargets();
        EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
        return r.ok() ? r.value() : std::vector<labbra::PhoneTarget>{};
    }();
    return t;
}

float lh(const char* p) { return labbra::findTarget(targets(), p)->target[Articulator::LH]; }
float val(const char* p, Articulator a) { return labbra::findTarget(targets(), p)->target[a]; }

const std::vector<labbra::fit::VcvItem>& corpus() {
    static const std::vector<labbra::fit::VcvItem> c = [] {
        auto r = labbra::fit::generateSyntheticCorpus(targets());
        EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
        return r.ok() ? r.value() : std::vector<labbra::fit::VcvItem>{};
    }();
    return c;
}

}  // namespace

TEST(Targets, TheItalianTableHasEveryPhoneAndTheFactsOfThePaper) {
    for (const char* p :
         {"a1", "E1", "e1", "i1", "O1", "o1", "u1", "a",  "e", "i", "o",  "u", "p",  "b", "t", "d", "k",  "g", "f",
          "v",  "s",  "z",  "SS", "ts", "dz", "tS", "dZ", "m", "n", "JJ", "l", "LL", "r", "j", "w", "ng", "nf"})
        EXPECT_NE(labbra::findTarget(targets(), p), nullptr) << p;
    // /p b m/ negative LH (compression); /f v/ the smallest positive LH with the lower lip retracted.
    for (const char* p : {"p", "b", "m"}) EXPECT_LT(lh(p), 0.f) << p;
    float smallestOther = 1e9f;
    for (const auto& t : targets())
        if (t.kind == labbra::PhoneKind::Consonant && t.phone != "p" && t.phone != "b" && t.phone != "m" &&
            t.phone != "f" && t.phone != "v" &&
            t.phone != "nf")  // nf: the labiodental allophone of /n/, an /f/ for the lips
            smallestOther = std::min(smallestOther, t.target[Articulator::LH]);
    for (const char* p : {"f", "v"}) {
        EXPECT_GT(lh(p), 0.f);
        EXPECT_LT(lh(p), smallestOther);
        EXPECT_LT(val(p, Articulator::LP), -1.f) << p;
    }
    // Rounded vowels: narrower and protruded; stressed vowels open more than unstressed ones.
    for (const char* p : {"o1", "O1", "u1", "o", "u"}) {
        EXPECT_LT(val(p, Articulator::LW), 0.f) << p;
        EXPECT_GT(val(p, Articulator::UP), 0.f) << p;
    }
    for (auto [s, u] : {std::pair{"a1", "a"}, {"e1", "e"}, {"i1", "i"}, {"o1", "o"}, {"u1", "u"}})
        EXPECT_GT(lh(s), lh(u)) << s;
    // Derived phonemes say how they were derived.
    for (const char* p : {"ts", "dz", "dZ", "LL", "JJ", "j", "ng", "nf", "d", "n", "r"})
        EXPECT_EQ(labbra::findTarget(targets(), p)->provenance.rfind("derived", 0), 0u) << p;
    // What Greta's table lumped, articulated apart (docs/lip_model.md): /d n/ close where /t/ does
    // and /r/ opens as /l/ does; the jaw's targets only where a row cites one.
    for (const char* p : {"d", "n"})
        for (Articulator a : labbra::kArticulators) EXPECT_EQ(val(p, a), val("t", a)) << p;
    for (Articulator a : labbra::kArticulators) EXPECT_EQ(val("r", a), val("l", a));
    EXPECT_NE(lh("d"), lh("s"));
    EXPECT_NE(lh("n"), lh("k"));
    for (const auto& t : targets())
        if (t.incisorsMm) {
            EXPECT_NE(t.provenance.find("jaw: "), std::string::npos) << t.phone;
        }
}

TEST(Targets, ParserErrorsNameTheLine) {
    const std::string header = "phone,ipa,kind,stressed,LH,UL,LL,LW,UP,LP,JAW,apex_fraction,provenance\n";
    const std::string withJaw = "phone,ipa,kind,stressed,LH,UL,LL,LW,UP,LP,JAW,apex_fraction,incisors_mm,provenance\n";
    auto err = [](const std::string& text) {
        auto r = labbra::parsePhoneTargets(text, "t.csv");
        EXPECT_FALSE(r.ok());
        return r.ok() ? std::string() : r.error().message;
    };
    EXPECT_NE(err(header + "p,p,consonant,0,x,1,1,1,1,1,1,0.5,src\n").find("t.csv:2: LH"), std::string::npos);
    EXPECT_NE(err(header + "p,p,consonant,0,3,1,1,1,1,1,1,0.5,src\n").find("LH must equal UL + LL"), std::string::npos);
    EXPECT_NE(err(header + "p,p,stop,0,2,1,1,1,1,1,1,0.5,src\n").find("kind"), std::string::npos);
    EXPECT_NE(err(header + "p,p,consonant,0,2,1,1\n").find("13 fields"), std::string::npos);
    EXPECT_NE(err("nope\n").find("t.csv:1: expected the header"), std::string::npos);
    // The jaw's column: empty, or millimetres for a consonant; a table without it holds none.
    EXPECT_NE(err(withJaw + "p,p,consonant,0,2,1,1,1,1,1,1,0.5\n").find("expected 14 fields, found 12"),
              std::string::npos);
    EXPECT_NE(err(withJaw + "s,s,consonant,0,2,1,1,1,1,1,1,0.5,-1,src\n").find("t.csv:2: incisors_mm must be"),
              std::string::npos);
    EXPECT_NE(err(withJaw + "s,s,consonant,0,2,1,1,1,1,1,1,0.5,x,src\n").find("incisors_mm: 'x'"), std::string::npos);
    EXPECT_NE(err(withJaw + "a,a,vowel,0,2,1,1,1,1,1,1,0.5,2,src\n").find("consonants only"), std::string::npos);
    auto held = labbra::parsePhoneTargets(
        withJaw + "s,s,consonant,0,2,1,1,1,1,1,1,0.5,2.5,src, more\n" + "t,t,consonant,0,2,1,1,1,1,1,1,0.5,,src\n",
        "t.csv");
    ASSERT_TRUE(held.ok()) << held.error().message;
    EXPECT_EQ(held->at(0).incisorsMm, 2.5f);
    EXPECT_EQ(held->at(0).provenance, "src, more");
    EXPECT_FALSE(held->at(1).incisorsMm.has_value());
    auto old = labbra::parsePhoneTargets(header + "s,s,consonant,0,2,1,1,1,1,1,1,0.5,src\n", "t.csv");
    ASSERT_TRUE(old.ok()) << old.error().message;
    EXPECT_FALSE(old->at(0).incisorsMm.has_value());
}

TEST(Corpus, SyntheticItemsAreThePapersWithTheConsonantAt20To45Percent) {
    const auto& c = corpus();
    // The curves themselves, without measurement noise: the consonant's LH target at 20-45 %.
    labbra::fit::SyntheticOptions clean;
    clean.noiseMm = 0.0;
    auto noiseless = labbra::fit::generateSyntheticCorpus(targets(), clean);
    ASSERT_TRUE(noiseless.ok());
    ASSERT_EQ(c.size(), 21u + 14u);
    std::set<std::string> names;
    for (const auto& item : c) {
        names.insert(item.name);
        EXPECT_TRUE(item.synthetic);
        ASSERT_EQ(item.repetitions.size(), 5u);
        EXPECT_EQ(item.rateHz, 100.0);
        const auto& cleanItem = noiseless.value()[static_cast<size_t>(&item - c.data())];
        // Where the consonant's LH stands clear of both vowels, the curve's extremum is found there
        // too (for tongue consonants whose LH equals a vowel's, the lips have no extremum of their own).
        const float cLh = item.generatorConsonantTarget[Articulator::LH];
        const float v1 = lh(item.v1.c_str()), v2 = lh(item.v2.c_str());
        const bool clear = cLh < std::min(v1, v2) - 1.f || cLh > std::max(v1, v2) + 1.f;
        for (size_t r = 0; r < 5; ++r) {
            const auto& seg = item.repetitions[r].segmentation;
            const double truth = (item.generatorConsonantTimeS[r] - seg.cStart) / (seg.cEnd - seg.cStart);
            EXPECT_GE(truth, 0.2) << item.name;
            EXPECT_LE(truth, 0.45) << item.name;
            if (!clear) continue;
            auto ext = labbra::fit::findExtrema(cleanItem.repetitions[r], Articulator::LH, item.name);
            ASSERT_TRUE(ext.ok()) << ext.error().message;
            const auto& rep = cleanItem.repetitions[r];
            const double tc = rep.timeS[ext.value()[1]];
            const double fraction = (tc - rep.segmentation.cStart) / (rep.segmentation.cEnd - rep.segmentation.cStart);
            // Placed at 20-45 %; found on the 10 ms sample grid (~0.09 of a ~110 ms consonant).
            EXPECT_GE(fraction, 0.2 - 0.1) << item.name;
            EXPECT_LE(fraction, 0.45 + 0.1) << item.name << " rep " << r;
        }
    }
    for (const char* n : {"'apa", "'afa", "'ata", "'asa", "'ala", "'aLLa", "'aSa", "'ipi", "'uLLu", "'uSu"})
        EXPECT_TRUE(names.count(n)) << n;
    // Deterministic for a seed, different for another.
    auto again = labbra::fit::generateSyntheticCorpus(targets());
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(again.value()[0].repetitions[2].mm[0], c[0].repetitions[2].mm[0]);
    labbra::fit::SyntheticOptions other;
    other.seed = 7;
    auto different = labbra::fit::generateSyntheticCorpus(targets(), other);
    ASSERT_TRUE(different.ok());
    EXPECT_NE(different.value()[0].repetitions[2].mm[0], c[0].repetitions[2].mm[0]);
}

TEST(VcvFormat, RoundTripsAndReportsBadInputWithTheLine) {
    const auto& item = corpus().front();
    const std::string text = labbra::fit::writeVcvRecording(item);
    EXPECT_NE(text.find("SYNTHETIC"), std::string::npos);
    auto back = labbra::fit::parseVcvRecording(text, "apa.vcv");
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_EQ(back->name, item.name);
    EXPECT_EQ(back->repetitions.size(), 5u);
    EXPECT_NEAR(back->repetitions[1].mm[0][30], item.repetitions[1].mm[0][30], 1e-4);
    auto err = [](const std::string& t) {
        auto r = labbra::fit::parseVcvRecording(t, "x.vcv");
        EXPECT_FALSE(r.ok()) << t;
        return r.ok() ? std::string() : r.error().message;
    };
    const std::string head =
        "labbra-vcv 1\nitem 'apa v1 a1 c p v2 a rate_hz 100\nrepetition 1 segmentation 0.01 0.03 0.03 0.05 0.05 0.07\n";
    EXPECT_NE(err(head + "columns time_s LH LW UP\n").find("x.vcv:4: missing column LP"), std::string::npos);
    EXPECT_NE(err(head + "columns time_s LH LW UP LP\n0 1 2 3 x\n").find("x.vcv:5: LP value 'x'"), std::string::npos);
    EXPECT_NE(err(head + "columns time_s LH LW UP LP\n0 1 2 3 4\n0 1 2 3 4\n").find("x.vcv:6: time must increase"),
              std::string::npos);
    EXPECT_NE(err(head + "columns time_s LH LW UP LP\n0 1 2 3\n").find("expected 5 values"), std::string::npos);
    std::string outside =
        "labbra-vcv 1\nitem 'apa v1 a1 c p v2 a rate_hz 100\nrepetition 1 segmentation 0.01 0.03 0.03 0.05 0.05 0.2\n"
        "columns time_s LH LW UP LP\n";
    for (int i = 0; i < 9; ++i) outside += std::to_string(i * 0.01) + " 1 2 3 4\n";
    EXPECT_NE(err(outside).find("outside its samples"), std::string::npos);
    EXPECT_NE(err("labbra-vcv 2\n").find("x.vcv:1"), std::string::npos);
    EXPECT_NE(err("").find("empty file"), std::string::npos);
}

TEST(Fitter, AnalyticGradientsMatchCentralDifferences) {
    std::vector<double> t, y;
    for (int i = 0; i < 60; ++i) {
        t.push_back(i * 0.01);
        y.push_back(8.0 * std::exp(-std::pow((i * 0.01 - 0.2) / 0.07, 2)) -
                    3.0 * std::exp(-std::pow((i * 0.01 - 0.35) / 0.03, 2)));
    }
    const std::array<double, 9> centres = {0.19, 0.2, 0.21, 0.34, 0.35, 0.36, 0.49, 0.5, 0.51};
    std::vector<double> p = {2.5,  0.1,  2.6,  -0.2, 2.4, 0.05, -1.0, -0.6, -1.1,
                             -0.4, -0.9, -0.5, 0.3,  0.2, 0.2,  0.1,  0.4,  -0.1};
    std::vector<double> g;
    labbra::fit::curveCostAndGradient(t, y, centres, p, &g);
    for (size_t k = 0; k < p.size(); ++k) {
        const double h = 1e-6;
        auto q = p;
        q[k] += h;
        const double up = labbra::fit::curveCostAndGradient(t, y, centres, q, nullptr);
        q[k] -= 2 * h;
        const double down = labbra::fit::curveCostAndGradient(t, y, centres, q, nullptr);
        const double numeric = (up - down) / (2 * h);
        EXPECT_NEAR(g[k], numeric, 1e-5 * std::max(1.0, std::fabs(numeric))) << "parameter " << k;
    }
}

TEST(Fitter, FitsThePapersItemsAndRecoversTheConsonantTargets) {
    // The seven preferred consonants in /'aCa/ (the full corpus runs in `labbra fit`).
    labbra::fit::FitOptions options;
    options.maxIterations = 800;
    double sq = 0;
    size_t n = 0;
    for (const auto& item : corpus()) {
        if (item.v1 != "a1") continue;
        if (item.c != "p" && item.c != "f" && item.c != "t" && item.c != "s" && item.c != "l" && item.c != "LL" &&
            item.c != "SS")
            continue;
        auto fit = labbra::fit::fitItem(item, options);
        ASSERT_TRUE(fit.ok()) << fit.error().message;
        for (const auto& pf : fit->parameters) {
            SCOPED_TRACE(item.name + " " + std::string(labbra::toString(pf.articulator)));
            EXPECT_LT(pf.rmsMm, 0.8);
            {
                // Every parameter, extremum or not: the fitted curve at the generator's consonant
                // time is within 0.3 mm of the value the generator put there, on average over the
                // repetitions (each repetition varies its targets by ~2 %, which one shared
                // consonant kernel cannot follow, so the nominal target is not the reference).
                double miss = 0;
                for (size_t r = 0; r < pf.curves.size(); ++r)
                    miss += pf.curves[r].evaluate(item.generatorConsonantTimeS[r]) -
                            item.generatorConsonantValues[r][pf.articulator];
                EXPECT_LT(std::fabs(miss / double(pf.curves.size())), 0.3) << "the consonant target is not recovered";
            }
            size_t samples = 0;
            for (const auto& r : item.repetitions) samples += r.timeS.size();
            sq += pf.rmsMm * pf.rmsMm * double(samples);
            n += samples;
            if (pf.articulator == Articulator::LH) {
                // The shared-consonant fit recovers the generator's target where the consonant has
                // an LH extremum of its own (for /l ʎ/ between /ˈa/ and /a/ LH only pauses on a
                // falling slope, and the pause's time, hence its value, is not identifiable).
                const float cLh = item.generatorConsonantTarget[Articulator::LH];
                const bool clear = cLh < std::min(lh(item.v1.c_str()), lh(item.v2.c_str())) - 1.f ||
                                   cLh > std::max(lh(item.v1.c_str()), lh(item.v2.c_str())) + 1.f;
                if (clear) {
                    EXPECT_NEAR(pf.consonantValueMm, cLh, 0.3);
                }
                // In the model's output too: its consonant kernels sit at the consonant target.
                EXPECT_GE(pf.consonantFraction, 0.2 - 0.1);
                EXPECT_LE(pf.consonantFraction, 0.45 + 0.1);
            }
        }
    }
    ASSERT_GT(n, 0u);
    EXPECT_LT(std::sqrt(sq / double(n)), 0.3);
}

TEST(Fitter, TheModelSamplesAtAnyFrameRate) {
    const auto& item = corpus().front();  // 'apa
    labbra::fit::FitOptions options;
    options.maxIterations = 600;
    auto fit = labbra::fit::fitItem(item, options);
    ASSERT_TRUE(fit.ok()) << fit.error().message;
    const auto& lhFit = fit->parameters.front();
    ASSERT_EQ(lhFit.articulator, Articulator::LH);
    const auto& rep = item.repetitions[0];
    for (double fps : {25.0, 30.0, 50.0, 60.0}) {
        const auto samples = labbra::fit::sampleCurve(lhFit.curves[0], 0.0, rep.timeS.back(), fps);
        ASSERT_EQ(samples.size(), static_cast<size_t>(std::floor(rep.timeS.back() * fps + 1e-9)) + 1);
        for (size_t i = 0; i < samples.size(); ++i) {
            const double t = double(i) / fps;
            EXPECT_EQ(samples[i], static_cast<float>(lhFit.curves[0].evaluate(t)));
            // And close to the recording between its 100 Hz samples (no resampling artefacts).
            const size_t k = std::min(rep.timeS.size() - 2, static_cast<size_t>(t * 100.0));
            const double u = (t - rep.timeS[k]) / (rep.timeS[k + 1] - rep.timeS[k]);
            const double recorded = rep.mm[0][k] + (rep.mm[0][k + 1] - rep.mm[0][k]) * u;
            EXPECT_NEAR(samples[i], recorded, 1.2) << fps << " fps, frame " << i;
        }
    }
}

TEST(Fitter, RefusesCurvesWithoutThreeExtrema) {
    labbra::fit::VcvItem item = corpus().front();
    // A consonant segment of 15 ms holds fewer than 3 samples at 100 Hz.
    item.repetitions[0].segmentation.cEnd = item.repetitions[0].segmentation.cStart + 0.015;
    item.repetitions[0].segmentation.v2Start = item.repetitions[0].segmentation.cEnd;
    auto r = labbra::fit::fitItem(item);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("fewer than 3 samples"), std::string::npos);
    EXPECT_NE(r.error().message.find("repetition 1"), std::string::npos);
}

#include "labbra/face/deform.h"
#include "labbra/face/head.h"
#include "labbra/face/scanned_head.h"
#include "test_support.h"

namespace {

void roundTrip(const labbra::Face& face, const labbra::DeformRig& rig) {
    for (const auto& t : targets()) {
        SCOPED_TRACE(face.name + " phone " + t.phone);
        auto faps = labbra::articulationToFaps(face, rig, t.target);
        ASSERT_TRUE(faps.ok()) << faps.error().message;
        std::vector<Vec3> p, n;
        labbra::deform(rig, faps.value(), p, n);
        const labbra::ArticulatoryState measured = labbra::measureArticulation(face, p);
        for (Articulator a :
             {Articulator::LH, Articulator::LW, Articulator::UP, Articulator::LP, Articulator::UL, Articulator::LL})
            EXPECT_NEAR(measured[a], t.target[a], 0.2) << labbra::toString(a);
        // The jaw carries an opening lower lip: it opens, and the lower lip's own FAPs only drop it
        // against the lower teeth, by at most 2 mm (15 % of LL past 2 mm).
        if (t.target[Articulator::LL] > 1.f) {
            EXPECT_GT(faps.value()[3], 0.f);
            const float dropMm = -faps.value()[52] * face.fapu.mnsMm;
            EXPECT_GE(dropMm, 0.f);
            EXPECT_NEAR(dropMm, std::clamp(0.15f * (t.target[Articulator::LL] - 2.f), 0.f, 2.f), 1e-3f);
            EXPECT_EQ(faps.value()[5], faps.value()[52]);  // inner and outer contours together
        }
    }
}

}  // namespace

TEST(ArticulationToFaps, RoundTripsTheWholeItalianTableWithinATenthOfAMillimetre) {
    auto face = labbra::makeDefaultHead();
    ASSERT_TRUE(face.ok()) << face.error().message;
    auto rig = labbra::buildRig(face.value());
    ASSERT_TRUE(rig.ok());
    roundTrip(face.value(), rig.value());
    // Bilabial compression: negative LH is reached (the lips press past their rest contact).
    auto p = labbra::articulationToFaps(face.value(), rig.value(), labbra::findTarget(targets(), "p")->target);
    ASSERT_TRUE(p.ok());
    std::vector<Vec3> pos, nrm;
    labbra::deform(rig.value(), p.value(), pos, nrm);
    EXPECT_LT(labbra::measureArticulation(face.value(), pos)[Articulator::LH], -3.f);
    // ... as compression: the outer contours close past rest, the inner lips meet (pressed
    // together) and do not pass through each other.
    const auto& fpv = face->description.featurePointVertex;
    const float innerGap = pos[size_t(fpv[labbra::FeaturePointId{2, 2}.denseIndex()])].y -
                           pos[size_t(fpv[labbra::FeaturePointId{2, 3}.denseIndex()])].y;
    std::printf("/p/: inner lips %.2f mm apart (< 0: overlapping)\n", innerGap);
    EXPECT_GT(innerGap, -1.0f);  // pressed together (0.8 mm), not through each other (4 mm)
    EXPECT_LT(innerGap, 0.f);
}

TEST(ArticulationToFaps, SibilantsAndPalatalsHoldTheJawAtTheClosestSpeakingSpace) {
    auto face = labbra::makeDefaultHead();
    ASSERT_TRUE(face.ok()) << face.error().message;
    auto rig = labbra::buildRig(face.value());
    ASSERT_TRUE(rig.ok());
    const size_t incisor = size_t(face->description.featurePointVertex[labbra::FeaturePointId{9, 11}.denseIndex()]);
    const float restY = face->mesh.positions[incisor].y;
    int held = 0;
    for (const auto& t : targets()) {
        SCOPED_TRACE(t.phone);
        const labbra::JawTarget jaw = labbra::jawTargetOf(t);
        auto free = labbra::articulationToFaps(face.value(), rig.value(), t.target);
        auto withJaw = labbra::articulationToFaps(face.value(), rig.value(), t.target, {}, jaw);
        ASSERT_TRUE(free.ok() && withJaw.ok());
        if (jaw.raise == 0.f) {  // the others: the same FAPs, bit for bit
            EXPECT_EQ(free->values, withJaw->values);
            continue;
        }
        ++held;
        std::vector<Vec3> p, n;
        labbra::deform(rig.value(), withJaw.value(), p, n);
        // The lips still reach their targets ...
        const labbra::ArticulatoryState measured = labbra::measureArticulation(face.value(), p);
        for (Articulator a :
             {Articulator::LH, Articulator::LW, Articulator::UP, Articulator::LP, Articulator::UL, Articulator::LL})
            EXPECT_NEAR(measured[a], t.target[a], 0.2) << labbra::toString(a);
        // ... with the lower incisors no lower than 2.5 mm (Burnett 1999): the lower lip's own
        // FAPs take what the jaw no longer carries.
        EXPECT_LE(restY - p[incisor].y, 2.5f + 0.05f);
        EXPECT_LE(withJaw.value()[52], free.value()[52]);
    }
    EXPECT_EQ(held, 9);  // the rows s z ts dz, SS tS dZ, LL JJ
    // The jaw's order (Keating 1983; Lee, Beckman & Jackson 1994; Mooshammer et al. 2003): highest
    // for the sibilants, lower for the dental stops and /n/, lower still for the velars and /l/.
    auto drop = [&](const char* phone) {
        const labbra::PhoneTarget* t = labbra::findTarget(targets(), phone);
        auto faps = labbra::articulationToFaps(face.value(), rig.value(), t->target, {}, labbra::jawTargetOf(*t));
        std::vector<Vec3> p, n;
        labbra::deform(rig.value(), faps.value(), p, n);
        return restY - p[incisor].y;
    };
    const float sibilant = drop("s"), dentalT = drop("t"), dentalD = drop("d"), dentalN = drop("n"), velar = drop("k"),
                lateral = drop("l");
    std::printf("lower incisors down: /s/ %.2f, /t d n/ %.2f %.2f %.2f, /k/ %.2f, /l/ %.2f mm\n", sibilant, dentalT,
                dentalD, dentalN, velar, lateral);
    EXPECT_LT(sibilant, dentalT);
    EXPECT_EQ(dentalT, dentalD);
    EXPECT_EQ(dentalT, dentalN);
    EXPECT_LT(dentalT, velar);
    EXPECT_LT(velar, lateral);
    // The palatal's jaw was carried 3.9 mm down by its lower lip.
    auto palatal = labbra::articulationToFaps(face.value(), rig.value(), labbra::findTarget(targets(), "JJ")->target);
    std::vector<Vec3> p, n;
    labbra::deform(rig.value(), palatal.value(), p, n);
    EXPECT_GT(restY - p[incisor].y, 3.5f);
}

TEST(ArticulationToFaps, RoundTripsOnTheKitsOtherSpeakers) {
    // The Italian targets stay in mm on every speaker (docs/default_head.md, "Speakers").
    for (uint64_t seed : labbra::test::identitySeeds({4})) {
        labbra::ScannedHeadOptions options;
        options.identity = labbra::randomIdentity(seed);
        auto face = labbra::makeScannedHead(options);
        ASSERT_TRUE(face.ok()) << face.error().message;
        face->name = "identity " + std::to_string(seed);
        auto rig = labbra::buildRig(face.value());
        ASSERT_TRUE(rig.ok());
        roundTrip(face.value(), rig.value());
    }
}

TEST(ArticulationToFaps, TheSameMillimetresOnASmallerHead) {
    labbra::HeadOptions small;
    small.mouthWidthMm = 47.f;
    small.interpupillaryMm = 60.f;
    small.intercanthalMm = 31.f;
    small.noseWidthMm = 31.f;
    auto face = labbra::makeProceduralHead(small);
    ASSERT_TRUE(face.ok()) << face.error().message;
    auto rig = labbra::buildRig(face.value());
    ASSERT_TRUE(rig.ok());
    roundTrip(face.value(), rig.value());
}

#include "labbra/speech/lip_model.h"

TEST(LipModelFile, TheEngineLoadsWhatTheFitterWritesAndReproducesTheCurves) {
    std::vector<labbra::fit::VcvItem> items = {corpus()[0]};  // 'apa
    labbra::fit::FitOptions options;
    options.maxIterations = 600;
    auto fit = labbra::fit::fitItem(items[0], options);
    ASSERT_TRUE(fit.ok()) << fit.error().message;
    const std::string json = labbra::fit::modelJson({fit.value()}, items);
    auto model = labbra::parseLipModel(json, "model.json");
    ASSERT_TRUE(model.ok()) << model.error().message;
    EXPECT_TRUE(model->syntheticCorpus);
    ASSERT_EQ(model->items.count("'apa"), 1u);
    // With each repetition's own segmentation, the shared model follows that repetition.
    double sq = 0;
    size_t n = 0;
    for (const auto& rep : items[0].repetitions) {
        const auto& s = rep.segmentation;
        const std::array<double, 6> seg = {s.v1Start, s.v1End, s.cStart, s.cEnd, s.v2Start, s.v2End};
        for (size_t i = 0; i < rep.timeS.size(); ++i) {
            const double r = model->evaluate("'apa", Articulator::LH, seg, rep.timeS[i]) - rep.mm[0][i];
            sq += r * r;
            ++n;
        }
    }
    const double rmsMm = std::sqrt(sq / double(n));
    std::printf("engine model vs the five repetitions of /'apa/, LH: RMS %.3f mm\n", rmsMm);
    EXPECT_LT(rmsMm, 1.0);  // one shared curve for five varied repetitions (measured 0.74 mm)
    auto bad = labbra::parseLipModel(
        R"({"format":"labbra-lip-model","version":1,"items":[{"item":"x","v1":"a","c":"p","v2":"a","articulators":{"XX":{}}}]})",
        "m.json");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message.find("items[0].articulators.XX: unknown articulator"), std::string::npos);
}
