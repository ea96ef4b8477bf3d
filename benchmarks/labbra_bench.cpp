// labbra benchmarks: deformation kernels (the sparse rig on the CPU reference with 1 and N threads
// and in Vulkan compute, and the dense morph-target baseline on the CPU and in Vulkan), each
// checked against the CPU reference; the machine's memory bandwidth (a STREAM triad on the CPU,
// and on the Vulkan device) in the same run; render throughput; and end to end, `labbra render`
// and the README demo (`labbra say`) as separate processes with their peak memory. Every number
// is a median of repeated runs; comparisons are ratios from this one run. Vulkan kernels are
// timed with GPU timestamps (vkCmdWriteTimestamp) and on the wall clock.
//
// usage: labbra_bench --help (the options are listed in kUsage below; benchmarks/README.md)
#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <malloc.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "bench_support.h"
#include "gpu/morph_baseline.h"
#include "gpu/timing.h"
#include "gpu_triad.h"
#include "labbra/face/deform.h"
#include "labbra/face/head.h"
#include "labbra/gpu/render.h"
#include "labbra/mpeg4/fap_stream.h"
#include "labbra/speech/speech.h"
#include "labbra/util/files.h"
#include "readme_demo_fap.inc"

namespace {

using Clock = std::chrono::steady_clock;
using labbra::Vec3;

constexpr const char* kUsage = R"(usage: labbra_bench [options]
  --quick               fewer runs, meshes up to ~250k vertices, shorter end-to-end runs
  --out FILE.md         the results as Markdown (also printed on stdout)
  --json FILE.json      the results as JSON: device, triad_gbps, cases, end_to_end
  --kernel NAME[,NAME]  only these kernels: sparse-cpu-1 sparse-cpu-n sparse-vulkan dense-cpu-n dense-vulkan
  --vertices N          only the mesh size nearest N vertices (the mesh sizes are the default head
                        subdivided 0-5 times, each about 4x the one before; the run prints them)
  --max-vertices N      every mesh size up to N vertices (default 1,000,000; --quick 250,000)
  --max-level L         every mesh size up to L subdivisions (0-5), whatever the head's size
  --runs N              timed runs per case, after one warm-up (default 15; --quick 5)
  --case-seconds S      stop timing a case after S seconds once 3 runs are in (default 2)
  --frames N            distinct FAP frames the runs cycle through (default 8)
  --check-frames N      frames each kernel is checked on against the CPU reference (default 2)
  --time-budget S       measure no mesh size projected to end after S seconds (default: none)
  --gpu-triad-mib N     size of each array of the Vulkan triad (default 256)
  --device TEXT         prefer the Vulkan device whose name contains TEXT
  --validate            Vulkan validation + synchronization validation; exit 3 on any message
  --no-end-to-end       skip the end-to-end runs of the CLI
  --no-render           skip render throughput
  --labbra PATH         the CLI for the end-to-end runs (default build/labbra)
The Markdown and JSON files are rewritten after every case. Mismatches against the CPU
reference are reported, never an error: the exit status is 0 unless the benchmark could not run
(1) or --validate saw messages (3).)";

// The kernel variants, in the order they run on each mesh.
enum class Kernel { SparseCpu1, SparseCpuN, SparseVulkan, DenseCpuN, DenseVulkan };
constexpr Kernel kKernels[] = {Kernel::SparseCpu1, Kernel::SparseCpuN, Kernel::SparseVulkan, Kernel::DenseCpuN,
                               Kernel::DenseVulkan};
const char* kernelName(Kernel k) {
    switch (k) {
        case Kernel::SparseCpu1: return "sparse-cpu-1";
        case Kernel::SparseCpuN: return "sparse-cpu-n";
        case Kernel::SparseVulkan: return "sparse-vulkan";
        case Kernel::DenseCpuN: return "dense-cpu-n";
        case Kernel::DenseVulkan: return "dense-vulkan";
    }
    return "?";
}
bool isDense(Kernel k) { return k == Kernel::DenseCpuN || k == Kernel::DenseVulkan; }
bool isVulkan(Kernel k) { return k == Kernel::SparseVulkan || k == Kernel::DenseVulkan; }

// "Same output" for the dense baseline: within this distance of the CPU reference (positions).
constexpr double kDenseToleranceMm = 1e-4;
constexpr int kMaxLevel = 5;  // 1024x the triangles: ~15M vertices from a 15k-vertex head

struct BenchOptions {
    bool quick = false;
    std::string cli = "build/labbra";
    std::string outPath, jsonPath;
    std::vector<Kernel> kernels;  // empty: all
    uint64_t vertices = 0;        // 0: every size up to maxVertices
    uint64_t maxVertices = 0;     // 0: the default
    int maxLevel = -1;            // -1: none (maxVertices decides)
    int runs = 0;                 // 0: the default
    double caseSeconds = 2.0;
    int frames = 8;
    int checkFrames = 2;
    double timeBudgetS = 0.0;  // 0: none
    size_t gpuTriadMib = 256;
    std::string device;
    bool validate = false;
    bool endToEnd = true;
    bool render = true;
};

bool parseNumber(const std::string& text, double& out) {
    char* end = nullptr;
    out = std::strtod(text.c_str(), &end);
    return !text.empty() && end && *end == '\0' && std::isfinite(out) && out >= 0;
}

// nullopt after printing what is wrong.
std::optional<BenchOptions> parseOptions(int argc, char** argv, bool& help) {
    BenchOptions o;
    help = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&](double& out) {
            if (i + 1 >= argc || !parseNumber(argv[i + 1], out)) {
                std::fprintf(stderr, "labbra_bench: %s needs a non-negative number\n", a.c_str());
                return false;
            }
            ++i;
            return true;
        };
        auto text = [&](std::string& out) {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "labbra_bench: %s needs a value\n", a.c_str());
                return false;
            }
            out = argv[++i];
            return true;
        };
        double number = 0;
        std::string word;
        if (a == "--help" || a == "-h") {
            help = true;
            return o;
        } else if (a == "--quick") {
            o.quick = true;
        } else if (a == "--labbra") {
            if (!text(o.cli)) return std::nullopt;
        } else if (a == "--out") {
            if (!text(o.outPath)) return std::nullopt;
        } else if (a == "--json") {
            if (!text(o.jsonPath)) return std::nullopt;
        } else if (a == "--device") {
            if (!text(o.device)) return std::nullopt;
        } else if (a == "--kernel") {
            if (!text(word)) return std::nullopt;
            std::stringstream list(word);
            for (std::string name; std::getline(list, name, ',');) {
                const auto* found = std::find_if(std::begin(kKernels), std::end(kKernels),
                                                 [&](Kernel k) { return name == kernelName(k); });
                if (found == std::end(kKernels)) {
                    std::fprintf(stderr, "labbra_bench: unknown kernel '%s'\n%s\n", name.c_str(), kUsage);
                    return std::nullopt;
                }
                o.kernels.push_back(*found);
            }
        } else if (a == "--vertices" || a == "--max-vertices" || a == "--runs" || a == "--frames" ||
                   a == "--check-frames" || a == "--gpu-triad-mib" || a == "--max-level") {
            if (!value(number) || number != std::floor(number)) {
                if (number != std::floor(number))
                    std::fprintf(stderr, "labbra_bench: %s needs a whole number\n", a.c_str());
                return std::nullopt;
            }
            if (a == "--vertices") o.vertices = uint64_t(number);
            if (a == "--max-vertices") o.maxVertices = uint64_t(number);
            if (a == "--max-level") o.maxLevel = std::min(int(number), kMaxLevel);
            if (a == "--runs") o.runs = std::max(1, int(number));
            if (a == "--frames") o.frames = std::max(1, int(number));
            if (a == "--check-frames") o.checkFrames = std::max(1, int(number));
            if (a == "--gpu-triad-mib") o.gpuTriadMib = std::max<size_t>(1, size_t(number));
        } else if (a == "--case-seconds") {
            if (!value(o.caseSeconds)) return std::nullopt;
        } else if (a == "--time-budget") {
            if (!value(o.timeBudgetS)) return std::nullopt;
        } else if (a == "--validate") {
            o.validate = true;
        } else if (a == "--no-end-to-end") {
            o.endToEnd = false;
        } else if (a == "--no-render") {
            o.render = false;
        } else {
            std::fprintf(stderr, "labbra_bench: unknown option '%s'\n%s\n", a.c_str(), kUsage);
            return std::nullopt;
        }
    }
    if (o.runs == 0) o.runs = o.quick ? 5 : 15;
    if (o.maxVertices == 0) o.maxVertices = o.quick ? 250000 : 1000000;
    if (o.kernels.empty()) o.kernels.assign(std::begin(kKernels), std::end(kKernels));
    o.checkFrames = std::min(o.checkFrames, o.frames);
    return o;
}

