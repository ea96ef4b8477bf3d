// Articulation <-> FAPs on a given face (seed paper: "convert these parameters in FAPs"): the
// bridge between the lip model's millimetres and a face's deformation.
#pragma once

#include <span>

#include "labbra/face/deform.h"
#include "labbra/face/face.h"
#include "labbra/speech/articulation.h"
#include "labbra/util/vec.h"

namespace labbra {

// Measures the articulation of a deformed face from its feature points, relative to its neutral
// face: UL = rise of 8.1 (outer upper lip midpoint), LL = drop of 8.2, LH = UL + LL, LW = change of
// the 8.3-8.4 distance (outer corners), UP / LP = mean forward motion of the outer and inner lip
// midpoints (8.1 and 2.2 / 8.2 and 2.3: where a vermilion marker sits; LP less the lower incisors'
// (9.11) forward motion, where the face has them: the lip's own protrusion, not what the jaw's turn
// takes it back), JAW = drop of 2.1.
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
// for bilabial compression (LL < 0) the jaw rests and the lower-lip FAPs press the lip up. With
// LH < 0 the lips compress, they do not overlap: the outer contour reaches the target, the inner
// contour stops at contact (the inner points 2.2 / 2.3 and 2.6-2.9 pressed 0.8 mm together,
// where they passed 4 mm through each other).
// `jaw`: the consonant's own jaw target (JawTarget; coarticulation.h, jawAt). Where the jaw would
// carry the lower incisors (9.11) further down than it allows, the jaw stops there and the
// lower lip's own FAPs open the rest of LL. A face without 9.11 ignores it.
Result<FapFrame> articulationToFaps(const Face& face, const DeformRig& rig, const ArticulatoryState& target,
                                    const ArticulationFapOptions& options = {}, const JawTarget& jaw = {});

// How labiodental an articulation is (0..1): the lower lip drawn back (LP <= -1 mm) with the lips
// nearly closed (LL < 2 mm). Only /f v/ (and the allophone [ɱ]) produce it.
float labiodentalWeight(const ArticulatoryState& s);

// The labiodental contact: the marker data describe the lower lip's vermilion (LP), but in /f v/
// the lower lip is drawn back and up under the upper incisors. Adds to `faps`, scaled by `weight`:
// the lower-lip protrusion and raise (FAPs 16 and 5) that bring the inner lower lip midpoint
// (2.3) under the upper incisal edge (9.10), 0.05 MNS below it; the inner upper lip lifted 0.055
// MNS (FAPs 4, 8, 9) so that the incisors show resting on the lip, and the lower lip's sides
// raised 0.02 MNS (FAPs 10, 11) over the lower teeth.
Result<FapFrame> withLabiodentalContact(const Face& face, const DeformRig& rig, const FapFrame& faps, float weight);

}  // namespace labbra
