// The expression match (expressions.h): bounded least squares of FAP values against the scanned
// head's expression shapes, on the engine's own rig, and the report and figures of it.
#include "labbra/fitting/expressions.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iterator>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <queue>
#include <sstream>
#include <thread>

#include "fitting_embedded.h"
#include "labbra/face/deform.h"
#include "labbra/face/scanned_head.h"
#include "labbra/gpu/render.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/files.h"
#include "media/image_draw.h"

namespace labbra::fit {

namespace {

constexpr float kLipRegionGeodesicMm = 15.f;  // the radius around landmarks 48-67
constexpr float kLipRmsTargetMm = 1.f;

// The shapes that carry the target (lip RMS <= 1 mm).
bool hasTarget(const std::string& shape) {
    static const char* const targeted[] = {"jawOpen",      "jawOpen+mouthClose", "mouthFunnel",    "mouthPucker",
                                           "mouthSmile_L", "mouthSmile_R",       "mouthStretch_L", "mouthStretch_R"};
    return std::count(std::begin(targeted), std::end(targeted), shape) > 0;
}

std::vector<std::string> splitShape(const std::string& shape) {
    std::vector<std::string> parts;
    std::stringstream in(shape);
    for (std::string part; std::getline(in, part, '+');) parts.push_back(part);
    return parts;
}

// Which FAP set a shape is fitted with, and how its figure is framed.
bool isMouthShape(const std::string& shape) { return shape.starts_with("mouth") || shape.starts_with("jaw"); }
bool isEyeShape(const std::string& shape) { return shape.starts_with("brow") || shape.starts_with("eye"); }

// The FAPs a shape may use and their bounds, as distances in mm (or none): what a face can do,
// wider than any scan, so the bound rarely decides. Unidirectional FAPs start at 0.
struct FapRange {
    int first, last;
    float mm;
};
// The mouth and jaw: the inner and outer lip contours (4-13, 51-60), the jaw (3, 14, 15), the
// lips' protrusion (16, 17), the chin (18) and the cheeks (39-42), which a smile lifts.
constexpr FapRange kMouthFaps[] = {{3, 3, 30.f},   {4, 13, 15.f},  {14, 15, 10.f}, {16, 17, 15.f},
                                   {18, 18, 10.f}, {39, 42, 10.f}, {51, 60, 15.f}};
// The eyes and brows: the lids (19-22) and the brows (31-38).
constexpr FapRange kEyeFaps[] = {{19, 22, 15.f}, {31, 38, 15.f}};
constexpr FapRange kNoseFaps[] = {{61, 64, 10.f}};

std::vector<ExpressionFapBound> boundsFor(const std::string& shape, const Fapu& fapu) {
    std::vector<FapRange> ranges;
    const bool mouth = isMouthShape(shape), eyes = isEyeShape(shape);
    if (mouth || !eyes) ranges.insert(ranges.end(), std::begin(kMouthFaps), std::end(kMouthFaps));
    if (eyes || !mouth) ranges.insert(ranges.end(), std::begin(kEyeFaps), std::end(kEyeFaps));
    if (!mouth && !eyes) ranges.insert(ranges.end(), std::begin(kNoseFaps), std::end(kNoseFaps));
    std::vector<ExpressionFapBound> bounds;
    for (const FapRange& r : ranges)
        for (int n = r.first; n <= r.last; ++n) {
            const FapInfo& info = fapInfo(n);
            const float unit = fapu.unitSize(info.unit);
            const float limit = unit > 0.f ? r.mm / unit : 0.f;
            bounds.push_back({n, info.bidirectional ? -limit : 0.f, limit});
        }
    return bounds;
}

// Contiguous runs of a sorted vertex list, for the deformer's range calls.
std::vector<std::pair<uint32_t, uint32_t>> runsOf(const std::vector<uint32_t>& sorted) {
    std::vector<std::pair<uint32_t, uint32_t>> runs;
    for (uint32_t v : sorted) {
        if (!runs.empty() && runs.back().second == v)
            ++runs.back().second;
        else
            runs.push_back({v, v + 1});
    }
    return runs;
}

// The fit's residuals: for each fitted vertex, its weight times (deformed - scanned), in mm. The
// parameters are the FAP values over their bound's magnitude (each in [-1, 1]); the Jacobian is
// by central differences (one-sided at a bound), its columns spread over threads.
class ShapeResiduals : public ceres::CostFunction {
public:
    ShapeResiduals(const DeformRig& rig, const std::vector<uint32_t>& vertices, const std::vector<double>& weights,
                   const std::vector<Vec3>& target, const std::vector<ExpressionFapBound>& bounds, int threads)
        : rig_(rig),
          vertices_(vertices),
          runs_(runsOf(vertices)),
          weights_(weights),
          target_(target),
          bounds_(bounds),
          threads_(std::max(1, threads)) {
        set_num_residuals(int(vertices.size() * 3));
        mutable_parameter_block_sizes()->push_back(int(bounds.size()));
        for (const auto& b : bounds) scale_.push_back(std::max(std::abs(b.lower), std::abs(b.upper)));
    }