double medianMs(int runs, const std::function<void()>& fn) {
    fn();  // warm-up (also JIT of new pipelines on lavapipe)
    std::vector<double> t;
    for (int i = 0; i < runs; ++i) {
        const auto a = Clock::now();
        fn();
        t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// STREAM triad a = b + s * c over doubles, in GB/s (24 bytes per element, as STREAM counts).
double triadGBs(int threads, size_t n, int runs) {
    std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
    const double s = 3.0;
    auto run = [&] {
        std::vector<std::thread> pool;
        const size_t chunk = (n + threads - 1) / threads;
        for (int t = 0; t < threads; ++t)
            pool.emplace_back([&, t] {
                const size_t begin = std::min(n, chunk * t), end = std::min(n, begin + chunk);
                for (size_t i = begin; i < end; ++i) a[i] = b[i] + s * c[i];
            });
        for (auto& th : pool) th.join();
    };
    const double ms = medianMs(runs, run);
    return 24.0 * double(n) / (ms * 1e6);
}

std::string cpuName() {
    std::ifstream in("/proc/cpuinfo");
    for (std::string line; std::getline(in, line);)
        if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown CPU";
}

// MemAvailable, in bytes (0 when unknown).
uint64_t availableMemoryBytes() {
    std::ifstream in("/proc/meminfo");
    for (std::string line; std::getline(in, line);)
        if (line.rfind("MemAvailable:", 0) == 0) return std::strtoull(line.c_str() + 13, nullptr, 10) * 1024;
    return 0;
}

std::string fmt(const char* format, double value) {
    char text[64];
    std::snprintf(text, sizeof text, format, value);
    return text;
}

std::string mib(double bytes) { return fmt("%.0f MiB", bytes / double(1 << 20)); }

// The vertex count of each subdivision level, without building it: midpoint subdivision adds a
// vertex per edge, and each level doubles the edges and adds three per triangle.
std::vector<uint64_t> levelVertexCounts(const labbra::FaceMesh& mesh) {
    std::vector<uint64_t> edges;
    edges.reserve(mesh.indices.size());
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3)
        for (int k = 0; k < 3; ++k) {
            const uint64_t a = mesh.indices[t + k], b = mesh.indices[t + (k + 1) % 3];
            edges.push_back(std::min(a, b) << 32 | std::max(a, b));
        }
    std::sort(edges.begin(), edges.end());
    uint64_t e = uint64_t(std::unique(edges.begin(), edges.end()) - edges.begin());
    uint64_t v = mesh.positions.size(), f = mesh.indices.size() / 3;
    std::vector<uint64_t> counts{v};
    for (int level = 1; level <= kMaxLevel; ++level) {
        v += e;
        e = 2 * e + 3 * f;
        f *= 4;
        counts.push_back(v);
    }
    return counts;
}

// The value slots of the dense baseline's shapes (gpu_shared.h): one per FAP 3..68, or one per
// half where the rig's motion for the FAP depends on its sign (a lip sliding on the teeth), as an
// engine would add a corrective shape for each side.
std::vector<uint32_t> denseShapeSlots(const labbra::DeformRig& rig) {
    std::vector<uint32_t> slots;
    for (uint32_t f = 2; f < uint32_t(labbra::kFapCount); ++f) {
        if (rig.signDependent[f]) {
            slots.push_back(labbra::gpu::kPositiveHalfSlots + f);
            slots.push_back(labbra::gpu::kNegativeHalfSlots + f);
        } else {
            slots.push_back(f);
        }
    }
    return slots;
}

float slotValue(const labbra::gpu::FrameData& data, uint32_t slot) { return data.values[slot / 4][slot % 4]; }

// Dense morph targets on the CPU, like the GPU baseline (shaders/morph.comp): the shapes whose
// value is not 0 (shape-major, so each is one sequential stream), then the rig's rotations (as an
// engine's bones turn a blended mesh: labbra::rotatePositions), positions only.
void denseMorph(const labbra::DeformRig& rig, const labbra::gpu::DenseShapes& shapes,
                const labbra::gpu::FrameData& frameData, std::span<Vec3> out, uint32_t begin, uint32_t end) {
    const size_t n = rig.vertexCount;
    for (uint32_t v = begin; v < end; ++v)
        out[v] = {rig.restPositions[v * 3], rig.restPositions[v * 3 + 1], rig.restPositions[v * 3 + 2]};
    for (size_t s = 0; s < shapes.slots.size(); ++s) {
        const float value = slotValue(frameData, shapes.slots[s]);
        if (value == 0.f) continue;  // a shape at rest moves nothing
        const float* d = &shapes.deltas[s * n * 3];
        for (uint32_t v = begin; v < end; ++v) {
            out[v].x = out[v].x + value * d[v * 3];
            out[v].y = out[v].y + value * d[v * 3 + 1];
            out[v].z = out[v].z + value * d[v * 3 + 2];
        }
    }
    labbra::rotatePositions(rig, frameData, out, begin, end);
}

// Each shape's displacement per unit of its value that the sparse rig gives (translations only: a
// morph target cannot rotate, which is one reason engines bake rotations into bones). An influence
// on a FAP's whole value belongs to both halves' shapes.
labbra::gpu::DenseShapes denseShapes(const labbra::DeformRig& rig) {
    labbra::gpu::DenseShapes shapes{denseShapeSlots(rig), {}};
    shapes.deltas.assign(shapes.slots.size() * rig.vertexCount * 3, 0.f);
    std::array<std::vector<size_t>, labbra::kFapCount> shapesOfFap;
    for (size_t s = 0; s < shapes.slots.size(); ++s)
        shapesOfFap[size_t(labbra::fapIndexOfSlot(shapes.slots[s]))].push_back(s);
    for (uint32_t v = 0; v < rig.vertexCount; ++v)
        for (uint32_t k = rig.translationOffsets[v]; k < rig.translationOffsets[v + 1]; ++k) {
            const auto& t = rig.translations[k];
            const int f = labbra::fapIndexOfSlot(t.slot);
            if (f < 0) continue;  // a face's own morph target: the benchmark's rigs have none
            for (size_t s : shapesOfFap[size_t(f)]) {
                if (t.slot != uint32_t(f) && shapes.slots[s] != t.slot) continue;
                float* p = &shapes.deltas[(s * rig.vertexCount + v) * 3];
                p[0] += t.dx;
                p[1] += t.dy;
                p[2] += t.dz;
            }
        }
    return shapes;
}

template <class Fn>
void parallelFor(int threads, uint32_t n, Fn fn) {
    std::vector<std::thread> pool;
    const uint32_t chunk = (n + uint32_t(threads) - 1) / uint32_t(threads);
    for (int t = 0; t < threads; ++t) {
        const uint32_t b = std::min(n, chunk * uint32_t(t)), e = std::min(n, b + chunk);
        pool.emplace_back([=] { fn(b, e); });
    }
    for (auto& th : pool) th.join();
}

// Compulsory bytes of one frame (as the results file defines them): the data a kernel
// cannot avoid touching, each byte once. Sparse: the rig arrays the three passes read (rest
// positions, both CSR offset arrays and their influences, the triangles, the vertex-to-triangle
// adjacency) and the positions and normals written; the face normals are an intermediate and not
// counted. Dense: the rest positions, the blend shapes whose value is non-zero in the frame and that
// move something (a rotation FAP has an all-zero shape), and the positions written.
double sparseCompulsoryBytes(const labbra::DeformRig& rig) {
    const double nv = rig.vertexCount;
    return 12 * nv + 4.0 * (rig.translationOffsets.size() + rig.rotationOffsets.size() + rig.adjacencyOffsets.size()) +
           double(sizeof(labbra::gpu::TranslationInfluence)) * double(rig.translations.size()) +
           double(sizeof(labbra::gpu::RotationInfluence)) * double(rig.rotations.size()) +
           4.0 * double(rig.triangles.size()) + 4.0 * double(rig.adjacentTriangles.size()) + 24 * nv;
}

double denseCompulsoryBytes(const labbra::DeformRig& rig, const std::vector<labbra::FapFrame>& frames) {
    const std::vector<uint32_t> slots = denseShapeSlots(rig);
    std::vector<bool> hasShape(labbra::gpu::kValueSlots, false);
    for (const auto& t : rig.translations)
        if (const int f = labbra::fapIndexOfSlot(t.slot); f >= 0) {
            hasShape[t.slot] = true;
            if (t.slot == uint32_t(f))  // a whole-value influence moves both halves' shapes
                hasShape[labbra::gpu::kPositiveHalfSlots + uint32_t(f)] =
                    hasShape[labbra::gpu::kNegativeHalfSlots + uint32_t(f)] = true;
        }
    double shapes = 0;
    for (const auto& frame : frames) {
        const labbra::gpu::FrameData data = labbra::makeFrameData(rig, frame);
        for (uint32_t slot : slots) shapes += (slotValue(data, slot) != 0.f && hasShape[slot]) ? 1.0 : 0.0;
    }
    shapes /= double(frames.size());
    return double(rig.vertexCount) * (12 + 12 * shapes + 12);
}

// Floats compared, how many differ (bitwise, or beyond `toleranceMm` when it is > 0) and the
// largest difference (infinite where either is not a number).
struct Comparison {
    uint64_t compared = 0, differing = 0;
    double maxAbs = 0.0;
    void add(std::span<const float> got, std::span<const float> want, double toleranceMm) {
        const size_t n = std::min(got.size(), want.size());
        compared += std::max(got.size(), want.size());
        differing += std::max(got.size(), want.size()) - n;
        for (size_t i = 0; i < n; ++i) {
            const bool sameBits = std::bit_cast<uint32_t>(got[i]) == std::bit_cast<uint32_t>(want[i]);
            const bool nan = std::isnan(got[i]) || std::isnan(want[i]);
            const double d = nan ? (sameBits ? 0.0 : INFINITY) : std::fabs(double(got[i]) - double(want[i]));
            maxAbs = std::max(maxAbs, d);
            if (!(toleranceMm > 0 ? d <= toleranceMm : sameBits)) ++differing;
        }
    }
    void add(const std::vector<Vec3>& got, const std::vector<Vec3>& want, double toleranceMm) {
        add(std::span<const float>(&got.data()->x, got.size() * 3),
            std::span<const float>(&want.data()->x, want.size() * 3), toleranceMm);
    }
    std::string text(bool bitwise) const {
        if (compared == 0) return "not checked";
        if (differing == 0)
            return (bitwise ? "bit-exact, " : "within 1e-4 mm, ") + std::to_string(compared) + " floats";
        return std::to_string(differing) + " of " + std::to_string(compared) + " floats " +
               (bitwise ? "differ" : "beyond 1e-4 mm") + ", max abs diff " + fmt("%.3g", maxAbs);
    }
};
static_assert(sizeof(Vec3) == 12, "Vec3 is three packed floats");

struct Case {
    Kernel kernel = Kernel::SparseCpu1;
    std::string mesh;
    uint64_t vertices = 0;
    bool ran = false;
    std::string skipped;  // why it did not run
    double ms = 0.0;      // per frame: GPU timestamps for Vulkan kernels, the wall clock for the CPU
    double wallMs = 0.0;
    int runs = 0;
    double bytes = 0.0;  // compulsory bytes per frame
    double gbps = 0.0;
    bool bitExact = false;
    Comparison check;
    Comparison vsDenseCpu;  // dense Vulkan only: against the dense CPU baseline
};

struct MeshRow {
    std::string name;
    uint64_t vertices = 0, triangles = 0;
    double buildS = 0.0, positionsN = 0.0;  // subdivision + rig; sparse positions alone on N threads
};

struct EndToEnd {
    std::string what;
    bool ok = false;
    std::string failure;
    double wallS = 0.0, realTimeFactor = 0.0;
    long peakRssMib = 0;
};

using labbra::bench::runCommand;
using labbra::bench::RunResult;

// The end-to-end runs: `labbra render --demo` at 512x512 without anti-aliasing, with the default
// (1.5 x 1.5 supersampling) and with 2x2, and the README demo sentence through `labbra say`
// (Festival), each a process of its own run before anything else, so that its peak RSS is its own.
std::vector<EndToEnd> runEndToEnd(const BenchOptions& o) {
    std::vector<EndToEnd> out;
    const double seconds = o.quick ? 4.0 : 10.0;
    const std::string stem = "/tmp/labbra_bench_" + std::to_string(getpid());
    const std::string mp4 = stem + ".mp4", wav = stem + ".wav";
    for (const char* ss : {"1", "", "2"}) {  // "": the default anti-aliasing
        EndToEnd e;
        const std::string supersample = *ss ? std::string(" --supersample ") + ss : std::string();
        e.what = "labbra render --demo " + fmt("%g", seconds) + " --size 512x512" +
                 (*ss ? supersample : std::string(" (default anti-aliasing)")) + " (MP4, 25 fps)";
        std::vector<std::string> args{o.cli, "render", "--demo", fmt("%g", seconds), "--size", "512x512"};
        if (*ss) args.insert(args.end(), {"--supersample", ss});
        args.insert(args.end(), {"-o", mp4});
        const RunResult r = runCommand(args);
        e.ok = r.status == 0;
        e.failure = e.ok ? "" : o.cli + " exit " + std::to_string(r.status);
        e.wallS = r.wallS;
        e.realTimeFactor = e.ok ? seconds / r.wallS : 0.0;
        e.peakRssMib = r.maxRssKb / 1024;
        out.push_back(e);
    }
    {
        // README.md, "Set up and run the main job"; the real-time factor is the audio's length
        // over the wall time.
        EndToEnd e;
        const std::string sentence =
            "La pappa col pomodoro \xC3\xA8 buona, ma la frutta fresca \xC3\xA8 pi\xC3\xB9 buona.";
        e.what = "README demo: labbra say \"" + sentence + "\" --view both (MP4)";
        const RunResult r = runCommand({o.cli, "say", sentence, "--view", "both", "-o", mp4, "--wav", wav});
        e.ok = r.status == 0;
        e.wallS = r.wallS;
        e.peakRssMib = r.maxRssKb / 1024;
        if (e.ok) {
            auto bytes = labbra::readFile(wav);
            auto audio = bytes ? labbra::parseWav(bytes.value(), wav) : labbra::Result<labbra::Audio>(bytes.error());
            if (audio && audio->durationS() > 0) {
                e.realTimeFactor = audio->durationS() / r.wallS;
            } else {
                e.ok = false;
                e.failure = "no audio to time it by";
            }
        } else {
            e.failure = o.cli + " exit " + std::to_string(r.status) + " (Festival and ffmpeg installed?)";
        }
        out.push_back(e);
    }
    std::remove(mp4.c_str());
    std::remove(wav.c_str());
    for (const auto& e : out)
        if (e.ok)
            std::fprintf(stderr, "end to end: %s: %.1f s, %.2fx real time, %ld MiB\n", e.what.c_str(), e.wallS,
                         e.realTimeFactor, e.peakRssMib);
        else
            std::fprintf(stderr, "end to end: %s: failed (%s)\n", e.what.c_str(), e.failure.c_str());
    return out;
}

// What one timed run gives: ms per frame (GPU timestamps for Vulkan) and the wall clock.
struct Sample {
    double ms = 0.0, wallMs = 0.0;
};
using SampleFn = std::function<labbra::Result<Sample>(const labbra::FapFrame&)>;

// One warm-up, then up to `runs` timed runs cycling through the frames, stopping early after
// `maxSeconds` once three are in (the largest meshes take seconds per frame on one thread).
labbra::Status timeCase(const std::vector<labbra::FapFrame>& frames, int runs, double maxSeconds, const SampleFn& fn,
                        Case& c) {
    if (auto w = fn(frames[0]); !w) return w.error();
    std::vector<double> ms, wall;
    const auto start = Clock::now();
    for (int i = 0; i < runs; ++i) {
        auto s = fn(frames[size_t(i + 1) % frames.size()]);
        if (!s) return s.error();
        ms.push_back(s->ms);
        wall.push_back(s->wallMs);
        if (i + 1 >= 3 && secondsSince(start) > maxSeconds) break;
    }
    c.ms = median(ms);
    c.wallMs = median(wall);
    c.runs = int(ms.size());
    return {};
}

labbra::Result<Sample> wallSample(const std::function<void()>& fn) {
    const auto a = Clock::now();
    fn();
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - a).count();
    return Sample{ms, ms};
}

