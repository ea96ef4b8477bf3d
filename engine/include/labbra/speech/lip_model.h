// The fitted Italian lip model as the engine uses it: loaded from the JSON that `labbra fit`
// writes (the engine never links Ceres), evaluated for any segmentation at any time.
#pragma once

#include <array>
#include <map>
#include <string>
#include <string_view>

#include "labbra/speech/articulation.h"
#include "labbra/util/result.h"

namespace labbra {

struct LipKernel {
    double offsetS = 0, lambdaMm = 0, sigmaS = 0.05;  // centre relative to the extremum
};

struct LipExtremum {
    double fraction = 0.5;  // where the extremum falls in its acoustic segment (0..1)
    double valueMm = 0.0;   // the fitted curve at the extremum: the phone's target in this context
    std::array<LipKernel, 3> kernels;
    // How wide the extremum's gesture is: the median of its three kernel widths (one kernel may
    // be a wide baseline, rbf_fit.cpp), kept within 20-120 ms.
    double widthS() const;
};

// One /V1 C V2/ item: per articulator, the kernels of its three extrema.
struct LipItemModel {
    std::string v1, c, v2;
    std::map<Articulator, std::array<LipExtremum, 3>> articulators;
};

struct LipModel {
    bool syntheticCorpus = false;
    std::map<std::string, LipItemModel, std::less<>> items;  // keyed by item name, e.g. "'apa"

    // The articulator at time t (s) for an utterance of the item with this segmentation: the nine
    // kernels placed at each extremum's fraction of its segment. 0 when the item or articulator is absent.
    double evaluate(std::string_view item, Articulator a, const std::array<double, 6>& segmentation,
                    double timeS) const;
};

// Errors name the source and the JSON path.
Result<LipModel> parseLipModel(std::string_view json, std::string_view sourceName);

}  // namespace labbra
