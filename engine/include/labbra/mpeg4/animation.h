// FAP animations: keyframed tracks evaluated as a pure function of time (never frame deltas),
// so offline rendering is frame-exact at any frame rate.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/result.h"

namespace labbra {

enum class Interpolation : uint8_t { Linear, Smooth /* C1 Hermite through the keys (Catmull-Rom) */ };

struct FapKey {
    double timeS = 0.0;
    float value = 0.f;  // FAP units
};

struct FapTrack {
    int fapNumber = 0;  // 3..68
    // Or, when >= 0, the weight of the face's own morph target with this index
    // (FapFrame::morphWeights): an expression a .fap stream's FAP 2 shows through the head's own
    // shapes (labbra/bridge/high_level_faps.h). fapNumber is then 0.
    int morphTarget = -1;
    std::vector<FapKey> keys;  // strictly increasing times
    Interpolation interpolation = Interpolation::Smooth;
    float evaluate(double timeS) const;  // holds the first/last key outside the keyed range
};

struct FapAnimation {
    double fps = 25.0;
    double durationS = 0.0;
    std::vector<FapTrack> tracks;

    FapFrame evaluate(double timeS) const;
    bool drivesOwnShapes() const;  // a track moves one of the face's own morph targets
    int frameCount() const;        // frames at fps covering [0, durationS)
    double frameTime(int frame) const { return double(frame) / fps; }
    Status validate() const;
};

// The engine's own animation format (JSON, see docs/animation.md):
// {"format": "labbra-animation", "version": 1, "fps": 25, "duration_s": 4,
//  "tracks": {"open_jaw": {"interpolation": "smooth", "keys": [[0, 0], [0.5, 600], [1, 0]]}}}
Result<FapAnimation> parseAnimation(std::string_view json, std::string_view sourceName);

// A built-in expressive animation (speech-like jaw and lip cycles, blinks, brows, glances, head
// motion) used by the demo, the tests and the benchmarks. Deterministic.
FapAnimation demoAnimation(double durationS = 10.0, double fps = 25.0);

}  // namespace labbra
