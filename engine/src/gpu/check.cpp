#include "labbra/gpu/check.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <random>
#include <sstream>

#include "labbra/face/head.h"
#include "labbra/gpu/render.h"
#include "util/options.h"

namespace labbra {

bool GpuCheckOptions::isValid(std::string* why) const {
    if (randomFrames < 0 || randomFrames > 1000000) return invalid(why, "randomFrames must be in [0, 1000000]");
    return true;
}

namespace {

// A typical large value of each FAP, in its unit (Greta's slider ranges as a guide).
float typicalMagnitude(const FapInfo& f) {
    if (f.unit == FapUnit::AU) return f.number == 47 ? 300.f : 30000.f;
    if (f.number == 3) return 800.f;
    return 400.f;
}

uint32_t ulpDistance(float a, float b) {
    auto ordered = [](float f) {
        const int32_t i = std::bit_cast<int32_t>(f);
        return i < 0 ? int64_t(INT32_MIN) - int64_t(i) : int64_t(i);
    };
    const int64_t d = ordered(a) - ordered(b);
    return static_cast<uint32_t>(std::min<int64_t>(d < 0 ? -d : d, UINT32_MAX));
}

std::string describeFrame(const FapFrame& frame) {
    std::ostringstream out;
    int shown = 0;
    for (int n = kFirstLowLevelFap; n <= kFapCount; ++n)
        if (frame[n] != 0.f) {
            if (shown++ < 12) out << (shown > 1 ? " " : "") << fapInfo(n).name << "=" << frame[n];
        }
    if (shown > 12) out << " ... (" << shown << " FAPs)";
    int weights = 0;
    for (float w : frame.morphWeights) weights += w != 0.f;
    if (weights > 0) out << (shown ? ", " : "") << weights << " morph weights";
    if (shown == 0 && weights == 0) out << "neutral";
    return out.str();
}

}  // namespace

std::string GpuCheckSummary::verdict() const {
    std::ostringstream out;
    out << (bitExact() ? "bit-exact" : "NOT bit-exact") << ": " << deviceName << ", " << frames << " frames, "
        << floatsCompared << " floats, " << mismatchingFloats << " mismatching";
    if (!bitExact()) out << " (max " << maxUlp << " ulp)";
    return out.str();
}

std::string GpuCheckSummary::briefReport() const {
    std::string out = verdict();
    if (!bitExact() && !firstMismatch.empty()) out += "\nfirst mismatch: " + firstMismatch;
    return out;
}

Result<GpuCheckSummary> checkGpuDeformation(const GpuCheckOptions& options) {
    auto face = makeDefaultHead();
    if (!face) return face.error();
    auto rig = buildRig(face.value());
    if (!rig) return rig.error();
    if (options.morphTargets)
        if (auto st = addMorphTargets(rig.value(), face.value()); !st) return st.error();
    return checkGpuDeformation(face.value(), rig.value(), options);
}

std::vector<FapFrame> gpuCheckFrames(const GpuCheckOptions& options, size_t morphTargets) {
    std::vector<FapFrame> frames;
    for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) {
        const FapInfo& f = fapInfo(n);
        const float m = typicalMagnitude(f);
        for (float scale : {0.1f, 0.37f, 1.f}) {
            FapFrame frame;
            frame[n] = m * scale;
            frames.push_back(frame);
            if (f.bidirectional) {
                frame[n] = -m * scale;
                frames.push_back(frame);
            }
        }
    }
    FapFrame all;
    for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) all[n] = 0.3f * typicalMagnitude(fapInfo(n));
    frames.push_back(all);
    morphTargets = std::min(morphTargets, size_t(kMaxMorphTargets));
    for (size_t t = 0; t < morphTargets; ++t)
        for (float weight : {0.37f, 1.f}) {
            FapFrame frame;
            frame.morphWeights[t] = weight;
            frames.push_back(frame);
        }
    if (morphTargets > 0) {
        FapFrame blended = all;  // every target, and every FAP turning and moving what they moved
        for (size_t t = 0; t < morphTargets; ++t) blended.morphWeights[t] = 0.3f;
        frames.push_back(blended);
    }
    std::mt19937 rng(options.seed);
    std::uniform_real_distribution<float> unit(-1.f, 1.f);
    std::bernoulli_distribution active(0.4);
    for (int i = 0; i < options.randomFrames; ++i) {
        FapFrame frame;
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) {
            const FapInfo& f = fapInfo(n);
            if (!active(rng)) continue;
            float v = unit(rng) * typicalMagnitude(f);
            if (!f.bidirectional) v = std::fabs(v);
            frame[n] = v;
        }
        for (size_t t = 0; t < morphTargets; ++t)
            if (active(rng)) frame.morphWeights[t] = 0.5f * (unit(rng) + 1.f);
        frames.push_back(frame);
    }
    return frames;
}

Result<GpuCheckSummary> checkGpuDeformation(const Face& face, const DeformRig& rig, const GpuCheckOptions& options) {
    std::string why;
    if (!options.isValid(&why)) return makeError("GpuCheckOptions: " + why);
    RendererOptions ro;
    ro.validation = options.validation;
    ro.preferredDevice = options.preferredDevice;
    auto renderer = Renderer::create(ro);
    if (!renderer) return renderer.error();
    if (auto st = renderer.value()->setMesh(face.mesh); !st) return st.error();
    if (auto st = renderer.value()->setRig(rig); !st) return st.error();
    GpuCheckSummary summary;
    summary.deviceName = renderer.value()->deviceName();
    std::vector<Vec3> cpuP, cpuN, gpuP, gpuN;
    const bool drivesTargets = std::any_of(rig.translations.begin(), rig.translations.end(),
                                           [](const gpu::TranslationInfluence& t) { return fapIndexOfSlot(t.slot) < 0; });
    for (const FapFrame& frame : gpuCheckFrames(options, drivesTargets ? face.morphTargets.size() : 0)) {
        deform(rig, frame, cpuP, cpuN);
        if (auto st = renderer.value()->deformOnGpu(frame, gpuP, gpuN); !st) return st.error();
        ++summary.frames;
        for (uint32_t v = 0; v < rig.vertexCount; ++v)
            for (int k = 0; k < 6; ++k) {
                const float a = k < 3 ? cpuP[v][k] : cpuN[v][k - 3];
                const float b = k < 3 ? gpuP[v][k] : gpuN[v][k - 3];
                ++summary.floatsCompared;
                if (std::bit_cast<uint32_t>(a) == std::bit_cast<uint32_t>(b)) continue;
                ++summary.mismatchingFloats;
                summary.maxUlp = std::max(summary.maxUlp, ulpDistance(a, b));
                if (summary.firstMismatch.empty()) {
                    std::ostringstream out;
                    out.precision(9);
                    out << "vertex " << v << " " << (k < 3 ? "position" : "normal") << "."
                        << "xyz"[k % 3] << ": cpu " << a << " gpu " << b << " (cpu position " << cpuP[v].x << " "
                        << cpuP[v].y << " " << cpuP[v].z << ", gpu " << gpuP[v].x << " " << gpuP[v].y << " "
                        << gpuP[v].z << ") in frame " << summary.frames - 1 << ": " << describeFrame(frame);
                    summary.firstMismatch = out.str();
                }
            }
    }
    summary.validationMessages = renderer.value()->validationMessages();
    return summary;
}

}  // namespace labbra
