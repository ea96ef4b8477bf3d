#include "labbra/mpeg4/mpeg4.h"

#include <cassert>
#include <charconv>
#include <cmath>
#include <cstdlib>

namespace labbra {
namespace {

constexpr FapInfo kFapRows[kFapCount] = {
#define LABBRA_FAP(number, name, alt, group, unit, bidir, dir, fpg, fpi, qp, desc) \
    {number, #name, alt, group, FapUnit::unit, bidir, FapDirection::dir, {fpg, fpi}, qp, desc},
#include "labbra/mpeg4/fap_table.inc"
#undef LABBRA_FAP
};

constexpr FeaturePointInfo kFeaturePointRows[kFeaturePointCount] = {
#define LABBRA_FEATURE_POINT(group, index, meaning) {{group, index}, meaning},
#include "labbra/mpeg4/feature_point_table.inc"
#undef LABBRA_FEATURE_POINT
};

// Group sizes of FDP groups 2..11 (ISO/IEC 14496-2 Annex C); they sum to 84.
constexpr int kGroupSize[12] = {0, 0, 14, 14, 6, 4, 4, 1, 10, 15, 10, 6};

constexpr bool tableIsConsistent() {
    for (int i = 0; i < kFapCount; ++i)
        if (kFapRows[i].number != i + 1) return false;
    int dense = 0;
    for (int g = 2; g <= 11; ++g)
        for (int i = 1; i <= kGroupSize[g]; ++i, ++dense)
            if (kFeaturePointRows[dense].id.group != g || kFeaturePointRows[dense].id.index != i) return false;
    return dense == kFeaturePointCount;
}
static_assert(tableIsConsistent(), "fap_table.inc or feature_point_table.inc is out of order");

}  // namespace

std::string_view toString(FapUnit unit) {
    switch (unit) {
        case FapUnit::None: return "none";
        case FapUnit::MNS: return "MNS";
        case FapUnit::MW: return "MW";
        case FapUnit::ES: return "ES";
        case FapUnit::ENS: return "ENS";
        case FapUnit::IRISD: return "IRISD";
        case FapUnit::AU: return "AU";
    }
    return "?";
}

std::string_view toString(FapDirection direction) {
    switch (direction) {
        case FapDirection::None: return "none";
        case FapDirection::Up: return "up";
        case FapDirection::Down: return "down";
        case FapDirection::Left: return "left";
        case FapDirection::Right: return "right";
        case FapDirection::Forward: return "forward";
        case FapDirection::Growing: return "growing";
        case FapDirection::ConcaveUpward: return "concave upward";
    }
    return "?";
}

bool FeaturePointId::valid() const { return group >= 2 && group <= 11 && index >= 1 && index <= kGroupSize[group]; }

std::string FeaturePointId::toString() const { return std::to_string(group) + "." + std::to_string(index); }

std::optional<FeaturePointId> FeaturePointId::parse(std::string_view text) {
    const size_t dot = text.find('.');
    if (dot == std::string_view::npos || dot == 0 || dot + 1 >= text.size()) return std::nullopt;
    int g = 0, i = 0;
    const char* gEnd = text.data() + dot;
    const char* iEnd = text.data() + text.size();
    auto rg = std::from_chars(text.data(), gEnd, g);
    auto ri = std::from_chars(gEnd + 1, iEnd, i);
    if (rg.ec != std::errc{} || rg.ptr != gEnd || ri.ec != std::errc{} || ri.ptr != iEnd) return std::nullopt;
    if (g < 0 || g > 255 || i < 0 || i > 255) return std::nullopt;
    FeaturePointId id{static_cast<uint8_t>(g), static_cast<uint8_t>(i)};
    if (!id.valid()) return std::nullopt;
    return id;
}

int FeaturePointId::denseIndex() const {
    assert(valid());
    int dense = 0;
    for (int g = 2; g < group; ++g) dense += kGroupSize[g];
    return dense + index - 1;
}

FeaturePointId FeaturePointId::fromDenseIndex(int denseIndex) {
    assert(denseIndex >= 0 && denseIndex < kFeaturePointCount);
    return kFeaturePointRows[denseIndex].id;
}

std::span<const FapInfo, kFapCount> fapTable() { return std::span<const FapInfo, kFapCount>(kFapRows); }

const FapInfo& fapInfo(int number) {
    assert(number >= 1 && number <= kFapCount);
    return kFapRows[number - 1];
}

const FapInfo* findFap(std::string_view nameOrNumber) {
    if (nameOrNumber.empty()) return nullptr;
    int number = 0;
    auto r = std::from_chars(nameOrNumber.data(), nameOrNumber.data() + nameOrNumber.size(), number);
    if (r.ec == std::errc{} && r.ptr == nameOrNumber.data() + nameOrNumber.size())
        return (number >= 1 && number <= kFapCount) ? &kFapRows[number - 1] : nullptr;
    // Primary names win: the BIFS spelling of FAP 53/54 ("stretch_l_cornerlip") is the primary
    // name of FAP 6/7, so the standard's name must be found before any alternative spelling.
    for (const FapInfo& row : kFapRows)
        if (row.name == nameOrNumber) return &row;
    for (const FapInfo& row : kFapRows)
        if (!row.alternativeName.empty() && row.alternativeName == nameOrNumber) return &row;
    return nullptr;
}

std::span<const FeaturePointInfo, kFeaturePointCount> featurePointTable() {
    return std::span<const FeaturePointInfo, kFeaturePointCount>(kFeaturePointRows);
}

Vec3 directionVector(FapDirection direction) {
    switch (direction) {
        case FapDirection::Up: return {0.f, 1.f, 0.f};
        case FapDirection::Down: return {0.f, -1.f, 0.f};
        case FapDirection::Left: return {1.f, 0.f, 0.f};
        case FapDirection::Right: return {-1.f, 0.f, 0.f};
        case FapDirection::Forward: return {0.f, 0.f, 1.f};
        default: return {0.f, 0.f, 0.f};
    }
}

float Fapu::unitSize(FapUnit unit) const {
    switch (unit) {
        case FapUnit::MNS: return mnsMm;
        case FapUnit::MW: return mwMm;
        case FapUnit::ES: return esMm;
        case FapUnit::ENS: return ensMm;
        case FapUnit::IRISD: return irisdMm;
        case FapUnit::AU: return kAngleUnitRad;
        case FapUnit::None: return 0.f;
    }
    return 0.f;
}

Status parseFapAssignment(std::string_view assignment, FapFrame& frame) {
    const std::string quoted = "'" + std::string(assignment) + "'";
    const size_t eq = assignment.find('=');
    if (eq == std::string_view::npos) return makeError("FAP assignment " + quoted + ": expected NAME_OR_NUMBER=VALUE");
    const std::string_view key = assignment.substr(0, eq);
    const std::string valueText(assignment.substr(eq + 1));
    const FapInfo* fap = findFap(key);
    if (fap == nullptr)
        return makeError("FAP assignment " + quoted + ": unknown FAP '" + std::string(key) +
                         "' (see 'labbra faps' for the 68 names)");
    if (fap->number < kFirstLowLevelFap)
        return makeError("FAP assignment " + quoted + ": FAP " + std::to_string(fap->number) + " (" +
                         std::string(fap->name) + ") is high-level and takes no single value");
    if (valueText.empty()) return makeError("FAP assignment " + quoted + ": missing value");
    char* end = nullptr;
    const double value = std::strtod(valueText.c_str(), &end);
    if (end != valueText.c_str() + valueText.size())
        return makeError("FAP assignment " + quoted + ": value '" + valueText + "' is not a number");
    if (!std::isfinite(value)) return makeError("FAP assignment " + quoted + ": value must be finite");
    if (std::fabs(value) > kMaxFapMagnitude)
        return makeError("FAP assignment " + quoted + ": value out of range (|value| <= 1e6 " +
                         std::string(toString(fap->unit)) + ")");
    if (!fap->bidirectional && value < 0.0)
        return makeError("FAP assignment " + quoted + ": " + std::string(fap->name) +
                         " is unidirectional; its value must be >= 0");
    frame[fap->number] = static_cast<float>(value);
    return {};
}

}  // namespace labbra
