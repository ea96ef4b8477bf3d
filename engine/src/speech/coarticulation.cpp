// Coarticulation: phones -> gestures -> per-parameter kernels -> trajectories (coarticulation.h).
#include "labbra/speech/coarticulation.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "embedded_data.h"
#include "util/options.h"

namespace labbra {

bool CoarticulationOptions::isValid(std::string* why) const {
    if (!(minHoldS >= 0.0 && minHoldS <= 0.2)) return invalid(why, "minHoldS must be in [0, 0.2] s");
    if (!(consonantTargetMin >= 0.0 && consonantTargetMin <= consonantTargetMax && consonantTargetMax <= 1.0))
        return invalid(why, "consonant target fractions must satisfy 0 <= min <= max <= 1");
    return true;
}

Result<LipModel> italianLipModel() {
    return parseLipModel(embedded::italian_lip_model_json(), "engine/data/italian/lip_model.json");
}

namespace {

// The six independent parameters; LH is UL + LL.
constexpr std::array<Articulator, 6> kParameters = {Articulator::UL, Articulator::LL, Articulator::LW,
                                                    Articulator::UP, Articulator::LP, Articulator::JAW};
size_t slot(Articulator a) { return static_cast<size_t>(a); }
bool isRounding(Articulator a) { return a == Articulator::LW || a == Articulator::UP || a == Articulator::LP; }

char vowelLetter(const PhoneInfo* p) {
    if (!p || p->phoneClass != PhoneClass::Vowel) return 0;
    return static_cast<char>(std::tolower(static_cast<unsigned char>(p->festival[0])));
}

// What the fitted model says about a phone in a context: its target value, where the target falls
// in its segment and the width of its kernels.
struct ModelFacts {
    bool found = false;
    double valueMm = 0, fraction = 0.5, widthS = 0.06;
};

class ModelView {
public:
    explicit ModelView(const LipModel& m) : model_(m) {}