struct Report {
    std::string cpu;
    int threads = 1;
    std::string vulkanDevice;  // or why there is none
    std::optional<labbra::gpu::DeviceFacts> facts;
    int runs = 0;
    size_t triadBytes = 0;
    double triad1 = 0.0, triadN = 0.0;
    std::vector<labbra::bench::GpuTriadResult> gpuTriads;
    std::vector<std::string> gpuTriadFailures;
    std::vector<MeshRow> meshes;
    std::vector<Case> cases;
    std::vector<std::string> notes;
    std::string render;  // the render-throughput section
    std::vector<EndToEnd> endToEnd;
    bool endToEndRun = false;
    std::vector<std::string> validation;
    bool validated = false;
    std::vector<std::string> frames;  // what the frames are

    double vulkanTriad() const { return gpuTriads.empty() ? 0.0 : gpuTriads.front().gbps; }
    std::string device() const {
        // "Vulkan: NAME, TYPE, driver DRIVER; CPU: NAME, N threads" (benchmarks/gpu.sh names its
        // results after the Vulkan device's name, up to the first comma or bracket).
        return (facts ? "Vulkan: " + facts->name + ", " + facts->type +
                            (facts->driver.empty() ? "" : ", driver " + facts->driver)
                      : "Vulkan: none") +
               "; CPU: " + cpu + ", " + std::to_string(threads) + " threads";
    }
};

