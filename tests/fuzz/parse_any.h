// One dispatch over every parser of outside data, shared by the libFuzzer target and by the
// regression test that replays tests/fuzz/corpus/: the first byte picks the parser (mod 32), the
// rest is the input. 0 zones.json, 1 regions.json, 2 FAP assignment, 3 animation, 4 scene,
// 5 phone targets, 6 VCV recording, 7 lip model, 8 Festival .segs, 9 MBROLA .pho, 10 HTK .lab,
// 11 Praat TextGrid (and the writer: what it reads, written and read again, is the same),
// 12 .fap stream, 13 WAV, 14 and 27-31 text for Festival, 15 a .glb face mesh, 16 a batch manifest,
// 17 a packed head mesh, 18 a packed shape (engine/src/face/packed_mesh.h), 19 a perception
// test's key, 20 a listener's answers, 21 a pixel reader's report (labbra/apps/human_test.h),
// 22 a dense shape (an identity mode, packed_mesh.h) over 16 vertices, 23 a speaker's identity
// coefficients (labbra/face/scanned_head.h), 24 a lip region's vertex set over 64 vertices
// (labbra/fitting/expressions.h), 25 a face description's measured motions over 16 vertices
// (labbra/interop/gltf.h), 26 a face's high-level FAP shapes (visemes and expressions,
// labbra/bridge/high_level_faps.h) on the procedural head.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "face/packed_mesh.h"
#include "labbra/apps/batch.h"
#include "labbra/apps/human_test.h"
#include "labbra/bridge/high_level_faps.h"
#include "labbra/face/deform.h"
#include "labbra/face/face.h"
#include "labbra/face/head.h"
#include "labbra/face/scanned_head.h"
#include "labbra/fitting/expressions.h"
#include "labbra/fitting/fitting.h"
#include "labbra/interop/gltf.h"
#include "labbra/media/scene.h"
#include "labbra/mpeg4/animation.h"
#include "labbra/mpeg4/fap_stream.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/speech/articulation.h"
#include "labbra/speech/lip_model.h"
#include "labbra/speech/speech.h"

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

// A small rigged face for the parsers that convert on a face (the procedural head: quick to
// build, no shapes of its own, so an expression's shapes fall back to its FAPs).
struct RiggedFace {
    Face face;
    DeformRig rig;
    std::vector<PhoneTarget> targets;
};
inline const RiggedFace& riggedFace() {
    static const RiggedFace r = [] {
        RiggedFace out;
        auto face = makeProceduralHead();
        if (!face) __builtin_trap();
        out.face = std::move(face.value());
        auto rig = buildRig(out.face);
        if (!rig) __builtin_trap();
        out.rig = std::move(rig.value());
        auto targets = italianTargets();
        if (!targets) __builtin_trap();
        out.targets = std::move(targets.value());
        return out;
    }();
    return r;
}

inline void parseAny(const uint8_t* data, size_t size) {
    if (size == 0) return;
    const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
    switch (data[0] % 32) {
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
        case 7: (void)parseLipModel(text, "fuzz"); break;
        case 8: (void)parseAlignment(text, "fuzz", AlignmentFormat::FestivalSegs); break;
        case 9: (void)parseAlignment(text, "fuzz", AlignmentFormat::MbrolaPho); break;
        case 10: (void)parseAlignment(text, "fuzz", AlignmentFormat::HtkLab); break;
        case 11: {
            auto a = parseAlignment(text, "fuzz", AlignmentFormat::TextGrid);
            if (a) {
                // What was read, written and read again keeps its spoken phones and their times.
                auto again = parseAlignment(writeTextGrid(*a), "fuzz (written back)", AlignmentFormat::TextGrid);
                auto spoken = [](const Alignment& x) {
                    std::vector<PhoneSegment> out;
                    for (const PhoneSegment& p : x.phones)
                        if (p.phone != "#" && p.endS > p.startS) out.push_back(p);
                    return out;
                };
                if (!again) __builtin_trap();
                const auto before = spoken(*a), after = spoken(*again);
                if (before.size() != after.size()) __builtin_trap();
                for (size_t i = 0; i < before.size(); ++i)
                    if (before[i].phone != after[i].phone || before[i].startS != after[i].startS ||
                        before[i].endS != after[i].endS)
                        __builtin_trap();
            }
            break;
        }
        case 12: (void)parseFapStream(text, "fuzz"); break;
        case 13: (void)parseWav(text, "fuzz"); break;
        case 15: {
            std::vector<MorphTarget> targets;  // the morph targets (sparse accessors) too
            (void)parseGlbFaceMesh(text, "fuzz", 100000, &targets);
            break;
        }
        case 16: {
            const Manifest m = parseManifest(text, "fuzz", "/base");
            for (const BatchItem& item : m.items) (void)item.canonicalJson();
            break;
        }
        case 17: {
            auto mesh = decodePackedMesh(text, "fuzz");
            // What decodes, encodes back to the same bytes.
            if (mesh && encodePackedMesh(*mesh) != text) __builtin_trap();
            break;
        }
        case 18: {
            auto shape = decodePackedShape(text, "fuzz", 26719);
            if (shape && encodePackedShape(*shape) != text) __builtin_trap();
            if (shape) (void)shapeDisplacementsMm(*shape);
            break;
        }
        case 19: (void)parseHumanTestKey(text, "fuzz"); break;
        case 20: (void)parseHumanAnswers(text, "fuzz"); break;
        case 21: {
            std::vector<std::string> consonants;
            (void)parseLipreadingConfusions(text, "fuzz", consonants);
            break;
        }
        case 22: {
            auto shape = decodeDenseShape(text, "fuzz", 16);
            if (shape && shape->deltas.size() != 16) __builtin_trap();
            break;
        }
        case 23: (void)parseIdentityCoefficients(text, "fuzz"); break;
        case 25: {
            auto motions = parseMeasuredMotions(text, "fuzz", 16);
            if (motions)
                for (const auto& m : *motions)
                    if (m.perMm.size() != 16) __builtin_trap();
            break;
        }
        case 26: {
            const RiggedFace& r = riggedFace();
            (void)parseHighLevelFaps(text, "fuzz", r.face, r.rig, r.targets);
            break;
        }
        case 24: {
            auto region = fit::parseLipRegion(text, "fuzz", 64);
            if (region && (region->empty() || region->back() >= 64)) __builtin_trap();
            break;
        }
        default: {
            auto t = toFestivalText(text, "fuzz");
            if (t) (void)splitUtterances(t->latin1, 40);
        }
    }
}

}  // namespace labbra::fuzz
