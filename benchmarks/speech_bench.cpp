// The speech pipeline benchmark, each stage timed side by side in one run: Festival start-up and
// synthesis of a 2,000-word text, coarticulation with both models, the conversion of the
// articulation to FAPs on the default head, and `say` end to end (MP4) for one sentence at
// 512x512 with and without supersampling. Peak RSS after each stage.
// usage: labbra_speech_bench [--out FILE.md]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "bench_support.h"
#include "labbra/apps/speak.h"
#include "labbra/face/head.h"
#include "labbra/speech/coarticulation.h"
#include "labbra/speech/festival.h"

namespace {

double seconds(std::chrono::steady_clock::time_point since) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}
using labbra::bench::peakRssMb;

}  // namespace

int main(int argc, char** argv) {
    labbra::bench::useTheCliHeapSettings();
    std::string outPath;
    for (int i = 1; i + 1 < argc; ++i)
        if (std::string(argv[i]) == "--out") outPath = argv[i + 1];
    const char* sentences[] = {"La pappa col pomodoro è buona.", "Il gatto dorme sul divano, vicino alla finestra.",
                               "Domani andremo al mare con gli amici di Francesca.",
                               "Perché non vieni a cena da noi stasera?",
                               "Ventitré persone hanno visto la partita allo stadio."};
    std::string text;
    int words = 0;
    for (int i = 0; words < 2000; ++i) {
        std::istringstream in(sentences[i % 5]);
        std::string w;
        while (in >> w && words < 2000) {
            text += w + " ";
            ++words;
        }
    }
    std::ostringstream md;
    md << "# Speech pipeline benchmark\n\n| stage | wall | rate | peak RSS |\n|---|---|---|---|\n";
    char row[256];

    auto t = std::chrono::steady_clock::now();
    auto festival = labbra::Festival::start({});
    if (!festival) {
        std::fprintf(stderr, "%s\n", festival.error().message.c_str());
        return 1;
    }
    std::snprintf(row, sizeof row, "| Festival start-up (voice pc) | %.2f s | | %ld MB |\n", seconds(t), peakRssMb());
    md << row;
    t = std::chrono::steady_clock::now();
    auto spoken = (*festival)->say(text, "2,000 words");
    if (!spoken) {
        std::fprintf(stderr, "%s\n", spoken.error().message.c_str());
        return 1;
    }
    const double speechS = spoken->audio.durationS(), synthS = seconds(t);
    std::snprintf(row, sizeof row,
                  "| synthesis, 2,000 words (%d utterances, %.0f s of speech) | %.2f s | %.0fx real time | %ld MB |\n",
                  spoken->utterances, speechS, synthS, speechS / synthS, peakRssMb());
    md << row;

    auto table = labbra::italianTargets();
    auto model = labbra::italianLipModel();
    if (!table || !model) return 1;
    labbra::ArticulatoryTrajectory trajectory;
    for (auto m : {labbra::CoarticulationModel::Rbf, labbra::CoarticulationModel::CohenMassaro}) {
        labbra::CoarticulationOptions o;
        o.model = m;
        t = std::chrono::steady_clock::now();
        auto tr = labbra::coarticulate(spoken->alignment, *table, *model, o);
        if (!tr) return 1;
        const double s = seconds(t);
        std::snprintf(row, sizeof row, "| coarticulation, %s (%zu phones) | %.2f s | %.0fx real time | %ld MB |\n",
                      m == labbra::CoarticulationModel::Rbf ? "rbf" : "cohen-massaro", spoken->alignment.phones.size(),
                      s, speechS / s, peakRssMb());
        md << row;
        if (m == labbra::CoarticulationModel::Rbf) trajectory = std::move(tr.value());
    }
    auto face = labbra::makeDefaultHead();
    if (!face) return 1;
    auto rig = labbra::buildRig(*face);
    if (!rig) return 1;
    t = std::chrono::steady_clock::now();
    auto frames = labbra::speechFrames(*face, *rig, trajectory, nullptr, 25.0, speechS);
    if (!frames) return 1;
    const double fapS = seconds(t);
    std::snprintf(row, sizeof row, "| articulation -> FAPs, %zu frames at 25 fps | %.2f s | %.0f us/frame | %ld MB |\n",
                  frames->faps.size(), fapS, 1e6 * fapS / double(frames->faps.size()), peakRssMb());
    md << row;

    const std::filesystem::path dir = std::filesystem::temp_directory_path() / "labbra_speech_bench";
    std::filesystem::create_directories(dir);
    for (float ss : {1.f, 1.5f, 2.f}) {
        labbra::SayOptions o;
        o.text =
            "Nel mezzo del cammin di nostra vita mi ritrovai per una selva oscura, ché la diritta via era smarrita.";
        o.output = (dir / "sentence.mp4").string();
        o.render.width = o.render.height = 512;
        o.render.supersample = ss;
        t = std::chrono::steady_clock::now();
        auto summary = labbra::say(o, festival->get());
        if (!summary) {
            std::fprintf(stderr, "%s\n", summary.error().message.c_str());
            return 1;
        }
        const double s = seconds(t);
        std::snprintf(
            row, sizeof row,
            "| say to MP4, one sentence (%.1f s), 512x512, supersample %g | %.2f s | %.2fx real time | %ld MB |\n",
            summary->audioS, double(ss), s, summary->audioS / s, peakRssMb());
        md << row;
    }
    std::filesystem::remove_all(dir);
    md << "\nThe rates are seconds of speech per second of wall time. Festival's start-up is paid once per\n"
          "process (the `Festival` object serves every utterance after it).\n";
    std::fputs(md.str().c_str(), stdout);
    if (!outPath.empty()) std::ofstream(outPath) << md.str();
    return 0;
}
