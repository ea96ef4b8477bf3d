// A head driven through its own blendshapes: game avatars animate speech with ARKit's 52
// expression shapes, not with MPEG-4 deformation. The lip model's millimetres of each instant
// (UL, LL, LW, UP, LP; LH follows, as measureArticulation defines them) are matched by weighting
// the head's ARKit-named morph targets (Face::morphTargets), a bounded least-squares solve per
// instant; the weights drive the same deformer as the FAPs (deform.h: addMorphTargets), so the
// CPU reference and the GPU agree bit for bit, and a game engine that plays the weights on the
// asset shows the same face.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/face/deform.h"
#include "labbra/face/face.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/speech/articulation.h"
#include "labbra/util/result.h"

namespace labbra {

// What moves the face's lips: its FAP rig (the engine's deformation, the default), its own
// ARKit blendshapes, or its own visemes (Oculus' 15, as Ready Player Me names them: viseme_aa,
// viseme_PP...).
enum class FaceDrive : uint8_t { Faps, Arkit, Visemes };
std::string_view toString(FaceDrive drive);
std::optional<FaceDrive> parseFaceDrive(std::string_view text);  // "faps", "arkit", "visemes"
// Whether the drive weights the head's own morph targets (the rig must carry them).
inline bool drivesOwnShapes(FaceDrive drive) { return drive != FaceDrive::Faps; }

// Which of Oculus' visemes a morph target is: "viseme_PP", "visemePP", "VISEME_pp" and
// "v_PP" are "PP"; the canonical names are sil, PP, FF, TH, DD, kk, CH, SS, nn, RR, aa, E, I,
// O, U. Nullopt: not a viseme.
std::optional<std::string> parseVisemeTargetName(std::string_view targetName);

// ARKit's names for its 52 blendshapes (ARFaceAnchor.BlendShapeLocation), e.g. "jawOpen",
// "eyeBlinkLeft".
std::span<const std::string_view> arkitShapeNames();

// Which ARKit shape a morph target is, whatever the file's convention: "eyeBlinkLeft",
// "eyeBlink_L", "EyeBlink_l", "blendShape1.eyeBlinkLeft" and "ARKit_eyeBlinkLeft" are one shape.
// `control` is the ARKit name without its side ("eyeBlink", "jawOpen", "browInnerUp": a kit that
// splits ARKit's browInnerUp into _L and _R gives both halves the one control); `side` is the
// name's: -1 right, 0 none, +1 left (the face's own left, +x). Nullopt: not an ARKit shape.
struct ArkitTargetName {
    std::string control;
    int side = 0;
};
std::optional<ArkitTargetName> parseArkitTargetName(std::string_view targetName);
// The face's own morph target (Face::morphTargets, within kMaxMorphTargets) that `name` names:
// the same name, or the same ARKit shape and side ("mouthSmileLeft" is the kit's "mouthSmile_L"
// and an avatar's "BS_mouthSmileLeft"; a half, "browInnerUpLeft", is ARKit's whole browInnerUp on a
// face that has it whole). Nullopt: the face has none.
std::optional<size_t> findMorphTarget(const Face& face, std::string_view name);

struct BlendshapeDriveOptions {
    // The weights' ridge: mm^2 of residual that a unit weight costs (times each control's own
    // factor, kept low for the shapes speech uses most). Larger: fewer, smaller weights.
    float regularisationMm2 = 3.f;
    // A cost linear in each weight (mm^2 per unit, times the control's factor): a sparse solve,
    // few shapes each doing much, where the ridge alone mixes every shape a little (a funnel, a
    // pucker and a smile cancelling one another look like none of them).
    float sparsityMm2 = 0.5f;
    // Projected coordinate-descent sweeps at most (the measurement is linear in the weights, so
    // the solve is one bounded quadratic problem); it stops earlier once no weight moves 1e-7.
    int maxSweeps = 2000;
    // The controls: the head's ARKit shapes, or its visemes (Arkit or Visemes).
    FaceDrive drive = FaceDrive::Arkit;
    bool isValid(std::string* why) const;
};

// One control of the solve: an ARKit shape or a viseme, and the head's targets it moves together
// (a left and a right half are weighted alike: speech is symmetric).
struct BlendshapeControl {
    std::string name;                      // ARKit control, e.g. "mouthSmile", or viseme, e.g. "PP"
    std::vector<uint32_t> targets;         // indices into Face::morphTargets
    std::vector<std::string> targetNames;  // as the file names them
    std::vector<int> geometricSides;       // per target: -1 right, 0 both, +1 left, from where it moves the face
};

struct BlendshapeDriveSummary {
    std::vector<BlendshapeControl> lipControls;   // the controls the lip solve weights
    std::vector<std::string> blinkTargets;        // eyeBlink's
    std::vector<std::string> gazeAndBrowTargets;  // eyeLook*'s and brow*'s (applyEyesAndBrows)
    std::vector<std::string> ignoredTargets;      // not ARKit, or not driven
    std::vector<std::string> warnings;            // e.g. a name's side the geometry contradicts
    std::string briefReport() const;
};

// The articulatory measurement of the lips that a set of weights gives, predicted from the
// targets' displacements at the feature points (exact for the positions; the solve's model).
class BlendshapeDrive {
public:
    // Needs the feature points measureArticulation reads (8.1-8.4, 2.2, 2.3) and a jawOpen
    // target (the ARKit drive) or three visemes at least (the viseme drive); errors name the
    // face and what is missing.
    static Result<BlendshapeDrive> make(const Face& face, const BlendshapeDriveOptions& options = {},
                                        BlendshapeDriveSummary* summary = nullptr);