    FapFrame frameOf(const double* p) const {
        FapFrame frame;
        for (size_t j = 0; j < bounds_.size(); ++j) frame[bounds_[j].fap] = float(p[j] * scale_[j]);
        return frame;
    }

    void residualsAt(const double* p, double* out, std::vector<Vec3>& positions) const {
        const gpu::FrameData data = makeFrameData(rig_, frameOf(p));
        for (const auto& [begin, end] : runs_) deformPositions(rig_, data, positions, begin, end);
        for (size_t i = 0; i < vertices_.size(); ++i) {
            const Vec3 d = positions[vertices_[i]] - target_[i];
            for (int c = 0; c < 3; ++c) out[3 * i + size_t(c)] = weights_[i] * double(d[c]);
        }
    }

    bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
        const double* p = parameters[0];
        const size_t n = bounds_.size(), m = vertices_.size() * 3;
        std::vector<Vec3> positions(rig_.vertexCount);
        residualsAt(p, residuals, positions);
        if (!jacobians || !jacobians[0]) return true;
        double* jac = jacobians[0];  // row-major: m rows of n
        auto column = [&](size_t j, std::vector<Vec3>& buffer, std::vector<double>& plus, std::vector<double>& minus) {
            constexpr double h = 2e-3;  // of the bound: ~0.03 mm for a 15 mm bound, well above float noise
            std::vector<double> q(p, p + n);
            const double lo = bounds_[j].lower / scale_[j], hi = bounds_[j].upper / scale_[j];
            const double up = std::min(p[j] + h, std::max(hi, p[j])), down = std::max(p[j] - h, std::min(lo, p[j]));
            q[j] = up;
            residualsAt(q.data(), plus.data(), buffer);
            q[j] = down;
            residualsAt(q.data(), minus.data(), buffer);
            const double span = up - down;
            for (size_t r = 0; r < m; ++r) jac[r * n + j] = span > 0 ? (plus[r] - minus[r]) / span : 0.0;
        };
        const size_t workers = std::min<size_t>(size_t(threads_), n);
        std::vector<std::thread> pool;
        for (size_t w = 0; w < workers; ++w)
            pool.emplace_back([&, w] {
                std::vector<Vec3> buffer(rig_.vertexCount);
                std::vector<double> plus(m), minus(m);
                for (size_t j = w; j < n; j += workers) column(j, buffer, plus, minus);
            });
        for (auto& t : pool) t.join();
        return true;
    }

