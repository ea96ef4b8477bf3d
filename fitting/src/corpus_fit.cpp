// `labbra fit` as one library call: corpus in, model, report and figures out.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "labbra/fitting/fitting.h"
#include "labbra/util/files.h"

namespace labbra::fit {
namespace {

std::string fileSafe(const std::string& name) {
    std::string out;
    for (char ch : name)
        if (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-') out.push_back(ch);
    return out;
}

Status makeDirectory(const std::string& path) {
    std::error_code ec;
    std::filesystem::create_directories(path, ec);
    if (!std::filesystem::is_directory(path, ec)) return makeError(path + ": cannot create the directory");
    return {};
}

}  // namespace

bool CorpusFitOptions::isValid(std::string* why) const { return fit.isValid(why); }

Result<CorpusFitSummary> fitCorpus(const CorpusFitOptions& o) {
    std::string why;
    if (!o.isValid(&why)) return makeError("fit: " + why);
    CorpusFitSummary summary;
    std::vector<VcvItem> items;
    if (o.corpusDirectory.empty()) {
        auto targets = italianTargets();
        if (!targets) return targets.error();
        auto corpus = generateSyntheticCorpus(targets.value());
        if (!corpus) return corpus.error();
        items = std::move(corpus.value());
        summary.synthetic = true;
    } else {
        auto corpus = loadCorpus(o.corpusDirectory);
        if (!corpus) return corpus.error();
        items = std::move(corpus.value());
        summary.corpusDirectory = o.corpusDirectory;
    }
    summary.items = items.size();
    if (!o.corpusCopyDirectory.empty()) {
        if (auto st = makeDirectory(o.corpusCopyDirectory); !st) return st.error();
        for (const auto& item : items)
            if (auto st = writeFileAtomically(o.corpusCopyDirectory + "/" + fileSafe(item.name) + ".vcv",
                                              writeVcvRecording(item));
                !st)
                return st.error();
    }
    const auto start = std::chrono::steady_clock::now();
    std::vector<ItemFit> fits;
    for (const auto& item : items) {
        auto f = fitItem(item, o.fit);
        if (!f) return f.error();
        fits.push_back(std::move(f.value()));
    }
    summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // Over every curve, as the report computes it: each parameter's RMS weighted by its samples.
    double squares = 0, samples = 0;
    for (size_t i = 0; i < fits.size(); ++i)
        for (const auto& pf : fits[i].parameters) {
            double n = 0;
            for (const auto& rep : items[i].repetitions) n += double(rep.timeS.size());
            squares += pf.rmsMm * pf.rmsMm * n;
            samples += n;
            summary.maxAbsMm = std::max(summary.maxAbsMm, pf.maxAbsMm);
            summary.curves += pf.curves.size();
        }
    summary.rmsMm = samples > 0 ? std::sqrt(squares / samples) : 0.0;
    auto write = [&](const std::string& path, const std::string& bytes) -> Status {
        if (path.empty()) return {};
        if (auto st = writeFileAtomically(path, bytes); !st) return st;
        summary.written.push_back(path);
        return {};
    };
    if (auto st = write(o.modelPath, modelJson(fits, items)); !st) return st.error();
    if (auto st = write(o.reportPath, reportJson(fits, items)); !st) return st.error();
    if (!o.plotDirectory.empty()) {
        if (auto st = makeDirectory(o.plotDirectory); !st) return st.error();
        for (size_t i = 0; i < fits.size(); ++i)
            for (const auto& pf : fits[i].parameters) {
                if (pf.articulator != Articulator::LH && pf.articulator != Articulator::LW &&
                    pf.articulator != Articulator::UP && pf.articulator != Articulator::LP)
                    continue;
                const std::string path = o.plotDirectory + "/" + fileSafe(items[i].name) + "_" +
                                         std::string(toString(pf.articulator)) + ".svg";
                if (auto st = writeFileAtomically(path, plotSvg(items[i], pf)); !st) return st.error();
                ++summary.figures;
            }
    }
    return summary;
}

std::string CorpusFitSummary::briefReport() const {
    char line[512];
    std::string out;
    if (synthetic)
        std::snprintf(line, sizeof line, "corpus: %zu synthetic /'VCV/ items (no real ELITE recordings are public)\n",
                      items);
    else
        std::snprintf(line, sizeof line, "corpus: %zu items from %s\n", items, corpusDirectory.c_str());
    out += line;
    std::snprintf(line, sizeof line,
                  "fitted %zu items (%zu curves) in %.2f s (%.0f curves/s), overall RMS %.3f mm, max %.3f mm\n", items,
                  curves, seconds, seconds > 0 ? curves / seconds : 0.0, rmsMm, maxAbsMm);
    out += line;
    for (const std::string& path : written) out += "wrote " + path + "\n";
    if (figures > 0) out += "wrote " + std::to_string(figures) + " figures\n";
    return out;
}

}  // namespace labbra::fit
