// Private parts of the lip-reading evaluation shared by its source files.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "labbra/apps/lipreading.h"
#include "labbra/speech/festival.h"
#include "util/random.h"

namespace labbra::lipreading {

// How the repetitions of a /'VCV/ token vary (the evaluation's and the perception test's options).
struct TokenVariation {
    uint32_t seed = 1;
    int repetitions = 1;
    std::vector<std::string> voices{"pc", "lp"};  // repetition r in voices[r % size]
    double durationStretch = 1.0;                 // Festival's Duration_Stretch, before the jitter
    double rateJitter = 0.20;                     // times 1 +- this, stratified over the repetitions
    double segmentJitter = 0.08;                  // each segment's duration times exp(N(0, this))
};

// The choice of tokens checked: Italian consonants and unstressed vowels (each once), Italian
// voices, the jitters within 0-0.5. The messages name the option ("consonants: 'x' is not ...").
bool validTokens(const std::vector<std::string>& consonants, const std::vector<std::string>& vowels,
                 const TokenVariation& variation, std::string* why);

// One spoken /'VCV/ token: Festival's audio and phones of repetition r of the consonant between
// the vowels, in this repetition's voice and rate, each segment's duration varied inside
// Festival (the audio has the durations the phones say). `random` is the token's own generator,
// from the seed and the token alone, after the draws the timing took: what else varies with the
// token (its lights) is drawn from it next.
struct SpokenToken {
    SpokenText spoken;
    std::string voice;
    double stretch = 1;
    uint64_t hash = 0;  // of the seed and the token: seeds its liveliness
    Random random{0};
};
Result<SpokenToken> speakToken(const std::string& consonant, const std::string& vowel, int repetition,
                               const TokenVariation& variation,
                               const std::map<std::string, std::unique_ptr<Festival>>& festivals);

// The index of the consonant's group in italianConsonantGroups(), or -1.
int groupOf(std::string_view consonant);

// Linear discriminant analysis: features standardised on the training set, one centroid per
// class, a pooled within-class covariance shrunk toward its diagonal; the answer is the class
// nearest in Mahalanobis distance (equal priors).
class ShrinkageLda {
public:
    Status train(const std::vector<std::vector<float>>& samples, const std::vector<int>& classes, int classCount,
                 double shrinkage);
    int predict(const std::vector<float>& sample) const;

private:
    size_t dims_ = 0;
    std::vector<double> mean_, scale_, chol_;
    std::vector<std::vector<double>> centroids_;
    std::vector<bool> present_;
};

// A condition's scores as the report writes them, and its confusion matrix as CSV.
nlohmann::ordered_json conditionJson(const LipreadingCondition& condition, const std::vector<std::string>& consonants);
std::string confusionCsv(const LipreadingCondition& condition, const std::vector<std::string>& consonants);

// Fills every score of a condition from its confusion matrix.
void scoreCondition(LipreadingCondition& condition, const std::vector<std::string>& consonants,
                    double clusterThreshold);

}  // namespace labbra::lipreading
