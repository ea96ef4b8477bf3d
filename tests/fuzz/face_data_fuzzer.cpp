// Fuzzes every parser of outside data: zones.json, regions.json, FAP assignments, animation
// files, scene files, phone target tables and VCV recordings. The first byte picks the parser
// (mod 8: ... 7 lip model); the rest is the input.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "labbra/animation.h"
#include "labbra/articulation.h"
#include "labbra/fitting.h"
#include "labbra/lip_model.h"
#include "labbra/face.h"
#include "labbra/scene.h"
#include "labbra/mpeg4.h"

namespace {

const labbra::FaceDescription& smallDescription() {
    static const labbra::FaceDescription d = [] {
        labbra::FaceDescription out;
        out.regionNames = {"upper_lip", "lower_lip", "eyeball_l"};
        out.vertexRegion = {0, 0, 1, 1, 2, 2, 2, 2};
        for (int i = 0; i < labbra::kFeaturePointCount; ++i) out.featurePointVertex[i] = i % 8;
        out.pivots["eyeball_l"] = {32.f, 13.f, 70.f};
        return out;
    }();
    return d;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size == 0) return 0;
    const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
    switch (data[0] % 8) {
        case 0: (void)labbra::parseZoneSet(text, "fuzz", smallDescription()); break;
        case 1: (void)labbra::parseFaceDescription(text, "fuzz", 8); break;
        case 2: {
            labbra::FapFrame frame;
            (void)labbra::parseFapAssignment(text, frame);
            break;
        }
        case 3: (void)labbra::parseAnimation(text, "fuzz"); break;
        case 4: (void)labbra::parseScene(text, "fuzz"); break;
        case 5: (void)labbra::parsePhoneTargets(text, "fuzz"); break;
        case 6: (void)labbra::fit::parseVcvRecording(text, "fuzz"); break;
        default: (void)labbra::parseLipModel(text, "fuzz");
    }
    return 0;
}
