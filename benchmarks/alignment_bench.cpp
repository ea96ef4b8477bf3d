// The aligner benchmark: `labbra evaluate alignment` over every condition (accuracy, baseline,
// wrong transcripts), then a long recording (by default 10 minutes) aligned by `labbra align`
// as a separate process: its wall time, its peak RSS, and its boundary errors.
// usage: labbra_alignment_bench [--cli build/labbra] [--minutes 10] [--sentences 24]
//                               [--out FILE.md] [--json FILE.json]
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench_support.h"
#include "labbra/apps/align.h"
#include "labbra/speech/festival.h"
#include "labbra/util/files.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string fmt(const char* f, double v) {
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

using labbra::bench::runCommand;
using labbra::bench::RunResult;

// A long text from a small grammar (deterministic): every sentence different, all Italian.
std::string longText(int sentences) {
    const char* subjects[] = {"Il gatto",   "La nonna",     "Mio fratello", "Il medico",          "La maestra",
                              "Un bambino", "Il pescatore", "La ragazza",   "Il vecchio sindaco", "Mia zia"};
    const char* verbs[] = {"mangia", "guarda", "porta",   "cerca",   "vende",
                           "compra", "trova",  "prepara", "dipinge", "racconta"};
    const char* objects[] = {"una mela rossa",          "il pane caldo",     "la barca blu",      "un libro antico",
                             "la pasta fresca",         "le chiavi di casa", "un mazzo di fiori", "la torta di mele",
                             "il giornale del mattino", "una lettera lunga"};
    const char* places[] = {"al mercato",       "in cucina",     "vicino al porto",     "sotto la pioggia",
                            "nel giardino",     "dopo cena",     "davanti alla chiesa", "con molta calma",
                            "prima di partire", "tutti i giorni"};
    std::string text;
    for (int s = 0; s < sentences; ++s) {
        const int a = s % 10, b = (s / 10 + 3 * s) % 10, c = (s / 100 + 7 * s + 1) % 10, d = (11 * s + s / 10) % 10;
        text += std::string(subjects[a]) + " " + verbs[b] + " " + objects[c] + " " + places[d] + ". ";
    }
    return text;
}

}  // namespace