    const std::vector<double>& scales() const { return scale_; }

private:
    const DeformRig& rig_;
    const std::vector<uint32_t>& vertices_;
    std::vector<std::pair<uint32_t, uint32_t>> runs_;
    const std::vector<double>& weights_;
    const std::vector<Vec3>& target_;
    const std::vector<ExpressionFapBound>& bounds_;
    std::vector<double> scale_;
    int threads_;
};

struct FittingSetup {
    Face face;
    DeformRig rig;
    ScannedHeadSummary head;
    std::vector<uint32_t> lipRegion, faceRegion;  // sorted
};

Result<FittingSetup> makeSetup(const ExpressionFitOptions& options) {
    FittingSetup s;
    ScannedHeadOptions headOptions;
    headOptions.dataDirectory = options.dataDirectory;
    headOptions.identity = options.identity;
    auto face = makeScannedHead(headOptions, &s.head);
    if (!face) return face.error();
    s.face = std::move(face.value());
    if (!options.zonesPath.empty()) {
        auto text = readFile(options.zonesPath);
        if (!text) return text.error();
        auto zones = parseZoneSet(*text, options.zonesPath, s.face.description);
        if (!zones) return zones.error();
        s.face.zones = std::move(zones.value());
        if (auto st = validateFace(s.face); !st) return st.error();
    }
    auto rig = buildRig(s.face);
    if (!rig) return rig.error();
    s.rig = std::move(rig.value());
    std::string text, source;
    if (options.lipRegionPath.empty()) {
        text = std::string(embedded::ict_lip_region_json());
        source = "fitting/data/ict_lip_region.json";
    } else {
        auto read = readFile(options.lipRegionPath);
        if (!read) return read.error();
        text = std::move(read.value());
        source = options.lipRegionPath;
    }
    auto lips = parseLipRegion(text, source, s.head.vertexCount);
    if (!lips) return lips.error();
    s.lipRegion = std::move(lips.value());
    for (const ScannedHeadPart& part : s.head.parts)
        if (part.name == "face")
            for (size_t v = part.firstVertex; v < part.firstVertex + part.vertexCount; ++v)
                s.faceRegion.push_back(uint32_t(v));
    if (s.faceRegion.empty()) return makeError("the vendored head has no part named \"face\"");
    std::vector<uint32_t> merged;
    std::set_union(s.faceRegion.begin(), s.faceRegion.end(), s.lipRegion.begin(), s.lipRegion.end(),
                   std::back_inserter(merged));
    s.faceRegion = std::move(merged);
    return s;
}

Result<std::vector<Vec3>> scanOf(const std::string& shape, const ExpressionFitOptions& options, size_t vertexCount) {
    std::vector<Vec3> sum(vertexCount, Vec3{0.f});
    ScannedHeadOptions headOptions;
    headOptions.dataDirectory = options.dataDirectory;
    for (const std::string& part : splitShape(shape)) {
        auto d = scannedHeadShape(part, headOptions);
        if (!d) return makeError("shape " + shape + ": " + d.error().message);
        for (size_t v = 0; v < std::min(d->size(), vertexCount); ++v) sum[v] += (*d)[v];
    }
    return sum;
}

float rmsOver(const std::vector<uint32_t>& vertices, const std::vector<float>& values) {
    double s = 0.0;
    for (uint32_t v : vertices) s += double(values[v]) * values[v];
    return vertices.empty() ? 0.f : float(std::sqrt(s / double(vertices.size())));
}
float maxOver(const std::vector<uint32_t>& vertices, const std::vector<float>& values) {
    float m = 0.f;
    for (uint32_t v : vertices) m = std::max(m, values[v]);
    return m;
}

Result<ExpressionFitResult> fitShape(const FittingSetup& s, const std::string& shape,
                                     const ExpressionFitOptions& options) {
    ExpressionFitResult result;
    result.shape = shape;
    result.heldOut = !expressionShapeTunable(shape);
    const size_t n = s.rig.vertexCount;
    auto scan = scanOf(shape, options, n);
    if (!scan) return scan.error();
    result.scanDisplacementMm = std::move(scan.value());
    result.bounds = boundsFor(shape, s.face.fapu);

    std::vector<bool> inLips(n, false);
    for (uint32_t v : s.lipRegion) inLips[v] = true;
    std::vector<double> weights;
    std::vector<Vec3> target;
    for (uint32_t v : s.faceRegion) {
        weights.push_back(inLips[v] ? 1.0 : std::sqrt(double(options.faceWeight)));
        target.push_back(s.face.mesh.positions[v] + result.scanDisplacementMm[v]);
    }
    const auto residuals =
        std::make_unique<ShapeResiduals>(s.rig, s.faceRegion, weights, target, result.bounds, options.threads);
    const std::vector<double>& scales = residuals->scales();
    // Bounded Levenberg-Marquardt from a start; the better of two starts is kept: every FAP at
    // 0, and the shape's main mover alone at its best (the small, local lip and brow FAPs can
    // otherwise settle first and hold the jaw or the lids half way).
    auto solveFrom = [&](std::vector<double> p, ceres::Solver::Summary& summary) {
        ceres::Problem::Options po;
        po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
        ceres::Problem problem(po);
        problem.AddResidualBlock(residuals.get(), nullptr, p.data());
        for (size_t j = 0; j < result.bounds.size(); ++j) {
            problem.SetParameterLowerBound(p.data(), int(j), result.bounds[j].lower / scales[j]);
            problem.SetParameterUpperBound(p.data(), int(j), result.bounds[j].upper / scales[j]);
        }
        ceres::Solver::Options so;
        so.minimizer_type = ceres::TRUST_REGION;
        so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
        so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
        so.max_num_iterations = options.maxIterations;
        so.function_tolerance = 1e-7;
        so.parameter_tolerance = 1e-7;
        so.logging_type = ceres::SILENT;
        so.minimizer_progress_to_stdout = false;
        so.num_threads = 1;
        ceres::Solve(so, &problem, &summary);
        return p;
    };
    std::vector<std::vector<double>> starts{std::vector<double>(result.bounds.size(), 0.0)};
    {
        // The shape's main mover alone (the jaw for the mouth, the upper lids for the eyes), at
        // the best of 16 fractions of its bound, as a second start.
        std::vector<size_t> movers;
        for (size_t j = 0; j < result.bounds.size(); ++j)
            if (result.bounds[j].fap == 3 || result.bounds[j].fap == 19 || result.bounds[j].fap == 20)
                movers.push_back(j);
        std::vector<double> r(weights.size() * 3);
        std::vector<Vec3> buffer(n);
        double best = INFINITY;
        int bestK = 0;
        for (int k = 0; k <= 16 && !movers.empty(); ++k) {
            std::vector<double> p(result.bounds.size(), 0.0);
            for (size_t j : movers) p[j] = double(result.bounds[j].upper) / scales[j] * k / 16.0;
            residuals->residualsAt(p.data(), r.data(), buffer);
            double cost = 0.0;
            for (double x : r) cost += x * x;
            if (cost < best) best = cost, bestK = k;
        }
        if (bestK > 0) {
            std::vector<double> p(result.bounds.size(), 0.0);
            for (size_t j : movers) p[j] = double(result.bounds[j].upper) / scales[j] * bestK / 16.0;
            starts.push_back(p);
        }
    }
    std::vector<double> p;
    double bestCost = INFINITY;
    for (const auto& start : starts) {
        ceres::Solver::Summary summary;
        auto solved = solveFrom(start, summary);
        if (!summary.IsSolutionUsable()) return makeError("shape " + shape + ": the fit failed: " + summary.message);
        result.iterations += int(summary.iterations.size()) - 1;
        if (summary.final_cost < bestCost) {
            bestCost = summary.final_cost;
            p = std::move(solved);
            result.termination = ceres::TerminationTypeToString(summary.termination_type);
        }
    }
    result.starts = int(starts.size());

    FapFrame frame;
    for (size_t j = 0; j < result.bounds.size(); ++j) {
        result.faps.push_back(float(p[j] * scales[j]));
        frame[result.bounds[j].fap] = result.faps.back();
    }
    std::vector<Vec3> positions, normals;
    deform(s.rig, frame, positions, normals);
    result.errorMm.assign(n, 0.f);
    std::vector<float> scanMm(n, 0.f);
    for (uint32_t v : s.faceRegion) {
        result.errorMm[v] = length(positions[v] - (s.face.mesh.positions[v] + result.scanDisplacementMm[v]));
        scanMm[v] = length(result.scanDisplacementMm[v]);
    }
    result.lipRmsMm = rmsOver(s.lipRegion, result.errorMm);
    result.lipMaxMm = maxOver(s.lipRegion, result.errorMm);
    result.faceRmsMm = rmsOver(s.faceRegion, result.errorMm);
    result.faceMaxMm = maxOver(s.faceRegion, result.errorMm);
    result.scanLipRmsMm = rmsOver(s.lipRegion, scanMm);
    result.scanFaceRmsMm = rmsOver(s.faceRegion, scanMm);
    return result;
}

double round3(double v) { return std::round(v * 1e3) / 1e3; }

}  // namespace

