// Shared fixtures for the tests: the default head (the scanned ICT head) and the procedural head,
// each with its rig, built once per process.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "labbra/face/deform.h"
#include "labbra/face/head.h"

namespace labbra::test {

struct DefaultHead {
    Face face;
    DeformRig rig;
};

// A face and its rig, or the test process stops: every test of the file depends on it.
inline DefaultHead riggedOrAbort(Result<Face> face) {
    if (!face) {
        ADD_FAILURE() << face.error().message;
        std::abort();
    }
    auto rig = buildRig(face.value());
    if (!rig) {
        ADD_FAILURE() << rig.error().message;
        std::abort();
    }
    return DefaultHead{std::move(face.value()), std::move(rig.value())};
}

inline const DefaultHead& defaultHead() {
    static const DefaultHead head = riggedOrAbort(makeDefaultHead());
    return head;
}

// The procedural head (the rig's region template and a fast fixture), built once per process.
inline const DefaultHead& proceduralHead() {
    static const DefaultHead head = riggedOrAbort(makeProceduralHead());
    return head;
}

inline std::vector<Vec3> deformed(const DeformRig& rig, const FapFrame& frame, std::vector<Vec3>* normals = nullptr) {
    std::vector<Vec3> p, n;
    deform(rig, frame, p, n);
    if (normals) *normals = n;
    return p;
}

inline FeaturePointId fp(int g, int i) { return FeaturePointId{uint8_t(g), uint8_t(i)}; }

}  // namespace labbra::test
