// The data-driven Italian lip model (seed paper section 4): VCV recordings, a synthetic corpus
// generator, and the radial-basis-function fitter (quasi-Newton with analytic gradients, Ceres).
// This library links Ceres; the engine never does: it loads the fitted model from JSON.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/speech/articulation.h"
#include "labbra/util/result.h"

namespace labbra::fit {

// Acoustic segmentation of one repetition of /V1 C V2/, seconds from the start of the recording.
struct Segmentation {
    double v1Start = 0, v1End = 0, cStart = 0, cEnd = 0, v2Start = 0, v2End = 0;
};

struct Repetition {
    Segmentation segmentation;
    std::vector<double> timeS;                             // strictly increasing, at the item's rate
    std::array<std::vector<float>, kArticulatorCount> mm;  // per articulator; empty when absent
    bool has(Articulator a) const { return !mm[static_cast<size_t>(a)].empty(); }
};

// One /'VCV/ item as an ELITE-style system delivers it: repetitions of the same item.
struct VcvItem {
    std::string name;       // e.g. "'apa"
    std::string v1, c, v2;  // phone names of the target table, e.g. "a1", "p", "a"
    double rateHz = 100.0;
    bool synthetic = false;
    std::vector<Repetition> repetitions;
    // Synthetic items only: the consonant target the generator used (mm), for checking the fit.
    ArticulatoryState generatorConsonantTarget;
    std::vector<double> generatorConsonantTimeS;  // per repetition: when the generator put it
    // Per repetition: the value it put there (the target with the repetition's variability).
    std::vector<ArticulatoryState> generatorConsonantValues;
};

// The recording format (docs/lip_model.md): text, '#' comments, then
//   labbra-vcv 1
//   item 'apa v1 a1 c p v2 a rate_hz 100 [synthetic]
//   repetition 1 segmentation V1_START V1_END C_START C_END V2_START V2_END
//   columns time_s LH LW UP LP [UL LL JAW]
//   <one sample per line>
//   repetition 2 ...
Result<VcvItem> parseVcvRecording(std::string_view text, std::string_view sourceName);
std::string writeVcvRecording(const VcvItem& item);

struct SyntheticOptions {
    uint32_t seed = 2001;
    int repetitions = 5;
    double rateHz = 100.0;        // ELITE's 100 Hz
    double noiseMm = 0.1;         // ELITE's ~0.1 mm accuracy
    double durationJitter = 0.1;  // relative variability of the segment durations between repetitions
    bool isValid(std::string* why) const;
};

// The paper's items: /'aCa/ for the 21 Italian consonants, and C in {p f t s l ʎ ʃ} with V in {i u}.
std::vector<std::array<std::string, 3>> defaultItems();
// A corpus generated from the target table, labelled synthetic. Deterministic for a seed.
Result<std::vector<VcvItem>> generateSyntheticCorpus(const std::vector<PhoneTarget>& targets,
                                                     const SyntheticOptions& options = {});

// f(t) = sum_j lambda_j exp(-(t - t_j)^2 / sigma_j^2), nine kernels: each of the three extrema
// (V1, C, V2) and its neighbouring samples.
struct Kernel {
    double centreS = 0, lambda = 0, sigmaS = 0.05;
};
struct CurveModel {
    std::array<Kernel, 9> kernels;
    double evaluate(double t) const;
};

// Samples a fitted curve at any frame rate: frame i is evaluate(startS + i / fps), i.e. the
// function itself, with no resampling of the 100 Hz data (a pure function of time).
std::vector<float> sampleCurve(const CurveModel& curve, double startS, double endS, double fps);

enum class Solver : uint8_t { Lbfgs, Bfgs };

struct FitOptions {
    // BFGS: 4x faster and more accurate than LBFGS on these 66-parameter problems
    // (benchmarks/results/2026-12-13-fit-2vcpu.md).
    Solver solver = Solver::Bfgs;
    int maxIterations = 2000;
    bool isValid(std::string* why) const;
};

struct CurveFitSummary {
    int iterations = 0;
    double finalCost = 0;
    double rmsMm = 0;
    double maxAbsMm = 0;
    std::string termination;
};

// The fit of one articulator over the repetitions of one item.
struct ParameterFit {
    Articulator articulator = Articulator::LH;
    std::vector<CurveModel> curves;               // one per repetition (C kernels shared)
    std::vector<std::array<double, 3>> extremaS;  // per repetition: times of the V1, C, V2 extrema
    std::vector<CurveFitSummary> summaries;       // per repetition
    double rmsMm = 0, maxAbsMm = 0;               // over all repetitions
    // Shared pairs: the (lambda, sigma) of the three kernels at each extremum, common to all
    // repetitions (V1 from the V1-shared fit, C from the C-shared fit, V2 from the V2-shared fit).
    std::array<std::array<Kernel, 3>, 3> shared{};
    double consonantValueMm = 0;   // fitted curve at the C extremum, mean of repetitions
    double consonantFraction = 0;  // C extremum within the acoustic C (0..1), mean
    int iterations = 0;
    std::string termination;
};

struct ItemFit {
    std::string item;
    std::vector<ParameterFit> parameters;
};

// Fits every articulator present in the item. Errors name the item and the repetition.
Result<ItemFit> fitItem(const VcvItem& item, const FitOptions& options = {});

// Finds the V1, C and V2 extrema of one curve from the acoustic segmentation; an error when a
// segment holds fewer than 3 samples.
Result<std::array<size_t, 3>> findExtrema(const Repetition& rep, Articulator a, std::string_view where);

// Gradient check helper for the tests: the cost and analytic gradient of the single-curve problem
// at `parameters` (lambda_j, log sigma_j for the 9 kernels).
double curveCostAndGradient(const std::vector<double>& t, const std::vector<double>& y,
                            const std::array<double, 9>& centres, const std::vector<double>& parameters,
                            std::vector<double>* gradient);

// Outputs of `labbra fit`.
std::string modelJson(const std::vector<ItemFit>& fits, const std::vector<VcvItem>& items);
std::string reportJson(const std::vector<ItemFit>& fits, const std::vector<VcvItem>& items);
// A figure like the paper's figures 11-14: repetitions, fitted curves, segmentation lines.
std::string plotSvg(const VcvItem& item, const ParameterFit& fit);

}  // namespace labbra::fit