const Case* findCase(const Report& r, Kernel k, uint64_t vertices) {
    for (const auto& c : r.cases)
        if (c.kernel == k && c.vertices == vertices) return &c;
    return nullptr;
}

std::string cell(const Case* c, bool withWall) {
    if (!c) return "-";
    if (!c->ran) return "not run";
    std::string s = fmt("%.3f ms", c->ms);
    if (withWall) s += " (wall " + fmt("%.3f", c->wallMs) + ")";
    return s;
}

std::string markdown(const Report& r) {
    std::ostringstream md;
    md << "# labbra benchmark results\n\n";
    md << "- CPU: " << r.cpu << ", " << r.threads << " hardware threads\n";
    md << "- Vulkan device: " << r.vulkanDevice << "\n";
    if (r.facts) {
        const auto& f = *r.facts;
        md << "- Vulkan: " << f.type << ", driver " << (f.driver.empty() ? "unknown" : f.driver) << ", API "
           << VK_API_VERSION_MAJOR(f.apiVersion) << "." << VK_API_VERSION_MINOR(f.apiVersion) << "."
           << VK_API_VERSION_PATCH(f.apiVersion) << "; timestamps: " << f.timestampValidBits << " valid bits, period "
           << f.timestampPeriodNs << " ns; maxStorageBufferRange " << mib(double(f.maxStorageBufferRange))
           << "; largest device-local heap " << mib(double(f.largestDeviceLocalHeapBytes)) << "\n";
        md << "- The renderer's buffers (rig, per-frame data, vertex buffer) live in " << f.bufferMemory << "\n";
    }
    md << "- Runs: median of up to " << r.runs
       << " after one warm-up (fewer, at least 3, where a case passed its time limit), all measured in this one "
          "process\n";
    for (const auto& f : r.frames) md << "- Frames: " << f << "\n";
    md << "\n## Definitions\n\n"
          "- **Effective bandwidth** = compulsory bytes / time: the rig data read once, the positions and normals "
          "written once, nothing counted twice (sparse: rest positions, the CSR offsets and influences, triangles, "
          "vertex-to-triangle adjacency, positions and normals written; dense: rest positions, the blend shapes of "
          "the FAPs that are non-zero and move something, positions written).\n"
          "- **Triad**: the STREAM triad on the CPU with all "
       << r.threads
       << " hardware threads, measured in this run (`triad_gbps` in the JSON; `triad_fraction` = effective "
          "bandwidth / triad_gbps for every kernel). Vulkan kernels are also given as a fraction of the Vulkan "
          "triad on device-local memory.\n"
          "- **Vulkan times** are GPU timestamps (vkCmdWriteTimestamp at the top and the bottom of the pipe around "
          "the kernel's dispatches, times timestampPeriod); the wall time (write the frame's data, record, submit, "
          "wait) is beside it.\n"
          "- **Checks**: each kernel's output on the check frames against the CPU reference (`deform`, one "
          "thread): sparse kernels bit for bit (positions and normals), dense within 1e-4 mm (positions: the "
          "baseline writes no normals).\n\n";

    md << "## Memory bandwidth\n\n";
    md << "STREAM-like triad on the CPU, " << (r.triadBytes >> 20) << " MiB moved:\n\n";
    md << "| threads | GB/s |\n|---|---|\n| 1 | " << fmt("%.1f", r.triad1) << " |\n| " << r.threads << " | "
       << fmt("%.1f", r.triadN) << " |\n\n";
    if (!r.gpuTriads.empty() || !r.gpuTriadFailures.empty()) {
        md << "The triad on the Vulkan device (vec4 floats, GPU timestamps):\n\n| memory | MiB per array | ms | GB/s "
              "|\n|---|---|---|---|\n";
        for (const auto& t : r.gpuTriads)
            md << "| " << t.memory << " | " << (t.bytesPerArray >> 20) << " | " << fmt("%.3f", t.ms) << " | "
               << fmt("%.1f", t.gbps) << " |\n";
        for (const auto& f : r.gpuTriadFailures) md << "| " << f << " | | | |\n";
        md << "\n";
    }

    md << "## Deformation throughput (sparse = positions + normals, dense morph targets = positions only)\n\n";
    md << "| mesh | vertices | CPU 1 thread | CPU " << r.threads
       << " threads | of which positions | Vulkan compute | dense CPU " << r.threads << " thr | dense Vulkan | CPU "
       << r.threads << "thr Mvert/s | sparse CPU " << r.threads
       << "thr bandwidth | dense/sparse (CPU) |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& m : r.meshes) {
        const Case* c1 = findCase(r, Kernel::SparseCpu1, m.vertices);
        const Case* cn = findCase(r, Kernel::SparseCpuN, m.vertices);
        const Case* gv = findCase(r, Kernel::SparseVulkan, m.vertices);
        const Case* dc = findCase(r, Kernel::DenseCpuN, m.vertices);
        const Case* dv = findCase(r, Kernel::DenseVulkan, m.vertices);
        const bool n = cn && cn->ran;
        md << "| " << m.name << " | " << m.vertices << " | " << cell(c1, false) << " | " << cell(cn, false) << " | "
           << (n ? fmt("%.3f ms", m.positionsN) : "-") << " | " << cell(gv, true) << " | " << cell(dc, false) << " | "
           << cell(dv, true) << " | " << (n ? fmt("%.0f", double(m.vertices) / (cn->ms * 1e3)) : "-") << " | "
           << (n ? fmt("%.1f GB/s", cn->gbps) + fmt(" (%.0f %% of triad)", 100.0 * cn->gbps / r.triadN) : "-") << " | "
           << (n && dc && dc->ran ? fmt("%.2fx", dc->ms / cn->ms) : "-") << " |\n";
    }
    md << "\nVulkan compute: GPU timestamps, wall time in brackets. Meshes built (subdivideFace, then buildRig) in";
    for (size_t i = 0; i < r.meshes.size(); ++i)
        md << (i ? ", " : " ") << fmt("%.1f s", r.meshes[i].buildS) << " (" << r.meshes[i].vertices << ")";
    md << ".\n\n";

    md << "## Kernel cases (what the JSON holds)\n\n";
    md << "| kernel | mesh | vertices | ms/frame | wall ms | runs | compulsory MiB | GB/s | % CPU triad | % Vulkan "
          "triad | "
          "check against the CPU reference |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& c : r.cases) {
        md << "| " << kernelName(c.kernel) << " | " << c.mesh << " | " << c.vertices << " | ";
        if (!c.ran) {
            md << "not run: " << c.skipped << " | | | | | | | |\n";
            continue;
        }
        const double vt = r.vulkanTriad();
        md << fmt("%.3f", c.ms) << " | " << fmt("%.3f", c.wallMs) << " | " << c.runs << " | "
           << fmt("%.1f", c.bytes / double(1 << 20)) << " | " << fmt("%.2f", c.gbps) << " | "
           << fmt("%.1f", 100.0 * c.gbps / r.triadN) << " | "
           << (isVulkan(c.kernel) && vt > 0 ? fmt("%.1f", 100.0 * c.gbps / vt) : "-") << " | "
           << (c.bitExact ? "yes: " : "**NO**: ") << c.check.text(!isDense(c.kernel));
        if (c.kernel == Kernel::DenseVulkan && c.vsDenseCpu.compared)
            md << "; against dense CPU: max abs diff " << fmt("%.3g", c.vsDenseCpu.maxAbs) << " mm";
        md << " |\n";
    }
    md << "\n";
    for (const auto& n : r.notes) md << "- " << n << "\n";
    if (!r.notes.empty()) md << "\n";

    md << r.render;
    if (r.endToEndRun) {
        md << "## End to end (each a separate process, run first so its peak RSS is its own)\n\n";
        md << "| what | wall | real-time factor | peak RSS |\n|---|---|---|---|\n";
        for (const auto& e : r.endToEnd)
            if (e.ok)
                md << "| " << e.what << " | " << fmt("%.2f s", e.wallS) << " | " << fmt("%.2fx", e.realTimeFactor)
                   << " | " << e.peakRssMib << " MiB |\n";
            else
                md << "| " << e.what << " | failed (" << e.failure << ") | | |\n";
        md << "\n";
    } else {
        md << "## End to end\n\nNot run (--no-end-to-end, or a single case was asked for).\n\n";
    }
    if (r.validated) {
        md << "## Vulkan validation\n\nvalidation: " << r.validation.size() << " messages\n\n";
        for (const auto& m : r.validation) md << "- " << m << "\n";
        if (!r.validation.empty()) md << "\n";
    }
    return md.str();
}

