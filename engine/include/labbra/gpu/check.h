// `labbra check gpu`: the Vulkan compute deformation against the CPU reference, float by float.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "labbra/face/deform.h"
#include "labbra/face/face.h"
#include "labbra/util/result.h"

namespace labbra {

struct GpuCheckOptions {
    int randomFrames = 1000;      // random FAP frames after the single-FAP and all-FAP frames
    uint32_t seed = 1;            // the random frames are a pure function of the seed
    bool validation = false;      // Vulkan validation + synchronization validation
    std::string preferredDevice;  // substring of the device name, e.g. "llvmpipe"
    // The default head's check also drives its own blendshapes (the rig with its morph targets,
    // deform.h addMorphTargets), as `--drive arkit` does.
    bool morphTargets = true;
    bool isValid(std::string* why) const;
};

struct GpuCheckSummary {
    std::string deviceName;
    size_t frames = 0;
    size_t floatsCompared = 0;  // positions and normals
    size_t mismatchingFloats = 0;
    uint32_t maxUlp = 0;        // largest distance in units in the last place
    std::string firstMismatch;  // vertex, CPU and GPU values, and the FAP frame
    std::vector<std::string> validationMessages;

    bool bitExact() const { return mismatchingFloats == 0 && floatsCompared > 0; }
    std::string verdict() const;      // one line
    std::string briefReport() const;  // the verdict, and the first mismatch when there is one
};

// The frames checked: every FAP 3-68 alone at several values (both signs where bidirectional),
// all FAPs together, then with `morphTargets` > 0 each of that many morph targets alone and all
// together, then `randomFrames` random frames (FAPs, and weights when there are targets).
std::vector<FapFrame> gpuCheckFrames(const GpuCheckOptions& options, size_t morphTargets = 0);

// The frames drive the rig's morph targets when it carries them (addMorphTargets).
Result<GpuCheckSummary> checkGpuDeformation(const Face& face, const DeformRig& rig, const GpuCheckOptions& options);
// The same on the default head.
Result<GpuCheckSummary> checkGpuDeformation(const GpuCheckOptions& options);

}  // namespace labbra