int main(int argc, char** argv) {
    std::string cli = "build/labbra", outPath, jsonPath;
    double minutes = 10;
    int sentences = 24;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--cli")
            cli = argv[i + 1];
        else if (a == "--minutes")
            minutes = std::atof(argv[i + 1]);
        else if (a == "--sentences")
            sentences = std::atoi(argv[i + 1]);
        else if (a == "--out")
            outPath = argv[i + 1];
        else if (a == "--json")
            jsonPath = argv[i + 1];
        else {
            std::fprintf(stderr, "unknown option %s\n", a.c_str());
            return 2;
        }
    }
    std::string md = "# The aligner: boundary errors, and a long recording\n\n";
    {
        std::ifstream cpu("/proc/cpuinfo");
        std::string line, model;
        while (std::getline(cpu, line))
            if (line.rfind("model name", 0) == 0) {
                model = line.substr(line.find(':') + 2);
                break;
            }
        md += "Machine: " + model + ", " + std::to_string(sysconf(_SC_NPROCESSORS_ONLN)) +
              " CPUs (the aligner runs on one thread). Command: `build/benchmarks/labbra_alignment_bench --minutes " +
              fmt("%g", minutes) + " --sentences " + std::to_string(sentences) + "`.\n\n";
    }

    // ---- 1. The evaluation.
    labbra::AlignmentEvaluationOptions eo;
    eo.sentences = sentences;
    eo.reportPath = jsonPath;
    const auto evalStart = Clock::now();
    auto report = labbra::evaluateAlignment(eo);
    if (!report) {
        std::fprintf(stderr, "%s\n", report.error().message.c_str());
        return 1;
    }
    md += "## `labbra evaluate alignment --sentences " + std::to_string(sentences) + "`\n\n";
    md +=
        "The test speakers are synthetic (docs/speech.md). Boundary errors of matched phones (starts, and ends "
        "before a pause), in ms; the baseline stretches Festival's timing linearly over the recording's speech "
        "span.\n\n";
    md +=
        "| condition | items | median | p90 | within 40 ms | baseline median | baseline p90 | baseline within 40 "
        "ms | median gain | /p b m/ closure inside (baseline) | right text refused / warned | wrong text refused / "
        "flagged | s aligned | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& c : report->conditions) {
        md += "| " + c.name + " | " + std::to_string(c.items) + " | " + fmt("%.1f", c.aligner.medianMs) + " | " +
              fmt("%.1f", c.aligner.p90Ms) + " | " + fmt("%.1f %%", 100 * c.aligner.within40Ms) + " | " +
              fmt("%.1f", c.baseline.medianMs) + " | " + fmt("%.1f", c.baseline.p90Ms) + " | " +
              fmt("%.1f %%", 100 * c.baseline.within40Ms) + " | " + fmt("%.0f %%", 100 * c.medianImprovement) + " | " +
              fmt("%.0f %%", 100 * c.aligner.bilabialInside) + " (" + fmt("%.0f %%", 100 * c.baseline.bilabialInside) +
              ") | " + std::to_string(c.rejected) + " / " + std::to_string(c.warned) + " | " +
              std::to_string(c.wrongTranscriptsRejected) + " / " + std::to_string(c.wrongTranscriptsFlagged) + " of " +
              std::to_string(c.wrongTranscripts) + " | " + fmt("%.0f", c.secondsAligned) + " | " +
              fmt("%.1f", c.wallS) + " |\n";
    }
    md += "\nConditions:\n\n";
    for (const auto& c : report->conditions) md += "- `" + c.name + "`: " + c.description + "\n";
    md += "\nEvaluation wall time: " + fmt("%.1f", std::chrono::duration<double>(Clock::now() - evalStart).count()) +
          " s.\n\n";

    // ---- 2. A long recording: Festival lp, each phone 0.7-1.3x, 10 % faster, aligned with pc.
    const fs::path dir = fs::temp_directory_path() / ("labbra_alignment_bench_" + std::to_string(getpid()));
    fs::create_directories(dir);
    labbra::FestivalOptions fo;
    fo.voice = "lp";
    auto lp = labbra::Festival::start(fo);
    if (!lp) {
        std::fprintf(stderr, "%s\n", lp.error().message.c_str());
        return 1;
    }
    // About 3.6 s per sentence at lp's rate, 3.25 s 10 % faster; a little more than asked.
    const std::string text = longText(int(std::ceil(minutes * 60 / 3.2)));
    auto plain = (*lp)->say(text, "long text");
    if (!plain) {
        std::fprintf(stderr, "%s\n", plain.error().message.c_str());
        return 1;
    }
    labbra::Retiming retiming;
    retiming.durationStretch = 1 / 1.1;
    int n = 0;
    for (const auto& p : plain->alignment.phones)
        if (p.phone != "#") retiming.phoneFactors.push_back(1.0 + 0.3 * std::sin(1.7 * n++));
    auto recording = (*lp)->sayRetimed(text, retiming, "long text");
    if (!recording) {
        std::fprintf(stderr, "%s\n", recording.error().message.c_str());
        return 1;
    }
    lp->reset();  // Festival exits: its peak RSS is a finished child's
    rusage children{};
    getrusage(RUSAGE_CHILDREN, &children);
    const std::string wav = (dir / "long.wav").string(), txt = (dir / "long.txt").string(),
                      grid = (dir / "long.TextGrid").string();
    if (!labbra::writeFileAtomically(wav, labbra::wavBytes(recording->audio)) ||
        !labbra::writeFileAtomically(txt, text)) {
        std::fprintf(stderr, "cannot write %s\n", dir.c_str());
        return 1;
    }
    const RunResult run = runCommand({cli, "align", wav, "--text-file", txt, "--voice", "pc", "--textgrid", grid});
    md += "## A long recording: `labbra align` as a process of its own\n\n";
    md += "Festival lp says " + std::to_string(plain->alignment.words.size()) +
          " words (generated sentences), each phone 0.7-1.3 times its duration, 10 % faster: " +
          fmt("%.1f", recording->audio.durationS()) +
          " s of audio. `labbra align long.wav --text-file long.txt --voice pc`:\n\n";
    if (run.status != 0) {
        md += "**failed** (exit " + std::to_string(run.status) + ")\n";
    } else {
        auto back = labbra::readFile(grid);
        auto aligned = back ? labbra::parseAlignment(*back, grid, labbra::AlignmentFormat::TextGrid)
                            : labbra::Result<labbra::Alignment>(back.error());
        std::vector<double> e;
        if (aligned) e = labbra::compareBoundaries(recording->alignment, *aligned).errorsS;
        std::sort(e.begin(), e.end());
        auto at = [&](double q) { return e.empty() ? 0.0 : 1000 * e[size_t(q * double(e.size() - 1))]; };
        const double within =
            e.empty() ? 0.0 : double(std::upper_bound(e.begin(), e.end(), 0.04) - e.begin()) / double(e.size());
        md +=
            "| audio s | wall s | x real time | peak RSS (MiB) | Festival's peak RSS (MiB) | boundaries | median ms | "
            "p90 ms "
            "| within 40 ms |\n|---|---|---|---|---|---|---|---|---|\n";
        md += "| " + fmt("%.1f", recording->audio.durationS()) + " | " + fmt("%.1f", run.wallS) + " | " +
              fmt("%.1f", recording->audio.durationS() / run.wallS) + " | " + fmt("%.0f", run.maxRssKb / 1024.0) +
              " | " + fmt("%.0f", children.ru_maxrss / 1024.0) + " | " + std::to_string(e.size()) + " | " +
              fmt("%.1f", at(0.5)) + " | " + fmt("%.1f", at(0.9)) + " | " + fmt("%.1f %%", 100 * within) + " |\n\n";
        md +=
            "The peak RSS is the larger of `labbra align`'s own and its Festival's (the kernel reports the largest "
            "process of the tree); Festival's alone is measured on the Festival that made the recording.\n";
    }
    std::error_code ec;
    fs::remove_all(dir, ec);
    std::printf("%s", md.c_str());
    if (!outPath.empty() && !labbra::writeFileAtomically(outPath, md)) {
        std::fprintf(stderr, "cannot write %s\n", outPath.c_str());
        return 1;
    }
    return 0;
}
