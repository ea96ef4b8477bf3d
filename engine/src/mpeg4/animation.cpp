#include "labbra/mpeg4/animation.h"

#include <algorithm>
#include <cmath>

#include "util/json_reader.h"

namespace labbra {

float FapTrack::evaluate(double t) const {
    if (keys.empty()) return 0.f;
    if (t <= keys.front().timeS) return keys.front().value;
    if (t >= keys.back().timeS) return keys.back().value;
    const auto it =
        std::upper_bound(keys.begin(), keys.end(), t, [](double v, const FapKey& k) { return v < k.timeS; });
    const size_t i = static_cast<size_t>(it - keys.begin());  // keys[i-1].t <= t < keys[i].t
    const FapKey& a = keys[i - 1];
    const FapKey& b = keys[i];
    const double u = (t - a.timeS) / (b.timeS - a.timeS);
    if (interpolation == Interpolation::Linear) return static_cast<float>(a.value + (b.value - a.value) * u);
    // Catmull-Rom tangents (non-uniform spacing), clamped at the ends.
    auto tangent = [&](size_t k) -> double {
        if (k == 0 || k + 1 >= keys.size()) return 0.0;
        return (keys[k + 1].value - keys[k - 1].value) / (keys[k + 1].timeS - keys[k - 1].timeS);
    };
    const double h = b.timeS - a.timeS;
    const double m0 = tangent(i - 1) * h, m1 = tangent(i) * h;
    const double u2 = u * u, u3 = u2 * u;
    return static_cast<float>((2 * u3 - 3 * u2 + 1) * a.value + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * b.value +
                              (u3 - u2) * m1);
}

FapFrame FapAnimation::evaluate(double t) const {
    FapFrame frame;
    for (const FapTrack& track : tracks) {
        if (track.morphTarget >= 0)
            frame.morphWeights[size_t(track.morphTarget)] = track.evaluate(t);
        else
            frame[track.fapNumber] = track.evaluate(t);
    }
    return frame;
}

bool FapAnimation::drivesOwnShapes() const {
    return std::any_of(tracks.begin(), tracks.end(), [](const FapTrack& t) { return t.morphTarget >= 0; });
}

int FapAnimation::frameCount() const { return static_cast<int>(std::ceil(durationS * fps - 1e-9)); }

Status FapAnimation::validate() const {
    if (!(fps > 0.0 && fps <= 1000.0)) return makeError("animation: fps must be in (0, 1000]");
    if (!(durationS > 0.0 && durationS <= 24 * 3600.0)) return makeError("animation: duration must be in (0, 24 h]");
    for (const FapTrack& t : tracks) {
        if (t.morphTarget >= int(kMaxMorphTargets))
            return makeError("animation: track for morph target " + std::to_string(t.morphTarget) + " (expected 0.." +
                             std::to_string(kMaxMorphTargets - 1) + ")");
        if (t.morphTarget < 0 && (t.fapNumber < kFirstLowLevelFap || t.fapNumber > kFapCount))
            return makeError("animation: track for FAP " + std::to_string(t.fapNumber) + " (expected 3..68)");
        for (size_t i = 1; i < t.keys.size(); ++i)
            if (!(t.keys[i].timeS > t.keys[i - 1].timeS))
                return makeError("animation: track " +
                                 (t.morphTarget >= 0 ? "of morph target " + std::to_string(t.morphTarget)
                                                     : std::string(fapInfo(t.fapNumber).name)) +
                                 ": key times must increase (key " + std::to_string(i) + ")");
    }
    return {};
}

Result<FapAnimation> parseAnimation(std::string_view text, std::string_view source) {
    auto parsed = json::parseText(text, source);
    if (!parsed) return parsed.error();
    const json::Json& root = parsed.value();
    try {
        json::onlyKeys(root, "", {"format", "version", "fps", "duration_s", "tracks", "comment"});
        if (json::string(json::member(root, "format", ""), "format") != "labbra-animation")
            throw json::FieldError{"format: expected \"labbra-animation\""};
        json::integer(json::member(root, "version", ""), "version", 1, 1);
        FapAnimation a;
        a.fps = json::numberIn(json::member(root, "fps", ""), "fps", 1, 1000);
        a.durationS = json::numberIn(json::member(root, "duration_s", ""), "duration_s", 1e-3, 24 * 3600);
        const json::Json& tracks = json::member(root, "tracks", "");
        if (!tracks.is_object()) throw json::FieldError{"tracks: expected an object keyed by FAP name or number"};
        for (auto it = tracks.begin(); it != tracks.end(); ++it) {
            const std::string path = json::join("tracks", it.key());
            const FapInfo* info = findFap(it.key());
            if (!info) throw json::FieldError{path + ": unknown FAP '" + it.key() + "'"};
            if (info->number < kFirstLowLevelFap) throw json::FieldError{path + ": FAP " + it.key() + " is high-level"};
            FapTrack track;
            track.fapNumber = info->number;
            const json::Json& t = it.value();
            json::onlyKeys(t, path, {"interpolation", "keys"});
            if (t.contains("interpolation")) {
                const std::string interp = json::string(t["interpolation"], json::join(path, "interpolation"));
                if (interp == "linear")
                    track.interpolation = Interpolation::Linear;
                else if (interp == "smooth")
                    track.interpolation = Interpolation::Smooth;
                else
                    throw json::FieldError{json::join(path, "interpolation") + ": expected linear or smooth"};
            }
            const json::Json& keys = json::member(t, "keys", path);
            if (!keys.is_array() || keys.empty())
                throw json::FieldError{json::join(path, "keys") + ": expected [[time_s, value], ...]"};
            for (size_t i = 0; i < keys.size(); ++i) {
                const std::string kp = json::join(json::join(path, "keys"), i);
                if (!keys[i].is_array() || keys[i].size() != 2)
                    throw json::FieldError{kp + ": expected [time_s, value]"};
                FapKey k;
                k.timeS = json::numberIn(keys[i][0], kp + "[0]", 0, 24 * 3600);
                k.value =
                    static_cast<float>(json::numberIn(keys[i][1], kp + "[1]", -kMaxFapMagnitude, kMaxFapMagnitude));
                if (!info->bidirectional && k.value < 0.f)
                    throw json::FieldError{kp + "[1]: " + std::string(info->name) +
                                           " is unidirectional; values must be >= 0"};
                if (!track.keys.empty() && !(k.timeS > track.keys.back().timeS))
                    throw json::FieldError{kp + "[0]: key times must increase"};
                track.keys.push_back(k);
            }
            a.tracks.push_back(std::move(track));
        }
        if (auto st = a.validate(); !st) throw json::FieldError{st.error().message};
        return a;
    } catch (const json::FieldError& e) {
        return makeError(std::string(source) + ": " + e.message);
    }
}

FapAnimation demoAnimation(double durationS, double fps) {
    FapAnimation a;
    a.fps = fps;
    a.durationS = durationS;
    a.tracks.reserve(32);  // track() hands out references: no reallocation while building
    auto track = [&](const char* name, Interpolation interp = Interpolation::Smooth) -> FapTrack& {
        FapTrack t;
        t.fapNumber = findFap(name)->number;
        t.interpolation = interp;
        a.tracks.push_back(t);
        return a.tracks.back();
    };
    // Syllable-like cycles: the jaw and the lips open and close ~4.5 times a second with a
    // deterministic variation of depth, with bilabial closures every few syllables.
    FapTrack& jaw = track("open_jaw");
    FapTrack& upper = track("lower_t_midlip");
    FapTrack& lower = track("raise_b_midlip");
    FapTrack& stretchL = track("stretch_l_cornerlip");
    FapTrack& stretchR = track("stretch_r_cornerlip");
    FapTrack& pushT = track("push_t_lip");
    FapTrack& pushB = track("push_b_lip");
    const double syllable = 1.0 / 4.5;
    int n = 0;
    for (double t = 0.0; t <= durationS + syllable; t += syllable, ++n) {
        const double depth = 0.55 + 0.45 * std::fabs(std::sin(1.7 * n + 0.3));
        const bool bilabial = n % 5 == 2;
        const bool rounded = n % 7 == 4;
        const bool spread = n % 6 == 1;
        jaw.keys.push_back({t, 0.f});
        jaw.keys.push_back({t + syllable * 0.5, static_cast<float>(380.0 * depth)});
        upper.keys.push_back({t, bilabial ? 60.f : 0.f});
        upper.keys.push_back({t + syllable * 0.5, static_cast<float>(-120.0 * depth)});
        lower.keys.push_back({t, bilabial ? -220.f : 0.f});
        lower.keys.push_back({t + syllable * 0.5, static_cast<float>(-160.0 * depth)});
        const float corner = spread ? 110.f : (rounded ? -90.f : 10.f);
        stretchL.keys.push_back({t + syllable * 0.5, corner});
        stretchR.keys.push_back({t + syllable * 0.5, corner});
        pushT.keys.push_back({t + syllable * 0.5, rounded ? 160.f : 0.f});
        pushB.keys.push_back({t + syllable * 0.5, rounded ? 140.f : 0.f});
    }
    // Blinks every ~3.1 s.
    FapTrack& blinkL = track("close_t_l_eyelid", Interpolation::Linear);
    FapTrack& blinkR = track("close_t_r_eyelid", Interpolation::Linear);
    for (double t = 0.8; t < durationS; t += 3.1) {
        for (FapTrack* b : {&blinkL, &blinkR}) {
            b->keys.push_back({t, 0.f});
            b->keys.push_back({t + 0.08, 1024.f});
            b->keys.push_back({t + 0.2, 0.f});
        }
    }
    // Brows rise on emphasis, glances, a slow nod and turn of the head.
    FapTrack& browL = track("raise_l_m_eyebrow");
    FapTrack& browR = track("raise_r_m_eyebrow");
    FapTrack& yawL = track("yaw_l_eyeball");
    FapTrack& yawR = track("yaw_r_eyeball");
    FapTrack& pitch = track("head_pitch");
    FapTrack& yaw = track("head_yaw");
    for (double t = 0.0; t <= durationS + 2.0; t += 2.0) {
        const int k = static_cast<int>(t / 2.0);
        const float brow = k % 2 ? 160.f : 0.f;
        browL.keys.push_back({t, brow});
        browR.keys.push_back({t, brow});
        const float glance = static_cast<float>(9000.0 * std::sin(1.3 * k));
        yawL.keys.push_back({t, glance});
        yawR.keys.push_back({t, glance});
        pitch.keys.push_back({t, static_cast<float>(4000.0 * std::sin(0.9 * k))});
        yaw.keys.push_back({t, static_cast<float>(7000.0 * std::sin(0.6 * k + 1.0))});
    }
    return a;
}

}  // namespace labbra
