// Private parts of the lip-reading evaluation shared by its source files.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "labbra/apps/lipreading.h"

namespace labbra::lipreading {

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

// Fills every score of a condition from its confusion matrix.
void scoreCondition(LipreadingCondition& condition, const std::vector<std::string>& consonants,
                    double clusterThreshold);

}  // namespace labbra::lipreading