std::vector<std::string> defaultExpressionShapes() {
    return {"jawOpen",        "jawOpen+mouthClose", "mouthFunnel",      "mouthPucker",      "mouthSmile_L",
            "mouthSmile_R",   "mouthStretch_L",     "mouthStretch_R",   "mouthPress_L",     "mouthPress_R",
            "mouthRollLower", "mouthRollUpper",     "mouthLowerDown_L", "mouthLowerDown_R", "mouthUpperUp_L",
            "mouthUpperUp_R", "mouthFrown_L",       "mouthFrown_R",     "browInnerUp_L",    "browInnerUp_R",
            "browDown_L",     "browDown_R",         "eyeBlink_L",       "eyeBlink_R"};
}

bool expressionShapeTunable(const std::string& shape) {
    return shape == "jawOpen" || shape == "mouthFunnel" ||
           (shape.size() > 2 && shape.compare(shape.size() - 2, 2, "_L") == 0 && shape.find('+') == std::string::npos);
}

bool ExpressionFitOptions::isValid(std::string* why) const {
    auto fail = [&](const std::string& m) {
        if (why) *why = m;
        return false;
    };
    if (shapes.empty()) return fail("expressions: no shapes to fit");
    if (!(faceWeight >= 0.f && faceWeight <= 1.f)) return fail("expressions: face weight must be within [0, 1]");
    if (maxIterations < 1 || maxIterations > 1000) return fail("expressions: iterations must be within [1, 1000]");
    if (threads < 1 || threads > 256) return fail("expressions: threads must be within [1, 256]");
    for (float c : identity)
        if (!(std::abs(c) <= kIdentityCoefficientLimit)) return fail("expressions: identity coefficient out of range");
    return true;
}

