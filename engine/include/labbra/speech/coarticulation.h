// From a phone alignment to lip trajectories in millimetres (the seed paper's section 4 extended
// from /'VCV/ items to any utterance). Two selectable models:
//  - Rbf (default): each phone contributes a kernel whose target, time and width come from the
//    fitted RBF model for its vowel context (lip_model.h); normalised Gaussian kernels pass
//    exactly through the targets (their amplitudes are solved, as the paper's lambda_j).
//  - CohenMassaro: dominance functions (Cohen & Massaro 1993) with resistance for the bilabials
//    and labiodentals (Cosi et al. 2002; docs/reference/italian.md section 6).
// Both: a geminate is one long gesture; consecutive bilabials (m p) or labiodentals (nf f) share
// one closure; consonants leave the lip rounding and protrusion free, so rounding anticipates
// across them (look-ahead); bilabial closure and labiodental contact are held for at least
// minHoldS, so every /p b m/ and /f v/ shows at 25 fps; speeds stay under kMaxSpeedMmPerS.
// Evaluation is a pure function of time.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "labbra/speech/articulation.h"
#include "labbra/speech/lip_model.h"
#include "labbra/speech/speech.h"

namespace labbra {

enum class CoarticulationModel : uint8_t { Rbf, CohenMassaro };

// The fastest each parameter moves in fluent speech (mm/s), in the order of kArticulators (LH LW
// UP LP UL LL JAW). Peak velocities measured with articulography and optoelectronic systems
// (ELITE among them) reach ~200-350 mm/s for the lower lip with the jaw at a bilabial release,
// less for the upper lip, the jaw alone and the protrusions. Lip opening (LH = UL + LL) is bounded
// by the sum of the two lips' bounds. Targets a fast phone cannot reach at these speeds are
// undershot, as in fast speech.
inline constexpr std::array<float, kArticulatorCount> kMaxSpeedMmPerS = {550.f, 150.f, 100.f, 150.f,
                                                                         200.f, 350.f, 300.f};

struct CoarticulationOptions {
    CoarticulationModel model = CoarticulationModel::Rbf;
    double minHoldS = 0.045;  // bilabial closure and labiodental contact last at least this long
    // Where a consonant's target falls within its acoustic segment (the ELITE finding, seed paper).
    double consonantTargetMin = 0.20, consonantTargetMax = 0.45;
    bool isValid(std::string* why) const;
};

// One articulatory gesture: a phone, or a geminate / homorganic pair merged into one.
struct Gesture {
    std::string label;  // the phones it covers, e.g. "p p" or "nf f"
    const PhoneInfo* phone = nullptr;
    double startS = 0, endS = 0;                      // the acoustic span
    double targetS = 0;                               // when the target is reached (the middle of the hold)
    double holdS = 0;                                 // half-length of a held target (closure, contact); 0 when none
    ArticulatoryState target;                         // mm; LH = UL + LL
    std::array<bool, kArticulatorCount> specified{};  // which parameters the gesture constrains
    JawTarget jaw;                                    // its row's jaw target held fully, or none
};

class ArticulatoryTrajectory {
public:
    // The articulation at any time (s); holds the first and last targets outside the utterance.
    ArticulatoryState evaluate(double timeS) const;
    const std::vector<Gesture>& gestures() const { return gestures_; }
    // The phone label (Festival name, "#" for pauses) sounding at timeS.
    std::string_view phoneAt(double timeS) const;
    double durationS() const { return durationS_; }
    CoarticulationModel model() const { return model_; }

    struct Kernel {
        double centreS = 0, holdS = 0, widthBeforeS = 0.05, widthAfterS = 0.05;
        double amplitude = 0;   // the value it pulls towards (mm)
        double dominance = 1;   // Cohen-Massaro alpha (1 for Rbf)
        double resistance = 0;  // Cohen-Massaro: how much it suppresses the others inside its hold
    };

private:
    friend struct TrajectoryBuilder;  // coarticulation.cpp: the steps of coarticulate()
    friend Result<ArticulatoryTrajectory> coarticulate(const Alignment&, const std::vector<PhoneTarget>&,
                                                       const LipModel&, const CoarticulationOptions&);
    double evaluateOne(size_t parameter, double timeS) const;
    CoarticulationModel model_ = CoarticulationModel::Rbf;
    std::vector<Gesture> gestures_;
    std::vector<PhoneSegment> phones_;
    // Kernels per independent parameter: UL, LL, LW, UP, LP, JAW (LH = UL + LL).
    std::array<std::vector<Kernel>, 6> kernels_;
    double maxReachS_ = 0.5;  // beyond this distance a kernel's weight is negligible (< e^-30)
    double durationS_ = 0;
};

// Builds the trajectories of an utterance. Errors: an empty alignment, a phone without a target.
Result<ArticulatoryTrajectory> coarticulate(const Alignment& alignment, const std::vector<PhoneTarget>& table,
                                            const LipModel& model, const CoarticulationOptions& options = {});

// The tongue of an utterance (the face has one, the lip data does not): how far the tip is raised
// to its place, 0 (resting behind the lower incisors, carried by the jaw) to 1 (on the alveolar
// ridge), how far back it goes (0..1 of the way to the ridge's depth), and how far the body rises
// to the palate (0..1). Each phone with a TonguePlace pulls toward its place with a dominance
// that is flat over its hold and falls off as a Gaussian as wide as half the phone, stronger for
// the contact consonants than for the vowels (Cohen-Massaro, as for the lips); phones the
// lips make (TonguePlace::Free) leave the tongue to their neighbours, so the tip of /ala/ stays
// up through a following /m/ only as far as the vowels let it. A pure function of time.
struct TongueState {
    float tipRaise = 0.f;
    float tipBack = 0.f;
    float bodyRaise = 0.f;
};
TongueState tongueAt(const ArticulatoryTrajectory& trajectory, double timeS);

// The jaw's consonantal target of an utterance (articulation.h, JawTarget), from the rows of the
// target table that set one (`incisors_mm`). In the Italian table the sibilants and
// postalveolars (s z ts dz ʃ tʃ dʒ) hold the lower incisors at the closest speaking space, 2.5 mm
// below occlusion (Burnett 1999, the mean over 30 adults; every sibilant takes it), where the
// incisors meet the tongue's air stream (Lee, Beckman & Jackson 1994: the jaw is highest for [s]
// and [ʃ]), and the palatals ɲ ʎ hold it as high (Tabain 2009: the laminal palatal has the
// highest jaw of all places). Burnett's 1.4 mm forward is left out: the default head's lower
// incisors rest 0.6 mm behind the upper ones, and would pass them. `raise` is flat over the
// middle half of such a consonant and falls off as a Gaussian as wide as a quarter of it (20 to
// 100 ms), to 0 at five widths; elsewhere it is 0. Neighbouring holders give the strongest
// raise and their drops weighted by their raises. A pure function of time.
JawTarget jawAt(const ArticulatoryTrajectory& trajectory, double timeS);

// The default lip model: `labbra fit` on the default synthetic corpus, embedded
// (engine/data/italian/lip_model.json).
Result<LipModel> italianLipModel();

}  // namespace labbra
