#include "labbra/speech/lip_model.h"

#include <algorithm>
#include <cmath>

#include "util/json_reader.h"

namespace labbra {

namespace {

// The kernels of the item's three extrema, placed in this segmentation, summed at t.
double kernelSum(const std::array<LipExtremum, 3>& extrema, const std::array<double, 3>& centres, double t) {
    double f = 0.0;
    for (size_t g = 0; g < 3; ++g)
        for (const LipKernel& k : extrema[g].kernels) {
            const double d = t - (centres[g] + k.offsetS);
            f += k.lambdaMm * std::exp(-(d * d) / (k.sigmaS * k.sigmaS));
        }
    return f;
}

}  // namespace

double LipExtremum::widthS() const {
    std::array<double, 3> s = {kernels[0].sigmaS, kernels[1].sigmaS, kernels[2].sigmaS};
    std::sort(s.begin(), s.end());
    return std::clamp(s[1], 0.02, 0.12);
}

double LipModel::evaluate(std::string_view item, Articulator a, const std::array<double, 6>& seg, double t) const {
    auto it = items.find(item);
    if (it == items.end()) return 0.0;
    auto at = it->second.articulators.find(a);
    if (at == it->second.articulators.end()) return 0.0;
    const auto& extrema = at->second;
    std::array<double, 3> centres{};
    for (size_t g = 0; g < 3; ++g) centres[g] = seg[2 * g] + extrema[g].fraction * (seg[2 * g + 1] - seg[2 * g]);
    // The V1, C and V2 kernels come from three separate shared fits (rbf_fit.cpp), so their sum
    // misses each fit's extremum: on /'apa/ it overshot the /p/ closure by 3 mm. One Gaussian per
    // extremum, as wide as that extremum's kernels, takes the curve through the three fitted
    // values (valueMm): a 3x3 solve per call keeps this a pure function of t.
    std::array<std::array<double, 4>, 3> m{};
    std::array<double, 3> width{};
    for (size_t g = 0; g < 3; ++g) width[g] = extrema[g].widthS();
    for (size_t g = 0; g < 3; ++g) {
        for (size_t h = 0; h < 3; ++h) {
            const double d = centres[g] - centres[h];
            m[g][h] = std::exp(-(d * d) / (width[h] * width[h]));
        }
        m[g][3] = extrema[g].valueMm - kernelSum(extrema, centres, centres[g]);
    }
    std::array<double, 3> correction{};
    bool solvable = true;
    for (size_t c = 0; c < 3 && solvable; ++c) {  // Gaussian elimination, partial pivoting
        size_t p = c;
        for (size_t r = c + 1; r < 3; ++r)
            if (std::fabs(m[r][c]) > std::fabs(m[p][c])) p = r;
        if (std::fabs(m[p][c]) < 1e-6) solvable = false;
        std::swap(m[p], m[c]);
        for (size_t r = c + 1; r < 3 && solvable; ++r) {
            const double f = m[r][c] / m[c][c];
            for (size_t k = c; k < 4; ++k) m[r][k] -= f * m[c][k];
        }
    }
    if (solvable)
        for (size_t c = 3; c-- > 0;) {
            double v = m[c][3];
            for (size_t k = c + 1; k < 3; ++k) v -= m[c][k] * correction[k];
            correction[c] = v / m[c][c];
        }
    double f = kernelSum(extrema, centres, t);
    for (size_t g = 0; g < 3; ++g) {
        const double d = t - centres[g];
        f += correction[g] * std::exp(-(d * d) / (width[g] * width[g]));
    }
    return f;
}

Result<LipModel> parseLipModel(std::string_view text, std::string_view source) {
    auto parsed = json::parseText(text, source);
    if (!parsed) return parsed.error();
    const json::Json& root = parsed.value();
    try {
        json::onlyKeys(root, "", {"format", "version", "comment", "synthetic_corpus", "items"});
        if (json::string(json::member(root, "format", ""), "format") != "labbra-lip-model")
            throw json::FieldError{"format: expected \"labbra-lip-model\""};
        json::integer(json::member(root, "version", ""), "version", 1, 1);
        LipModel model;
        if (root.contains("synthetic_corpus")) {
            if (!root["synthetic_corpus"].is_boolean())
                throw json::FieldError{"synthetic_corpus: expected true or false"};
            model.syntheticCorpus = root["synthetic_corpus"].get<bool>();
        }
        const json::Json& items = json::member(root, "items", "");
        if (!items.is_array()) throw json::FieldError{"items: expected an array"};
        for (size_t i = 0; i < items.size(); ++i) {
            const std::string p = json::join("items", i);
            const json::Json& ji = items[i];
            json::onlyKeys(ji, p, {"item", "v1", "c", "v2", "articulators"});
            LipItemModel item;
            const std::string name = json::string(json::member(ji, "item", p), json::join(p, "item"));
            item.v1 = json::string(json::member(ji, "v1", p), json::join(p, "v1"));
            item.c = json::string(json::member(ji, "c", p), json::join(p, "c"));
            item.v2 = json::string(json::member(ji, "v2", p), json::join(p, "v2"));
            const json::Json& arts = json::member(ji, "articulators", p);
            if (!arts.is_object()) throw json::FieldError{json::join(p, "articulators") + ": expected an object"};
            for (auto it = arts.begin(); it != arts.end(); ++it) {
                const std::string ap = json::join(json::join(p, "articulators"), it.key());
                Articulator a;
                if (!parseArticulator(it.key(), a)) throw json::FieldError{ap + ": unknown articulator"};
                std::array<LipExtremum, 3> extrema{};
                static constexpr const char* groups[3] = {"v1", "c", "v2"};
                for (int g = 0; g < 3; ++g) {
                    const std::string gp = json::join(ap, groups[g]);
                    const json::Json& jg = json::member(it.value(), groups[g], ap);
                    json::onlyKeys(jg, gp, {"extremum_fraction", "value_mm", "kernels"});
                    LipExtremum& e = extrema[static_cast<size_t>(g)];
                    e.fraction = json::numberIn(json::member(jg, "extremum_fraction", gp),
                                                json::join(gp, "extremum_fraction"), -1, 2);
                    e.valueMm = json::numberIn(json::member(jg, "value_mm", gp), json::join(gp, "value_mm"), -200, 200);
                    const json::Json& ks = json::member(jg, "kernels", gp);
                    if (!ks.is_array() || ks.size() != 3)
                        throw json::FieldError{json::join(gp, "kernels") + ": expected 3 kernels"};
                    for (size_t k = 0; k < 3; ++k) {
                        const std::string kp = json::join(json::join(gp, "kernels"), k);
                        json::onlyKeys(ks[k], kp, {"offset_s", "lambda_mm", "sigma_s"});
                        e.kernels[k].offsetS =
                            json::numberIn(json::member(ks[k], "offset_s", kp), json::join(kp, "offset_s"), -1, 1);
                        e.kernels[k].lambdaMm = json::numberIn(json::member(ks[k], "lambda_mm", kp),
                                                               json::join(kp, "lambda_mm"), -1e4, 1e4);
                        e.kernels[k].sigmaS =
                            json::numberIn(json::member(ks[k], "sigma_s", kp), json::join(kp, "sigma_s"), 1e-4,
                                           1e4);  // a very wide kernel is a legitimate baseline
                    }
                }
                item.articulators[a] = extrema;
            }
            if (!model.items.emplace(name, std::move(item)).second)
                throw json::FieldError{json::join(p, "item") + ": '" + name + "' appears twice"};
        }
        return model;
    } catch (const json::FieldError& e) {
        return makeError(std::string(source) + ": " + e.message);
    }
}

}  // namespace labbra
