// The batch benchmark: items per hour for a manifest of 20 short Italian sentences with 1 and 2
// workers (side by side in one run, fresh output folders), and the cost of one item against its
// length (about 1 s, 10 s and 60 s of speech). Default head, 512x512, the default anti-aliasing
// (1.5 x 1.5 supersampling, RenderOptions), 25 fps, MP4.
// usage: labbra_batch_bench [--out FILE.md] [--work DIR]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "bench_support.h"
#include "labbra/apps/batch.h"

namespace fs = std::filesystem;

namespace {

const char* kSentences[] = {"La pappa col pomodoro è buona.",
                            "Il gatto dorme sul divano.",
                            "Domani andremo al mare.",
                            "Perché non vieni a cena?",
                            "Ventitré persone hanno visto la partita.",
                            "Buongiorno a tutti.",
                            "Ciao, come stai?",
                            "La frutta fresca è più buona.",
                            "Mi piace leggere la sera.",
                            "Il treno parte alle otto.",
                            "Vorrei un caffè, per favore.",
                            "Oggi piove a Padova.",
                            "La bambina gioca nel parco.",
                            "Abbiamo comprato il pane.",
                            "Il libro è sul tavolo.",
                            "Fa freddo questa mattina.",
                            "Mia sorella vive a Milano.",
                            "Chiudi la finestra, per piacere.",
                            "Il cane abbaia ai passanti.",
                            "Ci vediamo domani sera."};

std::string jsonString(const std::string& s) {
    std::string out = "\"";
    for (char c : s) out += c == '"' ? std::string("\\\"") : std::string(1, c);
    return out + "\"";
}

}  // namespace

int main(int argc, char** argv) {
    labbra::bench::useTheCliHeapSettings();
    std::string outPath;
    fs::path work = fs::temp_directory_path() / "labbra_batch_bench";
    for (int i = 1; i + 1 < argc; ++i) {
        if (std::string(argv[i]) == "--out") outPath = argv[i + 1];
        if (std::string(argv[i]) == "--work") work = argv[i + 1];
    }
    fs::remove_all(work);
    fs::create_directories(work);
    std::string manifest;
    for (int i = 0; i < 20; ++i)
        manifest += "{\"id\": \"s" + std::to_string(i + 1) + "\", \"text\": " + jsonString(kSentences[i]) + "}\n";
    std::ofstream(work / "twenty.jsonl") << manifest;

    std::ostringstream md;
    md << "# Batch benchmark\n\n## 20 short sentences (default head, 512x512, default anti-aliasing, 25 fps, MP4 + WAV "
          "+ FAP + "
          "tracks + TextGrid)\n\n"
       << "| workers | items | speech | wall | items per hour | speech per wall second | peak RSS "
          "|\n|---|---|---|---|---|---|---|\n";
    double itemsPerHour[3] = {0, 0, 0};
    for (int jobs : {1, 2}) {
        labbra::BatchOptions o;
        o.manifestPath = (work / "twenty.jsonl").string();
        o.outputDir = (work / ("jobs" + std::to_string(jobs))).string();
        o.jobs = jobs;
        auto s = labbra::runBatch(o);
        if (!s || s->failed) {
            std::fprintf(stderr, "batch_bench: %s\n",
                         s ? s->failures.front().message.c_str() : s.error().message.c_str());
            return 1;
        }
        itemsPerHour[jobs] = 3600.0 * s->rendered / s->wallS;
        char row[256];
        std::snprintf(row, sizeof row, "| %d | %d | %.1f s | %.1f s | %.0f | %.2fx | %ld MiB |\n", jobs, s->rendered,
                      s->audioS, s->wallS, itemsPerHour[jobs], s->audioS / s->wallS, labbra::bench::peakRssMb());
        md << row;
        std::fputs(row, stdout);
    }
    char ratio[128];
    std::snprintf(ratio, sizeof ratio, "\n2 workers / 1 worker: %.2fx the items per hour.\n",
                  itemsPerHour[2] / itemsPerHour[1]);
    md << ratio;

    md << "\n## One item against its length (1 worker)\n\n| words | speech | wall | wall per second of speech "
          "|\n|---|---|---|---|\n";
    for (int words : {2, 24, 150}) {
        std::string text;
        int n = 0;
        for (int i = 0; n < words; ++i) {
            std::istringstream in(kSentences[i % 20]);
            for (std::string w; in >> w && n < words; ++n) text += w + " ";
        }
        const std::string id = "w" + std::to_string(words);
        std::ofstream(work / (id + ".jsonl")) << "{\"id\": \"" << id << "\", \"text\": " << jsonString(text) << "}\n";
        labbra::BatchOptions o;
        o.manifestPath = (work / (id + ".jsonl")).string();
        o.outputDir = (work / id).string();
        auto s = labbra::runBatch(o);
        if (!s || s->failed) {
            std::fprintf(stderr, "batch_bench: %s\n",
                         s ? s->failures.front().message.c_str() : s.error().message.c_str());
            return 1;
        }
        char row[256];
        std::snprintf(row, sizeof row, "| %d | %.1f s | %.1f s | %.2f s |\n", words, s->audioS, s->wallS,
                      s->wallS / s->audioS);
        md << row;
        std::fputs(row, stdout);
    }
    md << "\nWall times include starting Festival and building the default head and its Vulkan device (per worker, "
          "~1-2 s), "
          "which the short items pay for in the first run.\n";
    if (!outPath.empty()) std::ofstream(outPath) << md.str();
    fs::remove_all(work);
    return 0;
}
