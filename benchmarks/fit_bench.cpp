// The lip-model fit benchmark: the whole default synthetic corpus fitted with LBFGS and with
// BFGS, wall time, curves per second and overall RMS, side by side in one run.
// usage: labbra_fit_bench [--out FILE.md]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "labbra/fitting/fitting.h"

int main(int argc, char** argv) {
    std::string outPath;
    for (int i = 1; i + 1 < argc; ++i)
        if (std::string(argv[i]) == "--out") outPath = argv[i + 1];
    labbra::fit::initializeCeresLogging(argv[0]);
    auto targets = labbra::italianTargets();
    if (!targets) return 1;
    auto corpus = labbra::fit::generateSyntheticCorpus(targets.value());
    if (!corpus) return 1;
    std::ostringstream md;
    md << "# Lip-model fit benchmark\n\nThe default synthetic corpus: " << corpus->size()
       << " items x 5 repetitions x 7 articulators, each fitted three times (V1, C, V2 shared).\n\n"
          "| solver | wall | curves/s | overall RMS | mean iterations |\n|---|---|---|---|---|\n";
    for (auto solver : {labbra::fit::Solver::Lbfgs, labbra::fit::Solver::Bfgs}) {
        labbra::fit::FitOptions options;
        options.solver = solver;
        const auto start = std::chrono::steady_clock::now();
        double sq = 0, its = 0;
        size_t n = 0, curves = 0, params = 0;
        for (const auto& item : corpus.value()) {
            auto fit = labbra::fit::fitItem(item, options);
            if (!fit) return 1;
            for (const auto& pf : fit->parameters) {
                size_t samples = 0;
                for (const auto& r : item.repetitions) samples += r.timeS.size();
                sq += pf.rmsMm * pf.rmsMm * double(samples);
                n += samples;
                curves += item.repetitions.size();
                its += pf.iterations;
                ++params;
            }
        }
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        char line[256];
        std::snprintf(line, sizeof line, "| %s | %.1f s | %.1f | %.3f mm | %.0f |\n",
                      solver == labbra::fit::Solver::Lbfgs ? "LBFGS" : "BFGS", wall, curves / wall,
                      std::sqrt(sq / double(n)), its / double(params));
        md << line;
        std::fputs(line, stderr);
    }
    std::fputs(md.str().c_str(), stdout);
    if (!outPath.empty()) std::ofstream(outPath) << md.str();
    return 0;
}
