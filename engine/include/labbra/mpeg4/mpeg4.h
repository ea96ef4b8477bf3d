// MPEG-4 facial animation: the 68 FAPs, the 84 feature points and the FAP units.
// Every view here is generated from fap_table.inc and feature_point_table.inc.
#pragma once

#include <array>
#include <bitset>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "labbra/util/vec.h"

#include "labbra/util/result.h"

namespace labbra {

inline constexpr int kFapCount = 68;           // FAP 1..68
inline constexpr int kFirstLowLevelFap = 3;    // FAPs 3..68 are the 66 low-level FAPs
inline constexpr int kFeaturePointCount = 84;  // groups 2..11
inline constexpr float kAngleUnitRad = 1e-5f;  // AU: ISO/IEC 14496-2, FAPU table

// The unit a FAP value is expressed in (ISO/IEC 14496-2 FAPU table).
enum class FapUnit : uint8_t { None, MNS, MW, ES, ENS, IRISD, AU };

// The motion a positive value produces, in the face frame (+x = face's own left, +y up, +z forward).
enum class FapDirection : uint8_t { None, Up, Down, Left, Right, Forward, Growing, ConcaveUpward };

std::string_view toString(FapUnit unit);
std::string_view toString(FapDirection direction);

// A feature point name such as 2.1 (group 2, index 1).
struct FeaturePointId {
    uint8_t group = 0;
    uint8_t index = 0;

    bool valid() const;
    std::string toString() const;
    // Parses "G.I"; returns nullopt for anything that is not one of the 84 feature points.
    static std::optional<FeaturePointId> parse(std::string_view text);
    // Dense index 0..83 in table order; only for valid ids.
    int denseIndex() const;
    static FeaturePointId fromDenseIndex(int denseIndex);
    friend bool operator==(FeaturePointId, FeaturePointId) = default;
};

struct FapInfo {
    int number;                        // 1..68
    std::string_view name;             // e.g. "open_jaw"
    std::string_view alternativeName;  // BIFS spelling where it differs, else empty
    int group;                         // FAP group 1..10
    FapUnit unit;
    bool bidirectional;
    FapDirection direction;
    FeaturePointId featurePoint;  // {0,0} for FAPs 1 and 2
    int quantiserStep;
    std::string_view description;
};

struct FeaturePointInfo {
    FeaturePointId id;
    std::string_view meaning;
};

// The 68 rows in FAP order; fapTable()[n - 1] is FAP n.
std::span<const FapInfo, kFapCount> fapTable();
const FapInfo& fapInfo(int number);  // number in 1..68 (asserted)

// Looks a FAP up by number ("3"), by name ("open_jaw") or by its alternative spelling.
const FapInfo* findFap(std::string_view nameOrNumber);

std::span<const FeaturePointInfo, kFeaturePointCount> featurePointTable();

// Unit vector of a translational direction; zero for None/Growing/ConcaveUpward.
Vec3 directionVector(FapDirection direction);

// FAP units of one neutral face, in millimetres per unit (FAPU0 / 1024), and AU in radians.
struct Fapu {
    float esMm = 0.f;     // ES0/1024,    ES0 = 3.5.x - 3.6.x
    float irisdMm = 0.f;  // IRISD0/1024, IRISD0 = 3.1.y - 3.3.y
    float ensMm = 0.f;    // ENS0/1024,   ENS0 = 3.5.y - 9.15.y
    float mnsMm = 0.f;    // MNS0/1024,   MNS0 = 9.15.y - 2.2.y
    float mwMm = 0.f;     // MW0/1024,    MW0 = 8.3.x - 8.4.x

    // Size of one unit: millimetres for distance units, radians for AU, 0 for None.
    float unitSize(FapUnit unit) const;
};

// One frame of FAP values in FAP units, indexed by FAP number. FAPs 1 and 2 (viseme,
// expression) are carried by the interop layer, not here: their slots stay 0.
// The most morph targets a face's deformer drives (Face::morphTargets; gpu_shared.h gives each
// a value slot after the FAPs').
inline constexpr int kMaxMorphTargets = 96;

// One frame of a face's animation: the 68 FAP values, and for a head driven through its own
// blendshapes (labbra/bridge/blendshape_drive.h) the weights of its morph targets, in
// Face::morphTargets order (0 on a head driven by FAPs alone). A .fap stream carries the FAPs only.
struct FapFrame {
    std::array<float, kFapCount> values{};
    std::array<float, kMaxMorphTargets> morphWeights{};
    float& operator[](int number) { return values[static_cast<size_t>(number - 1)]; }
    float operator[](int number) const { return values[static_cast<size_t>(number - 1)]; }
};

// Parses "NAME_OR_NUMBER=VALUE" (a CLI or script assignment) into frame. The error names the
// token and what is wrong: unknown FAP, a value that is not a finite number, a negative value for
// a unidirectional FAP, a high-level FAP, or a value beyond +-kMaxFapMagnitude.
inline constexpr float kMaxFapMagnitude = 1.0e6f;
Status parseFapAssignment(std::string_view assignment, FapFrame& frame);

}  // namespace labbra