namespace labbra::fit {
// Ceres logs through glog, which is process-global: a program calls this once, early (the
// library never does it behind the program's back).
void initializeCeresLogging(const char* programName);
// Reads every *.vcv file of a directory, in name order.
Result<std::vector<VcvItem>> loadCorpus(const std::string& directory);

// `labbra fit`: a corpus (a directory of .vcv recordings, or the synthetic one) fitted item by item,
// with the model, the report, the figures of LH, LW, UP and LP, and a copy of the corpus as .vcv
// files written where asked (atomically).
struct CorpusFitOptions {
    std::string corpusDirectory;  // empty: the synthetic corpus from the Italian targets
    std::string modelPath;        // the model the engine loads (parseLipModel)
    std::string reportPath;       // per-curve fit statistics (JSON)
    std::string plotDirectory;    // one SVG per item and articulator
    std::string corpusCopyDirectory;
    FitOptions fit;
    bool isValid(std::string* why) const;
};

struct CorpusFitSummary {
    size_t items = 0;
    size_t curves = 0;
    bool synthetic = false;
    std::string corpusDirectory;
    double seconds = 0;
    double rmsMm = 0, maxAbsMm = 0;  // over every curve
    size_t figures = 0;
    std::vector<std::string> written;
    std::string briefReport() const;
};

Result<CorpusFitSummary> fitCorpus(const CorpusFitOptions& options);
}  // namespace labbra::fit
