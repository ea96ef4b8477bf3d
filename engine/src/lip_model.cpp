#include "labbra/lip_model.h"

#include <cmath>

#include "json_reader.h"

namespace labbra {

double LipModel::evaluate(std::string_view item, Articulator a, const std::array<double, 6>& seg, double t) const {
    auto it = items.find(item);
    if (it == items.end()) return 0.0;
    auto at = it->second.articulators.find(a);
    if (at == it->second.articulators.end()) return 0.0;
    double f = 0.0;
    for (int g = 0; g < 3; ++g) {
        const LipExtremum& e = at->second[static_cast<size_t>(g)];
        const double start = seg[static_cast<size_t>(2 * g)], end = seg[static_cast<size_t>(2 * g + 1)];
        const double centre = start + e.fraction * (end - start);
        for (const LipKernel& k : e.kernels) {
            const double d = t - (centre + k.offsetS);
            f += k.lambdaMm * std::exp(-(d * d) / (k.sigmaS * k.sigmaS));
        }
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
            if (!root["synthetic_corpus"].is_boolean()) throw json::FieldError{"synthetic_corpus: expected true or false"};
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
                    e.fraction = json::numberIn(json::member(jg, "extremum_fraction", gp), json::join(gp, "extremum_fraction"), -1, 2);
                    e.valueMm = json::numberIn(json::member(jg, "value_mm", gp), json::join(gp, "value_mm"), -200, 200);
                    const json::Json& ks = json::member(jg, "kernels", gp);
                    if (!ks.is_array() || ks.size() != 3) throw json::FieldError{json::join(gp, "kernels") + ": expected 3 kernels"};
                    for (size_t k = 0; k < 3; ++k) {
                        const std::string kp = json::join(json::join(gp, "kernels"), k);
                        json::onlyKeys(ks[k], kp, {"offset_s", "lambda_mm", "sigma_s"});
                        e.kernels[k].offsetS = json::numberIn(json::member(ks[k], "offset_s", kp), json::join(kp, "offset_s"), -1, 1);
                        e.kernels[k].lambdaMm = json::numberIn(json::member(ks[k], "lambda_mm", kp), json::join(kp, "lambda_mm"), -1e4, 1e4);
                        e.kernels[k].sigmaS = json::numberIn(json::member(ks[k], "sigma_s", kp), json::join(kp, "sigma_s"), 1e-4, 1e4);  // a very wide kernel is a legitimate baseline
                    }
                }
                item.articulators[a] = extrema;
            }
            if (!model.items.emplace(name, std::move(item)).second) throw json::FieldError{json::join(p, "item") + ": '" + name + "' appears twice"};
        }
        return model;
    } catch (const json::FieldError& e) {
        return makeError(std::string(source) + ": " + e.message);
    }
}

}  // namespace labbra
