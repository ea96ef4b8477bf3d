#include "labbra/mpeg4/high_level.h"

#include <algorithm>
#include <cmath>

#include "embedded_data.h"
#include "util/json_reader.h"

namespace labbra {

FapFrame HighLevelFaps::resolve(const FapStreamFrame& f) const {
    FapFrame out;
    auto add = [&](const FapFrame& shape, double weight) {
        if (weight == 0.0) return;
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) out[n] += static_cast<float>(weight * shape[n]);
        for (size_t t = 0; t < out.morphWeights.size(); ++t)
            out.morphWeights[t] += static_cast<float>(weight * shape.morphWeights[t]);
    };
    if (f.mask.test(0)) {
        // viseme1 x blend/63 + viseme2 x (1 - blend/63) (ISO/IEC 14496-2, FAP 1).
        const double blend = std::clamp(f.viseme[2], 0, 63) / 63.0;
        const int v1 = f.viseme[0], v2 = f.viseme[1];
        if (v1 > 0 && v1 < kVisemeCount) add(visemes[size_t(v1)], blend);
        if (v2 > 0 && v2 < kVisemeCount) add(visemes[size_t(v2)], 1.0 - blend);
    }
    if (f.mask.test(1)) {
        // expression1 x intensity1/63 + expression2 x intensity2/63, on the neutral face (FAP 2).
        const int e1 = f.expression[0], e2 = f.expression[2];
        if (e1 > 0 && e1 < kExpressionCount) add(expressions[size_t(e1)], std::clamp(f.expression[1], 0, 63) / 63.0);
        if (e2 > 0 && e2 < kExpressionCount) add(expressions[size_t(e2)], std::clamp(f.expression[3], 0, 63) / 63.0);
    }
    for (int n = kFirstLowLevelFap; n <= kFapCount; ++n)
        if (f.mask.test(size_t(n - 1))) out[n] += f.values[n];
    return out;
}

Result<FapAnimation> fapStreamAnimation(const FapStream& stream, const HighLevelFaps& highLevel) {
    if (stream.frames.empty()) return makeError("the FAP stream has no frames");
    FapAnimation a;
    a.fps = stream.fps;
    const int first = stream.frames.front().number;
    std::array<bool, kFapCount> used{};
    std::array<bool, kMaxMorphTargets> usedShape{};  // the face's own shapes an expression shows
    std::vector<FapFrame> resolved;
    resolved.reserve(stream.frames.size());
    FapFrame held;  // a FAP missing from a frame's mask keeps its last value
    for (size_t i = 0; i < stream.frames.size(); ++i) {
        const FapStreamFrame& f = stream.frames[i];
        if (i > 0 && f.number <= stream.frames[i - 1].number)
            return makeError("frame " + std::to_string(i + 1) + " of the stream: frame number " +
                             std::to_string(f.number) + " does not follow " +
                             std::to_string(stream.frames[i - 1].number));
        FapFrame lowLevel = held;
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n)
            if (f.mask.test(size_t(n - 1))) lowLevel[n] = f.values[n];
        held = lowLevel;
        FapStreamFrame withHeld = f;
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) {
            withHeld.values[n] = lowLevel[n];
            withHeld.mask.set(size_t(n - 1), true);
        }
        const FapFrame out = highLevel.resolve(withHeld);
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) used[size_t(n - 1)] = used[size_t(n - 1)] || out[n] != 0.f;
        for (size_t t = 0; t < out.morphWeights.size(); ++t) usedShape[t] = usedShape[t] || out.morphWeights[t] != 0.f;
        resolved.push_back(out);
    }
    for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) {
        if (!used[size_t(n - 1)]) continue;
        FapTrack t;
        t.fapNumber = n;
        t.interpolation = Interpolation::Linear;
        for (size_t i = 0; i < resolved.size(); ++i)
            t.keys.push_back({double(stream.frames[i].number - first) / stream.fps, resolved[i][n]});
        a.tracks.push_back(std::move(t));
    }
    for (size_t shape = 0; shape < usedShape.size(); ++shape) {
        if (!usedShape[shape]) continue;
        FapTrack t;
        t.morphTarget = int(shape);
        t.interpolation = Interpolation::Linear;
        for (size_t i = 0; i < resolved.size(); ++i)
            t.keys.push_back({double(stream.frames[i].number - first) / stream.fps, resolved[i].morphWeights[shape]});
        a.tracks.push_back(std::move(t));
    }
    a.durationS = double(stream.frames.back().number - first + 1) / stream.fps;
    if (auto st = a.validate(); !st) return st.error();
    return a;
}

}  // namespace labbra