Result<std::vector<uint32_t>> deriveLipRegion(const std::string& dataDirectory) {
    ScannedHeadOptions headOptions;
    headOptions.dataDirectory = dataDirectory;
    ScannedHeadSummary head;
    auto face = makeScannedHead(headOptions, &head);
    if (!face) return face.error();
    const FaceMesh& mesh = face->mesh;
    const ScannedHeadPart* facePart = nullptr;
    for (const ScannedHeadPart& p : head.parts)
        if (p.name == "face") facePart = &p;
    if (!facePart || head.landmarks68.size() != 68)
        return makeError("the vendored head lacks its face part or landmarks");
    auto inFace = [&](uint32_t v) {
        return v >= facePart->firstVertex && v < facePart->firstVertex + facePart->vertexCount;
    };
    // The face skin's edges, each once, for Dijkstra from the lip landmarks.
    std::vector<std::vector<std::pair<uint32_t, float>>> edges(mesh.vertexCount());
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = mesh.indices[t + size_t(k)], b = mesh.indices[t + size_t((k + 1) % 3)];
            if (!inFace(a) || !inFace(b)) continue;
            const float d = length(mesh.positions[a] - mesh.positions[b]);
            edges[a].push_back({b, d});
            edges[b].push_back({a, d});
        }
    std::vector<float> distance(mesh.vertexCount(), INFINITY);
    using Item = std::pair<float, uint32_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
    for (int l = 48; l <= 67; ++l) {
        const auto v = uint32_t(head.landmarks68[size_t(l)]);
        distance[v] = 0.f;
        open.push({0.f, v});
    }
    while (!open.empty()) {
        const auto [d, v] = open.top();
        open.pop();
        if (d > distance[v]) continue;
        for (const auto& [w, length] : edges[v])
            if (d + length < distance[w] && d + length <= kLipRegionGeodesicMm) {
                distance[w] = d + length;
                open.push({distance[w], w});
            }
    }
    const int upper = face->description.findRegion("upper_lip"), lower = face->description.findRegion("lower_lip");
    std::vector<uint32_t> region;
    for (uint32_t v = 0; v < head.vertexCount; ++v) {
        const int r = face->description.vertexRegion[v];
        const bool innerLip = !inFace(v) && (r == upper || r == lower);
        if (distance[v] <= kLipRegionGeodesicMm || innerLip) region.push_back(v);
    }
    return region;
}

std::string writeLipRegion(const std::vector<uint32_t>& vertices) {
    nlohmann::ordered_json root;
    root["format"] = "labbra-vertex-set";
    root["about"] =
        "The lip region of the expression match (docs/expressions.md): the vendored head's face skin within 15 mm, "
        "along the mesh's edges, of the Multi-PIE lip landmarks 48-67, and the inner lips (the rig's upper_lip and "
        "lower_lip regions beyond the face part). Written by `labbra evaluate expressions --write-lip-region`.";
    root["vertices"] = vertices;
    std::string text = root.dump();
    return text + "\n";
}

