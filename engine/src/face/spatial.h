// Spatial helpers shared by the rigging of faces and the glTF import: a thin-plate-spline warp
// between two sets of corresponding points, and an exact nearest-vertex search.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "labbra/util/result.h"
#include "labbra/util/vec.h"
#include "util/glm_bridge.h"

namespace labbra {

// A 3-D thin-plate spline (kernel |r|, plus an affine part) through point pairs src -> dst.
class ThinPlate {
public:
    static Result<ThinPlate> fit(const std::vector<glm::dvec3>& src, const std::vector<glm::dvec3>& dst) {
        const size_t n = src.size();
        if (n < 4) return makeError("at least 4 feature points are needed to place the face");
        const size_t m = n + 4;
        std::vector<double> a(m * m, 0.0), b(m * 3, 0.0);
        double meanK = 0;
        for (size_t i = 0; i < n; ++i)
            for (size_t j = 0; j < n; ++j) {
                a[i * m + j] = glm::length(src[i] - src[j]);
                meanK += a[i * m + j];
            }
        meanK /= double(n * n);
        for (size_t i = 0; i < n; ++i) {
            a[i * m + i] += 1e-6 * meanK;  // a whisper of smoothing keeps coincident points solvable
            const double p[4] = {1.0, src[i].x, src[i].y, src[i].z};
            for (size_t k = 0; k < 4; ++k) {
                a[i * m + n + k] = p[k];
                a[(n + k) * m + i] = p[k];
            }
            for (int c = 0; c < 3; ++c) b[i * 3 + size_t(c)] = dst[i][c];
        }
        // Gaussian elimination with partial pivoting, three right-hand sides.
        for (size_t c = 0; c < m; ++c) {
            size_t piv = c;
            for (size_t r = c + 1; r < m; ++r)
                if (std::fabs(a[r * m + c]) > std::fabs(a[piv * m + c])) piv = r;
            if (std::fabs(a[piv * m + c]) < 1e-12)
                return makeError("the feature points are degenerate (all on a plane or a line?)");
            if (piv != c) {
                for (size_t k = 0; k < m; ++k) std::swap(a[c * m + k], a[piv * m + k]);
                for (size_t k = 0; k < 3; ++k) std::swap(b[c * 3 + k], b[piv * 3 + k]);
            }
            for (size_t r = c + 1; r < m; ++r) {
                const double f = a[r * m + c] / a[c * m + c];
                if (f == 0.0) continue;
                for (size_t k = c; k < m; ++k) a[r * m + k] -= f * a[c * m + k];
                for (size_t k = 0; k < 3; ++k) b[r * 3 + k] -= f * b[c * 3 + k];
            }
        }
        for (size_t c = m; c-- > 0;) {
            for (size_t k = c + 1; k < m; ++k)
                for (size_t q = 0; q < 3; ++q) b[c * 3 + q] -= a[c * m + k] * b[k * 3 + q];
            for (size_t q = 0; q < 3; ++q) b[c * 3 + q] /= a[c * m + c];
        }
        ThinPlate t;
        t.src_ = src;
        t.coefficients_ = std::move(b);
        return t;
    }
    glm::dvec3 operator()(const glm::dvec3& x) const {
        const size_t n = src_.size();
        glm::dvec3 out(0.0);
        for (size_t i = 0; i < n; ++i) {
            const double k = glm::length(x - src_[i]);
            out += k * glm::dvec3(coefficients_[i * 3], coefficients_[i * 3 + 1], coefficients_[i * 3 + 2]);
        }
        const double p[4] = {1.0, x.x, x.y, x.z};
        for (size_t k = 0; k < 4; ++k)
            out += p[k] * glm::dvec3(coefficients_[(n + k) * 3], coefficients_[(n + k) * 3 + 1],
                                     coefficients_[(n + k) * 3 + 2]);
        return out;
    }

private:
    std::vector<glm::dvec3> src_;
    std::vector<double> coefficients_;
};

// The nearest vertex to a point: a k-d tree over the points (split at the median of the widest
// axis), searched branch and bound. Exact, and ties go to the lowest index, so the answer is the
// brute-force one whatever the tree's shape.
class NearestVertex {
public:
    explicit NearestVertex(const std::vector<Vec3>& points) : points_(points) {
        order_.resize(points.size());
        for (size_t i = 0; i < order_.size(); ++i) order_[i] = uint32_t(i);
        axis_.assign(points.size(), 0);
        build(0, order_.size());
    }
    // Index of the nearest point (0 for an empty set).
    uint32_t operator()(const glm::vec3& q) const {
        float best = std::numeric_limits<float>::infinity();
        uint32_t bestIndex = 0;
        search(0, order_.size(), q, best, bestIndex);
        return bestIndex;
    }
    // The distance to the nearest point when it is below `limitMm`, else `limitMm`: branches
    // farther than the limit are never opened (the ambient occlusion probes ask this far from the
    // surface).
    float distanceWithin(const glm::vec3& q, float limitMm) const {
        float best = limitMm * limitMm;
        uint32_t bestIndex = 0;
        search(0, order_.size(), q, best, bestIndex);
        return std::min(std::sqrt(best), limitMm);
    }

private:
    static constexpr size_t kLeafSize = 8;
    float coordinate(uint32_t i, int axis) const { return toGlm(points_[i])[axis]; }
    void build(size_t lo, size_t hi) {
        if (hi - lo <= kLeafSize) return;
        glm::vec3 low(std::numeric_limits<float>::infinity()), high(-std::numeric_limits<float>::infinity());
        for (size_t k = lo; k < hi; ++k) {
            low = glm::min(low, toGlm(points_[order_[k]]));
            high = glm::max(high, toGlm(points_[order_[k]]));
        }
        const glm::vec3 extent = high - low;
        const int axis = extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
        const size_t mid = lo + (hi - lo) / 2;
        std::nth_element(order_.begin() + std::ptrdiff_t(lo), order_.begin() + std::ptrdiff_t(mid),
                         order_.begin() + std::ptrdiff_t(hi), [&](uint32_t a, uint32_t b) {
                             const float ca = coordinate(a, axis), cb = coordinate(b, axis);
                             return ca < cb || (ca == cb && a < b);
                         });
        axis_[mid] = uint8_t(axis);
        build(lo, mid);
        build(mid + 1, hi);
    }
    void consider(uint32_t i, const glm::vec3& q, float& best, uint32_t& bestIndex) const {
        const glm::vec3 d = toGlm(points_[i]) - q;
        const float d2 = glm::dot(d, d);
        if (d2 < best || (d2 == best && i < bestIndex)) {
            best = d2;
            bestIndex = i;
        }
    }
    void search(size_t lo, size_t hi, const glm::vec3& q, float& best, uint32_t& bestIndex) const {
        if (hi - lo <= kLeafSize) {
            for (size_t k = lo; k < hi; ++k) consider(order_[k], q, best, bestIndex);
            return;
        }
        const size_t mid = lo + (hi - lo) / 2;
        const int axis = axis_[mid];
        consider(order_[mid], q, best, bestIndex);
        const float offset = q[axis] - coordinate(order_[mid], axis);
        // The near side first; the far side only if the splitting plane is within the best
        // distance (<=: an equally near point with a lower index may lie there).
        if (offset < 0.f) {
            search(lo, mid, q, best, bestIndex);
            if (offset * offset <= best) search(mid + 1, hi, q, best, bestIndex);
        } else {
            search(mid + 1, hi, q, best, bestIndex);
            if (offset * offset <= best) search(lo, mid, q, best, bestIndex);
        }
    }
    const std::vector<Vec3>& points_;
    std::vector<uint32_t> order_;
    std::vector<uint8_t> axis_;  // the split axis of the node whose median sits at this position
};

}  // namespace labbra
