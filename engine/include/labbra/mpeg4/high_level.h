// The high-level FAPs (ISO/IEC 14496-2; docs/reference/mpeg4.md section 3): FAP 1 blends two of
// the 14 visemes, FAP 2 two of the 6 expressions. Their shapes are per-face data, read by
// labbra/bridge/high_level_faps.h. And the playback of .fap streams: FAP streams as animations.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "labbra/mpeg4/animation.h"
#include "labbra/mpeg4/fap_stream.h"
#include "labbra/util/result.h"

namespace labbra {

inline constexpr int kVisemeCount = 15;     // 0 (none) and the 14 visemes
inline constexpr int kExpressionCount = 7;  // 0 (neutral) and the 6 expressions

struct HighLevelFaps {
    std::array<std::string, kVisemeCount> visemeNames;
    std::array<FapFrame, kVisemeCount> visemes{};  // low-level FAPs of each viseme (0: neutral)
    std::array<std::string, kExpressionCount> expressionNames;
    std::array<FapFrame, kExpressionCount> expressions{};

    // The low-level FAPs of one stream frame: viseme1 x blend/63 + viseme2 x (1 - blend/63), plus
    // expression1 x intensity1/63 + expression2 x intensity2/63, plus the frame's own FAPs 3-68
    // (added: a stream may animate the eyes over a viseme). Selections out of range count as 0.
    FapFrame resolve(const FapStreamFrame& frame) const;
};

// A FAP stream as an animation: frame numbers relative to the first frame (writers differ on
// where they start) must increase; a FAP missing from a frame's mask holds its last value (0
// before it first appears); FAPs 1 and 2 resolved through `highLevel`. Keys at each frame,
// linear in between.
Result<FapAnimation> fapStreamAnimation(const FapStream& stream, const HighLevelFaps& highLevel);

}  // namespace labbra