    // The consonant (table name) between vowels with these letters ('a', 'i', 'u'; 0 for a pause).
    const LipItemModel* consonantItem(std::string_view c, char before, char after) const {
        const LipItemModel* aContext = nullptr;
        for (const auto& [name, item] : model_.items) {
            if (item.c != c) continue;
            const char v1 = item.v1.empty() ? 0 : item.v1[0], v2 = item.v2.empty() ? 0 : item.v2[0];
            if (v1 == before && v2 == after) return &item;
            if (v1 == 'a' && v2 == 'a') aContext = &item;
        }
        return aContext;
    }
    // A vowel (table name): mean over the items where it is V1 (stressed) or V2 (unstressed).
    ModelFacts vowel(std::string_view v, Articulator a) const {
        ModelFacts f;
        int n = 0;
        double value = 0, fraction = 0, width = 0;
        for (const auto& [name, item] : model_.items) {
            const int group = item.v1 == v ? 0 : item.v2 == v ? 2 : -1;
            if (group < 0) continue;
            auto at = item.articulators.find(a);
            if (at == item.articulators.end()) continue;
            const LipExtremum& e = at->second[static_cast<size_t>(group)];
            value += e.valueMm;
            fraction += e.fraction;
            width += e.widthS();
            ++n;
        }
        if (n == 0) return f;
        return {true, value / n, fraction / n, width / n};
    }
    static ModelFacts consonant(const LipItemModel* item, Articulator a) {
        if (!item) return {};
        auto at = item->articulators.find(a);
        if (at == item->articulators.end()) return {};
        const LipExtremum& e = at->second[1];
        return {true, e.valueMm, e.fraction, e.widthS()};
    }
    static double vowelOf(const LipItemModel* item, Articulator a, int group) {
        auto at = item->articulators.find(a);
        return at == item->articulators.end() ? 0.0 : at->second[static_cast<size_t>(group)].valueMm;
    }

private:
    const LipModel& model_;
};

// Who gives way when a transition would be faster than the articulators move (fast speech
// undershoots): a tongue consonant's lips least (they only ride on the jaw), then vowels and
// glides, then the lips at rest, then the protrusion of the postalveolars, and the labial holds
// never.
constexpr int kNeverYields = 5;
int stiffness(const Gesture& g, Articulator a) {
    const PhoneInfo& p = *g.phone;
    if (p.phoneClass == PhoneClass::Pause) return 3;
    if (p.phoneClass == PhoneClass::Vowel || p.phoneClass == PhoneClass::Glide) return 2;
    if (p.lipPlace == LipPlace::Bilabial && (a == Articulator::UL || a == Articulator::LL || a == Articulator::JAW))
        return kNeverYields;
    if (p.lipPlace == LipPlace::Labiodental && (a == Articulator::LL || a == Articulator::LP)) return kNeverYields;
    if (p.lipPlace == LipPlace::Postalveolar && isRounding(a)) return 4;
    return 1;
}

bool holdsParameter(const Gesture& g, Articulator a) {
    if (g.phone->phoneClass == PhoneClass::Pause) return true;
    if (g.phone->lipPlace == LipPlace::Bilabial)
        return a == Articulator::UL || a == Articulator::LL || a == Articulator::JAW;
    if (g.phone->lipPlace == LipPlace::Labiodental) return a == Articulator::LL || a == Articulator::LP;
    return false;
}

}  // namespace

double ArticulatoryTrajectory::evaluateOne(size_t p, double t) const {
    const std::vector<Kernel>& ks = kernels_[p];
    if (ks.empty()) return 0.0;
    // Kernels are sorted by centre; only those within reach contribute (weights below e^-30 are
    // left out the same way at every time, so the function stays a pure function of t).
    auto first =
        std::lower_bound(ks.begin(), ks.end(), t - maxReachS_, [](const Kernel& k, double v) { return k.centreS < v; });
    auto last =
        std::upper_bound(ks.begin(), ks.end(), t + maxReachS_, [](double v, const Kernel& k) { return v < k.centreS; });
    if (first == last)
        return t < ks.front().centreS  ? ks.front().amplitude
               : t > ks.back().centreS ? ks.back().amplitude
                                       : first->amplitude;
    const bool cm = model_ == CoarticulationModel::CohenMassaro;
    auto distance = [&](const Kernel& k) { return std::max(0.0, std::fabs(t - k.centreS) - k.holdS); };
    // Cohen-Massaro resistance (Cosi et al. 2002): D'_r = D_r prod_{s != r} (1 - R_s(t)), R_s the
    // resistance inside s's hold, fading over 15 ms outside it. The product over all s, divided by
    // r's own factor, gives each r's suppression.
    double allResist = 1.0;
    if (cm)
        for (auto k = first; k != last; ++k)
            if (k->resistance > 0) {
                const double d = distance(*k);
                allResist *= 1.0 - k->resistance * std::exp(-(d * d) / (0.015 * 0.015));
            }
    double num = 0, den = 0;
    for (auto k = first; k != last; ++k) {
        const double d = distance(*k);
        const double width = t < k->centreS ? k->widthBeforeS : k->widthAfterS;
        double w;
        if (cm) {
            // D = alpha exp(-theta |tau|^c) with c = 1 and theta = 1 / width (Cohen & Massaro 1993).
            w = k->dominance * std::exp(-d / width);
            const double own = k->resistance > 0 ? 1.0 - k->resistance * std::exp(-(d * d) / (0.015 * 0.015)) : 1.0;
            w *= allResist / own;
        } else {
            w = std::exp(-(d * d) / (width * width));  // the paper's Gaussian kernel
        }
        num += w * k->amplitude;
        den += w;
    }
    if (!(den > 1e-250)) {
        // Far from every kernel: the nearest one holds.
        auto best = first;
        for (auto k = first; k != last; ++k)
            if (std::fabs(k->centreS - t) < std::fabs(best->centreS - t)) best = k;
        return best->amplitude;
    }
    return num / den;
}

ArticulatoryState ArticulatoryTrajectory::evaluate(double t) const {
    ArticulatoryState s;
    for (size_t p = 0; p < kParameters.size(); ++p) s[kParameters[p]] = static_cast<float>(evaluateOne(p, t));
    s[Articulator::LH] = s[Articulator::UL] + s[Articulator::LL];
    return s;
}

namespace {

// Where each TonguePlace puts the tongue: tip raise, tip retraction (both as fractions of the way
// to the alveolar ridge) and body raise (fraction of the way to the palate). Apical consonants
// touch the ridge; sibilants stop just short of it; the postalveolars raise the blade behind it;
// the palatals press the body up with the tip down; the velars raise only the back.
// The dominance (Cohen & Massaro's alpha) says how strongly a phone holds the tongue against its
// neighbours: a contact consonant must make its contact, as a bilabial must close, while a vowel
// barely constrains the tip.
struct TongueTarget {
    TongueState state;
    double dominance = 1.0;
};
std::optional<TongueTarget> tongueTarget(TonguePlace place) {
    switch (place) {
        case TonguePlace::Free: return std::nullopt;
        case TonguePlace::Low: return TongueTarget{{0.f, 0.f, 0.f}, 1.0};
        case TonguePlace::Apical: return TongueTarget{{1.f, 1.f, 0.2f}, 12.0};
        case TonguePlace::Sibilant: return TongueTarget{{0.8f, 0.5f, 0.2f}, 8.0};
        case TonguePlace::Postalveolar: return TongueTarget{{0.75f, 1.f, 0.4f}, 8.0};
        case TonguePlace::Palatal: return TongueTarget{{0.15f, 0.f, 1.f}, 6.0};
        case TonguePlace::Velar: return TongueTarget{{0.f, 0.f, 0.5f}, 3.0};
    }
    return std::nullopt;
}

// How far t lies outside the middle half of a gesture's phone (0 inside it): the tongue's and the
// jaw's holds are flat there and fall off as Gaussians of this distance.
double outsideMiddleHalf(const Gesture& g, double t) {
    return std::max(0.0, std::fabs(t - 0.5 * (g.startS + g.endS)) - 0.25 * (g.endS - g.startS));
}

}  // namespace

TongueState tongueAt(const ArticulatoryTrajectory& trajectory, double t) {
    const auto& gestures = trajectory.gestures();
    // Gestures are in time order; those ending long before t or starting long after weigh < e^-30.
    constexpr double kReachS = 0.6;
    auto it = std::lower_bound(gestures.begin(), gestures.end(), t - kReachS,
                               [](const Gesture& g, double v) { return g.endS < v; });
    double weightSum = 0, tip = 0, back = 0, body = 0;
    for (; it != gestures.end() && it->startS <= t + kReachS; ++it) {
        if (!it->phone) continue;
        const auto target = tongueTarget(it->phone->tongue);
        if (!target) continue;
        // Flat over the middle half of the phone, then a Gaussian as wide as half the phone.
        const double outside = outsideMiddleHalf(*it, t);
        const double width = std::max(0.03, 0.5 * (it->endS - it->startS));
        const double w = target->dominance * std::exp(-(outside * outside) / (width * width));
        weightSum += w;
        tip += w * target->state.tipRaise;
        back += w * target->state.tipBack;
        body += w * target->state.bodyRaise;
    }
    if (weightSum < 1e-9) return {};
    return {static_cast<float>(tip / weightSum), static_cast<float>(back / weightSum),
            static_cast<float>(body / weightSum)};
}

JawTarget jawAt(const ArticulatoryTrajectory& trajectory, double t) {
    const auto& gestures = trajectory.gestures();
    // A raise ends 5 widths past its phone's middle half (e^-25), at most 0.5 s past its end:
    // every gesture that can reach t is scanned.
    constexpr double kMaxWidthS = 0.1, kReachS = 5 * kMaxWidthS + 0.1;
    auto it = std::lower_bound(gestures.begin(), gestures.end(), t - kReachS,
                               [](const Gesture& g, double v) { return g.endS < v; });
    double raiseMax = 0, raiseSum = 0, dropSum = 0;
    for (; it != gestures.end() && it->startS <= t + kReachS; ++it) {
        const JawTarget& target = it->jaw;
        if (target.raise <= 0.f) continue;
        const double outside = outsideMiddleHalf(*it, t);
        // Narrower than the tongue's reach: nothing else competes for the jaw's split, so a
        // wider tail would hold the jaw up through the middle of the vowels around.
        const double width = std::clamp(0.25 * (it->endS - it->startS), 0.02, kMaxWidthS);
        if (outside >= 5 * width) continue;
        const double raise = std::exp(-(outside * outside) / (width * width)) * double(target.raise);
        // Neighbouring holders (/ssa/, /ʃʃ/...): the strongest raise, their drops weighted by
        // their raises, so that a handover between different drops is continuous.
        raiseMax = std::max(raiseMax, raise);
        raiseSum += raise;
        dropSum += raise * double(target.incisorDropMm);
    }
    if (raiseSum <= 0) return {};
    return {static_cast<float>(raiseMax), static_cast<float>(dropSum / raiseSum)};
}

std::string_view ArticulatoryTrajectory::phoneAt(double t) const {
    if (phones_.empty()) return "#";
    auto it =
        std::upper_bound(phones_.begin(), phones_.end(), t, [](double v, const PhoneSegment& p) { return v < p.endS; });
    if (it == phones_.end()) return "#";
    return t < it->startS ? std::string_view("#") : std::string_view(it->phone);
}

namespace {

// Step 1: the phones as gestures. Geminates and homorganic labial pairs are one gesture.
Result<std::vector<Gesture>> mergeIntoGestures(const Alignment& alignment) {
    std::vector<Gesture> gs;
    for (size_t i = 0; i < alignment.phones.size(); ++i) {
        const PhoneSegment& seg = alignment.phones[i];
        const PhoneInfo* info = findPhone(seg.phone);
        if (!info)
            return makeError("coarticulation: phone " + std::to_string(i + 1) + " '" + seg.phone +
                             "' is not an Italian phone");
        if (!(seg.endS > seg.startS) || (i > 0 && seg.startS < alignment.phones[i - 1].endS - 1e-6))
            return makeError("coarticulation: phone " + std::to_string(i + 1) + " '" + seg.phone +
                             "' has times out of order");
        if (!gs.empty()) {
            Gesture& prev = gs.back();
            const bool contiguous = seg.startS <= prev.endS + 1e-6;
            const bool samePause = info->phoneClass == PhoneClass::Pause && prev.phone->phoneClass == PhoneClass::Pause;
            const bool geminate = info->phoneClass == PhoneClass::Consonant && prev.phone == info;
            const bool homorganic = info->phoneClass == PhoneClass::Consonant &&
                                    prev.phone->phoneClass == PhoneClass::Consonant &&
                                    (info->lipPlace == LipPlace::Bilabial || info->lipPlace == LipPlace::Labiodental) &&
                                    prev.phone->lipPlace == info->lipPlace;
            if (contiguous && (samePause || geminate || homorganic)) {
                prev.endS = seg.endS;
                prev.label += " " + seg.phone;
                if (homorganic && !geminate) prev.phone = info;  // "m p": the closure ends as the stop
                continue;
            }
        }
        Gesture g;
        g.label = seg.phone;
        g.phone = info;
        g.startS = seg.startS;
        g.endS = seg.endS;
        gs.push_back(std::move(g));
    }
    return gs;
}

// Step 2: each gesture's target, time and width from the fitted model for its context; `widths`
// gets the natural width of each gesture per parameter.
Status placeTargets(std::vector<Gesture>& gs, std::vector<std::array<double, 6>>& widths,
                    const std::vector<PhoneTarget>& table, const LipModel& lipModel, const CoarticulationOptions& o) {
    widths.assign(gs.size(), {});
    const ModelView view(lipModel);
    auto neighbourVowel = [&](size_t i, int step) -> const Gesture* {
        for (ptrdiff_t j = ptrdiff_t(i) + step; j >= 0 && j < ptrdiff_t(gs.size()); j += step) {
            const PhoneClass c = gs[size_t(j)].phone->phoneClass;
            if (c == PhoneClass::Vowel || c == PhoneClass::Pause) return &gs[size_t(j)];
        }
        return nullptr;
    };
    // Vowels and pauses first: a consonant's opening depends on its vowels'.
    std::vector<size_t> order;
    for (int pass = 0; pass < 2; ++pass)
        for (size_t i = 0; i < gs.size(); ++i) {
            const PhoneClass c = gs[i].phone->phoneClass;
            if ((c == PhoneClass::Vowel || c == PhoneClass::Pause) == (pass == 0)) order.push_back(i);
        }
    for (size_t i : order) {
        Gesture& g = gs[i];
        const PhoneInfo& p = *g.phone;
        const double dur = g.endS - g.startS;
        if (p.phoneClass == PhoneClass::Pause) {
            g.specified.fill(true);  // the lips at rest
            g.targetS = 0.5 * (g.startS + g.endS);
            g.holdS = std::max(0.0, 0.5 * dur - 0.12);
            widths[i].fill(0.06);
            continue;
        }
        const PhoneTarget* t = findTarget(table, p.target);
        if (!t)
            return makeError("coarticulation: the target table has no row '" + std::string(p.target) + "' for phone '" +
                             g.label + "'");
        g.target = t->target;
        if (p.phoneClass == PhoneClass::Consonant) g.jaw = jawTargetOf(*t);
        for (Articulator a : kArticulators) g.specified[slot(a)] = true;
        double fraction = t->apexFraction, width = 0.06;
        if (p.phoneClass == PhoneClass::Vowel) {
            int n = 0;
            double f = 0, w = 0;
            for (size_t k = 0; k < kParameters.size(); ++k) {
                const ModelFacts m = view.vowel(p.target, kParameters[k]);
                if (!m.found) continue;
                g.target[kParameters[k]] = static_cast<float>(m.valueMm);
                widths[i][k] = m.widthS;
                f += m.fraction;
                w += m.widthS;
                ++n;
            }
            if (n > 0) {
                fraction = f / n;
                width = w / n;
            }
            for (size_t k = 0; k < kParameters.size(); ++k)
                if (widths[i][k] == 0) widths[i][k] = width;
            fraction = std::clamp(fraction, 0.2, 0.8);
        } else {
            const Gesture* before = neighbourVowel(i, -1);
            const Gesture* after = neighbourVowel(i, +1);
            const char vb = before ? vowelLetter(before->phone) : 0, va = after ? vowelLetter(after->phone) : 0;
            const LipItemModel* item = view.consonantItem(p.target, vb, va);
            const bool exactContext =
                item && item->v1.size() && item->v1[0] == vb && item->v2.size() && item->v2[0] == va;
            int n = 0;
            double f = 0;
            for (size_t k = 0; k < kParameters.size(); ++k) {
                const Articulator a = kParameters[k];
                const ModelFacts m = ModelView::consonant(item, a);
                widths[i][k] = m.found ? m.widthS : 0.05;
                if (!m.found) continue;
                double value = m.valueMm;
                const bool opening = a == Articulator::UL || a == Articulator::LL || a == Articulator::JAW;
                // A tongue consonant rides on its vowels' jaw: outside the fitted contexts its
                // opening is the /aCa/ value scaled by the neighbouring vowels' opening (a pause
                // counts as closed).
                if (!exactContext && opening && p.lipPlace != LipPlace::Bilabial &&
                    p.lipPlace != LipPlace::Labiodental) {
                    const double aOpening = 0.5 * (ModelView::vowelOf(item, a, 0) + ModelView::vowelOf(item, a, 2));
                    auto openingOf = [&](const Gesture* v) { return v ? double(v->target[a]) : 0.0; };
                    const double context = 0.5 * (openingOf(before) + openingOf(after));
                    if (std::fabs(aOpening) > 1e-3) value *= std::clamp(context / aOpening, 0.0, 1.5);
                }
                g.target[a] = static_cast<float>(value);
                f += m.fraction;
                ++n;
            }
            if (n > 0) fraction = f / n;
            fraction = std::clamp(fraction, o.consonantTargetMin, o.consonantTargetMax);
            // Consonants leave what the lips do not need to their vowels: rounding and
            // protrusion anticipate across them (look-ahead). The labials and the protruded
            // postalveolars specify their own.
            for (Articulator a : {Articulator::LW, Articulator::UP, Articulator::LP}) g.specified[slot(a)] = false;
            if (p.lipPlace == LipPlace::Labiodental) g.specified[slot(Articulator::LP)] = true;
            if (p.lipPlace == LipPlace::Postalveolar || p.phoneClass == PhoneClass::Glide)
                for (Articulator a : {Articulator::LW, Articulator::UP, Articulator::LP}) g.specified[slot(a)] = true;
            if (p.lipPlace == LipPlace::Bilabial || p.lipPlace == LipPlace::Labiodental)
                g.holdS = std::max(0.5 * o.minHoldS + 0.003, 0.25 * dur);
        }
        g.targetS = g.startS + fraction * dur;
        g.target[Articulator::LH] = g.target[Articulator::UL] + g.target[Articulator::LL];
    }
    return {};
}

// Keeps the targets in time order, with room between holds.
void spaceHolds(std::vector<Gesture>& gs) {
    for (size_t i = 1; i < gs.size(); ++i) {
        Gesture &a = gs[i - 1], &b = gs[i];
        if (b.targetS < a.targetS + 0.012) b.targetS = a.targetS + 0.012;
        const double room = (b.targetS - a.targetS) - 0.010;
        if (a.holdS + b.holdS > room) {
            const double scale = std::max(0.0, room) / (a.holdS + b.holdS);
            a.holdS *= scale;
            b.holdS *= scale;
        }
    }
}

}  // namespace

// The parts of the trajectory that reach into its kernels.
struct TrajectoryBuilder {
    using Owners = std::array<std::vector<size_t>, kParameters.size()>;

