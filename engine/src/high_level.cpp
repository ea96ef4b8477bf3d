#include "labbra/high_level.h"

#include <algorithm>
#include <cmath>

#include "embedded_data.h"
#include "json_reader.h"

namespace labbra {

FapFrame HighLevelFaps::resolve(const FapStreamFrame& f) const {
    FapFrame out;
    auto add = [&](const FapFrame& shape, double weight) {
        if (weight == 0.0) return;
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) out[n] += static_cast<float>(weight * shape[n]);
    };
    if (f.mask.test(0)) {
        // viseme1 x blend/63 + viseme2 x (1 - blend/63) (ISO/IEC 14496-2, FAP 1).
        const double blend = std::clamp(f.viseme[2], 0, 63) / 63.0;
        const int v1 = f.viseme[0], v2 = f.viseme[1];
        if (v1 > 0 && v1 < kVisemeCount) add(visemes[size_t(v1)], blend);
        if (v2 > 0 && v2 < kVisemeCount) add(visemes[size_t(v2)], 1.0 - blend);
    }
    if (f.mask.test(1)) {
        // expression1 x intensity1/63 + expression2 x intensity2/63, on the neutral face (FAP 2).
        const int e1 = f.expression[0], e2 = f.expression[2];
        if (e1 > 0 && e1 < kExpressionCount) add(expressions[size_t(e1)], std::clamp(f.expression[1], 0, 63) / 63.0);
        if (e2 > 0 && e2 < kExpressionCount) add(expressions[size_t(e2)], std::clamp(f.expression[3], 0, 63) / 63.0);
    }
    for (int n = kFirstLowLevelFap; n <= kFapCount; ++n)
        if (f.mask.test(size_t(n - 1))) out[n] += f.values[n];
    return out;
}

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
                auto lips = articulationToFaps(face, rig, t->target);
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
            json::onlyKeys(v, p, {"name", "faps", "comment"});
            out.expressionNames[size_t(n)] = json::string(json::member(v, "name", p), json::join(p, "name"));
            out.expressions[size_t(n)] = parseFaps(json::member(v, "faps", p), json::join(p, "faps"));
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

Result<FapAnimation> fapStreamAnimation(const FapStream& stream, const HighLevelFaps& highLevel) {
    if (stream.frames.empty()) return makeError("the FAP stream has no frames");
    FapAnimation a;
    a.fps = stream.fps;
    const int first = stream.frames.front().number;
    std::array<bool, kFapCount> used{};
    std::vector<FapFrame> resolved;
    resolved.reserve(stream.frames.size());
    FapFrame held;  // a FAP missing from a frame's mask keeps its last value
    for (size_t i = 0; i < stream.frames.size(); ++i) {
        const FapStreamFrame& f = stream.frames[i];
        if (i > 0 && f.number <= stream.frames[i - 1].number)
            return makeError("frame " + std::to_string(i + 1) + " of the stream: frame number " +
                             std::to_string(f.number) + " does not follow " +
                             std::to_string(stream.frames[i - 1].number));
        FapFrame lowLevel = held;
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n)
            if (f.mask.test(size_t(n - 1))) lowLevel[n] = f.values[n];
        held = lowLevel;
        FapStreamFrame withHeld = f;
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) {
            withHeld.values[n] = lowLevel[n];
            withHeld.mask.set(size_t(n - 1), true);
        }
        const FapFrame out = highLevel.resolve(withHeld);
        for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) used[size_t(n - 1)] = used[size_t(n - 1)] || out[n] != 0.f;
        resolved.push_back(out);
    }
    for (int n = kFirstLowLevelFap; n <= kFapCount; ++n) {
        if (!used[size_t(n - 1)]) continue;
        FapTrack t;
        t.fapNumber = n;
        t.interpolation = Interpolation::Linear;
        for (size_t i = 0; i < resolved.size(); ++i)
            t.keys.push_back({double(stream.frames[i].number - first) / stream.fps, resolved[i][n]});
        a.tracks.push_back(std::move(t));
    }
    a.durationS = double(stream.frames.back().number - first + 1) / stream.fps;
    if (auto st = a.validate(); !st) return st.error();
    return a;
}

}  // namespace labbra
