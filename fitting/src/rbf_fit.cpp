// The radial-basis-function fit of the seed paper, section 4.
//
// Each curve: f(t) = sum_j lambda_j exp(-(t - t_j)^2 / sigma_j^2) with nine centres t_j, the three
// extrema (V1, C, V2) and their neighbouring samples. The repetitions of an item are fitted
// together: the three kernels of one extremum share (lambda, sigma) across the repetitions (the
// paper's shared consonant pair; the same is done for V1 and for V2), the other kernels are free
// per repetition. Quasi-Newton (Ceres GradientProblemSolver, LBFGS or BFGS) on the summed squared
// error with the paper's analytic gradients.
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include <ceres/ceres.h>

#include "labbra/fitting/fitting.h"
#include "util/options.h"

namespace labbra::fit {

bool FitOptions::isValid(std::string* why) const {
    if (maxIterations < 1 || maxIterations > 100000) return invalid(why, "maxIterations must be in [1, 100000]");
    return true;
}

double CurveModel::evaluate(double t) const {
    double f = 0.0;
    for (const Kernel& k : kernels) {
        const double d = t - k.centreS;
        f += k.lambda * std::exp(-(d * d) / (k.sigmaS * k.sigmaS));
    }
    return f;
}

std::vector<float> sampleCurve(const CurveModel& curve, double startS, double endS, double fps) {
    std::vector<float> out;
    if (!(fps > 0.0) || !(endS >= startS)) return out;
    const auto n = static_cast<size_t>(std::floor((endS - startS) * fps + 1e-9)) + 1;
    out.reserve(n);
    for (size_t i = 0; i < n; ++i) out.push_back(static_cast<float>(curve.evaluate(startS + double(i) / fps)));
    return out;
}

namespace {

// Parametrisation, chosen for conditioning (docs/reference/engineering.md: free widths make amplitudes run away
// and widths go negative): each kernel has (lambda, s) with sigma = kSigma0 * exp(s), so sigma
// stays positive and the width's scale is logarithmic; a small ridge on lambda keeps the three
// nearly coincident kernels of an extremum (10 ms apart) from trading huge opposite amplitudes.
constexpr double kSigma0 = 0.06;  // s
constexpr double kRidge = 1e-3;   // per kernel, in mm^2 of cost per mm^2 of lambda
// A weak prior on the log-width: without it a kernel centred on a sample can shrink to a spike
// that fits that sample's noise (sigma -> 0), or widen into a constant (sigma -> infinity); with
// it a width moves from kSigma0 only as far as the data pay for.
constexpr double kWidthPrior = 0.02;  // mm^2 of cost per unit of s^2

double sigmaOf(double s) { return kSigma0 * std::exp(s); }

struct Curve {
    const std::vector<double>* t;
    const std::vector<float>* y;
    std::array<double, 9> centres;
};

// Parameter layout: [shared group: 3 kernels x (lambda, s)] then per curve [the 6 other kernels x
// (lambda, s)]. `group` is the extremum (0 V1, 1 C, 2 V2) whose kernels are shared.
class JointProblem : public ceres::FirstOrderFunction {
public:
    JointProblem(std::vector<Curve> curves, int group) : curves_(std::move(curves)), group_(group) {}
    int NumParameters() const override { return 6 + 12 * static_cast<int>(curves_.size()); }

    // Index of kernel k (0..8) of curve c in the parameter vector (lambda; s follows).
    int index(size_t c, int k) const {
        const int g = k / 3;
        if (g == group_) return 2 * (k % 3);
        const int local = (g < group_ ? g : g - 1) * 3 + k % 3;  // 0..5 among the free kernels
        return 6 + 12 * static_cast<int>(c) + 2 * local;
    }

