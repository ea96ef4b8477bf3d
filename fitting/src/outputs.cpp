// Outputs of the fit: the model file the engine loads, the report, and SVG figures.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>

#include <nlohmann/json.hpp>

#include "labbra/fitting/fitting.h"

namespace labbra::fit {

namespace {
double round6(double v) { return std::round(v * 1e6) / 1e6; }
}  // namespace

std::string modelJson(const std::vector<ItemFit>& fits, const std::vector<VcvItem>& items) {
    nlohmann::json root;
    root["format"] = "labbra-lip-model";
    root["version"] = 1;
    root["comment"] =
        "RBF lip model (seed paper section 4): per item and articulator, for each extremum (V1, C, V2) the "
        "three kernels shared by the repetitions. offset_s is the kernel centre relative to the extremum; "
        "extremum_fraction is where the extremum falls within its acoustic segment and value_mm the fitted "
        "curve there (means of repetitions).";
    bool synthetic = false;
    nlohmann::json jitems = nlohmann::json::array();
    for (size_t i = 0; i < fits.size(); ++i) {
        const VcvItem& item = items[i];
        synthetic = synthetic || item.synthetic;
        nlohmann::json ji;
        ji["item"] = item.name;
        ji["v1"] = item.v1;
        ji["c"] = item.c;
        ji["v2"] = item.v2;
        nlohmann::json params = nlohmann::json::object();
        for (const ParameterFit& pf : fits[i].parameters) {
            nlohmann::json jp;
            static constexpr const char* groups[3] = {"v1", "c", "v2"};
            const double step = 1.0 / item.rateHz;
            for (int g = 0; g < 3; ++g) {
                double fraction = 0.0;
                for (size_t r = 0; r < pf.extremaS.size(); ++r) {
                    const Segmentation& s = item.repetitions[r].segmentation;
                    const double start = g == 0 ? s.v1Start : g == 1 ? s.cStart : s.v2Start;
                    const double end = g == 0 ? s.v1End : g == 1 ? s.cEnd : s.v2End;
                    fraction += (pf.extremaS[r][static_cast<size_t>(g)] - start) / (end - start);
                }
                // One consistent fit: the consonant-shared one (its C kernels are common to all
                // repetitions; its vowel kernels are averaged over them).
                nlohmann::json kernels = nlohmann::json::array();
                for (int k = 0; k < 3; ++k) {
                    double lambda = 0.0, sigma = 0.0;
                    for (const CurveModel& c : pf.curves) {
                        lambda += c.kernels[static_cast<size_t>(3 * g + k)].lambda;
                        sigma += c.kernels[static_cast<size_t>(3 * g + k)].sigmaS;
                    }
                    const double n = double(pf.curves.size());
                    // A kernel the fit widened without bound is a constant baseline: at 1000 s it is
                    // flat to 1e-6 over any utterance, and the file stays in range.
                    kernels.push_back({{"offset_s", round6((k - 1) * step)},
                                       {"lambda_mm", round6(lambda / n)},
                                       {"sigma_s", round6(std::min(sigma / n, 1000.0))}});
                }
                // The fitted curve at the extremum (mean of repetitions): the phone's target in this
                // context, which the coarticulation model places in any utterance.
                double value = 0.0;
                for (size_t r = 0; r < pf.curves.size(); ++r)
                    value += pf.curves[r].evaluate(pf.extremaS[r][static_cast<size_t>(g)]);
                jp[groups[g]] = {{"extremum_fraction", round6(fraction / double(pf.extremaS.size()))},
                                 {"value_mm", round6(value / double(pf.curves.size()))},
                                 {"kernels", kernels}};
            }
            params[std::string(toString(pf.articulator))] = jp;
        }
        ji["articulators"] = params;
        jitems.push_back(ji);
    }
    root["synthetic_corpus"] = synthetic;
    root["items"] = jitems;
    return root.dump(1) + "\n";
}

std::string reportJson(const std::vector<ItemFit>& fits, const std::vector<VcvItem>& items) {
    nlohmann::json root;
    root["format"] = "labbra-fit-report";
    root["version"] = 1;
    double sq = 0.0;
    size_t count = 0;
    double worst = 0.0;
    nlohmann::json jitems = nlohmann::json::array();
    for (size_t i = 0; i < fits.size(); ++i) {
        nlohmann::json ji;
        ji["item"] = fits[i].item;
        ji["synthetic"] = items[i].synthetic;
        nlohmann::json params = nlohmann::json::object();
        for (const ParameterFit& pf : fits[i].parameters) {
            nlohmann::json jp;
            jp["rms_mm"] = round6(pf.rmsMm);
            jp["max_abs_mm"] = round6(pf.maxAbsMm);
            jp["iterations"] = pf.iterations;
            jp["termination"] = pf.termination;
            jp["consonant_extremum_fraction"] = round6(pf.consonantFraction);
            jp["consonant_value_mm"] = round6(pf.consonantValueMm);
            if (items[i].synthetic) {
                jp["generator_consonant_target_mm"] = round6(items[i].generatorConsonantTarget[pf.articulator]);
                // The fitted curves at the generator's consonant times minus what it put there,
                // averaged over the repetitions: how well the shared consonant fit recovers it.
                const VcvItem& item = items[i];
                if (item.generatorConsonantValues.size() == pf.curves.size()) {
                    double miss = 0;
                    for (size_t r = 0; r < pf.curves.size(); ++r)
                        miss += pf.curves[r].evaluate(item.generatorConsonantTimeS[r]) -
                                item.generatorConsonantValues[r][pf.articulator];
                    jp["consonant_recovery_error_mm"] = round6(miss / double(pf.curves.size()));
                }
            }
            nlohmann::json curves = nlohmann::json::array();
            for (const CurveFitSummary& cs : pf.summaries)
                curves.push_back({{"rms_mm", round6(cs.rmsMm)},
                                  {"max_abs_mm", round6(cs.maxAbsMm)},
                                  {"cost", round6(cs.finalCost)}});
            jp["curves"] = curves;
            params[std::string(toString(pf.articulator))] = jp;
            size_t n = 0;
            for (const auto& rep : items[i].repetitions) n += rep.timeS.size();
            sq += pf.rmsMm * pf.rmsMm * double(n);
            count += n;
            worst = std::max(worst, pf.maxAbsMm);
        }
        ji["articulators"] = params;
        jitems.push_back(ji);
    }
    root["rms_mm"] = round6(count ? std::sqrt(sq / double(count)) : 0.0);
    root["max_abs_mm"] = round6(worst);
    root["items"] = jitems;
    return root.dump(1) + "\n";
}

std::string plotSvg(const VcvItem& item, const ParameterFit& fit) {
    // Axes: time (s) on x, the articulator in mm on y; thin grey lines for the recorded curves,
    // coloured lines for the fitted curves, dashed verticals for the acoustic segmentation.
    const double W = 720, H = 360, left = 70, right = 20, top = 40, bottom = 50;
    double t0 = 1e9, t1 = -1e9, y0 = 1e9, y1 = -1e9;
    for (const auto& rep : item.repetitions) {
        t0 = std::min(t0, rep.timeS.front());
        t1 = std::max(t1, rep.timeS.back());
        for (float v : rep.mm[static_cast<size_t>(fit.articulator)]) {
            y0 = std::min(y0, double(v));
            y1 = std::max(y1, double(v));
        }
    }
    const double pad = std::max(0.5, 0.08 * (y1 - y0));
    y0 -= pad;
    y1 += pad;
    auto X = [&](double t) { return left + (t - t0) / (t1 - t0) * (W - left - right); };
    auto Y = [&](double v) { return top + (y1 - v) / (y1 - y0) * (H - top - bottom); };
    std::ostringstream o;
    o.precision(5);
    o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H
      << "' font-family='sans-serif' font-size='12'>\n";
    o << "<rect width='100%' height='100%' fill='white'/>\n";
    o << "<text x='" << W / 2 << "' y='22' text-anchor='middle' font-size='15'>" << toString(fit.articulator) << " of /"
      << item.name << "/" << (item.synthetic ? " (synthetic corpus)" : "") << ": " << item.repetitions.size()
      << " repetitions (grey) and RBF fits (colour), RMS " << std::fixed << std::setprecision(2) << fit.rmsMm
      << " mm</text>\n";
    o.unsetf(std::ios::fixed);
    o << std::setprecision(6);
    // Axes and ticks.
    o << "<line x1='" << left << "' y1='" << H - bottom << "' x2='" << W - right << "' y2='" << H - bottom
      << "' stroke='black'/>\n";
    o << "<line x1='" << left << "' y1='" << top << "' x2='" << left << "' y2='" << H - bottom
      << "' stroke='black'/>\n";
    for (double t = std::ceil(t0 * 10) / 10; t <= t1 + 1e-9; t += 0.1)
        o << "<line x1='" << X(t) << "' y1='" << H - bottom << "' x2='" << X(t) << "' y2='" << H - bottom + 5
          << "' stroke='black'/><text x='" << X(t) << "' y='" << H - bottom + 18 << "' text-anchor='middle'>"
          << std::round(t * 10) / 10 << "</text>\n";
    const double ystep = (y1 - y0) > 12 ? 4.0 : (y1 - y0) > 5 ? 2.0 : (y1 - y0) > 2 ? 1.0 : 0.5;
    for (double v = std::ceil(y0 / ystep) * ystep; v <= y1 + 1e-9; v += ystep)
        o << "<line x1='" << left - 5 << "' y1='" << Y(v) << "' x2='" << left << "' y2='" << Y(v)
          << "' stroke='black'/><text x='" << left - 8 << "' y='" << Y(v) + 4 << "' text-anchor='end'>" << v
          << "</text>\n";
    o << "<text x='" << (left + W - right) / 2 << "' y='" << H - 12 << "' text-anchor='middle'>time (s)</text>\n";
    o << "<text x='18' y='" << (top + H - bottom) / 2 << "' text-anchor='middle' transform='rotate(-90 18 "
      << (top + H - bottom) / 2 << ")'>" << toString(fit.articulator) << " (mm, relative to rest)</text>\n";
    if (y0 < 0 && y1 > 0)
        o << "<line x1='" << left << "' y1='" << Y(0) << "' x2='" << W - right << "' y2='" << Y(0)
          << "' stroke='#ccc'/>\n";
    static constexpr const char* colours[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
    // Segmentation of the first repetition (the others are similar): V1 | C | V2.
    const Segmentation& s = item.repetitions.front().segmentation;
    for (double t : {s.v1Start, s.cStart, s.cEnd, s.v2End})
        o << "<line x1='" << X(t) << "' y1='" << top << "' x2='" << X(t) << "' y2='" << H - bottom
          << "' stroke='#555' stroke-dasharray='4 3'/>\n";
    o << "<text x='" << X(0.5 * (s.v1Start + s.cStart)) << "' y='" << top + 12 << "' text-anchor='middle'>" << item.v1
      << "</text>";
    o << "<text x='" << X(0.5 * (s.cStart + s.cEnd)) << "' y='" << top + 12 << "' text-anchor='middle'>" << item.c
      << "</text>";
    o << "<text x='" << X(0.5 * (s.cEnd + s.v2End)) << "' y='" << top + 12 << "' text-anchor='middle'>" << item.v2
      << "</text>\n";
    for (size_t r = 0; r < item.repetitions.size(); ++r) {
        const auto& rep = item.repetitions[r];
        const auto& y = rep.mm[static_cast<size_t>(fit.articulator)];
        o << "<polyline fill='none' stroke='#999' stroke-width='1' points='";
        for (size_t i = 0; i < rep.timeS.size(); ++i) o << X(rep.timeS[i]) << "," << Y(y[i]) << " ";
        o << "'/>\n<polyline fill='none' stroke='" << colours[r % 6] << "' stroke-width='1.6' points='";
        for (double t = rep.timeS.front(); t <= rep.timeS.back(); t += 0.004)
            o << X(t) << "," << Y(fit.curves[r].evaluate(t)) << " ";
        o << "'/>\n";
        for (int g = 0; g < 3; ++g)
            o << "<circle cx='" << X(fit.extremaS[r][static_cast<size_t>(g)]) << "' cy='"
              << Y(fit.curves[r].evaluate(fit.extremaS[r][static_cast<size_t>(g)])) << "' r='2.5' fill='"
              << colours[r % 6] << "'/>\n";
    }
    o << "</svg>\n";
    return o.str();
}

}  // namespace labbra::fit
