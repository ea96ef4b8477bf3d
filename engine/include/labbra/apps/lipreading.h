// Measured lip-readability: the seed paper's goal (a face whose lips can be read) made a number.
// /'VCV/ items for the Italian consonants are produced through the path `labbra say` uses
// (Festival's timing, the coarticulated lip model, the FAPs, the Vulkan renderer), rendered front
// and profile, and read back by a reader that sees only the pixels: it segments the mouth by
// colour, measures the opening, the lips, the teeth and (in profile) the protrusion, and a
// shrinkage LDA trained on held-out repetitions names the consonant. The confusions are compared
// with the Italian homophenous groups (docs/reference/italian.md section 5e). The operation behind
// `labbra evaluate lipreading`.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/apps/pose.h"
#include "labbra/gpu/render.h"
#include "labbra/util/result.h"

namespace labbra {

// ---- The consonants and their visual groups ----

// The 21 Italian consonants (Festival names), in the report's order: group by group.
std::span<const std::string_view> lipreadingConsonants();

// The homophenous groups of Italian and their prototypes (the seed paper's /p f t s l ʎ ʃ/). The
// membership of k g (here with t) and r (here with l) is the uncertain part of docs/reference/italian.md 5e.
struct ConsonantGroup {
    std::string_view name;       // "bilabial", "labiodental", ...
    std::string_view prototype;  // Festival name
    std::vector<std::string_view> members;
};
std::span<const ConsonantGroup> italianConsonantGroups();

// ---- The reader: pixels only ----

enum class ReaderView : uint8_t { Front, Profile };

// Where the reader looks for the mouth: a box in fractions of the image (the framing of the
// camera is known, as a lip-reading experimenter knows where the face is on the screen).
struct MouthSearch {
    float x0 = 0.3f, y0 = 0.5f, x1 = 0.7f, y1 = 0.82f;
};

// What the reader learns from the face at rest (the item's first frame): where the lips are,
// their size (every feature is divided by it, so the reader is resolution independent) and the
// skin's brightness (the thresholds follow the lighting).
struct MouthReference {
    ReaderView view = ReaderView::Front;
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;   // the region the frames are read in (pixels)
    float scalePx = 1;                    // front: lip width at rest; profile: nose tip to lower lip
    float skinLuma = 1;                   // 0-255
    float centreX = 0;                    // front: the mouth's centre column
    std::array<uint8_t, 3> background{};  // profile: the backdrop's colour
};
Result<MouthReference> locateMouth(const Image& neutral, ReaderView view, const MouthSearch& search = {});

// The measurements of one frame, in units of MouthReference::scalePx (areas in its square).
inline constexpr std::array<std::string_view, 12> kFrontFeatureNames = {
    "lip_width",           "lip_height",  "opening_height", "opening_width", "opening_area", "upper_lip_thickness",
    "lower_lip_thickness", "upper_teeth", "lower_teeth",    "dark_cavity",   "inner_red",    "lip_area"};
inline constexpr std::array<std::string_view, 6> kProfileFeatureNames = {
    "upper_lip_protrusion", "lower_lip_protrusion", "lip_top", "lip_bottom", "open_rows", "lip_contact_depth"};
std::vector<float> readMouth(const Image& frame, const MouthReference& reference);

// ---- The evaluation ----

struct LipreadingOptions {
    std::vector<std::string> consonants;             // Festival names; empty: all 21
    std::vector<std::string> vowels{"a", "i", "u"};  // the V of /'VCV/
    int repetitions = 5;
    uint32_t seed = 1;
    // Variability between repetitions (each repetition differs in all of these):
    std::vector<std::string> voices{"pc", "lp"};  // repetition r is timed by voices[r % size]
    double rateJitter = 0.20;     // Festival's Duration_Stretch in 1 +- this, stratified over the repetitions
    double segmentJitter = 0.08;  // each segment's duration times exp(N(0, this))
    bool headMotion = true;       // the small aperiodic head motion of `labbra say`, seeded per item
    double lightJitterDeg = 8.0;  // key and fill lights turned by up to this
    double lightIntensityJitter = 0.10;
    // Rendering: front and profile at `size` (the default resolution), and two small conditions at
    // `smallSize`: the whole head, and a mouth crop.
    int size = 512;
    int smallSize = 128;
    int supersample = 2;
    double fps = 25.0;
    // The conditions to evaluate; empty: all of them ("front", "profile", "front-profile",
    // "front-small", "mouth-small").
    std::vector<std::string> conditions;
    double shrinkage = 0.3;          // the LDA's pooled covariance is shrunk this far toward its diagonal
    double clusterThreshold = 0.10;  // consonants whose mutual confusion is at least this are grouped
    FaceSource face;                 // default: the default head
    std::string festivalPath = "festival";
    bool validation = false;                              // Vulkan validation + synchronization validation
    std::function<void(int done, int total)> onProgress;  // items rendered and read
    bool isValid(std::string* why) const;
};

struct DetectionScore {
    double accuracy = 0;          // the class against all the others, over every test item
    double chance = 0;            // always answering the majority
    double balancedAccuracy = 0;  // mean of hit rate and correct-rejection rate (chance 0.5)
};

struct GroupScore {
    std::string name;
    double accuracy = 0;  // items of the group answered with a member of the group
    double chance = 0;    // a uniform guess landing in the group
};

struct LipreadingCondition {
    std::string name;                         // "front", "profile", "front-profile", "front-small", "mouth-small"
    std::string description;                  // what the reader sees
    std::vector<std::vector<int>> confusion;  // [presented][answered], counts, in `consonants` order
    double accuracy = 0, chance = 0;
    std::vector<double> perConsonant;
    std::vector<GroupScore> groups;  // per italianConsonantGroups() (those with a tested member)
    double groupAccuracy = 0, groupChance = 0;
    DetectionScore bilabialVsRest, labiodentalVsRest;
    int errors = 0;
    double errorsWithinGroups = 0, errorsWithinGroupsChance = 0;  // fraction of the wrong answers
    std::vector<std::vector<std::string>> clusters;               // groups found by clustering the confusions
    double adjustedRandIndex = 0;  // clusters against italianConsonantGroups (1 = the same)
};

struct LipreadingReport {
    std::vector<std::string> consonants, vowels;
    int repetitions = 0;
    uint32_t seed = 0;
    int stimuli = 0;
    int framesRendered = 0;
    std::string deviceName;
    double wallS = 0;
    std::vector<LipreadingCondition> conditions;  // in the order of the options; "front" first when present
    // The key frame the reader chose for repetition 0 of every item, front and profile mouth
    // crops side by side: one row per consonant, one pair of columns per vowel.
    Image keyFrames;
    std::vector<std::string> warnings;
    std::string briefReport() const;  // the stimuli and a table of the scores per condition
};

// With `faceRenderer` given, its face and renderer are used (options.face and options.validation
// are then ignored): a host evaluating many variants keeps one device.
Result<LipreadingReport> evaluateLipreading(const LipreadingOptions& options, FaceRenderer* faceRenderer = nullptr);

// The scores of any confusion matrix ([presented][answered] counts over `consonants`, Festival
// names), e.g. one from a perception test with people, computed as the evaluation computes its own.
// Errors: a matrix that is not square over the consonants, negative counts, an unknown consonant.
Result<LipreadingCondition> scoreConfusions(const std::vector<std::vector<int>>& confusion,
                                            const std::vector<std::string>& consonants, double clusterThreshold = 0.10);

// The report's files: for each condition confusion_<name>.csv and confusion_<name>.png (a heat map
// with the phone labels, the reference groups outlined), key_frames.png, and the JSON report
// (`accuracy`, `group_accuracy`, `bilabial_vs_rest`, `labiodental_vs_rest` ... of the first
// condition at the top level, every condition under `conditions`). All written atomically.
struct LipreadingOutputs {
    std::string directory = "lipreading";
    std::string reportPath;  // default: <directory>/report.json
};
Result<std::vector<std::string>> writeLipreadingReport(const LipreadingReport& report,
                                                       const LipreadingOutputs& outputs);
std::string lipreadingJson(const LipreadingReport& report);
Image confusionHeatMap(const LipreadingCondition& condition, std::span<const std::string> consonants);

}  // namespace labbra