std::string json(const Report& r) {
    nlohmann::ordered_json j;
    j["device"] = r.device();
    j["triad_gbps"] = r.triadN;
    j["cases"] = nlohmann::ordered_json::array();
    for (const auto& c : r.cases) {
        if (!c.ran) continue;
        nlohmann::ordered_json o;
        o["kernel"] = kernelName(c.kernel);
        o["vertices"] = c.vertices;
        o["ms"] = c.ms;
        o["gbps"] = c.gbps;
        o["triad_fraction"] = r.triadN > 0 ? c.gbps / r.triadN : 0.0;
        o["bit_exact"] = c.bitExact;
        j["cases"].push_back(o);
    }
    j["end_to_end"] = nlohmann::ordered_json::array();
    for (const auto& e : r.endToEnd) {
        if (!e.ok) continue;
        nlohmann::ordered_json o;
        o["what"] = e.what;
        o["real_time_factor"] = e.realTimeFactor;
        o["peak_rss_mib"] = e.peakRssMib;
        j["end_to_end"].push_back(o);
    }
    // Two-space indent, one object per line in the arrays: short enough to read in a terminal
    // (benchmarks/gpu.sh prints it) and still one value per key.
    std::string out = "{\n";
    out += "  \"device\": " + j["device"].dump() + ",\n";
    out += "  \"triad_gbps\": " + j["triad_gbps"].dump() + ",\n";
    for (const char* key : {"cases", "end_to_end"}) {
        out += "  \"" + std::string(key) + "\": [";
        const auto& items = j[key];
        for (size_t i = 0; i < items.size(); ++i) out += (i ? ",\n    " : "\n    ") + items[i].dump();
        out += items.empty() ? "]" : "\n  ]";
        out += std::string(key) == "cases" ? ",\n" : "\n";
    }
    return out + "}\n";
}

