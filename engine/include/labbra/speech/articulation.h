// Articulatory parameters of the lips (seed paper section 4 and its future work), in millimetres
// relative to the lips at rest, and the Italian target table (engine/data/italian/targets.csv).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/util/result.h"

namespace labbra {

// LH lip height (= UL + LL), LW lip width, UP / LP upper / lower lip protrusion, UL / LL upper /
// lower lip vertical opening (the paper's future work: the lips treated separately), JAW opening.
enum class Articulator : uint8_t { LH, LW, UP, LP, UL, LL, JAW };
inline constexpr int kArticulatorCount = 7;
inline constexpr std::array<Articulator, kArticulatorCount> kArticulators = {
    Articulator::LH, Articulator::LW, Articulator::UP, Articulator::LP,
    Articulator::UL, Articulator::LL, Articulator::JAW};
std::string_view toString(Articulator a);
bool parseArticulator(std::string_view name, Articulator& out);

struct ArticulatoryState {
    std::array<float, kArticulatorCount> mm{};
    float& operator[](Articulator a) { return mm[static_cast<size_t>(a)]; }
    float operator[](Articulator a) const { return mm[static_cast<size_t>(a)]; }
};

// The jaw's own consonantal target, where a phone has one. The lips' data fix the jaw only
// through the lower lip it carries; some consonants also hold the lower incisors where the
// tongue's task needs them (coarticulation.h, jawAt). `raise` (0..1) is how fully the jaw keeps
// to it (0: the jaw carries the lower lip as the lips' data say; 1: the lower incisors drop at most
// `incisorDropMm` below rest, the lower lip's own depressor taking the rest of its opening).
struct JawTarget {
    float raise = 0.f;
    float incisorDropMm = 0.f;
};

enum class PhoneKind : uint8_t { Vowel, Consonant, Glide };

struct PhoneTarget {
    std::string phone;  // Festival/Greta name, e.g. "a1", "p", "SS", "LL"
    std::string ipa;    // e.g. "ˈa", "p", "ʃ", "ʎ"
    PhoneKind kind = PhoneKind::Consonant;
    bool stressed = false;
    ArticulatoryState target;
    float apexFraction = 0.5f;  // time of the LH apex as a fraction of the phone
    // The jaw's own target (JawTarget): the lower incisors' greatest drop below rest at this
    // consonant; none where the jaw simply carries the lower lip.
    std::optional<float> incisorsMm;
    std::string provenance;  // where the numbers come from, or how they were derived
};

// The jaw's target of a row held fully (raise 1), or none (raise 0) where the row sets none.
JawTarget jawTargetOf(const PhoneTarget& row);

// Parses a target table (the format of engine/data/italian/targets.csv). Errors name the line.
Result<std::vector<PhoneTarget>> parsePhoneTargets(std::string_view csv, std::string_view sourceName);
// The embedded Italian table.
Result<std::vector<PhoneTarget>> italianTargets();
const PhoneTarget* findTarget(const std::vector<PhoneTarget>& table, std::string_view phone);

}  // namespace labbra
