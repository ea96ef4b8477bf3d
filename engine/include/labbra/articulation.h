// Articulatory parameters of the lips (seed paper section 4 and its future work), in millimetres
// relative to the lips at rest, and the Italian target table (engine/data/italian/targets.csv).
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/result.h"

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

enum class PhoneKind : uint8_t { Vowel, Consonant, Glide };

struct PhoneTarget {
    std::string phone;  // Festival/Greta name, e.g. "a1", "p", "SS", "LL"
    std::string ipa;    // e.g. "ˈa", "p", "ʃ", "ʎ"
    PhoneKind kind = PhoneKind::Consonant;
    bool stressed = false;
    ArticulatoryState target;
    float apexFraction = 0.5f;  // time of the LH apex as a fraction of the phone
    std::string provenance;     // where the numbers come from, or how they were derived
};

// Parses a target table (the format of engine/data/italian/targets.csv). Errors name the line.
Result<std::vector<PhoneTarget>> parsePhoneTargets(std::string_view csv, std::string_view sourceName);
// The embedded Italian table.
Result<std::vector<PhoneTarget>> italianTargets();
const PhoneTarget* findTarget(const std::vector<PhoneTarget>& table, std::string_view phone);

}  // namespace labbra

// ---- Articulation <-> FAPs on a given face (seed paper: "convert these parameters in FAPs") ----
#include <span>

#include "labbra/vec.h"

#include "labbra/deform.h"
#include "labbra/face.h"

namespace labbra {

// Measures the articulation of a deformed face from its feature points, relative to its neutral
// face: UL = rise of 8.1 (outer upper lip midpoint), LL = drop of 8.2, LH = UL + LL, LW = change of
// the 8.3-8.4 distance (outer corners), UP / LP = mean forward motion of the outer and inner lip
// midpoints (8.1 and 2.2 / 8.2 and 2.3: where a vermilion marker sits), JAW = drop of 2.1.
ArticulatoryState measureArticulation(const Face& face, std::span<const Vec3> positions);

struct ArticulationFapOptions {
    int iterations = 6;         // Newton steps on the face's own deformation
    float toleranceMm = 0.01f;  // stop when every articulator is this close
};

// The lip and jaw FAPs (3; 4, 5, 8-11, 51, 52, 55-58 vertical; 6, 7, 53, 54 width; 16, 17
// protrusion) that put this face's lips at `target` (UL, LL, LW, UP, LP; LH follows), through its
// FAPUs and geometry: the same millimetres give the same lip shape on heads of different sizes.
// Solved by Newton iterations on the face's own deformer (only the feature-point vertices are
// evaluated). The jaw carries the lower lip (it is solved from LL; JAW is measured, not imposed);
// for bilabial compression (LL < 0) the jaw rests and the lower-lip FAPs press the lip up.
Result<FapFrame> articulationToFaps(const Face& face, const DeformRig& rig, const ArticulatoryState& target,
                                    const ArticulationFapOptions& options = {});

// How labiodental an articulation is (0..1): the lower lip drawn back (LP <= -1 mm) with the lips
// nearly closed (LL < 2 mm). Only /f v/ (and the allophone [ɱ]) produce it.
float labiodentalWeight(const ArticulatoryState& s);

// The labiodental contact: the marker data describe the lower lip's vermilion (LP), but in /f v/
// the lip's inner edge rolls back and up against the upper incisors. Adds to `faps` the lower-lip
// protrusion and raise (FAPs 16 and 5) that bring the inner lower lip midpoint (2.3) to 1 mm in
// front of the upper incisal edge (9.10) on this face, scaled by `weight`.
Result<FapFrame> withLabiodentalContact(const Face& face, const DeformRig& rig, const FapFrame& faps, float weight);

}  // namespace labbra