Result<std::vector<uint32_t>> parseLipRegion(std::string_view text, std::string_view sourceName, size_t vertexCount) {
    const std::string source(sourceName);
    nlohmann::json root = nlohmann::json::parse(text, nullptr, false);
    if (root.is_discarded() || !root.is_object()) return makeError(source + ": not a JSON object");
    // (value() would throw on a format that is not a string: checked by type first.)
    if (!root.contains("format") || !root["format"].is_string() ||
        root["format"].get<std::string>() != "labbra-vertex-set")
        return makeError(source + ": format: expected \"labbra-vertex-set\"");
    if (!root.contains("vertices") || !root["vertices"].is_array() || root["vertices"].empty())
        return makeError(source + ": vertices: expected an array of vertex indices");
    std::vector<uint32_t> vertices;
    const auto& list = root["vertices"];
    for (size_t i = 0; i < list.size(); ++i) {
        if (!list[i].is_number_integer() || list[i].get<int64_t>() < 0 || list[i].get<uint64_t>() >= vertexCount)
            return makeError(source + ": vertices[" + std::to_string(i) + "]: expected a vertex index below " +
                             std::to_string(vertexCount));
        const auto v = list[i].get<uint32_t>();
        if (!vertices.empty() && v <= vertices.back())
            return makeError(source + ": vertices[" + std::to_string(i) + "]: not ascending");
        vertices.push_back(v);
    }
    return vertices;
}

Result<ExpressionReport> evaluateExpressions(const ExpressionFitOptions& options) {
    std::string why;
    if (!options.isValid(&why)) return makeError(why);
    auto names = scannedHeadShapeNames({options.dataDirectory, {}});
    if (!names) return names.error();
    for (const std::string& shape : options.shapes) {
        const auto parts = splitShape(shape);
        if (parts.empty()) return makeError("expressions: an empty shape name");
        for (const std::string& part : parts)
            if (!std::count(names->begin(), names->end(), part))
                return makeError("expressions: shape '" + part + "' is not one of the vendored head's " +
                                 std::to_string(names->size()) + " (e.g. jawOpen, mouthSmile_L, eyeBlink_R)");
        if (shape == "mouthClose")
            return makeError("expressions: mouthClose is a corrective for jawOpen: score jawOpen+mouthClose");
    }
    auto setup = makeSetup(options);
    if (!setup) return setup.error();
    ExpressionReport report;
    report.face = "ict_head";
    if (!options.identity.empty())
        report.face += " (an identity of " + std::to_string(setup->head.identityModes) + " modes)";
    report.lipRegionVertices = setup->lipRegion.size();
    report.faceRegionVertices = setup->faceRegion.size();
    report.faceWeight = options.faceWeight;
    for (const std::string& shape : options.shapes) {
        auto fit = fitShape(*setup, shape, options);
        if (!fit) return fit.error();
        report.shapes.push_back(std::move(fit.value()));
    }
    return report;
}

std::string ExpressionReport::briefReport() const {
    std::string out = "expressions on " + face + ": lip region " + std::to_string(lipRegionVertices) +
                      " vertices, face region " + std::to_string(faceRegionVertices) + "\n";
    char line[200];
    std::snprintf(line, sizeof line, "  %-22s %8s %8s %9s %9s %13s  %s\n", "shape", "lip rms", "lip max", "face rms",
                  "face max", "scan lip rms", "target 1 mm");
    out += line;
    for (const ExpressionFitResult& r : shapes) {
        std::snprintf(line, sizeof line, "  %-22s %8.2f %8.2f %9.2f %9.2f %13.2f  %s\n",
                      (r.shape + (r.heldOut ? " *" : "")).c_str(), r.lipRmsMm, r.lipMaxMm, r.faceRmsMm, r.faceMaxMm,
                      r.scanLipRmsMm, hasTarget(r.shape) ? (r.lipRmsMm <= kLipRmsTargetMm ? "met" : "not met") : "-");
        out += line;
    }
    out += "  (mm; * held out: zones and weights are tuned on the _L shapes, jawOpen and mouthFunnel only)\n";
    return out;
}