    // Step 3: one kernel per gesture that specifies a parameter, shaped by the model (widths
    // from the fit, or Cohen-Massaro's dominance and resistance). Returns the owners: for each
    // parameter, the gestures its kernels belong to.
    static Owners shapeKernels(ArticulatoryTrajectory& out, const std::vector<Gesture>& gs,
                               const std::vector<std::array<double, 6>>& widths, const CoarticulationOptions& o) {
        const bool cm = o.model == CoarticulationModel::CohenMassaro;
        Owners ownersOf;
        for (size_t k = 0; k < kParameters.size(); ++k) {
            const Articulator a = kParameters[k];
            std::vector<size_t>& owners = ownersOf[k];
            for (size_t i = 0; i < gs.size(); ++i)
                if (gs[i].specified[slot(a)]) owners.push_back(i);
            std::vector<ArticulatoryTrajectory::Kernel>& ks = out.kernels_[k];
            for (size_t j = 0; j < owners.size(); ++j) {
                const Gesture& g = gs[owners[j]];
                ArticulatoryTrajectory::Kernel kern;
                kern.centreS = g.targetS;
                kern.holdS = holdsParameter(g, a) ? g.holdS : 0.0;
                kern.amplitude = g.target[a];
                ks.push_back(kern);
            }
            for (size_t j = 0; j < ks.size(); ++j) {
                const Gesture& g = gs[owners[j]];
                const double natural = widths[owners[j]][k];
                const bool rounded = isRounding(a) && g.phone->phoneClass != PhoneClass::Pause &&
                                     (g.target[Articulator::UP] > 0.3f || g.target[Articulator::LW] < -0.5f);
                auto gapTo = [&](size_t other) {
                    return std::max(0.004,
                                    std::fabs(ks[other].centreS - ks[j].centreS) - ks[other].holdS - ks[j].holdS);
                };
                if (cm) {
                    // Cohen-Massaro: theta = 1 / width; labials dominate and resist; rounding
                    // anticipates with a small theta<- (wide anticipatory side).
                    const bool labial = holdsParameter(g, a) && g.phone->phoneClass != PhoneClass::Pause;
                    ks[j].widthBeforeS = ks[j].widthAfterS = g.phone->phoneClass == PhoneClass::Vowel ? 0.06 : 0.04;
                    if (rounded) ks[j].widthBeforeS = 0.12;
                    ks[j].dominance = labial || rounded                          ? 1.0
                                      : g.phone->phoneClass == PhoneClass::Vowel ? 0.8
                                      : g.phone->phoneClass == PhoneClass::Pause ? 0.6
                                                                                 : 0.5;
                    ks[j].resistance = labial ? 0.98 : 0.0;
                    continue;
                }
                // Widths from the fitted model, kept between 0.35 and 0.6 of the gap to each
                // neighbour: wide enough that the curve does not sag between targets, narrow enough
                // that the amplitudes stay well determined (a diagonally dominant system).
                // Rounding and protrusion anticipate: a rounded target takes the widest
                // anticipatory side, its unrounded predecessor the narrowest carry-over.
                const double before = j > 0 ? gapTo(j - 1) : 0.5;
                const double after = j + 1 < ks.size() ? gapTo(j + 1) : 0.5;
                ks[j].widthBeforeS = std::clamp(natural, 0.35 * before, 0.6 * before);
                ks[j].widthAfterS = std::clamp(natural, 0.35 * after, 0.6 * after);
                if (rounded) ks[j].widthBeforeS = 0.6 * before;
                if (isRounding(a) && j + 1 < ks.size()) {
                    const Gesture& next = gs[owners[j + 1]];
                    const bool nextRounded =
                        next.phone->phoneClass != PhoneClass::Pause &&
                        (next.target[Articulator::UP] > 0.3f || next.target[Articulator::LW] < -0.5f);
                    if (nextRounded && !rounded) ks[j].widthAfterS = 0.35 * after;
                }
            }
            double reach = 0.0;
            for (const auto& kern : ks)
                reach = std::max(reach, kern.holdS + (cm ? 12.0 : 5.5) * std::max(kern.widthBeforeS, kern.widthAfterS));
            out.maxReachS_ = std::max(out.maxReachS_, reach);
        }
        return ownersOf;
    }

