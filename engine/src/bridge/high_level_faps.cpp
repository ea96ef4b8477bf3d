// FAP 1 and FAP 2 shapes of a face read from its data file; visemes that name a phone become
// that phone's lip target on this face (the articulation -> FAP bridge).
#include "labbra/bridge/high_level_faps.h"

#include <algorithm>
#include <cmath>

#include "embedded_data.h"
#include "labbra/bridge/articulation_faps.h"
#include "labbra/bridge/blendshape_drive.h"
#include "labbra/util/files.h"
#include "util/json_reader.h"

namespace labbra {

namespace {

FapFrame parseFaps(const json::Json& faps, const std::string& path) {
    if (!faps.is_object()) throw json::FieldError{path + ": expected an object of FAP names and values"};
    FapFrame f;
    for (auto it = faps.begin(); it != faps.end(); ++it) {
        const std::string p = json::join(path, it.key());
        const FapInfo* info = findFap(it.key());
        if (!info) throw json::FieldError{p + ": unknown FAP"};
        if (info->number < kFirstLowLevelFap) throw json::FieldError{p + ": a shape is made of low-level FAPs (3-68)"};
        f[info->number] = static_cast<float>(json::numberIn(it.value(), p, -kMaxFapMagnitude, kMaxFapMagnitude));
    }
    return f;
}

// An expression's shapes ({"mouthSmileLeft": 1, ...}: weights 0..1 at full intensity) as morph
// weights of this face; nullopt when the face lacks one of them (it then takes the FAPs).
std::optional<FapFrame> parseOwnShapes(const json::Json& shapes, const std::string& path, const Face& face) {
    if (!shapes.is_object() || shapes.empty())
        throw json::FieldError{path + ": expected an object of shape names and weights"};
    FapFrame f;
    bool all = true;
    for (auto it = shapes.begin(); it != shapes.end(); ++it) {
        const float weight = static_cast<float>(json::numberIn(it.value(), json::join(path, it.key()), 0.0, 1.0));
        if (const auto t = findMorphTarget(face, it.key()))
            f.morphWeights[*t] = weight;
        else
            all = false;
    }
    if (!all) return std::nullopt;
    return f;
}

}  // namespace

Result<HighLevelFaps> parseHighLevelFaps(std::string_view text, std::string_view source, const Face& face,
                                         const DeformRig& rig, const std::vector<PhoneTarget>& targets) {
    auto parsed = json::parseText(text, source);
    if (!parsed) return parsed.error();
    const json::Json& root = parsed.value();
    HighLevelFaps out;
    out.visemeNames[0] = "sil";
    out.expressionNames[0] = "neutral";
    try {
        json::onlyKeys(root, "", {"format", "version", "comment", "visemes", "expressions"});
        if (json::string(json::member(root, "format", ""), "format") != "labbra-high-level-faps")
            throw json::FieldError{"format: expected \"labbra-high-level-faps\""};
        json::integer(json::member(root, "version", ""), "version", 1, 1);
        auto entries = [&](const char* key, int count, auto&& each) {
            const json::Json& object = json::member(root, key, "");
            if (!object.is_object()) throw json::FieldError{std::string(key) + ": expected an object keyed by number"};
            for (int n = 1; n < count; ++n) {
                const std::string k = std::to_string(n);
                if (!object.contains(k))
                    throw json::FieldError{json::join(key, k) + ": missing (every one of 1.." +
                                           std::to_string(count - 1) + " is needed)"};
                each(n, object[k], json::join(key, k));
            }
            for (auto it = object.begin(); it != object.end(); ++it) {
                const std::string& k = it.key();
                const bool known = !k.empty() && k.size() <= 2 && std::all_of(k.begin(), k.end(), ::isdigit) &&
                                   std::stoi(k) >= 1 && std::stoi(k) < count && std::to_string(std::stoi(k)) == k;
                if (!known)
                    throw json::FieldError{json::join(key, k) + ": not a number in 1.." + std::to_string(count - 1)};
            }
        };
        entries("visemes", kVisemeCount, [&](int n, const json::Json& v, const std::string& p) {
            json::onlyKeys(v, p, {"name", "phone", "faps", "comment"});
            out.visemeNames[size_t(n)] = json::string(json::member(v, "name", p), json::join(p, "name"));
            FapFrame shape;
            if (v.contains("phone")) {
                const std::string phone = json::string(v["phone"], json::join(p, "phone"));
                const PhoneTarget* t = findTarget(targets, phone);
                if (!t) throw json::FieldError{json::join(p, "phone") + ": '" + phone + "' is not in the target table"};
                auto lips = articulationToFaps(face, rig, t->target, {}, jawTargetOf(*t));
                if (!lips) throw json::FieldError{json::join(p, "phone") + ": " + lips.error().message};
                auto contact = withLabiodentalContact(face, rig, *lips, labiodentalWeight(t->target));
                if (!contact) throw json::FieldError{json::join(p, "phone") + ": " + contact.error().message};
                shape = *contact;
            }
            if (v.contains("faps")) {
                const FapFrame extra = parseFaps(v["faps"], json::join(p, "faps"));
                for (int k = kFirstLowLevelFap; k <= kFapCount; ++k) shape[k] += extra[k];
            }
            if (!v.contains("phone") && !v.contains("faps")) throw json::FieldError{p + ": needs a phone or faps"};
            out.visemes[size_t(n)] = shape;
        });
        entries("expressions", kExpressionCount, [&](int n, const json::Json& v, const std::string& p) {
            json::onlyKeys(v, p, {"name", "faps", "shapes", "comment"});
            out.expressionNames[size_t(n)] = json::string(json::member(v, "name", p), json::join(p, "name"));
            // A face that has every one of the expression's shapes shows it through them (its
            // scan or its artist's sculpt; MPEG-4 leaves FAP 2's realisation to the face model);
            // any other face through the low-level FAPs.
            const FapFrame faps = parseFaps(json::member(v, "faps", p), json::join(p, "faps"));
            std::optional<FapFrame> own;
            if (v.contains("shapes")) own = parseOwnShapes(v["shapes"], json::join(p, "shapes"), face);
            out.expressions[size_t(n)] = own ? *own : faps;
        });
    } catch (const json::FieldError& e) {
        return makeError(std::string(source) + ": " + e.message);
    }
    return out;
}

Result<HighLevelFaps> defaultHighLevelFaps(const Face& face, const DeformRig& rig) {
    auto targets = italianTargets();
    if (!targets) return targets.error();
    return parseHighLevelFaps(embedded::default_head_high_level_json(), "engine/data/default_head/high_level.json",
                              face, rig, *targets);
}

Result<FapAnimation> loadAnimationFile(const std::string& path, const Face& face, const DeformRig& rig) {
    auto text = readFile(path);
    if (!text) return text.error();
    if (!path.ends_with(".fap")) return parseAnimation(*text, path);
    auto stream = parseFapStream(*text, path);
    if (!stream) return stream.error();
    auto highLevel = defaultHighLevelFaps(face, rig);
    if (!highLevel) return highLevel.error();
    auto animation = fapStreamAnimation(*stream, *highLevel);
    if (!animation) return makeError(path + ": " + animation.error().message);
    return animation;
}

}  // namespace labbra