// Both files, rewritten whole (atomically) after each case: a run cut short still leaves
// what it measured.
void writeOutputs(const BenchOptions& o, const Report& r) {
    if (!o.outPath.empty())
        if (auto st = labbra::writeFileAtomically(o.outPath, markdown(r)); !st)
            std::fprintf(stderr, "labbra_bench: %s\n", st.error().message.c_str());
    if (!o.jsonPath.empty())
        if (auto st = labbra::writeFileAtomically(o.jsonPath, json(r)); !st)
            std::fprintf(stderr, "labbra_bench: %s\n", st.error().message.c_str());
}

// The largest buffer a storage binding of the sparse deformation covers.
uint64_t largestSparseBuffer(const labbra::DeformRig& rig) {
    const uint64_t nv = rig.vertexCount;
    return std::max({4 * uint64_t(rig.restPositions.size()), 24 * nv,
                     uint64_t(sizeof(labbra::gpu::TranslationInfluence)) * rig.translations.size(),
                     uint64_t(sizeof(labbra::gpu::RotationInfluence)) * rig.rotations.size(),
                     4 * uint64_t(rig.triangles.size()), 4 * uint64_t(rig.adjacentTriangles.size())});
}

// Runs the selected kernels on one mesh and appends their cases to the report.
void measureMesh(const BenchOptions& o, Report& report, labbra::Renderer* gpu, labbra::gpu::GpuTimer* timer,
                 const labbra::Face& face, const labbra::DeformRig& rig, MeshRow& row,
                 const std::vector<labbra::FapFrame>& frames) {
    const int threads = report.threads;
    auto selected = [&](Kernel k) { return std::find(o.kernels.begin(), o.kernels.end(), k) != o.kernels.end(); };
    const std::vector<labbra::FapFrame> checkFrames(frames.begin(), frames.begin() + o.checkFrames);
    // The CPU reference on the check frames: `deform`, one thread.
    std::vector<std::vector<Vec3>> refP(checkFrames.size()), refN(checkFrames.size());
    for (size_t f = 0; f < checkFrames.size(); ++f)
        labbra::deform(rig, checkFrames[f], refP[f], refN[f], {.threads = 1});
    const double sparseBytes = sparseCompulsoryBytes(rig);
    const double denseBytes = denseCompulsoryBytes(rig, frames);
    const double deltaBytes = double(denseShapeSlots(rig).size()) * 12.0 * rig.vertexCount;

    // Whether the Vulkan cases can run on this mesh, and why not.
    std::string vulkanSkip;
    if (!gpu) vulkanSkip = "no Vulkan device";
    if (gpu && report.facts && largestSparseBuffer(rig) > report.facts->maxStorageBufferRange)
        vulkanSkip = "a rig buffer of " + mib(double(largestSparseBuffer(rig))) +
                     " exceeds the device's maxStorageBufferRange (" +
                     mib(double(report.facts->maxStorageBufferRange)) + ")";
    bool uploaded = false;
    auto upload = [&]() -> bool {
        if (uploaded) return true;
        if (!vulkanSkip.empty()) return false;
        if (auto st = gpu->setMesh(face.mesh); !st) {
            vulkanSkip = "setMesh: " + st.error().message;
            return false;
        }
        if (auto st = gpu->setRig(rig); !st) {
            vulkanSkip = "setRig: " + st.error().message;
            return false;
        }
        uploaded = true;
        return true;
    };
    // Whether the dense baseline fits: its shapes once in host memory, and once more in the
    // device's (on lavapipe that is host memory too).
    const uint64_t available = availableMemoryBytes();
    const bool wantDense = selected(Kernel::DenseCpuN) || selected(Kernel::DenseVulkan);
    std::string denseSkip;
    if (wantDense && available && deltaBytes * (selected(Kernel::DenseVulkan) && gpu ? 2.5 : 1.5) > double(available))
        denseSkip = "its " + std::to_string(denseShapeSlots(rig).size()) + " blend shapes need " + mib(deltaBytes) +
                    " (and as much again for the Vulkan copy), " + mib(double(available)) + " of memory available";
    labbra::gpu::DenseShapes deltas;
    if (wantDense && denseSkip.empty()) deltas = denseShapes(rig);

    std::vector<Vec3> p, n;
    std::vector<Vec3> denseOut(rig.vertexCount);
    for (Kernel k : kKernels) {
        if (!selected(k)) continue;
        Case c;
        c.kernel = k;
        c.mesh = row.name;
        c.vertices = rig.vertexCount;
        c.bytes = isDense(k) ? denseBytes : sparseBytes;
        std::fprintf(stderr, "  %s ...", kernelName(k));
        std::fflush(stderr);
        const auto caseStart = Clock::now();
        SampleFn sample;
        std::function<labbra::Status(const labbra::FapFrame&, size_t)> check;  // adds frame f to c.check
        if (isDense(k) && !denseSkip.empty()) c.skipped = denseSkip;
        if (isVulkan(k) && !upload()) c.skipped = vulkanSkip;
        auto runDenseCpu = [&](const labbra::FapFrame& frame) {
            const labbra::gpu::FrameData data = labbra::makeFrameData(rig, frame);  // as deform() does, timed
            parallelFor(threads, rig.vertexCount,
                        [&](uint32_t b, uint32_t e) { denseMorph(rig, deltas, data, denseOut, b, e); });
        };
        auto checkDenseCpu = [&](size_t f) { runDenseCpu(checkFrames[f]); };
        if (c.skipped.empty()) switch (k) {
                case Kernel::SparseCpu1:
                case Kernel::SparseCpuN: {
                    const int t = k == Kernel::SparseCpu1 ? 1 : threads;
                    sample = [&, t](const labbra::FapFrame& frame) {
                        return wallSample([&] { labbra::deform(rig, frame, p, n, {.threads = t}); });
                    };
                    check = [&, t](const labbra::FapFrame& frame, size_t f) -> labbra::Status {
                        labbra::deform(rig, frame, p, n, {.threads = t});
                        c.check.add(p, refP[f], 0.0);
                        c.check.add(n, refN[f], 0.0);
                        return {};
                    };
                    break;
                }
                case Kernel::SparseVulkan:
                    sample = [&](const labbra::FapFrame& frame) -> labbra::Result<Sample> {
                        auto t = timer->timeDeformation(frame);
                        if (!t) return t.error();
                        return Sample{t->gpuMs, t->wallMs};
                    };
                    check = [&](const labbra::FapFrame& frame, size_t f) -> labbra::Status {
                        if (auto st = gpu->deformOnGpu(frame, p, n); !st) return st;
                        c.check.add(p, refP[f], 0.0);
                        c.check.add(n, refN[f], 0.0);
                        return {};
                    };
                    break;
                case Kernel::DenseCpuN:
                    sample = [&](const labbra::FapFrame& frame) { return wallSample([&] { runDenseCpu(frame); }); };
                    check = [&](const labbra::FapFrame&, size_t f) -> labbra::Status {
                        checkDenseCpu(f);
                        c.check.add(denseOut, refP[f], kDenseToleranceMm);
                        return {};
                    };
                    break;
                case Kernel::DenseVulkan: {
                    const double limit = report.facts
                                             ? double(std::min<uint64_t>(report.facts->maxStorageBufferRange,
                                                                         report.facts->maxMemoryAllocationSize
                                                                             ? report.facts->maxMemoryAllocationSize
                                                                             : UINT64_MAX))
                                             : 0.0;
                    if (deltaBytes > limit) {
                        c.skipped = "its blend shapes (" + mib(deltaBytes) +
                                    ") exceed the device's maxStorageBufferRange or maxMemoryAllocationSize (" +
                                    mib(limit) + ")";
                        break;
                    }
                    if (auto st = labbra::gpu::setMorphTargets(*gpu, deltas); !st) {
                        c.skipped = "setMorphTargets: " + st.error().message;
                        break;
                    }
                    sample = [&](const labbra::FapFrame& frame) -> labbra::Result<Sample> {
                        auto t = timer->timeMorphTargets(frame);
                        if (!t) return t.error();
                        return Sample{t->gpuMs, t->wallMs};
                    };
                    check = [&](const labbra::FapFrame& frame, size_t f) -> labbra::Status {
                        if (auto st = labbra::gpu::morphTargetsOnGpu(*gpu, frame, p); !st) return st;
                        c.check.add(p, refP[f], kDenseToleranceMm);
                        checkDenseCpu(f);
                        c.vsDenseCpu.add(p, denseOut, 0.0);
                        return {};
                    };
                    break;
                }
            }
        if (c.skipped.empty() && isVulkan(k) && !timer) c.skipped = "no GPU timestamps on this device's queue";
        if (c.skipped.empty()) {
            if (auto st = timeCase(frames, o.runs, o.caseSeconds, sample, c); !st) c.skipped = st.error().message;
        }
        if (c.skipped.empty()) {
            for (size_t f = 0; f < checkFrames.size() && c.skipped.empty(); ++f)
                if (auto st = check(checkFrames[f], f); !st) c.skipped = "check: " + st.error().message;
        }
        c.ran = c.skipped.empty();
        c.bitExact = c.ran && c.check.compared > 0 && c.check.differing == 0;
        c.gbps = c.ran && c.ms > 0 ? c.bytes / (c.ms * 1e6) : 0.0;
        if (c.ran)
            std::fprintf(stderr, " %.3f ms (wall %.3f, %d runs), %.2f GB/s, %s [%.1f s]\n", c.ms, c.wallMs, c.runs,
                         c.gbps, c.check.text(!isDense(k)).c_str(), secondsSince(caseStart));
        else
            std::fprintf(stderr, " not run: %s\n", c.skipped.c_str());
        if (k == Kernel::SparseCpuN && c.ran) {
            const labbra::gpu::FrameData data = labbra::makeFrameData(rig, frames[0]);
            p.resize(rig.vertexCount);
            row.positionsN = medianMs(std::min(o.runs, 5), [&] {
                parallelFor(threads, rig.vertexCount,
                            [&](uint32_t b, uint32_t e) { labbra::deformPositions(rig, data, p, b, e); });
            });
        }
        report.cases.push_back(std::move(c));
        writeOutputs(o, report);
    }
}

