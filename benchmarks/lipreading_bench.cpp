// The lip-reading evaluation benchmark: the full evaluation (21 consonants x a i u x 5
// repetitions, all five conditions) and the front view alone, timed in one run, with peak RSS
// and the headline numbers of each (so a change in speed and a change in legibility show together).
// usage: labbra_lipreading_bench [--out FILE.md]
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "bench_support.h"
#include "labbra/apps/lipreading.h"

using labbra::bench::peakRssMb;

int main(int argc, char** argv) {
    labbra::bench::useTheCliHeapSettings();
    std::string outPath;
    for (int i = 1; i + 1 < argc; ++i)
        if (std::string(argv[i]) == "--out") outPath = argv[i + 1];
    std::ostringstream md;
    md << "# Lip-reading evaluation benchmark\n\n"
       << "| run | stimuli | frames rendered and read | wall | ms per frame | peak RSS | front: correct | p b m vs "
          "rest | f v vs rest |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";
    std::string device;
    for (int run = 0; run < 2; ++run) {
        labbra::LipreadingOptions o;
        if (run == 1) o.conditions = {"front"};
        const auto start = std::chrono::steady_clock::now();
        auto report = labbra::evaluateLipreading(o);
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (!report) {
            std::fprintf(stderr, "lipreading_bench: %s\n", report.error().message.c_str());
            return 1;
        }
        device = report->deviceName;
        const labbra::LipreadingCondition& front = report->conditions.front();
        char row[512];
        std::snprintf(row, sizeof row, "| %s | %d | %d | %.1f s | %.1f | %ld MiB | %.1f %% | %.1f %% | %.1f %% |\n",
                      run == 0 ? "full (5 conditions)" : "front view only", report->stimuli, report->framesRendered,
                      wall, 1000.0 * wall / report->framesRendered, peakRssMb(), 100 * front.accuracy,
                      100 * front.bilabialVsRest.accuracy, 100 * front.labiodentalVsRest.accuracy);
        md << row;
        std::fputs(row, stdout);
    }
    md << "\nDevice: " << device << ". Wall time includes Festival (both voices), the stimuli, the renders "
       << "(512x512 and 128x128, supersample 2), the reader and the classifier. Peak RSS is the process's, "
          "cumulative.\n";
    if (!outPath.empty()) {
        std::ofstream out(outPath);
        out << md.str();
    }
    return 0;
}