std::string ExpressionReport::json() const {
    nlohmann::ordered_json root;
    root["format"] = "labbra-expression-report";
    root["face"] = face;
    root["units"] = "mm; FAP values in the face's FAPU";
    root["lip_region_vertices"] = lipRegionVertices;
    root["face_region_vertices"] = faceRegionVertices;
    root["fit"] = {{"method", "bounded least squares (Ceres, Levenberg-Marquardt), FAPs starting at 0"},
                   {"weights", {{"lip_region", 1.0}, {"rest_of_face", round3(faceWeight)}}}};
    root["target_lip_rms_mm"] = kLipRmsTargetMm;
    nlohmann::ordered_json jshapes = nlohmann::ordered_json::object();
    for (const ExpressionFitResult& r : shapes) {
        nlohmann::ordered_json s;
        s["lip_rms_mm"] = round3(r.lipRmsMm);
        s["lip_max_mm"] = round3(r.lipMaxMm);
        s["face_rms_mm"] = round3(r.faceRmsMm);
        s["face_max_mm"] = round3(r.faceMaxMm);
        s["scan_lip_rms_mm"] = round3(r.scanLipRmsMm);
        s["scan_face_rms_mm"] = round3(r.scanFaceRmsMm);
        nlohmann::ordered_json faps = nlohmann::ordered_json::object(), bounds = nlohmann::ordered_json::object();
        for (size_t j = 0; j < r.bounds.size(); ++j) {
            const std::string name(fapInfo(r.bounds[j].fap).name);
            faps[name] = round3(r.faps[j]);
            bounds[name] = {round3(r.bounds[j].lower), round3(r.bounds[j].upper)};
        }
        s["faps"] = faps;
        s["fap_bounds"] = bounds;
        s["held_out"] = r.heldOut;
        if (hasTarget(r.shape)) s["target_met"] = r.lipRmsMm <= kLipRmsTargetMm;
        s["iterations"] = r.iterations;
        s["starts"] = r.starts;
        s["termination"] = r.termination;
        jshapes[r.shape] = s;
    }
    root["shapes"] = jshapes;
    return root.dump(2) + "\n";
}

namespace {

// A perceptual ramp for the error: dark blue at 0, through teal and yellow, to red at the top.
Vec3 heatColour(float t) {
    t = std::clamp(t, 0.f, 1.f);
    static const Vec3 stops[] = {{0.05f, 0.08f, 0.35f},
                                 {0.05f, 0.45f, 0.55f},
                                 {0.35f, 0.75f, 0.25f},
                                 {0.95f, 0.85f, 0.15f},
                                 {0.85f, 0.12f, 0.08f}};
    const float x = t * 4.f;
    const int i = std::min(3, int(x));
    const float f = x - float(i);
    return stops[i] * (1.f - f) + stops[i + 1] * f;
}

Rgb toRgb(Vec3 linear) {
    auto enc = [](float c) {
        c = std::clamp(c, 0.f, 1.f);
        const float s = c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.f / 2.4f) - 0.055f;
        return uint8_t(std::lround(s * 255.f));
    };
    return {enc(linear.x), enc(linear.y), enc(linear.z)};
}

void blit(Image& into, const Image& from, int x0, int y0) {
    for (int y = 0; y < from.height; ++y)
        std::copy_n(&from.rgba[size_t(y) * size_t(from.width) * 4], size_t(from.width) * 4,
                    &into.rgba[(size_t(y0 + y) * size_t(into.width) + size_t(x0)) * 4]);
}

constexpr float kHeatScaleMm = 3.f;  // the ramp's top

}  // namespace

