// A speech scientist's use of the installed package: fit the lip model to recordings with the
// `fitting` component, load the fitted model into the engine and sample it, all through
// find_package(labbra COMPONENTS fitting). The recordings here are the engine's synthetic /'apa/
// and /'afa/ (a real corpus arrives through labbra::fit::loadCorpus the same way).
// usage: labbra_fit_consumer OUT_DIR   (exit 0 on success)
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <labbra/fitting/fitting.h>
#include <labbra/speech/lip_model.h>

namespace {

int fail(const std::string& what) {
    std::fprintf(stderr, "labbra_fit_consumer: %s\n", what.c_str());
    return 1;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) return fail("usage: labbra_fit_consumer OUT_DIR");
    const std::string outDir = argv[1];
    labbra::fit::initializeCeresLogging(argv[0]);
    auto targets = labbra::italianTargets();
    if (!targets) return fail(targets.error().message);
    labbra::fit::SyntheticOptions synthetic;
    synthetic.repetitions = 3;
    auto corpus = labbra::fit::generateSyntheticCorpus(*targets, synthetic);
    if (!corpus) return fail(corpus.error().message);

    std::vector<labbra::fit::VcvItem> items;
    for (const auto& item : *corpus)
        if (item.name == "'apa" || item.name == "'afa") {
            // Through the text format, as a user's recording would arrive.
            auto reread = labbra::fit::parseVcvRecording(labbra::fit::writeVcvRecording(item), item.name);
            if (!reread) return fail(reread.error().message);
            items.push_back(*reread);
        }
    if (items.size() != 2) return fail("expected /'apa/ and /'afa/ in the synthetic corpus");

    std::vector<labbra::fit::ItemFit> fits;
    for (const auto& item : items) {
        auto fit = labbra::fit::fitItem(item);
        if (!fit) return fail(fit.error().message);
        for (const auto& parameter : fit->parameters)
            if (!(parameter.rmsMm < 0.5))
                return fail(item.name + " " + std::string(labbra::toString(parameter.articulator)) + ": RMS " +
                            std::to_string(parameter.rmsMm) + " mm");
        fits.push_back(std::move(*fit));
    }
    const std::string modelJson = labbra::fit::modelJson(fits, items);
    std::ofstream(outDir + "/model.json") << modelJson;
    std::ofstream(outDir + "/apa_LH.svg") << labbra::fit::plotSvg(items[0], fits[0].parameters[0]);

    // The engine side: the fitted model, sampled at 60 fps over the first repetition.
    auto model = labbra::parseLipModel(modelJson, "model.json");
    if (!model) return fail(model.error().message);
    const auto& rep = items[0].repetitions[0];
    const std::array<double, 6> seg{rep.segmentation.v1Start, rep.segmentation.v1End,   rep.segmentation.cStart,
                                    rep.segmentation.cEnd,    rep.segmentation.v2Start, rep.segmentation.v2End};
    double closedLh = 1e9, openLh = -1e9;
    for (double t = seg[0]; t <= seg[5]; t += 1.0 / 60.0) {
        const double lh = model->evaluate(items[0].name, labbra::Articulator::LH, seg, t);
        closedLh = std::min(closedLh, lh);
        openLh = std::max(openLh, lh);
    }
    // The engine's evaluation follows the recording it was fitted to.
    const auto& recorded = rep.mm[static_cast<size_t>(labbra::Articulator::LH)];
    double squared = 0;
    for (size_t i = 0; i < rep.timeS.size(); ++i) {
        const double e = model->evaluate(items[0].name, labbra::Articulator::LH, seg, rep.timeS[i]) - recorded[i];
        squared += e * e;
    }
    const double rmsMm = std::sqrt(squared / double(rep.timeS.size()));
    std::printf("engine vs recording, /'apa/ LH repetition 1: RMS %.2f mm over %zu samples\n", rmsMm, rep.timeS.size());
    // /p/ presses the lips as far as the recording does; /a/ opens them by a centimetre or more.
    const double recordedClosure = *std::min_element(recorded.begin(), recorded.end());
    if (!(std::fabs(closedLh - recordedClosure) < 1.0 && openLh > 8.0 && rmsMm < 1.5))
        return fail("the fitted /'apa/ lip height runs " + std::to_string(closedLh) + ".." + std::to_string(openLh) +
                    " mm (recorded closure " + std::to_string(recordedClosure) + " mm, RMS " + std::to_string(rmsMm) +
                    " mm)");
    std::printf(
        "labbra_fit_consumer: fitted %zu items; /'apa/ lip height %.1f..%.1f mm at 60 fps; wrote %s/model.json\n",
        fits.size(), closedLh, openLh, outDir.c_str());
    return 0;
}
