// The synthetic VCV corpus: ELITE-like curves generated from the target table, since the real
// Padova recordings are not public. Every file it writes says SYNTHETIC.
#include <cmath>
#include <random>

#include "labbra/fitting/fitting.h"
#include "util/options.h"

namespace labbra::fit {

bool SyntheticOptions::isValid(std::string* why) const {
    if (repetitions < 1 || repetitions > 50) return invalid(why, "repetitions must be in [1, 50]");
    if (!(rateHz >= 50 && rateHz <= 1000)) return invalid(why, "rateHz must be in [50, 1000]");
    if (!(noiseMm >= 0 && noiseMm <= 2)) return invalid(why, "noiseMm must be in [0, 2]");
    if (!(durationJitter >= 0 && durationJitter <= 0.3)) return invalid(why, "durationJitter must be in [0, 0.3]");
    return true;
}

std::vector<std::array<std::string, 3>> defaultItems() {
    std::vector<std::array<std::string, 3>> items;
    // The 21 Italian consonants in /'aCa/ (seed paper, figure 10).
    for (const char* c : {"p",  "b",  "t",  "d",  "k", "g", "f",  "v", "s",  "z", "SS",
                          "ts", "dz", "tS", "dZ", "m", "n", "JJ", "l", "LL", "r"})
        items.push_back({"a1", c, "a"});
    // The preferred consonants of the identification tests in /i/ and /u/ contexts.
    for (const char* v : {"i", "u"})
        for (const char* c : {"p", "f", "t", "s", "l", "LL", "SS"}) items.push_back({std::string(v) + "1", c, v});
    return items;
}

namespace {

// Lips follow the neighbouring vowel where the consonant does not need them: the bilabials and
// labiodentals resist (they must close or tuck the lip), the tongue consonants take most of the
// vowel's rounding and spreading.
double coarticulation(const std::string& c) {
    if (c == "p" || c == "b" || c == "m" || c == "f" || c == "v") return 0.2;
    return 0.6;
}

// C1 smooth interpolation through keys (cosine ease between consecutive keys): the curve has its
// extrema at the keys where the direction changes, like the ELITE curves of the paper.
double easeThrough(const std::vector<std::pair<double, double>>& keys, double t) {
    if (t <= keys.front().first) return keys.front().second;
    for (size_t i = 1; i < keys.size(); ++i)
        if (t <= keys[i].first) {
            const double u = (t - keys[i - 1].first) / (keys[i].first - keys[i - 1].first);
            const double s = 0.5 - 0.5 * std::cos(u * 3.14159265358979);
            return keys[i - 1].second + (keys[i].second - keys[i - 1].second) * s;
        }
    return keys.back().second;
}

}  // namespace

Result<std::vector<VcvItem>> generateSyntheticCorpus(const std::vector<PhoneTarget>& targets,
                                                     const SyntheticOptions& o) {
    std::string why;
    if (!o.isValid(&why)) return makeError("SyntheticOptions: " + why);
    std::mt19937 rng(o.seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::normal_distribution<double> gauss(0.0, 1.0);
    const PhoneTarget* a = findTarget(targets, "a");
    if (!a) return makeError("synthetic corpus: the target table has no 'a'");
    std::vector<VcvItem> corpus;
    for (const auto& [v1, c, v2] : defaultItems()) {
        const PhoneTarget* tv1 = findTarget(targets, v1);
        const PhoneTarget* tc = findTarget(targets, c);
        const PhoneTarget* tv2 = findTarget(targets, v2);
        if (!tv1 || !tc || !tv2)
            return makeError("synthetic corpus: the target table lacks " + v1 + ", " + c + " or " + v2);
        VcvItem item;
        item.name = "'" + v1.substr(0, 1) + (c == "SS" ? "S" : c) + v2;
        item.v1 = v1;
        item.c = c;
        item.v2 = v2;
        item.rateHz = o.rateHz;
        item.synthetic = true;
        // The consonant's target in this vowel context (lips coarticulate with the vowel).
        ArticulatoryState ct = tc->target;
        for (Articulator ar : kArticulators) {
            const double k = coarticulation(c) *
                             (ar == Articulator::LH || ar == Articulator::UL || ar == Articulator::LL ? 0.3 : 1.0);
            ct[ar] = static_cast<float>(tc->target[ar] + k * (tv2->target[ar] - a->target[ar]));
        }
        ct[Articulator::LH] = ct[Articulator::UL] + ct[Articulator::LL];
        item.generatorConsonantTarget = ct;
        for (int r = 0; r < o.repetitions; ++r) {
            auto jitter = [&](double d) { return d * (1.0 + o.durationJitter * (2.0 * unit(rng) - 1.0)); };
            // Stressed V1 ~200 ms, singleton C ~110 ms (longer for the affricates), V2 ~160 ms.
            const double lead = jitter(0.18), d1 = jitter(0.20),
                         dc = jitter(c == "ts" || c == "dz" || c == "tS" || c == "dZ" ? 0.14 : 0.11), d2 = jitter(0.16),
                         tail = jitter(0.2);
            Segmentation s;
            s.v1Start = lead;
            s.v1End = s.cStart = lead + d1;
            s.cEnd = s.v2Start = s.cStart + dc;
            s.v2End = s.v2Start + d2;
            const double total = s.v2End + tail;
            // The consonant's articulatory target falls at 20-45 % of its acoustic duration.
            const double cFraction = 0.2 + 0.25 * unit(rng);
            const double tV1 = s.v1Start + d1 * (0.45 + 0.15 * unit(rng));
            const double tC = s.cStart + dc * cFraction;
            const double tV2 = s.v2Start + d2 * (0.4 + 0.15 * unit(rng));
            Repetition rep;
            rep.segmentation = s;
            item.generatorConsonantTimeS.push_back(tC);
            const int n = static_cast<int>(std::floor(total * o.rateHz)) + 1;
            for (int i = 0; i < n; ++i) rep.timeS.push_back(i / o.rateHz);
            ArticulatoryState placed;
            for (Articulator ar : kArticulators) {
                // Small target variability between repetitions (2 % plus 0.05 mm).
                auto vary = [&](double v) { return v * (1.0 + 0.02 * gauss(rng)) + 0.05 * gauss(rng); };
                const double keyV1 = vary(tv1->target[ar]), keyC = vary(ct[ar]), keyV2 = vary(tv2->target[ar]);
                placed[ar] = static_cast<float>(keyC);
                const std::vector<std::pair<double, double>> keys = {
                    {0.0, 0.0},   {tV1 - 0.17, 0.0}, {tV1, keyV1},      {tC, keyC},
                    {tV2, keyV2}, {tV2 + 0.2, 0.0},  {total + 1.0, 0.0}};
                auto& out = rep.mm[static_cast<size_t>(ar)];
                // UL and LL are measured separately and LH is their sum: give each 1/sqrt(2) of
                // the noise so that every channel, LH included, carries ~noiseMm.
                const bool half = ar == Articulator::UL || ar == Articulator::LL;
                const double sd = half ? o.noiseMm / std::sqrt(2.0) : o.noiseMm;
                for (double t : rep.timeS) out.push_back(static_cast<float>(easeThrough(keys, t) + sd * gauss(rng)));
            }
            placed[Articulator::LH] = placed[Articulator::UL] + placed[Articulator::LL];
            item.generatorConsonantValues.push_back(placed);
            // LH is UL + LL by definition: keep the measured channels consistent (noise included).
            auto& lh = rep.mm[static_cast<size_t>(Articulator::LH)];
            for (size_t i = 0; i < lh.size(); ++i)
                lh[i] =
                    rep.mm[static_cast<size_t>(Articulator::UL)][i] + rep.mm[static_cast<size_t>(Articulator::LL)][i];
            item.repetitions.push_back(std::move(rep));
        }
        corpus.push_back(std::move(item));
    }
    return corpus;
}

}  // namespace labbra::fit