// Render throughput on the default head (compute deformation + raster + readback).
std::string renderThroughput(const BenchOptions& o, labbra::Renderer& renderer, const labbra::Face& face,
                             const labbra::FapFrame& frame) {
    auto rig = labbra::buildRig(face);
    if (!rig) return "## Render throughput\n\nNot run: " + rig.error().message + "\n\n";
    if (auto st = renderer.setMesh(face.mesh); !st)
        return "## Render throughput\n\nNot run: " + st.error().message + "\n\n";
    if (auto st = renderer.setRig(rig.value()); !st)
        return "## Render throughput\n\nNot run: " + st.error().message + "\n\n";
    std::ostringstream md;
    md << "## Render throughput (default head, deformation + raster + readback)\n\n| size | supersample | ms/frame "
          "| fps |\n|---|---|---|---|\n";
    for (int size : {512, 1024})
        for (int ss : {1, 2}) {
            labbra::RenderOptions ro;
            ro.width = ro.height = size;
            ro.supersample = ss;
            const double ms =
                medianMs(std::min(o.runs, o.quick ? 5 : 10), [&] { (void)renderer.renderFrame(frame, ro); });
            md << "| " << size << "x" << size << " | " << ss << " | " << fmt("%.2f", ms) << " | "
               << fmt("%.1f", 1000.0 / ms) << " |\n";
            std::fprintf(stderr, "render %dx%d ss%d: %.1f ms\n", size, size, ss, ms);
        }
    md << "\n";
    return md.str();
}

}  // namespace

