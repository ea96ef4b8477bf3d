// labbra benchmarks: deformation throughput (CPU reference 1 thread and N threads, Vulkan compute,
// and the dense morph-target baseline on CPU and GPU), the machine's memory bandwidth (a STREAM
// triad) in the same run, render throughput, and end-to-end `labbra render` to MP4 with its peak
// memory. Every number is a median of repeated runs; comparisons are ratios from this one run.
//
// usage: labbra_bench [--quick] [--labbra PATH_TO_CLI] [--out FILE.md]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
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

#include "bench_support.h"
#include "gpu/morph_baseline.h"
#include "labbra/face/deform.h"
#include "labbra/face/head.h"
#include "labbra/gpu/render.h"
#include "labbra/mpeg4/animation.h"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;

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

struct MeshRow {
    std::string name;
    size_t vertices = 0, triangles = 0;
    double cpu1 = 0, cpuN = 0, gpu = 0, denseCpu = 0, denseGpu = 0, positionsN = 0;  // ms per frame
    double sparseBytes = 0, denseBytes = 0;
    bool denseMeasured = true;
};

// Dense morph targets on the CPU: positions only, like the GPU baseline.
void denseMorph(const labbra::DeformRig& rig, const std::vector<float>& deltas, const labbra::FapFrame& frame,
                std::vector<float>& out, uint32_t begin, uint32_t end) {
    const size_t n = rig.vertexCount;
    for (uint32_t v = begin; v < end; ++v) {
        float px = rig.restPositions[v * 3], py = rig.restPositions[v * 3 + 1], pz = rig.restPositions[v * 3 + 2];
        for (int s = 0; s < 66; ++s) {
            const float value = frame.values[static_cast<size_t>(s + 2)];
            const float* d = &deltas[(size_t(s) * n + v) * 3];
            px += value * d[0];
            py += value * d[1];
            pz += value * d[2];
        }
        out[v * 3] = px;
        out[v * 3 + 1] = py;
        out[v * 3 + 2] = pz;
    }
}

// Each FAP's blend shape: the displacement per FAP unit that the sparse rig gives (translations
// only: a morph target cannot rotate, which is one reason engines bake rotations into bones).
std::vector<float> denseDeltas(const labbra::DeformRig& rig) {
    std::vector<float> d(size_t(66) * rig.vertexCount * 3, 0.f);
    for (uint32_t v = 0; v < rig.vertexCount; ++v)
        for (uint32_t k = rig.translationOffsets[v]; k < rig.translationOffsets[v + 1]; ++k) {
            const auto& t = rig.translations[k];
            const size_t s = t.fapIndex - 2;
            float* p = &d[(s * rig.vertexCount + v) * 3];
            p[0] += t.dx;
            p[1] += t.dy;
            p[2] += t.dz;
        }
    return d;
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

struct RunResult {
    double wallS = 0;
    long maxRssKb = 0;
    int status = -1;
};

RunResult runCommand(const std::vector<std::string>& args) {
    std::vector<char*> argv;
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid = 0;
    RunResult r;
    const auto a = Clock::now();
    if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) return r;
    posix_spawn_file_actions_destroy(&actions);
    int status = 0;
    rusage usage{};
    wait4(pid, &status, 0, &usage);
    r.wallS = std::chrono::duration<double>(Clock::now() - a).count();
    r.maxRssKb = usage.ru_maxrss;
    r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

}  // namespace

