// Shared fixtures for the tests: the default head (the scanned ICT head) and the procedural head,
// each with its rig, built once per process.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>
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

// The kit's speakers a test runs on: `fallback` (the few CI affords), or those named by the
// environment's LABBRA_TEST_IDENTITIES ("1-50", "4,9,12"), so benchmarks/identities.sh runs the
// same assertions over the full set. A malformed list fails the test that asked.
inline std::vector<uint64_t> identitySeeds(std::vector<uint64_t> fallback) {
    const char* env = std::getenv("LABBRA_TEST_IDENTITIES");
    if (!env || !*env) return fallback;
    std::vector<uint64_t> seeds;
    std::stringstream in(env);
    for (std::string item; std::getline(in, item, ',');) {
        const size_t dash = item.find('-');
        char* end = nullptr;
        const uint64_t first = std::strtoull(item.c_str(), &end, 10);
        const uint64_t last = dash == std::string::npos ? first : std::strtoull(item.c_str() + dash + 1, &end, 10);
        if (item.empty() || *end != 0 || last < first || last - first > 1000) {
            ADD_FAILURE() << "LABBRA_TEST_IDENTITIES: '" << item << "' is not a seed or a range A-B";
            return fallback;
        }
        for (uint64_t s = first; s <= last; ++s) seeds.push_back(s);
    }
    return seeds;
}

}  // namespace labbra::test