int main(int argc, char** argv) {
    labbra::bench::useTheCliHeapSettings();
    bool help = false;
    const auto parsed = parseOptions(argc, argv, help);
    if (help) {
        std::printf("%s\n", kUsage);
        return 0;
    }
    if (!parsed) return 1;
    const BenchOptions& o = *parsed;
    const auto start = Clock::now();
    Report report;
    report.cpu = cpuName();
    report.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    report.runs = o.runs;
    const int threads = report.threads;
    const bool singleCase = o.vertices != 0 || o.kernels.size() < std::size(kKernels);

    if (o.endToEnd && !singleCase) {
        report.endToEndRun = true;
        if (access(o.cli.c_str(), X_OK) == 0)
            report.endToEnd = runEndToEnd(o);
        else
            report.notes.push_back("End to end not run: no CLI at " + o.cli + " (--labbra PATH)");
    }

    auto face0 = labbra::makeDefaultHead();
    if (!face0) {
        std::fprintf(stderr, "%s\n", face0.error().message.c_str());
        return 1;
    }
    // Without a Vulkan device the CPU paths are still measured; the Vulkan cases say why not.
    labbra::RendererOptions ro;
    ro.validation = o.validate;
    ro.preferredDevice = o.device;
    auto created = labbra::Renderer::create(ro);
    labbra::Renderer* gpu = created ? created.value().get() : nullptr;
    std::unique_ptr<labbra::gpu::GpuTimer> timer;
    if (gpu) {
        report.facts = labbra::gpu::deviceFacts(*gpu);
        report.vulkanDevice = gpu->deviceName();
        auto t = labbra::gpu::GpuTimer::create(*gpu);
        if (t)
            timer = std::move(t.value());
        else
            report.notes.push_back(t.error().message);
        std::fprintf(stderr, "Vulkan device: %s (%s; buffers in %s)\n", report.vulkanDevice.c_str(),
                     report.facts->driver.c_str(), report.facts->bufferMemory.c_str());
    } else {
        report.vulkanDevice = "none (" + created.error().message + ")";
        std::fprintf(stderr, "no Vulkan device (%s): measuring the CPU paths only\n", created.error().message.c_str());
    }

    // Memory bandwidth: the CPU triad, then the device's.
    report.triadBytes = 24 * (o.quick ? (size_t(1) << 22) : (size_t(1) << 24));
    report.triad1 = triadGBs(1, report.triadBytes / 24, o.runs);
    report.triadN = triadGBs(threads, report.triadBytes / 24, o.runs);
    std::fprintf(stderr, "CPU triad: %.1f GB/s (1 thread), %.1f GB/s (%d threads)\n", report.triad1, report.triadN,
                 threads);
    if (gpu && timer) {
        for (bool deviceLocal : {true, false}) {
            auto t =
                labbra::bench::measureGpuTriad(*gpu, *timer, deviceLocal, o.gpuTriadMib << 20, std::min(o.runs, 10));
            if (t) {
                std::fprintf(stderr, "Vulkan triad: %.1f GB/s in %s\n", t->gbps, t->memory.c_str());
                report.gpuTriads.push_back(t.value());
            } else {
                report.gpuTriadFailures.push_back(std::string(deviceLocal ? "device-local" : "buffer memory") +
                                                  ": not measured (" + t.error().message + ")");
            }
        }
    }

    // The frames: the README demo sentence as `labbra say` speaks it (benchmarks/data/
    // readme_demo.fap, embedded): the lips, jaw and tongue, the blinks and gaze, and the head's
    // motion, which moves every vertex in every frame. Evenly spaced over the utterance.
    auto stream = labbra::parseFapStream(readme_demo_fap(), "benchmarks/data/readme_demo.fap");
    if (!stream || stream->frames.empty()) {
        std::fprintf(stderr, "labbra_bench: %s\n",
                     stream ? "benchmarks/data/readme_demo.fap: no frames" : stream.error().message.c_str());
        return 1;
    }
    std::vector<labbra::FapFrame> frames;
    std::ostringstream times;
    const size_t streamFrames = stream->frames.size();
    for (int i = 0; i < o.frames; ++i) {
        const size_t k = std::min(streamFrames - 1, (2 * size_t(i) + 1) * streamFrames / (2 * size_t(o.frames)));
        frames.push_back(stream->frames[k].values);
        times << (i ? ", " : "") << fmt("%.2f", double(k) / stream->fps);
    }
    report.frames.push_back(
        std::to_string(o.frames) + " frames of the README demo sentence as `labbra say` speaks it " +
        "(benchmarks/data/readme_demo.fap: lips, jaw, tongue, blinks, gaze and head motion; " +
        "the head moves every vertex) at t = " + times.str() + " s, cycled through the runs; the first " +
        std::to_string(o.checkFrames) + " are the check frames");

    // The mesh sizes: the default head subdivided.
    const std::vector<uint64_t> counts = levelVertexCounts(face0->mesh);
    std::vector<int> levels;
    if (o.vertices) {
        int best = 0;
        for (int l = 1; l <= kMaxLevel; ++l)
            if (std::fabs(std::log(double(counts[l]) / double(o.vertices))) <
                std::fabs(std::log(double(counts[best]) / double(o.vertices))))
                best = l;
        levels.push_back(best);
    } else {
        for (int l = 0; l <= kMaxLevel; ++l)
            if (o.maxLevel >= 0 ? l <= o.maxLevel : double(counts[l]) <= 1.05 * double(o.maxVertices))
                levels.push_back(l);
    }
    std::string sizes;
    for (int l = 0; l <= kMaxLevel; ++l)
        sizes += (l ? ", " : "") + std::to_string(counts[l]) +
                 (std::find(levels.begin(), levels.end(), l) != levels.end() ? " (measured)" : "");
    std::fprintf(stderr, "mesh sizes (vertices, the default head subdivided 0-%d times): %s\n", kMaxLevel,
                 sizes.c_str());
    writeOutputs(o, report);
    std::optional<labbra::Face> face = face0.value();
    int builtLevel = 0;
    double lastBuildS = 0.0, lastMeasureS = 0.0;
    for (int level : levels) {
        const auto levelStart = Clock::now();
        // The next size, from the last: measuring scales with the four times as many triangles;
        // building grew ~8x from 3.7M to 15M vertices on the 2-vCPU machine (buildRig: 9 s, then
        // 74 s; subdivision is a few seconds).
        const double projectedS = 10.0 * lastBuildS + 4.5 * lastMeasureS;
        if (o.timeBudgetS > 0 && lastBuildS > 0 && secondsSince(start) + projectedS > o.timeBudgetS) {
            const std::string note = "Mesh sizes from " + std::to_string(counts[level]) +
                                     " vertices not measured: projected to take " + fmt("%.0f", projectedS) +
                                     " s, past the time budget of " + fmt("%.0f", o.timeBudgetS) + " s (" +
                                     fmt("%.0f", secondsSince(start)) + " s spent; --time-budget)";
            std::fprintf(stderr, "%s\n", note.c_str());
            report.notes.push_back(note);
            break;
        }
        for (; builtLevel < level; ++builtLevel) {
            // One level at a time (subdivideFace does at most 4 at once).
            auto finer = labbra::subdivideFace(*face, 1);
            if (!finer) {
                std::fprintf(stderr, "%s\n", finer.error().message.c_str());
                return 1;
            }
            face = std::move(finer.value());
        }
        const double subdivideS = secondsSince(levelStart);
        auto rig = labbra::buildRig(*face);
        if (!rig) {
            std::fprintf(stderr, "%s\n", rig.error().message.c_str());
            return 1;
        }
        MeshRow row;
        row.name = level == 0 ? "default head" : "default head subdivided x" + std::to_string(level);
        row.vertices = rig->vertexCount;
        row.triangles = face->mesh.triangleCount();
        row.buildS = secondsSince(levelStart);
        std::fprintf(stderr, "%s: %llu vertices, %llu triangles (built in %.1f s: subdivision %.1f s, rig %.1f s)\n",
                     row.name.c_str(), (unsigned long long)row.vertices, (unsigned long long)row.triangles, row.buildS,
                     subdivideS, row.buildS - subdivideS);
        report.meshes.push_back(row);
        measureMesh(o, report, gpu, timer.get(), *face, rig.value(), report.meshes.back(), frames);
        lastBuildS = row.buildS;
        lastMeasureS = secondsSince(levelStart) - row.buildS;
        writeOutputs(o, report);
    }

    if (gpu && o.render && !singleCase) report.render = renderThroughput(o, *gpu, face0.value(), frames[1]);
    if (gpu && o.validate) {
        report.validated = true;
        report.validation = gpu->validationMessages();
        for (const auto& m : report.validation) std::fprintf(stderr, "validation: %s\n", m.c_str());
    }
    writeOutputs(o, report);
    std::fputs(markdown(report).c_str(), stdout);
    std::fprintf(stderr, "labbra_bench: done in %.1f s\n", secondsSince(start));
    timer.reset();  // before the renderer
    return report.validated && !report.validation.empty() ? 3 : 0;
}