    // Step 4: the amplitudes solved so the curve passes through the targets, and the speeds
    // bounded (a target the articulator cannot reach in time is undershot); each gesture records
    // what it finally reaches.
    static void solveAmplitudes(ArticulatoryTrajectory& out, std::vector<Gesture>& gs, const Owners& ownersOf,
                                const CoarticulationOptions& o) {
        const bool cm = o.model == CoarticulationModel::CohenMassaro;
        // Pure function of time: maxReachS_ is fixed before any amplitude is solved.
        for (size_t k = 0; k < kParameters.size(); ++k) {
            const Articulator a = kParameters[k];
            std::vector<ArticulatoryTrajectory::Kernel>& ks = out.kernels_[k];
            const std::vector<size_t>& owners = ownersOf[k];
            std::vector<double> targets(ks.size());
            for (size_t j = 0; j < ks.size(); ++j) targets[j] = gs[owners[j]].target[a];
            const double limit = kMaxSpeedMmPerS[slot(a)];
            std::vector<char> dirty(ks.size(), 1);  // pairs (j, j + 1) to check this round
            for (int round = 0; round < 24; ++round) {
                // Amplitudes: the paper's lambda_j, solved so the curve passes through each target
                // (fixed-point iterations; the widths above keep the system diagonally dominant).
                // Cohen-Massaro keeps its targets as they are (its undershoot is the model).
                for (size_t j = 0; j < ks.size(); ++j) ks[j].amplitude = targets[j];
                if (!cm)
                    for (int it = 0; it < 40; ++it) {
                        double worst = 0;
                        std::vector<double> residual(ks.size());
                        for (size_t j = 0; j < ks.size(); ++j) {
                            residual[j] = targets[j] - out.evaluateOne(k, ks[j].centreS);
                            worst = std::max(worst, std::fabs(residual[j]));
                        }
                        // An amplitude may move from its target by at most 30 % of the step to its
                        // neighbours: beyond that the exact fit would overshoot between targets
                        // (a vowel next to a labial bulging past its own opening).
                        for (size_t j = 0; j < ks.size(); ++j) {
                            double step = 0.0;
                            if (j > 0) step = std::max(step, std::fabs(targets[j] - targets[j - 1]));
                            if (j + 1 < ks.size()) step = std::max(step, std::fabs(targets[j] - targets[j + 1]));
                            const double room = 0.3 * step + 0.05;
                            ks[j].amplitude =
                                std::clamp(ks[j].amplitude + residual[j], targets[j] - room, targets[j] + room);
                        }
                        if (worst < 1e-4) break;
                    }
                // Speeds: between consecutive targets, where the curve moves faster than the
                // articulator can, the less stiff target gives way (undershoot).
                bool changed = false;
                std::vector<char> next(ks.size(), 0);
                for (size_t j = 0; j + 1 < ks.size(); ++j) {
                    if (!dirty[j]) continue;
                    const double t0 = ks[j].centreS, t1 = ks[j + 1].centreS;
                    double fastest = 0, previous = out.evaluateOne(k, t0);
                    for (double t = t0 + 0.001; t <= t1 + 1e-9; t += 0.001) {
                        const double v = out.evaluateOne(k, t);
                        fastest = std::max(fastest, std::fabs(v - previous) / 0.001);
                        previous = v;
                    }
                    if (fastest <= 0.97 * limit) continue;
                    const double shrink = 0.93 * limit / fastest;
                    const int s0 = stiffness(gs[owners[j]], a), s1 = stiffness(gs[owners[j + 1]], a);
                    if (round < 6 || std::max(s0, s1) == kNeverYields) {
                        const size_t yield = s0 <= s1 ? j : j + 1;
                        const size_t keep = yield == j ? j + 1 : j;
                        targets[yield] = targets[keep] + (targets[yield] - targets[keep]) * shrink;
                    } else {
                        // A target squeezed from both sides cannot give way alone: both ends of the
                        // transition meet half way.
                        const double mid = 0.5 * (targets[j] + targets[j + 1]),
                                     half = 0.5 * (targets[j + 1] - targets[j]) * shrink;
                        targets[j] = mid - half;
                        targets[j + 1] = mid + half;
                    }
                    changed = true;
                    for (size_t m = j >= 3 ? j - 3 : 0; m < std::min(ks.size(), j + 4); ++m) next[m] = 1;
                }
                dirty.swap(next);
                if (!changed) break;
            }
            // Record what each gesture finally reaches for this parameter.
            for (size_t j = 0; j < ks.size(); ++j) gs[owners[j]].target[a] = static_cast<float>(targets[j]);
        }
    }
};

Result<ArticulatoryTrajectory> coarticulate(const Alignment& alignment, const std::vector<PhoneTarget>& table,
                                            const LipModel& lipModel, const CoarticulationOptions& o) {
    std::string why;
    if (!o.isValid(&why)) return makeError("coarticulation: " + why);
    if (alignment.phones.empty()) return makeError("coarticulation: the alignment has no phones");
    ArticulatoryTrajectory out;
    out.model_ = o.model;
    out.phones_ = alignment.phones;
    out.durationS_ = alignment.durationS();

    auto gestures = mergeIntoGestures(alignment);
    if (!gestures) return gestures.error();
    std::vector<Gesture>& gs = out.gestures_;
    gs = std::move(gestures.value());
    std::vector<std::array<double, 6>> widths;
    if (auto st = placeTargets(gs, widths, table, lipModel, o); !st) return st.error();
    spaceHolds(gs);
    const auto owners = TrajectoryBuilder::shapeKernels(out, gs, widths, o);
    TrajectoryBuilder::solveAmplitudes(out, gs, owners, o);
    for (Gesture& g : gs) g.target[Articulator::LH] = g.target[Articulator::UL] + g.target[Articulator::LL];
    return out;
}

}  // namespace labbra