    bool Evaluate(const double* p, double* cost, double* gradient) const override {
        const int n = NumParameters();
        if (gradient) std::fill(gradient, gradient + n, 0.0);
        double total = 0.0;
        for (size_t c = 0; c < curves_.size(); ++c) {
            const Curve& curve = curves_[c];
            for (size_t i = 0; i < curve.t->size(); ++i) {
                const double t = (*curve.t)[i];
                double f = 0.0;
                double e[9], d2[9], sig[9];
                for (int k = 0; k < 9; ++k) {
                    const int at = index(c, k);
                    sig[k] = sigmaOf(p[at + 1]);
                    const double d = t - curve.centres[k];
                    d2[k] = d * d;
                    const double q = d2[k] / (sig[k] * sig[k]);
                    e[k] = q > 40.0 ? 0.0 : std::exp(-q);  // exp(-40) ~ 4e-18: below any curve's precision
                    f += p[at] * e[k];
                }
                const double r = f - (*curve.y)[i];
                total += r * r;
                if (gradient) {
                    for (int k = 0; k < 9; ++k) {
                        const int at = index(c, k);
                        // d f / d lambda_j = e_j;  d f / d sigma_j = lambda_j e_j 2 d^2 / sigma^3
                        // (the paper's gradients), and d sigma / d s = sigma.
                        gradient[at] += 2.0 * r * e[k];
                        gradient[at + 1] += 2.0 * r * p[at] * e[k] * 2.0 * d2[k] / (sig[k] * sig[k]);
                    }
                }
            }
        }
        for (int at = 0; at < n; at += 2) {
            total += kRidge * p[at] * p[at] + kWidthPrior * p[at + 1] * p[at + 1];
            if (gradient) {
                gradient[at] += 2.0 * kRidge * p[at];
                gradient[at + 1] += 2.0 * kWidthPrior * p[at + 1];
            }
        }
        *cost = total;
        return std::isfinite(total);
    }

private:
    std::vector<Curve> curves_;
    int group_;
};

std::string where(const VcvItem& item, size_t rep) {
    return "item " + item.name + ", repetition " + std::to_string(rep + 1);
}

}  // namespace

double curveCostAndGradient(const std::vector<double>& t, const std::vector<double>& y,
                            const std::array<double, 9>& centres, const std::vector<double>& parameters,
                            std::vector<double>* gradient) {
    // The single-curve problem is the joint problem with one curve, V1 "shared" (trivially).
    std::vector<float> yf(y.begin(), y.end());
    JointProblem problem({Curve{&t, &yf, centres}}, 0);
    std::vector<double> mapped(18), g(18);
    // Map the 9 (lambda, s) pairs in kernel order onto the problem's layout.
    for (int k = 0; k < 9; ++k) {
        mapped[problem.index(0, k)] = parameters[2 * k];
        mapped[problem.index(0, k) + 1] = parameters[2 * k + 1];
    }
    double cost = 0.0;
    problem.Evaluate(mapped.data(), &cost, gradient ? g.data() : nullptr);
    if (gradient) {
        gradient->assign(18, 0.0);
        for (int k = 0; k < 9; ++k) {
            (*gradient)[2 * k] = g[problem.index(0, k)];
            (*gradient)[2 * k + 1] = g[problem.index(0, k) + 1];
        }
    }
    return cost;
}

Result<std::array<size_t, 3>> findExtrema(const Repetition& rep, Articulator a, std::string_view whereText) {
    const auto& y = rep.mm[static_cast<size_t>(a)];
    const Segmentation& s = rep.segmentation;
    auto range = [&](double from, double to) {
        size_t b = 0, e = 0;
        while (b < rep.timeS.size() && rep.timeS[b] < from) ++b;
        e = b;
        while (e < rep.timeS.size() && rep.timeS[e] <= to) ++e;
        return std::pair<size_t, size_t>{b, e};
    };
    std::array<size_t, 3> out{};
    const std::pair<double, double> segments[3] = {{s.v1Start, s.v1End}, {s.cStart, s.cEnd}, {s.v2Start, s.v2End}};
    static constexpr const char* names[3] = {"V1", "C", "V2"};
    for (int g : {0, 2, 1}) {
        auto [b, e] = range(segments[g].first, segments[g].second);
        if (e < b + 3)
            return makeError(std::string(whereText) + ": the " + names[g] + " segment holds fewer than 3 samples of " +
                             std::string(toString(a)) + " (need 3 extrema, each with its neighbours)");
        size_t best = b;
        double bestScore = -1.0;
        if (g == 1) {
            // The consonant's target is where the movement stops: a true extremum (/p/ between
            // two /a/) or a shoulder of a monotonic stretch (/l/ between /'a/ and /a/). Take the
            // slowest sample of a lightly smoothed curve (5-tap mean, against ~0.1 mm noise).
            auto smooth = [&](size_t i) {
                double sum = 0;
                int n = 0;
                for (int k = -2; k <= 2; ++k) {
                    const long j = static_cast<long>(i) + k;
                    if (j < 0 || j >= static_cast<long>(y.size())) continue;
                    sum += y[static_cast<size_t>(j)];
                    ++n;
                }
                return sum / n;
            };
            // A true extremum of the smoothed curve wins (the largest away from the chord of the
            // vowel extrema); without one, the slowest sample.
            const double t0 = rep.timeS[out[0]], t2 = rep.timeS[out[2]];
            double bestDeviation = -1.0, slowest = 1e30;
            size_t slowestAt = b;
            for (size_t i = std::max<size_t>(b, 1); i < std::min(e, y.size() - 1); ++i) {
                const double before = smooth(i) - smooth(i - 1), after = smooth(i + 1) - smooth(i);
                const double speed = std::fabs(smooth(i + 1) - smooth(i - 1));
                if (speed < slowest) slowest = speed, slowestAt = i;
                if (before * after <= 0.0) {
                    const double u = (rep.timeS[i] - t0) / (t2 - t0);
                    const double deviation = std::fabs(smooth(i) - (y[out[0]] + (y[out[2]] - y[out[0]]) * u));
                    if (deviation > bestDeviation) bestDeviation = deviation, best = i;
                }
            }
            if (bestDeviation < 0.0) best = slowestAt;
        } else {
            for (size_t i = b; i < e; ++i) {
                const double score = std::fabs(y[i]);
                if (score > bestScore) {
                    bestScore = score;
                    best = i;
                }
            }
        }
        // Keep the extremum off the ends so that both of its neighbours exist.
        out[g] = std::clamp<size_t>(best, 1, rep.timeS.size() - 2);
    }
    return out;
}

Result<ItemFit> fitItem(const VcvItem& item, const FitOptions& options) {
    std::string why;
    if (!options.isValid(&why)) return makeError("FitOptions: " + why);
    if (item.repetitions.empty()) return makeError("item " + item.name + ": no repetitions");
    ItemFit result;
    result.item = item.name;
    for (Articulator a : kArticulators) {
        if (!item.repetitions.front().has(a)) continue;
        ParameterFit pf;
        pf.articulator = a;
        std::vector<Curve> curves;
        std::vector<double> tStore;
        for (size_t r = 0; r < item.repetitions.size(); ++r) {
            const Repetition& rep = item.repetitions[r];
            if (!rep.has(a)) return makeError(where(item, r) + ": no " + std::string(toString(a)) + " samples");
            auto ext = findExtrema(rep, a, where(item, r));
            if (!ext) return ext.error();
            Curve c{&rep.timeS, &rep.mm[static_cast<size_t>(a)], {}};
            for (int g = 0; g < 3; ++g)
                for (int k = 0; k < 3; ++k) c.centres[g * 3 + k] = rep.timeS[ext.value()[g] + k - 1];
            curves.push_back(c);
            pf.extremaS.push_back({rep.timeS[ext.value()[0]], rep.timeS[ext.value()[1]], rep.timeS[ext.value()[2]]});
        }
        std::array<std::vector<CurveModel>, 3> models;  // per shared group
        for (int group = 0; group < 3; ++group) {
            JointProblem* problem = new JointProblem(curves, group);
            std::vector<double> p(static_cast<size_t>(problem->NumParameters()), 0.0);
            // Start: each kernel a third of the curve's value at its extremum, sigma = kSigma0.
            for (size_t c = 0; c < curves.size(); ++c)
                for (int k = 0; k < 9; ++k) {
                    const size_t sample =
                        std::lower_bound(curves[c].t->begin(), curves[c].t->end(), curves[c].centres[k]) -
                        curves[c].t->begin();
                    const double v = (*curves[c].y)[std::min(sample, curves[c].y->size() - 1)];
                    const int at = problem->index(c, k);
                    p[static_cast<size_t>(at)] = v / 3.0;
                    p[static_cast<size_t>(at) + 1] = 0.0;
                }
            ceres::GradientProblem gp(problem);
            ceres::GradientProblemSolver::Options so;
            so.line_search_direction_type = options.solver == Solver::Lbfgs ? ceres::LBFGS : ceres::BFGS;
            so.max_num_iterations = options.maxIterations;
            so.logging_type = ceres::SILENT;
            // The data carry ~0.1 mm of noise: converging far below that buys nothing.
            so.function_tolerance = 1e-9;
            so.gradient_tolerance = 1e-8;
            so.parameter_tolerance = 1e-10;
            ceres::GradientProblemSolver::Summary summary;
            ceres::Solve(so, gp, p.data(), &summary);
            const JointProblem& jp = *problem;  // owned by gp
            std::vector<CurveModel> ms(curves.size());
            for (size_t c = 0; c < curves.size(); ++c)
                for (int k = 0; k < 9; ++k) {
                    const int at = jp.index(c, k);
                    ms[c].kernels[static_cast<size_t>(k)] = {curves[c].centres[static_cast<size_t>(k)],
                                                             p[static_cast<size_t>(at)],
                                                             sigmaOf(p[static_cast<size_t>(at) + 1])};
                }
            for (int k = 0; k < 3; ++k)
                pf.shared[static_cast<size_t>(group)][static_cast<size_t>(k)] = {
                    0.0, p[static_cast<size_t>(2 * k)], sigmaOf(p[static_cast<size_t>(2 * k + 1)])};
            if (group == 1) {
                pf.iterations = static_cast<int>(summary.iterations.size());
                pf.termination = ceres::TerminationTypeToString(summary.termination_type);
            }
            models[static_cast<size_t>(group)] = std::move(ms);
        }
        // The consonant-shared fit is the item's curve model (the paper's example, /'apa/).
        pf.curves = models[1];
        double sq = 0.0, worst = 0.0, cValue = 0.0, cFraction = 0.0;
        size_t count = 0;
        for (size_t c = 0; c < curves.size(); ++c) {
            CurveFitSummary cs;
            double csq = 0.0;
            for (size_t i = 0; i < curves[c].t->size(); ++i) {
                const double r = pf.curves[c].evaluate((*curves[c].t)[i]) - (*curves[c].y)[i];
                csq += r * r;
                cs.maxAbsMm = std::max(cs.maxAbsMm, std::fabs(r));
            }
            cs.rmsMm = std::sqrt(csq / double(curves[c].t->size()));
            cs.finalCost = csq;
            cs.iterations = pf.iterations;
            cs.termination = pf.termination;
            sq += csq;
            count += curves[c].t->size();
            worst = std::max(worst, cs.maxAbsMm);
            pf.summaries.push_back(cs);
            const double tc = pf.extremaS[c][1];
            cValue += pf.curves[c].evaluate(tc);
            const Segmentation& s = item.repetitions[c].segmentation;
            cFraction += (tc - s.cStart) / (s.cEnd - s.cStart);
        }
        pf.rmsMm = std::sqrt(sq / double(count));
        pf.maxAbsMm = worst;
        pf.consonantValueMm = cValue / double(curves.size());
        pf.consonantFraction = cFraction / double(curves.size());
        result.parameters.push_back(std::move(pf));
    }
    return result;
}

}  // namespace labbra::fit

#include <glog/logging.h>

namespace labbra::fit {
void initializeCeresLogging(const char* programName) {
    if (!google::IsGoogleLoggingInitialized()) google::InitGoogleLogging(programName);
}
}  // namespace labbra::fit
