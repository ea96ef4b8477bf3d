// Shared by the speech tests: one Festival process per test executable, the Italian target table
// and lip model loaded once, phone lists as text, synthetic alignments, and the coarticulation
// guarantees checked on one trajectory.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "labbra/bridge/speech_faps.h"
#include "labbra/face/deform.h"
#include "labbra/speech/articulation.h"
#include "labbra/speech/coarticulation.h"
#include "labbra/speech/festival.h"
#include "labbra/speech/lip_model.h"
#include "labbra/speech/speech.h"

namespace labbra::test {

inline labbra::Festival& festival() {
    static std::unique_ptr<labbra::Festival> f = [] {
        auto started = labbra::Festival::start({});
        if (!started) {
            ADD_FAILURE() << started.error().message;
            std::abort();
        }
        return std::move(started.value());
    }();
    return *f;
}

inline const std::vector<labbra::PhoneTarget>& table() {
    static const auto t = labbra::italianTargets().value();
    return t;
}
inline const labbra::LipModel& model() {
    static const auto m = [] {
        auto r = labbra::italianLipModel();
        if (!r) {
            ADD_FAILURE() << r.error().message;
            std::abort();
        }
        return r.value();
    }();
    return m;
}

// Festival's timing of `text`, coarticulated with the Italian table and lip model: the phone
// gestures and the FAP frames they make on `face` at `fps`.
struct SpokenFrames {
    labbra::ArticulatoryTrajectory trajectory;
    labbra::SpeechFrames frames;
};
inline labbra::Result<SpokenFrames> speakOnFace(const std::string& text, const labbra::Face& face,
                                                const labbra::DeformRig& rig, double fps = 25.0) {
    auto said = festival().say(text);
    if (!said) return said.error();
    auto tr = labbra::coarticulate(said->alignment, table(), model());
    if (!tr) return tr.error();
    auto frames = labbra::speechFrames(face, rig, *tr, nullptr, fps, tr->durationS());
    if (!frames) return frames.error();
    return SpokenFrames{std::move(tr.value()), std::move(frames.value())};
}

// The vertex of feature point g.i.
inline size_t featurePointVertex(const labbra::Face& face, int g, int i) {
    return size_t(face.description.featurePointVertex[labbra::FeaturePointId{uint8_t(g), uint8_t(i)}.denseIndex()]);
}

inline std::vector<std::string> phonesOf(const Alignment& a) {
    std::vector<std::string> out;
    for (const auto& p : a.phones)
        if (p.phone != "#") out.push_back(p.phone);
    return out;
}
inline std::string joined(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& p : v) s += (s.empty() ? "" : " ") + p;
    return s;
}

// Phones back to back from their durations (s).
inline Alignment consecutivePhones(const std::vector<std::pair<const char*, double>>& phones) {
    Alignment a;
    double t = 0;
    for (auto [p, d] : phones) {
        a.phones.push_back({p, t, t + d});
        t += d;
    }
    return a;
}

// Checks the guarantees of coarticulation.h on one utterance; returns a description of the
// first violation, or "".
inline std::string violations(const ArticulatoryTrajectory& tr, double fps, double phase) {
    const auto& gs = tr.gestures();
    const double end = tr.durationS();
    std::vector<double> times;
    for (double t = phase; t < end; t += 1.0 / fps) times.push_back(t);
    char buf[256];
    for (const labbra::Gesture& g : gs) {
        const double window = 0.5 / fps;
        if (g.phone->lipPlace == LipPlace::Bilabial) {
            bool closed = false;
            for (double t : times)
                if (t >= g.startS - window && t <= g.endS + window && tr.evaluate(t)[Articulator::LH] <= 0.f)
                    closed = true;
            if (!closed) {
                std::snprintf(buf, sizeof buf, "/%s/ at %.3f-%.3f never closes at %.0f fps (phase %.3f)",
                              g.label.c_str(), g.startS, g.endS, fps, phase);
                return buf;
            }
        }
        if (g.phone->lipPlace == LipPlace::Labiodental) {
            bool contact = false;
            for (double t : times) {
                if (t < g.startS - window || t > g.endS + window) continue;
                const auto s = tr.evaluate(t);
                // The lower lip up under the upper teeth: hardly open, and drawn back.
                if (s[Articulator::LL] <= 1.0f && s[Articulator::LP] <= -1.5f) contact = true;
            }
            if (!contact) {
                std::snprintf(buf, sizeof buf, "/%s/ at %.3f-%.3f never reaches the teeth", g.label.c_str(), g.startS,
                              g.endS);
                return buf;
            }
        }
        if (g.phone->phoneClass == labbra::PhoneClass::Consonant) {
            const double f = (g.targetS - g.startS) / (g.endS - g.startS);
            if (f < 0.2 - 1e-9 || f > 0.45 + 1e-9) {
                std::snprintf(buf, sizeof buf, "/%s/ target at %.0f %% of its segment", g.label.c_str(), 100 * f);
                return buf;
            }
        }
    }
    // Speeds, sampled at 1 kHz: bounded everywhere, pauses included (no jumps).
    labbra::ArticulatoryState previous = tr.evaluate(0.0);
    for (double t = 0.001; t < end; t += 0.001) {
        const auto s = tr.evaluate(t);
        for (Articulator a : labbra::kArticulators) {
            if (a == Articulator::JAW) continue;
            const double speed = std::fabs(s[a] - previous[a]) / 0.001;
            if (speed > 1.03 * labbra::kMaxSpeedMmPerS[size_t(a)]) {
                std::snprintf(buf, sizeof buf, "%s moves at %.0f mm/s at %.3f s (bound %.0f)",
                              std::string(toString(a)).c_str(), speed, t, double(labbra::kMaxSpeedMmPerS[size_t(a)]));
                return buf;
            }
        }
        previous = s;
    }
    return "";
}

}  // namespace labbra::test
