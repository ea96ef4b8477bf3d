// One dispatch over every parser of outside data, shared by the libFuzzer target and by the
// regression test that replays tests/fuzz/corpus/: the first byte picks the parser (mod 8), the
// rest is the input. 0 zones.json, 1 regions.json, 2 FAP assignment, 3 animation, 4 scene,
// 5 phone targets, 6 VCV recording, 7 lip model.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "labbra/animation.h"
#include "labbra/articulation.h"
#include "labbra/face.h"
#include "labbra/fitting.h"
#include "labbra/lip_model.h"
#include "labbra/mpeg4.h"
#include "labbra/scene.h"

namespace labbra::fuzz {

inline const FaceDescription& smallDescription() {
    static const FaceDescription d = [] {
        FaceDescription out;
        out.regionNames = {"upper_lip", "lower_lip", "eyeball_l"};
        out.vertexRegion = {0, 0, 1, 1, 2, 2, 2, 2};
        for (int i = 0; i < kFeaturePointCount; ++i) out.featurePointVertex[i] = i % 8;
        out.pivots["eyeball_l"] = {32.f, 13.f, 70.f};
        return out;
    }();
    return d;
}

inline void parseAny(const uint8_t* data, size_t size) {
    if (size == 0) return;
    const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
    switch (data[0] % 8) {
        case 0: (void)parseZoneSet(text, "fuzz", smallDescription()); break;
        case 1: (void)parseFaceDescription(text, "fuzz", 8); break;
        case 2: {
            FapFrame frame;
            (void)parseFapAssignment(text, frame);
            break;
        }
        case 3: (void)parseAnimation(text, "fuzz"); break;
        case 4: (void)parseScene(text, "fuzz"); break;
        case 5: (void)parsePhoneTargets(text, "fuzz"); break;
        case 6: (void)fit::parseVcvRecording(text, "fuzz"); break;
        default: (void)parseLipModel(text, "fuzz");
    }
}

}  // namespace labbra::fuzz