Result<std::vector<std::string>> writeExpressionReport(const ExpressionReport& report, const ExpressionFitOptions& fit,
                                                       const ExpressionOutputs& outputs) {
    std::vector<std::string> written;
    std::string reportPath = outputs.reportPath;
    if (reportPath.empty() && !outputs.directory.empty()) reportPath = outputs.directory + "/report.json";
    if (!outputs.directory.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(outputs.directory, ec);
        if (ec) return makeError(outputs.directory + ": cannot create the directory: " + ec.message());
        auto setup = makeSetup(fit);
        if (!setup) return setup.error();
        RendererOptions ro;
        ro.validation = outputs.validation;
        auto renderer = Renderer::create(ro);
        if (!renderer) return renderer.error();
        const Face& face = setup->face;
        FaceMesh heat = face.mesh;
        std::vector<bool> inFace(heat.vertexCount(), false);
        for (uint32_t v : setup->faceRegion) inFace[v] = true;
        if (heat.surface.empty()) heat.surface.assign(heat.vertexCount(), kSurfaceDefault);
        if (heat.details.empty()) heat.details.assign(heat.vertexCount(), Vec4{-100.f, 0.f, 2.f, 0.f});
        for (size_t v = 0; v < heat.vertexCount(); ++v)
            if (inFace[v]) {
                heat.surface[v] = Vec4{kMaterialOpaqueOneSided, 0.f, 0.f, -100.f};
                heat.details[v] = Vec4{-100.f, 0.f, 2.f, heat.details[v].w};
            }
        (*renderer)->setFraming(framingOf(face));
        const int size = outputs.figureSize;
        for (const ExpressionFitResult& r : report.shapes) {
            RenderOptions view;
            view.width = view.height = size;
            view.zoom = 1.7f;
            view.lookAtMm = isEyeShape(r.shape) ? Vec3{0.f, 30.f, 60.f} : Vec3{0.f, -50.f, 60.f};
            std::vector<Vec3> scanned = face.mesh.positions, normals;
            for (size_t v = 0; v < std::min(scanned.size(), r.scanDisplacementMm.size()); ++v)
                scanned[v] += r.scanDisplacementMm[v];
            computeNormals(setup->rig, scanned, normals);
            FapFrame frame;
            for (size_t j = 0; j < r.bounds.size(); ++j) frame[r.bounds[j].fap] = r.faps[j];
            std::vector<Vec3> fitted, fittedNormals;
            deform(setup->rig, frame, fitted, fittedNormals);
            if (auto st = (*renderer)->setMesh(face.mesh); !st) return st.error();
            auto scanImage = (*renderer)->render(scanned, normals, view);
            if (!scanImage) return scanImage.error();
            auto fitImage = (*renderer)->render(fitted, fittedNormals, view);
            if (!fitImage) return fitImage.error();
            for (size_t v = 0; v < heat.vertexCount(); ++v)
                if (inFace[v]) {
                    const Vec3 c = heatColour(r.errorMm[v] / kHeatScaleMm);
                    heat.colors[v] = Vec4{c.x, c.y, c.z, 0.f};
                }
            if (auto st = (*renderer)->setMesh(heat); !st) return st.error();
            auto heatImage = (*renderer)->render(fitted, fittedNormals, view);
            if (!heatImage) return heatImage.error();

            const int header = 44, footer = 30;
            Image figure;
            figure.width = size * 3;
            figure.height = size + header + footer;
            figure.rgba.assign(size_t(figure.width) * size_t(figure.height) * 4, 255);
            blit(figure, *scanImage, 0, header);
            blit(figure, *fitImage, size, header);
            blit(figure, *heatImage, 2 * size, header);
            const Rgb ink{30, 30, 30};
            std::ostringstream title;
            title.setf(std::ios::fixed);
            title.precision(2);
            title << r.shape << (r.heldOut ? " (held out)" : "") << ":  lip RMS " << r.lipRmsMm << " mm, max "
                  << r.lipMaxMm << " mm;  face RMS " << r.faceRmsMm << " mm";
            drawText(figure, 8, 6, title.str(), ink, 2);
            drawText(figure, 8, 28, "scan", ink, 1);
            drawText(figure, size + 8, 28, "FAP fit", ink, 1);
            drawText(figure, 2 * size + 8, 28, "distance from the scan", ink, 1);
            // The heat map's ramp, 0 to kHeatScaleMm.
            const int rampX = 2 * size + 24, rampW = size - 80, rampY = header + size + 8;
            for (int x = 0; x < rampW; ++x)
                fillRect(figure, rampX + x, rampY, rampX + x + 1, rampY + 12,
                         toRgb(heatColour(float(x) / float(rampW))));
            drawText(figure, 2 * size + 8, rampY, "0", ink, 1);
            drawText(figure, rampX + rampW + 6, rampY, "3 mm+", ink, 1);
            const std::string path = outputs.directory + "/" + r.shape + ".png";
            if (auto st = writePng(figure, path); !st) return st.error();
            written.push_back(path);
        }
        const auto messages = (*renderer)->validationMessages();
        if (!messages.empty()) return makeError("Vulkan validation: " + messages.front());
    }
    if (!reportPath.empty()) {
        if (auto st = writeFileAtomically(reportPath, report.json()); !st) return st.error();
        written.push_back(reportPath);
    }
    return written;
}

}  // namespace labbra::fit
