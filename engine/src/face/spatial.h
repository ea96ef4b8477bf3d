// Spatial helpers shared by the rigging of faces and the glTF import: a thin-plate-spline warp
// between two sets of corresponding points, and a nearest-vertex search on a uniform grid.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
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

// Nearest vertex by a uniform grid (cells of `cellMm`), searched in growing shells.
class NearestVertex {
public:
    NearestVertex(const std::vector<Vec3>& points, float cellMm) : points_(points), cell_(cellMm) {
        lo_ = glm::vec3(1e30f);
        glm::vec3 hi(-1e30f);
        for (const Vec3& point : points) {
            const glm::vec3 p = toGlm(point);
            lo_ = glm::min(lo_, p);
            hi = glm::max(hi, p);
        }
        dims_ = glm::ivec3(glm::floor((hi - lo_) / cell_)) + 1;
        cells_.resize(size_t(dims_.x) * size_t(dims_.y) * size_t(dims_.z));
        for (size_t i = 0; i < points.size(); ++i) cells_[index(cellOf(toGlm(points[i])))].push_back(uint32_t(i));
    }
    uint32_t operator()(const glm::vec3& q) const {
        const glm::ivec3 c = glm::clamp(cellOf(q), glm::ivec3(0), dims_ - 1);
        float best = 1e30f;
        uint32_t bestIndex = 0;
        const int maxShell = std::max(dims_.x, std::max(dims_.y, dims_.z));
        for (int r = 0; r <= maxShell; ++r) {
            for (int x = c.x - r; x <= c.x + r; ++x)
                for (int y = c.y - r; y <= c.y + r; ++y)
                    for (int z = c.z - r; z <= c.z + r; ++z) {
                        if (std::max(std::abs(x - c.x), std::max(std::abs(y - c.y), std::abs(z - c.z))) != r) continue;
                        if (x < 0 || y < 0 || z < 0 || x >= dims_.x || y >= dims_.y || z >= dims_.z) continue;
                        for (uint32_t i : cells_[index({x, y, z})]) {
                            const glm::vec3 d = toGlm(points_[i]) - q;
                            const float d2 = glm::dot(d, d);
                            if (d2 < best || (d2 == best && i < bestIndex)) {
                                best = d2;
                                bestIndex = i;
                            }
                        }
                    }
            // Done once the shell searched is farther than the best found.
            if (best < 1e30f && std::sqrt(best) < float(r) * cell_) break;
        }
        return bestIndex;
    }

private:
    glm::ivec3 cellOf(const glm::vec3& p) const { return glm::ivec3(glm::floor((p - lo_) / cell_)); }
    size_t index(const glm::ivec3& c) const {
        return (size_t(c.z) * size_t(dims_.y) + size_t(c.y)) * size_t(dims_.x) + size_t(c.x);
    }
    const std::vector<Vec3>& points_;
    float cell_;
    glm::vec3 lo_;
    glm::ivec3 dims_;
    std::vector<std::vector<uint32_t>> cells_;
};

}  // namespace labbra