    // Sets frame.morphWeights of the lip controls' targets to the weights that put this head's
    // lips at `target` (the others are left as they are). A pure function of `target`: the
    // problem is strictly convex and solved from the same start, so weights follow the target
    // continuously in time. With the lips closed (LH <= 0) the inner lips are held in contact;
    // for /f v/ (labiodentalWeight) the lower lip is brought under the upper incisors. `jaw`:
    // the consonant's own jaw (JawTarget, as articulationToFaps takes it): jawOpen carries the
    // lower lip only as far as the lower incisors (9.11) may drop, mouthLowerDown the rest.
    void applyLips(const ArticulatoryState& target, FapFrame& frame, const JawTarget& jaw = {}) const;
    // Sets the eyeBlink targets' weights to `closed` (0 open .. 1 closed).
    void applyBlink(float closed, FapFrame& frame) const;
    // The gaze and the brows of `faps` through the head's eyeLook* and brow* targets (sides from
    // where each target moves the face):
    // - the eyeballs keep turning by FAPs 23-26; each eyeLook target (the lids and skin that
    //   follow the eye) is weighted by the pupil's angle in its direction, as the rig turns it,
    //   over the eye's range (1 at 30 degrees across, 25 up or down);
    // - the brows' points (4.1-4.6), where the rig puts them for FAPs 31-38, are matched across
    //   and up by the brow targets' weights (bounded least squares), and those FAPs set to 0 in
    //   `out` where the head can both raise and lower its brows.
    void applyEyesAndBrows(const DeformRig& rig, const FapFrame& faps, FapFrame& out) const;
    // A FAP animation's frame played through the head's own blendshapes: the lips the FAPs make
    // on this face (measured through `rig`, the face's rig, with the FAPs alone) solved as
    // weights, the upper lids' closure (FAPs 19 and 20, 1024 IRISD closed) as eyeBlink, the gaze
    // and brows as applyEyesAndBrows puts them; the lip, jaw and lid FAPs (3-22, 51-60), which the
    // blendshapes replace, set to 0; every other FAP (cheeks, tongue, head, nose, ears) kept.
    FapFrame retarget(const Face& face, const DeformRig& rig, const FapFrame& faps) const;
    // The lip measurement the solve predicts for these weights (Face::morphTargets order).
    ArticulatoryState predict(std::span<const float> morphWeights) const;
    // Each lip control's weight in `frame` (the first of its targets'), in lipControls order.
    std::vector<float> controlWeights(const FapFrame& frame) const;
    const std::vector<BlendshapeControl>& lipControls() const { return controls_; }

private:
    BlendshapeDriveOptions options_;
    std::vector<BlendshapeControl> controls_;
    std::vector<float> controlPenalty_;   // the ridge factor of each control
    int jawOpen_ = -1, mouthClose_ = -1;  // control indices (mouthClose never above jawOpen)
    std::vector<uint32_t> blinkTargets_;
    // The gaze's and the brows' targets, each with its displacement at the points it is matched
    // at: the pupils (3.5, 3.6), the brows (4.1-4.6); a point the face lacks has vertex -1.
    struct PointTargets {
        std::vector<uint32_t> targets;             // indices into Face::morphTargets
        std::vector<std::vector<Vec3>> perTarget;  // per target, the displacement at each point
        std::vector<int64_t> pointVertex;
        bool replacesFaps = false;
    };
    PointTargets eyes_, brows_;
    struct EyeLook {
        uint32_t target = 0;
        int eye = 0;           // the pupil it follows: eyes_.pointVertex index
        Vec3 direction{0.f};   // the pupil's motion it stands for (unit, x or y)
        float radiusMm = 0.f;  // pupil to eyeball centre
    };
    std::vector<EyeLook> eyeLook_;
    // Rest positions of the measured points and each control's displacement there:
    // 8.1, 8.2, 8.3, 8.4, 2.2, 2.3, and the upper incisal edge 9.10, the chin 2.1 and the lower
    // incisors 9.11 (when the head has them).
    static constexpr int kPoints = 9;
    std::array<Vec3, kPoints> rest_{};
    std::vector<std::array<Vec3, kPoints>> perControl_;
    bool hasIncisor_ = false, hasLowerIncisor_ = false;
    float mnsMm_ = 0.f;
};

// The per-frame weights of a head's morph targets, for an engine that animates itself: JSON
// ({"fps", "targets": [names], "frames": [[w, ...], ...]}) or CSV (time_s, frame, one column per
// target). Only the targets some frame moves are written.
std::string morphWeightsJson(const Face& face, std::span<const FapFrame> frames, double fps);
std::string morphWeightsCsv(const Face& face, std::span<const FapFrame> frames, double fps);

}  // namespace labbra