int main(int argc, char** argv) {
    labbra::bench::useTheCliHeapSettings();
    bool quick = false;
    std::string cli = "build/labbra", outPath;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--quick")
            quick = true;
        else if (a == "--labbra" && i + 1 < argc)
            cli = argv[++i];
        else if (a == "--out" && i + 1 < argc)
            outPath = argv[++i];
        else {
            std::fprintf(stderr, "usage: labbra_bench [--quick] [--labbra CLI] [--out FILE.md]\n");
            return 1;
        }
    }
    const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    const int runs = quick ? 5 : 15;
    // End to end.
    const double seconds = quick ? 4.0 : 10.0;
    const std::string mp4 = "/tmp/labbra_bench.mp4";
    std::ostringstream e2e;
    e2e << "## End to end: `labbra render --demo " << seconds
        << "` to MP4 at 25 fps (a separate process, run first so "
           "its peak RSS is its own)\n\n";
    e2e << "| size | supersample | wall | real-time factor | peak RSS |\n|---|---|---|---|---|\n";
    for (int ss : {1, 2}) {
        const RunResult r = runCommand({cli, "render", "--demo", std::to_string(seconds), "--size", "512x512",
                                        "--supersample", std::to_string(ss), "-o", mp4});
        if (r.status != 0) {
            e2e << "| 512x512 | " << ss << " | failed (" << cli << " exit " << r.status << ") | | |\n";
            continue;
        }
        e2e << "| 512x512 | " << ss << " | " << r.wallS << " s | " << seconds / r.wallS << "x | " << r.maxRssKb / 1024
            << " MiB |\n";
        std::fprintf(stderr, "end to end ss%d: %.1f s (%.2fx real time), %ld MiB\n", ss, r.wallS, seconds / r.wallS,
                     r.maxRssKb / 1024);
    }
    std::remove(mp4.c_str());
    std::ostringstream md;
    auto face0 = labbra::makeDefaultHead();
    if (!face0) {
        std::fprintf(stderr, "%s\n", face0.error().message.c_str());
        return 1;
    }
    // Without a Vulkan device the CPU paths are still measured; the GPU columns say why not.
    auto created = labbra::Renderer::create();
    labbra::Renderer* gpu = created ? created.value().get() : nullptr;
    if (!gpu)
        std::fprintf(stderr, "no Vulkan device (%s): measuring the CPU paths only\n", created.error().message.c_str());
    md << "# labbra benchmark results\n\n";
    md << "- CPU: " << cpuName() << ", " << threads << " hardware threads\n";
    md << "- Vulkan device: " << (gpu ? gpu->deviceName() : "none (" + created.error().message + ")") << "\n";
    md << "- Runs: median of " << runs << " after one warm-up, all measured in this one process\n\n";

    // Memory bandwidth.
    const size_t triadN = quick ? (size_t(1) << 22) : (size_t(1) << 24);
    const double bw1 = triadGBs(1, triadN, runs), bwN = triadGBs(threads, triadN, runs);
    md << "## Memory bandwidth (STREAM-like triad, " << (triadN * 24 >> 20) << " MiB moved)\n\n";
    md << "| threads | GB/s |\n|---|---|\n| 1 | " << bw1 << " |\n| " << threads << " | " << bwN << " |\n\n";
    std::fprintf(stderr, "triad: %.1f GB/s (1 thread), %.1f GB/s (%d threads)\n", bw1, bwN, threads);

    // Deformation throughput.
    const labbra::FapFrame frame = labbra::demoAnimation(4.0).evaluate(1.3);
    std::vector<MeshRow> rows;
    const int maxLevel = quick ? 2 : 3;
    for (int level = 0; level <= maxLevel; ++level) {
        auto face = labbra::subdivideFace(face0.value(), level);
        if (!face) return 1;
        auto rig = labbra::buildRig(face.value());
        if (!rig) {
            std::fprintf(stderr, "%s\n", rig.error().message.c_str());
            return 1;
        }
        MeshRow row;
        row.name = level == 0 ? "default head" : "default head subdivided x" + std::to_string(level);
        row.vertices = rig->vertexCount;
        row.triangles = face->mesh.triangleCount();
        std::vector<labbra::Vec3> p, n;
        const int r = level >= 3 ? std::max(3, runs / 3) : runs;
        row.cpu1 = medianMs(r, [&] { labbra::deform(rig.value(), frame, p, n, {.threads = 1}); });
        row.cpuN = medianMs(r, [&] { labbra::deform(rig.value(), frame, p, n, {.threads = threads}); });
        {
            const labbra::gpu::FrameData data = labbra::makeFrameData(rig.value(), frame);
            row.positionsN = medianMs(r, [&] {
                parallelFor(threads, rig->vertexCount,
                            [&](uint32_t b, uint32_t e) { labbra::deformPositions(rig.value(), data, p, b, e); });
            });
        }
        if (gpu) {
            if (auto st = gpu->setMesh(face->mesh); !st) return 1;
            if (auto st = gpu->setRig(rig.value()); !st) return 1;
            row.gpu = medianMs(r, [&] { (void)gpu->runDeformation(frame); });
        }
        const double nv = double(row.vertices);
        row.sparseBytes = 12 * nv + 8 * nv + 16.0 * rig->translations.size() + 8.0 * rig->rotations.size() + 12 * nv +
                          8 * nv + 4.0 * rig->adjacentTriangles.size() + 12.0 * row.triangles + 12 * nv;
        row.denseBytes = 66.0 * 12 * nv + 24 * nv;
        // The dense baseline needs 66 x 12 bytes per vertex: ~0.8 GB at 1M vertices.
        if (row.denseBytes < 3.5e9) {
            const auto deltas = denseDeltas(rig.value());
            std::vector<float> out(size_t(rig->vertexCount) * 3);
            row.denseCpu = medianMs(r, [&] {
                parallelFor(threads, rig->vertexCount,
                            [&](uint32_t b, uint32_t e) { denseMorph(rig.value(), deltas, frame, out, b, e); });
            });
            if (gpu) {
                if (auto st = labbra::gpu::setMorphTargets(*gpu, deltas); !st) return 1;
                row.denseGpu = medianMs(r, [&] { (void)labbra::gpu::runMorphTargets(*gpu, frame); });
            }
        } else {
            row.denseMeasured = false;
        }
        std::fprintf(
            stderr,
            "%s: %zu vertices: cpu1 %.2f ms, cpu%d %.2f ms, gpu %.2f ms, dense cpu %.2f ms, dense gpu %.2f ms\n",
            row.name.c_str(), row.vertices, row.cpu1, threads, row.cpuN, row.gpu, row.denseCpu, row.denseGpu);
        rows.push_back(row);
    }
    md << "## Deformation throughput (one FAP frame of the demo animation; sparse = positions + normals, "
          "dense morph targets = positions only)\n\n";
    md << "| mesh | vertices | CPU 1 thread | CPU " << threads
       << " threads | of which positions | Vulkan compute | dense CPU " << threads << " thr | dense Vulkan | CPU "
       << threads << "thr Mvert/s | sparse CPU " << threads
       << "thr bandwidth | dense/sparse (CPU) |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& r : rows) {
        char line[512];
        std::snprintf(
            line, sizeof line,
            "| %s | %zu | %.2f ms | %.2f ms | %.2f ms | %s | %s | %s | %.0f | %.1f GB/s (%.0f %% of triad) | %s |\n",
            r.name.c_str(), r.vertices, r.cpu1, r.cpuN, r.positionsN,
            gpu ? (std::to_string(r.gpu).substr(0, 6) + " ms").c_str() : "no device",
            r.denseMeasured ? (std::to_string(r.denseCpu).substr(0, 6) + " ms").c_str() : "not run (memory)",
            !gpu              ? "no device"
            : r.denseMeasured ? (std::to_string(r.denseGpu).substr(0, 6) + " ms").c_str()
                              : "not run (memory)",
            double(r.vertices) / (r.cpuN * 1e3), r.sparseBytes / (r.cpuN * 1e6),
            100.0 * (r.sparseBytes / (r.cpuN * 1e6)) / bwN,
            r.denseMeasured ? (std::to_string(r.denseCpu / r.cpuN).substr(0, 4) + "x").c_str() : "-");
        md << line;
    }
    md << "\nBandwidth counts the compulsory bytes of each path (rig data read once, positions and "
          "normals written once); the triad is the machine's measured ceiling.\n\n";

    // Render throughput (the default head: compute deformation + raster + readback).
    auto rig0 = labbra::buildRig(face0.value());
    if (gpu) {
        labbra::Renderer& renderer = *gpu;
        if (auto st = renderer.setMesh(face0->mesh); !st) return 1;
        if (auto st = renderer.setRig(rig0.value()); !st) return 1;
        md << "## Render throughput (default head, deformation + raster + readback)\n\n| size | supersample | ms/frame "
              "| fps |\n|---|---|---|---|\n";
        for (int size : {512, 1024})
            for (int ss : {1, 2}) {
                labbra::RenderOptions o;
                o.width = o.height = size;
                o.supersample = ss;
                const double ms = medianMs(quick ? 5 : 10, [&] { (void)renderer.renderFrame(frame, o); });
                md << "| " << size << "x" << size << " | " << ss << " | " << ms << " | " << 1000.0 / ms << " |\n";
                std::fprintf(stderr, "render %dx%d ss%d: %.1f ms\n", size, size, ss, ms);
            }
        md << "\n";
    }

    md << e2e.str() << "\n";
    const std::string text = md.str();
    std::fputs(text.c_str(), stdout);
    if (!outPath.empty()) std::ofstream(outPath) << text;
    return 0;
}
