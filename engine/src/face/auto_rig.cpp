// Automatic rigging (labbra/face/auto_rig.h). The order matters: feature points first (they place
// the template warp), then regions (the warp, corrected by parts and shapes), then the feature
// points that need regions (the tongue), pivots, FAPUs and zones.
#include "labbra/face/auto_rig.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <optional>
#include <queue>
#include <tuple>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "embedded_data.h"
#include "face/spatial.h"
#include "labbra/face/deform.h"
#include "labbra/face/head.h"
#include "util/glm_bridge.h"
#include "util/json_reader.h"

namespace labbra {
namespace {

enum class Kind : uint8_t {
    Skin,
    UpperTeeth,
    LowerTeeth,
    GumsTongue,
    ScleraL,
    ScleraR,
    IrisL,
    IrisR,
    LashesL,
    LashesR
};

Kind kindOfPart(const std::string& name) {
    static const std::pair<const char*, Kind> kNames[] = {
        {"upper_teeth", Kind::UpperTeeth}, {"lower_teeth", Kind::LowerTeeth}, {"gums_tongue", Kind::GumsTongue},
        {"sclera_l", Kind::ScleraL},       {"sclera_r", Kind::ScleraR},       {"iris_l", Kind::IrisL},
        {"iris_r", Kind::IrisR},           {"eyelashes_l", Kind::LashesL},    {"eyelashes_r", Kind::LashesR},
        {"eyeball_l", Kind::ScleraL},      {"eyeball_r", Kind::ScleraR}};
    for (const auto& [n, k] : kNames)
        if (name == n) return k;
    return Kind::Skin;
}

// Feature points taken from the Multi-PIE 68-point markup: one landmark, or the midpoint of two
// (the lid centres lie between the markup's two lid points).
struct LandmarkRule {
    const char* point;
    int first, second;  // second = -1: one landmark
};
constexpr LandmarkRule kLandmarkRules[] = {
    {"2.1", 8, -1},   {"2.2", 62, -1},  {"2.3", 66, -1},  {"2.4", 64, -1}, {"2.5", 60, -1},  {"2.6", 63, -1},
    {"2.7", 61, -1},  {"2.8", 65, -1},  {"2.9", 67, -1},  {"2.11", 9, -1}, {"2.12", 7, -1},  {"2.13", 12, -1},
    {"2.14", 4, -1},  {"3.1", 43, 44},  {"3.2", 37, 38},  {"3.3", 46, 47}, {"3.4", 40, 41},  {"3.7", 45, -1},
    {"3.8", 39, -1},  {"3.11", 42, -1}, {"3.12", 36, -1}, {"4.1", 22, -1}, {"4.2", 21, -1},  {"4.3", 24, -1},
    {"4.4", 19, -1},  {"4.5", 26, -1},  {"4.6", 17, -1},  {"8.1", 51, -1}, {"8.2", 57, -1},  {"8.3", 54, -1},
    {"8.4", 48, -1},  {"8.5", 53, -1},  {"8.6", 49, -1},  {"8.7", 56, -1}, {"8.8", 58, -1},  {"8.9", 50, -1},
    {"8.10", 52, -1}, {"9.3", 30, -1},  {"9.4", 31, -1},  {"9.5", 35, -1}, {"9.12", 28, -1}, {"9.15", 33, -1},
};

FeaturePointId fp(const char* name) { return *FeaturePointId::parse(name); }

// Rigid motion p -> R p + t that best maps `from` onto `to` (Horn 1987: the rotation is the unit
// quaternion of the largest eigenvalue of a symmetric 4x4 built from the cross-covariance).
struct RigidFit {
    glm::dmat3 rotation{1.0};
    glm::dvec3 translation{0.0};
    double rmsMm = 0, maxMm = 0;
};

RigidFit fitRigid(const std::vector<glm::dvec3>& from, const std::vector<glm::dvec3>& to) {
    glm::dvec3 cf(0.0), ct(0.0);
    for (size_t i = 0; i < from.size(); ++i) {
        cf += from[i];
        ct += to[i];
    }
    cf /= double(from.size());
    ct /= double(to.size());
    double s[3][3] = {};
    for (size_t i = 0; i < from.size(); ++i) {
        const glm::dvec3 a = from[i] - cf, b = to[i] - ct;
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) s[r][c] += a[r] * b[c];
    }
    double n[4][4] = {{s[0][0] + s[1][1] + s[2][2], s[1][2] - s[2][1], s[2][0] - s[0][2], s[0][1] - s[1][0]},
                      {s[1][2] - s[2][1], s[0][0] - s[1][1] - s[2][2], s[0][1] + s[1][0], s[2][0] + s[0][2]},
                      {s[2][0] - s[0][2], s[0][1] + s[1][0], -s[0][0] + s[1][1] - s[2][2], s[1][2] + s[2][1]},
                      {s[0][1] - s[1][0], s[2][0] + s[0][2], s[1][2] + s[2][1], -s[0][0] - s[1][1] + s[2][2]}};
    // Cyclic Jacobi: the eigenvectors of a symmetric 4x4.
    double v[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    for (int sweep = 0; sweep < 50; ++sweep) {
        double off = 0;
        for (int p = 0; p < 4; ++p)
            for (int q = p + 1; q < 4; ++q) off += n[p][q] * n[p][q];
        if (off < 1e-22) break;
        for (int p = 0; p < 4; ++p)
            for (int q = p + 1; q < 4; ++q) {
                if (std::fabs(n[p][q]) < 1e-300) continue;
                const double theta = (n[q][q] - n[p][p]) / (2 * n[p][q]);
                const double t = (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1));
                const double c = 1 / std::sqrt(t * t + 1), sn = t * c;
                for (int k = 0; k < 4; ++k) {
                    const double a = n[k][p], b = n[k][q];
                    n[k][p] = c * a - sn * b;
                    n[k][q] = sn * a + c * b;
                }
                for (int k = 0; k < 4; ++k) {
                    const double a = n[p][k], b = n[q][k];
                    n[p][k] = c * a - sn * b;
                    n[q][k] = sn * a + c * b;
                }
                for (int k = 0; k < 4; ++k) {
                    const double a = v[k][p], b = v[k][q];
                    v[k][p] = c * a - sn * b;
                    v[k][q] = sn * a + c * b;
                }
            }
    }
    int best = 0;
    for (int k = 1; k < 4; ++k)
        if (n[k][k] > n[best][best]) best = k;
    const double w = v[0][best], x = v[1][best], y = v[2][best], z = v[3][best];
    RigidFit fit;
    // Column-major glm: rotation[c][r].
    fit.rotation[0] = {w * w + x * x - y * y - z * z, 2 * (x * y + w * z), 2 * (x * z - w * y)};
    fit.rotation[1] = {2 * (x * y - w * z), w * w - x * x + y * y - z * z, 2 * (y * z + w * x)};
    fit.rotation[2] = {2 * (x * z + w * y), 2 * (y * z - w * x), w * w - x * x - y * y + z * z};
    fit.translation = ct - fit.rotation * cf;
    double sum = 0;
    for (size_t i = 0; i < from.size(); ++i) {
        const double e = glm::length(fit.rotation * from[i] + fit.translation - to[i]);
        sum += e * e;
        fit.maxMm = std::max(fit.maxMm, e);
    }
    fit.rmsMm = std::sqrt(sum / double(from.size()));
    return fit;
}

// The point of a rigid motion's rotation axis on the plane x = x0: (I - R) c = t, least squares
// in (y, z) (the motion is a rotation about an axis close to x).
std::optional<glm::dvec3> pivotOnPlaneX(const RigidFit& fit, double x0) {
    const glm::dmat3 m = glm::dmat3(1.0) - fit.rotation;
    double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
    for (int row = 0; row < 3; ++row) {
        const double my = m[1][row], mz = m[2][row], t = fit.translation[row] - m[0][row] * x0;
        a11 += my * my;
        a12 += my * mz;
        a22 += mz * mz;
        b1 += my * t;
        b2 += mz * t;
    }
    const double det = a11 * a22 - a12 * a12;
    if (std::fabs(det) < 1e-12) return std::nullopt;
    return glm::dvec3(x0, (b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det);
}

struct Sphere {
    glm::dvec3 centre{0.0};
    double radius = 0, rmsMm = 0;
};

// Algebraic least-squares sphere: |p|^2 + D x + E y + F z + G = 0, solved by normal equations.
std::optional<Sphere> fitSphere(const std::vector<glm::dvec3>& points) {
    if (points.size() < 4) return std::nullopt;
    double a[4][5] = {};
    for (const glm::dvec3& p : points) {
        const double row[4] = {p.x, p.y, p.z, 1.0};
        const double rhs = -glm::dot(p, p);
        for (int r = 0; r < 4; ++r) {
            for (int c = 0; c < 4; ++c) a[r][c] += row[r] * row[c];
            a[r][4] += row[r] * rhs;
        }
    }
    for (int c = 0; c < 4; ++c) {
        int piv = c;
        for (int r = c + 1; r < 4; ++r)
            if (std::fabs(a[r][c]) > std::fabs(a[piv][c])) piv = r;
        if (std::fabs(a[piv][c]) < 1e-12) return std::nullopt;
        for (int k = 0; k < 5; ++k) std::swap(a[c][k], a[piv][k]);
        for (int r = 0; r < 4; ++r) {
            if (r == c) continue;
            const double f = a[r][c] / a[c][c];
            for (int k = c; k < 5; ++k) a[r][k] -= f * a[c][k];
        }
    }
    const double d = a[0][4] / a[0][0], e = a[1][4] / a[1][1], f = a[2][4] / a[2][2], g = a[3][4] / a[3][3];
    Sphere s;
    s.centre = {-d / 2, -e / 2, -f / 2};
    const double r2 = glm::dot(s.centre, s.centre) - g;
    if (!(r2 > 0)) return std::nullopt;
    s.radius = std::sqrt(r2);
    double sum = 0;
    for (const glm::dvec3& p : points) {
        const double err = glm::length(p - s.centre) - s.radius;
        sum += err * err;
    }
    s.rmsMm = std::sqrt(sum / double(points.size()));
    return s;
}

class Rigger {
public:
    Rigger(AutoRigInput& in, const Face& tmpl, AutoRigSummary& summary) : in_(in), tmpl_(tmpl), sum_(summary) {}

    Result<Face> run(const AutoRigOptions& options);

private:
    glm::vec3 pos(int32_t v) const { return toGlm(in_.mesh.positions[size_t(v)]); }
    bool known(const char* p) const { return fpv_[fp(p).denseIndex()] >= 0; }
    // A feature point's position; one not placed yet (a head that gave few, as one rigged from its
    // own shapes does) is where the warp puts the template's, as it will be placed in the end.
    glm::vec3 at(const char* p) const {
        const FeaturePointId id = fp(p);
        const int32_t v = fpv_[id.denseIndex()];
        if (v >= 0) return pos(v);
        if (fromTemplate_ && tmpl_.hasFeaturePoint(id))
            return glm::vec3((*fromTemplate_)(glm::dvec3(toGlm(tmpl_.featurePoint(id)))));
        return glm::vec3(0.f);
    }
    // The height of an eye's corners (3.7 and 3.11 on the left, 3.12 and 3.8 on the right); where
    // the head did not give them (feature points placed from its shapes: the warp places the
    // corners later), its pupil's; else no limit.
    float eyeCornerY(bool left) const {
        const char* outer = left ? "3.7" : "3.12";
        const char* inner = left ? "3.11" : "3.8";
        if (known(outer) && known(inner)) return 0.5f * (at(outer).y + at(inner).y);
        const char* pupil = left ? "3.5" : "3.6";
        if (known(pupil)) return at(pupil).y;
        return -1e30f;
    }
    void set(const char* p, int32_t vertex, std::string how) {
        const int k = fp(p).denseIndex();
        if (fpv_[k] >= 0 || vertex < 0) return;
        fpv_[k] = vertex;
        how_[size_t(k)] = std::move(how);
    }
    // The vertex of `kind` that maximises score (or -1).
    template <class Score>
    int32_t best(Kind kind, Score score) const {
        int32_t bestVertex = -1;
        float bestScore = -1e30f;
        for (size_t v = 0; v < kinds_.size(); ++v) {
            if (kinds_[v] != kind || !drawn_[v]) continue;
            const float s = score(toGlm(in_.mesh.positions[v]));
            if (s > bestScore) {
                bestScore = s;
                bestVertex = int32_t(v);
            }
        }
        return bestVertex;
    }
    // The drawn vertex of `region` that maximises score (or -1).
    template <class Score>
    int32_t bestIn(int region, Score score) const {
        int32_t bestVertex = -1;
        float bestScore = -1e30f;
        for (size_t v = 0; v < kinds_.size(); ++v) {
            if (d_.vertexRegion[v] != region || !drawn_[v]) continue;
            const float s = score(toGlm(in_.mesh.positions[v]));
            if (s > bestScore) {
                bestScore = s;
                bestVertex = int32_t(v);
            }
        }
        return bestVertex;
    }
    // The front-facing skin vertex nearest to (x, y) seen from the front: the largest z among
    // the vertices within `toleranceMm` of the nearest one in the image plane.
    int32_t frontalSnap(float x, float y, float minZ) const {
        float bestD = 1e30f;
        for (size_t v = 0; v < kinds_.size(); ++v) {
            if (kinds_[v] != Kind::Skin || !drawn_[v]) continue;
            const glm::vec3 p = toGlm(in_.mesh.positions[v]);
            if (p.z < minZ) continue;
            bestD = std::min(bestD, std::hypot(p.x - x, p.y - y));
        }
        return best(Kind::Skin, [&](glm::vec3 p) {
            if (p.z < minZ || std::hypot(p.x - x, p.y - y) > bestD + 1.0f) return -1e30f;
            return p.z;
        });
    }
    void classifyVertices();
    void placeFromLandmarks();
    void placeByGeometry();
    void placeTongue();
    void placeEars();
    void splitGumsAndTongue();
    void keepFeaturePointsAtFullWeight(Face& face);
    void measureFapMotions(Face& face);
    Status sealLips(Face& face);
    Status warpRegions();
    void fitJaw();
    void refineByShapes();
    void fitEyeballs();
    void fitLids();
    void fitPupils();

    AutoRigInput& in_;
    const Face& tmpl_;
    AutoRigSummary& sum_;
    std::vector<Kind> kinds_;
    std::vector<bool> drawn_;  // referenced by a triangle
    std::array<int32_t, kFeaturePointCount> fpv_{};
    std::array<std::string, kFeaturePointCount> how_;
    FaceDescription d_;
    std::optional<RigidFit> jaw_;
    std::optional<ThinPlate> toTemplate_, fromTemplate_;
};

void Rigger::classifyVertices() {
    const size_t n = in_.mesh.vertexCount();
    kinds_.assign(n, Kind::Skin);
    if (in_.vertexPart.size() == n) {
        std::vector<Kind> partKinds;
        for (const std::string& name : in_.partNames) partKinds.push_back(kindOfPart(name));
        for (size_t v = 0; v < n; ++v)
            if (in_.vertexPart[v] < partKinds.size()) kinds_[v] = partKinds[in_.vertexPart[v]];
    }
    drawn_.assign(n, false);
    for (uint32_t i : in_.mesh.indices) drawn_[i] = true;
}

void Rigger::placeFromLandmarks() {
    if (in_.landmarks68.size() != 68) return;
    for (const LandmarkRule& rule : kLandmarkRules) {
        const int32_t a = in_.landmarks68[size_t(rule.first)];
        if (rule.second < 0) {
            set(rule.point, a, "landmark " + std::to_string(rule.first));
            continue;
        }
        const glm::vec3 mid = 0.5f * (pos(a) + pos(in_.landmarks68[size_t(rule.second)]));
        const int32_t v = best(Kind::Skin, [&](glm::vec3 p) { return -glm::length(p - mid); });
        set(rule.point, v,
            "landmarks " + std::to_string(rule.first) + "+" + std::to_string(rule.second) + " (midpoint, snapped)");
    }
}

void Rigger::placeByGeometry() {
    // Pupils: the iris straight behind the cornea's apex (the frontmost point of the sclera
    // mesh, which includes the cornea); without a sclera, the frontmost iris vertex. The scan's
    // optical axes diverge about 5 degrees: the apex is not in front of the eyeball centre.
    for (auto [sclera, iris, name] :
         {std::tuple{Kind::ScleraL, Kind::IrisL, "3.5"}, {Kind::ScleraR, Kind::IrisR, "3.6"}}) {
        const int32_t apex = best(sclera, [](glm::vec3 p) { return p.z; });
        if (apex >= 0) {
            const glm::vec3 a = pos(apex);
            set(name,
                best(iris,
                     [a](glm::vec3 p) {
                         return p.z > a.z - 5.f ? -100.f * std::hypot(p.x - a.x, p.y - a.y) + p.z : -1e30f;
                     }),
                "geometry: the iris behind the cornea's apex (the sclera mesh's frontmost point)");
        } else {
            set(name, best(iris, [](glm::vec3 p) { return p.z; }), "geometry: frontmost vertex of the iris");
        }
    }
    // Teeth: the central incisors are the frontmost teeth; their crowns' top and bottom on the
    // midline, where MPEG-4 places 9.8-9.11 (ISO/IEC 14496-2, figure C.1): the extreme point,
    // traded at half a millimetre a millimetre against the distance from the arch's own
    // midline (the mean x of its vertices: a speaker's teeth need not sit under the face's
    // midline). An incisal edge is nearly level across its 8-9 mm, so the lowest vertex alone
    // fell anywhere on it, 2-3 mm off the midline on either tooth (speaker by speaker).
    for (auto [teeth, top, bottom] : {std::tuple{Kind::UpperTeeth, "9.8", "9.10"}, {Kind::LowerTeeth, "9.11", "9.9"}}) {
        const Kind kind = teeth;  // a plain variable: lambdas may not capture structured bindings (clang)
        const int32_t front = best(kind, [](glm::vec3 p) { return p.z; });
        if (front < 0) continue;
        const float zFront = pos(front).z;
        double sumX = 0.0;
        size_t count = 0;
        for (size_t v = 0; v < kinds_.size(); ++v)
            if (kinds_[v] == kind) sumX += double(pos(int32_t(v)).x), ++count;
        const float midX = float(sumX / double(count));
        auto incisor = [&](float sign) {
            return best(kind, [&](glm::vec3 p) {
                const float off = std::fabs(p.x - midX);
                return off < 3.f && p.z > zFront - 4.f ? sign * p.y - 0.5f * off : -1e30f;
            });
        };
        set(top, incisor(1.f), "geometry: highest point of the central incisors' crowns, at the midline");
        set(bottom, incisor(-1.f), "geometry: lowest point of the central incisors' crowns, at the midline");
    }
    if (!(known("2.1") && known("8.2") && known("3.7") && known("3.12") && known("8.3") && known("9.15") &&
          known("9.3") && known("3.1") && known("3.3")))
        return;
    const glm::vec3 chin = at("2.1");
    set("2.10",
        best(Kind::Skin,
             [&](glm::vec3 p) { return std::fabs(p.x) < 1.5f && p.y < at("8.2").y && p.y > chin.y ? p.z : -1e30f; }),
        "geometry: most forward point of the midline between 8.2 and 2.1");
    const float lidOpening = at("3.1").y - at("3.3").y;
    for (auto [outer, inner, lower, upper, lowerOuter, upperOuter] :
         {std::tuple{"3.7", "3.11", "3.3", "3.1", "3.9", "3.13"}, {"3.12", "3.8", "3.4", "3.2", "3.10", "3.14"}}) {
        if (!known(lower) || !known(upper)) continue;
        const float minZ = at(outer).z - 10.f;
        set(lowerOuter, frontalSnap(at(lower).x, at(lower).y - 0.5f * lidOpening, minZ),
            "geometry: below 3.3/3.4 by half the lid opening");
        set(upperOuter, frontalSnap(at(upper).x, at(upper).y + 0.6f * lidOpening, minZ),
            "geometry: above 3.1/3.2 by 0.6 of the lid opening (the lid fold)");
        (void)inner;
    }
    for (auto [eye, corner, centre, bone] : {std::tuple{"3.7", "8.3", "5.1", "5.3"}, {"3.12", "8.4", "5.2", "5.4"}}) {
        const glm::vec3 e = at(eye), m = at(corner);
        set(centre, frontalSnap(0.5f * (e.x + m.x), 0.5f * (e.y + m.y), e.z - 25.f),
            "geometry: midway between the outer eye corner and the mouth corner");
        set(bone, frontalSnap(0.92f * e.x, e.y - 1.6f * lidOpening, e.z - 15.f),
            "geometry: below the outer eye corner by 1.6 lid openings (malar eminence)");
    }
    // The alae: the widest points of the nose between the subnasale and the tip.
    const glm::vec3 sn = at("9.15"), tip = at("9.3");
    for (auto [name, sign] : {std::pair{"9.1", 1.f}, {"9.2", -1.f}})
        set(name,
            best(Kind::Skin,
                 [&, s = sign](glm::vec3 p) {
                     return p.y > sn.y - 2.f && p.y < tip.y && p.z > sn.z - 12.f && std::fabs(p.x) < 25.f ? s * p.x
                                                                                                          : -1e30f;
                 }),
            sign > 0 ? "geometry: leftmost point of the nose wing (alare)"
                     : "geometry: rightmost point of the nose wing (alare)");
    const float intercanthal = known("3.11") && known("3.8") ? at("3.11").x - at("3.8").x : 33.f;
    if (in_.landmarks68.size() == 68) {
        const glm::vec3 nasion = pos(in_.landmarks68[27]);
        set("9.6", frontalSnap(-0.15f * intercanthal, nasion.y - 4.f, nasion.z - 10.f),
            "geometry: beside the nasion (landmark 27), 0.15 intercanthal widths to the right");
        set("9.7", frontalSnap(0.15f * intercanthal, nasion.y - 4.f, nasion.z - 10.f),
            "geometry: beside the nasion (landmark 27), 0.15 intercanthal widths to the left");
        // Trichion: forehead height tr-n = 1.22 n-sn (Farkas, docs/reference/anthropometry.md).
        const float trY = nasion.y + 1.22f * (nasion.y - sn.y);
        set("11.1",
            best(Kind::Skin,
                 [&](glm::vec3 p) {
                     return std::fabs(p.x) < 2.f && p.z > nasion.z - 45.f ? -std::fabs(p.y - trY) : -1e30f;
                 }),
            "measured shape: midline at tr-n = 1.22 n-sn above the nasion");
    }
    if (known("9.12")) {
        const glm::vec3 bump = at("9.12");
        set("9.13", frontalSnap(0.25f * intercanthal, bump.y, bump.z - 12.f), "geometry: beside 9.12, left");
        set("9.14", frontalSnap(-0.25f * intercanthal, bump.y, bump.z - 12.f), "geometry: beside 9.12, right");
    }
    if (known("11.1") && known("4.5") && known("4.6")) {
        const glm::vec3 tr = at("11.1");
        const float dropMm = 0.3f * (tr.y - at("4.5").y);
        set("11.3", frontalSnap(at("4.5").x + 3.f, tr.y - dropMm, at("4.5").z - 30.f),
            "measured shape: temple hairline above the outer brow, 0.3 of the forehead lower than 11.1");
        set("11.2", frontalSnap(at("4.6").x - 3.f, tr.y - dropMm, at("4.6").z - 30.f),
            "measured shape: temple hairline above the outer brow, 0.3 of the forehead lower than 11.1");
    }
    const int32_t top = best(Kind::Skin, [](glm::vec3 p) { return p.y; });
    set("11.4", top, "geometry: highest point of the skull");
    set("11.5", top, "geometry: 11.4 (no hair volume on the scan)");
    const float eyeY = at("3.7").y;
    set("11.6", best(Kind::Skin, [&](glm::vec3 p) { return std::fabs(p.x) < 2.f && p.y > eyeY ? -p.z : -1e30f; }),
        "geometry: most posterior midline point above the eyes (opisthocranion)");
    if (known("2.13"))
        set("7.1",
            best(Kind::Skin,
                 [&](glm::vec3 p) {
                     return std::fabs(p.x) < 2.f && std::fabs(p.y - at("2.13").y) < 12.f ? -p.z : -1e30f;
                 }),
            "geometry: back of the neck on the midline at the height of the jaw corners");
}

void Rigger::placeEars() {
    // The ear regions come from the warp; the feature points are their extremes.
    for (float sign : {1.f, -1.f}) {
        const bool left = sign > 0;
        const int region = d_.findRegion(left ? "ear_l" : "ear_r");
        glm::vec3 c(0.f);
        int count = 0;
        for (size_t v = 0; v < kinds_.size(); ++v)
            if (kinds_[v] == Kind::Skin && drawn_[v] && d_.vertexRegion[v] == region) {
                c += pos(int32_t(v));
                ++count;
            }
        if (count < 10) continue;
        c /= float(count);
        auto ear = [&](auto score) { return bestIn(region, score); };
        set(left ? "10.1" : "10.2", ear([](glm::vec3 p) { return p.y; }), "geometry: top of the ear");
        set(left ? "10.3" : "10.4", ear([](glm::vec3 p) { return -p.z; }), "geometry: back of the ear");
        set(left ? "10.5" : "10.6", ear([](glm::vec3 p) { return -p.y; }), "geometry: bottom of the lobe");
        set(left ? "10.7" : "10.8",
            ear([&](glm::vec3 p) { return p.y < c.y ? -sign * p.x - 0.3f * std::fabs(p.y - c.y) : -1e30f; }),
            "geometry: innermost point of the ear's lower half (lobe attachment)");
        set(left ? "10.9" : "10.10",
            ear([&](glm::vec3 p) { return p.y > c.y ? -sign * p.x - 0.3f * std::fabs(p.y - c.y) : -1e30f; }),
            "geometry: innermost point of the ear's upper half (helix attachment)");
    }
}

Status Rigger::warpRegions() {
    std::vector<glm::dvec3> mine, theirs;
    for (int k = 0; k < kFeaturePointCount; ++k) {
        const FeaturePointId id = FeaturePointId::fromDenseIndex(k);
        if (fpv_[k] < 0 || !tmpl_.hasFeaturePoint(id)) continue;
        mine.push_back(glm::dvec3(pos(fpv_[k])));
        theirs.push_back(glm::dvec3(toGlm(tmpl_.featurePoint(id))));
    }
    auto to = ThinPlate::fit(mine, theirs);
    if (!to) return to.error();
    auto from = ThinPlate::fit(theirs, mine);
    if (!from) return from.error();
    toTemplate_ = std::move(to.value());
    fromTemplate_ = std::move(from.value());
    // Skin takes the nearest template skin vertex's region; parts are set below.
    const FaceDescription& td = tmpl_.description;
    d_.regionNames = td.regionNames;
    // Regions the head's own parts provide are not taken from the template.
    std::vector<std::string> fromParts;
    for (size_t v = 0; v < kinds_.size(); ++v) {
        const char* r = nullptr;
        switch (kinds_[v]) {
            case Kind::UpperTeeth: r = "upper_teeth"; break;
            case Kind::LowerTeeth: r = "lower_teeth"; break;
            case Kind::GumsTongue: r = "tongue"; break;
            case Kind::ScleraL:
            case Kind::IrisL: r = "eyeball_l"; break;
            case Kind::ScleraR:
            case Kind::IrisR: r = "eyeball_r"; break;
            default: break;
        }
        if (r && std::find(fromParts.begin(), fromParts.end(), r) == fromParts.end()) fromParts.push_back(r);
    }
    std::vector<Vec3> skinPoints;
    std::vector<uint16_t> skinRegion;
    for (size_t v = 0; v < tmpl_.mesh.vertexCount(); ++v) {
        const std::string& r = td.regionNames[td.vertexRegion[v]];
        if (std::find(fromParts.begin(), fromParts.end(), r) != fromParts.end()) continue;
        skinPoints.push_back(tmpl_.mesh.positions[v]);
        skinRegion.push_back(td.vertexRegion[v]);
    }
    const NearestVertex nearest(skinPoints);
    const size_t n = in_.mesh.vertexCount();
    d_.vertexRegion.assign(n, 0);
    auto region = [&](const char* name) { return uint16_t(d_.findRegion(name)); };
    for (size_t v = 0; v < n; ++v) {
        switch (kinds_[v]) {
            case Kind::UpperTeeth: d_.vertexRegion[v] = region("upper_teeth"); break;
            case Kind::LowerTeeth: d_.vertexRegion[v] = region("lower_teeth"); break;
            case Kind::ScleraL:
            case Kind::IrisL: d_.vertexRegion[v] = region("eyeball_l"); break;
            case Kind::ScleraR:
            case Kind::IrisR: d_.vertexRegion[v] = region("eyeball_r"); break;
            default: {
                const glm::vec3 q((*toTemplate_)(glm::dvec3(pos(int32_t(v)))));
                d_.vertexRegion[v] = skinRegion[nearest(q)];
            }
        }
    }
    sum_.derived.push_back("regions of the skin from the template through a thin-plate warp on " +
                           std::to_string(mine.size()) + " feature points; parts override");
    return {};
}

void Rigger::fitJaw() {
    auto it = in_.shapes.find("jawOpen");
    if (it == in_.shapes.end() || it->second.size() != in_.mesh.vertexCount()) return;
    std::vector<glm::dvec3> from, to;
    for (size_t v = 0; v < kinds_.size(); ++v)
        if (kinds_[v] == Kind::LowerTeeth) {
            from.push_back(glm::dvec3(pos(int32_t(v))));
            to.push_back(from.back() + glm::dvec3(toGlm(it->second[v])));
        }
    if (from.size() < 10) return;
    const RigidFit fit = fitRigid(from, to);
    // Axis and angle of the rotation; the pivot is the point of the axis on the midline plane.
    const glm::dmat3& r = fit.rotation;
    glm::dvec3 axis(r[1][2] - r[2][1], r[2][0] - r[0][2], r[0][1] - r[1][0]);
    const double sinAngle = glm::length(axis) / 2, cosAngle = (r[0][0] + r[1][1] + r[2][2] - 1) / 2;
    if (glm::length(axis) < 1e-9) return;
    axis = glm::normalize(axis);
    const auto solved = pivotOnPlaneX(fit, 0.0);
    if (!solved) return;
    const glm::dvec3 pivot = *solved;
    jaw_ = fit;
    sum_.jawFitted = true;
    sum_.jawAngleDeg = float(std::atan2(sinAngle, cosAngle) * 180.0 / M_PI);
    sum_.jawFitRmsMm = float(fit.rmsMm);
    sum_.jawFitMaxMm = float(fit.maxMm);
    sum_.jawAxisOffXDeg = float(std::acos(std::min(1.0, std::fabs(axis.x))) * 180.0 / M_PI);
    sum_.jawPivotMm = toVec3(glm::vec3(pivot));
    d_.pivots["jaw_hinge"] = sum_.jawPivotMm;
    char line[200];
    std::snprintf(line, sizeof line,
                  "jaw hinge fitted to the lower teeth in jawOpen: %.1f degrees about an axis %.1f degrees off x, "
                  "through (y, z) = (%.1f, %.1f) mm; residual %.2f mm RMS, %.2f max",
                  sum_.jawAngleDeg, sum_.jawAxisOffXDeg, pivot.y, pivot.z, fit.rmsMm, fit.maxMm);
    sum_.derived.push_back(line);
}

void Rigger::refineByShapes() {
    const size_t n = in_.mesh.vertexCount();
    auto region = [&](const char* name) { return uint16_t(d_.findRegion(name)); };
    auto named = [&](size_t v) -> const std::string& { return d_.regionNames[d_.vertexRegion[v]]; };
    if (jaw_) {
        const auto& jawOpen = in_.shapes.at("jawOpen");
        size_t lips = 0, mouth = 0;
        for (size_t v = 0; v < n; ++v) {
            const glm::dvec3 p(pos(int32_t(v)));
            const double rigid = glm::length(jaw_->rotation * p + jaw_->translation - p);
            if (rigid < 1.0) continue;  // near the hinge: no evidence
            // How much of the jaw's motion the vertex follows in jawOpen.
            const double follow = glm::length(glm::dvec3(toGlm(jawOpen[v]))) / std::max(rigid, 1.0);
            const bool carried = follow > 0.5;
            if (kinds_[v] == Kind::Skin) {
                const std::string& r = named(v);
                if (r == "upper_lip" || r == "lower_lip") {
                    const uint16_t want = carried ? region("lower_lip") : region("upper_lip");
                    lips += d_.vertexRegion[v] != want;
                    d_.vertexRegion[v] = want;
                } else if (r == "mouth_roof" || r == "mouth_floor") {
                    const uint16_t want = carried ? region("mouth_floor") : region("mouth_roof");
                    mouth += d_.vertexRegion[v] != want;
                    d_.vertexRegion[v] = want;
                }
            }
        }
        sum_.derived.push_back("jawOpen: " + std::to_string(lips) + " lip and " + std::to_string(mouth) +
                               " mouth-cavity vertices moved to the jaw's side of the split");
    }
    for (auto [shape, lid, kind] :
         {std::tuple{"eyeBlink_L", "upper_eyelid_l", Kind::LashesL}, {"eyeBlink_R", "upper_eyelid_r", Kind::LashesR}}) {
        auto it = in_.shapes.find(shape);
        if (it == in_.shapes.end() || it->second.size() != n) continue;
        const bool left = kind == Kind::LashesL;
        const char* lower = left ? "lower_eyelid_l" : "lower_eyelid_r";
        const float cornerY = eyeCornerY(left);
        size_t marked = 0;
        for (size_t v = 0; v < n; ++v) {
            const float down = -it->second[v].y;
            if (kinds_[v] == kind) {
                d_.vertexRegion[v] = down > 1.5f ? region(lid) : region(lower);
                continue;
            }
            if (kinds_[v] != Kind::Skin || down < 1.5f || pos(int32_t(v)).y < cornerY) continue;
            if (d_.vertexRegion[v] != region(lid)) ++marked;
            d_.vertexRegion[v] = region(lid);
        }
        sum_.derived.push_back(std::string(shape) + ": " + std::to_string(marked) +
                               " skin vertices that close with the blink added to " + lid);
    }
    // Parts named after a template region (a user's "parts": {"tongue": [...]}) are that region.
    if (in_.vertexPart.size() == n)
        for (size_t v = 0; v < n; ++v) {
            const int labelled = d_.findRegion(in_.partNames[in_.vertexPart[v]]);
            if (labelled >= 0 && kinds_[v] == Kind::Skin) d_.vertexRegion[v] = uint16_t(labelled);
        }
    // Eyelashes without a blink shape follow the nearest lid.
    for (size_t v = 0; v < n; ++v)
        if ((kinds_[v] == Kind::LashesL || kinds_[v] == Kind::LashesR) &&
            named(v).find("eyelid") == std::string::npos) {
            const bool left = kinds_[v] == Kind::LashesL;
            const bool above = pos(int32_t(v)).y > eyeCornerY(left);
            d_.vertexRegion[v] = region(above ? (left ? "upper_eyelid_l" : "upper_eyelid_r")
                                              : (left ? "lower_eyelid_l" : "lower_eyelid_r"));
        }
}

// The gums and the tongue share one part (the kit's "gums and tongue"); FAPs 43-47 must move the
// tongue alone. Within 8 mm of an upper or 4 mm of a lower tooth: the gums, fixed to their teeth
// (the upper ones to the skull, the lower ones to the jaw; which, jawOpen says where it can).
// Farther, below the occlusal plane: the tongue; above it, the palate and the upper gums, except
// what faces up (the back of the tongue rising to the pharynx).
void Rigger::splitGumsAndTongue() {
    const size_t n = in_.mesh.vertexCount();
    std::vector<Vec3> upper, lower;
    for (size_t v = 0; v < n; ++v) {
        if (kinds_[v] == Kind::UpperTeeth) upper.push_back(in_.mesh.positions[v]);
        if (kinds_[v] == Kind::LowerTeeth) lower.push_back(in_.mesh.positions[v]);
    }
    if (upper.empty() || lower.empty() || !known("9.10") || !known("9.11")) return;
    const NearestVertex nearUpper(upper), nearLower(lower);
    std::vector<glm::vec3> normals(n, glm::vec3(0.f));
    for (size_t t = 0; t + 2 < in_.mesh.indices.size(); t += 3) {
        const uint32_t a = in_.mesh.indices[t], b = in_.mesh.indices[t + 1], c = in_.mesh.indices[t + 2];
        const glm::vec3 nn = glm::cross(pos(int32_t(b)) - pos(int32_t(a)), pos(int32_t(c)) - pos(int32_t(a)));
        normals[a] += nn;
        normals[b] += nn;
        normals[c] += nn;
    }
    const float occlusalY = 0.5f * (at("9.10").y + at("9.11").y);
    const uint16_t upperTeeth = uint16_t(d_.findRegion("upper_teeth")),
                   lowerTeeth = uint16_t(d_.findRegion("lower_teeth")), tongue = uint16_t(d_.findRegion("tongue"));
    size_t counts[3] = {0, 0, 0};
    for (size_t v = 0; v < n; ++v) {
        if (kinds_[v] != Kind::GumsTongue) continue;
        const glm::vec3 p = pos(int32_t(v));
        const float du = glm::length(toGlm(upper[nearUpper(p)]) - p), dl = glm::length(toGlm(lower[nearLower(p)]) - p);
        uint16_t r;
        // Where jawOpen shows it, a gum goes with the teeth it moves with: at the front the upper
        // incisors overlap the lower ones, and a distance rule gives the lower gum's labial side
        // to the upper teeth (stretched into a pink strip when the jaw opens).
        const bool gum = (du < 8.f && du < dl + 4.f) || dl < 4.f;
        std::optional<bool> carried;
        if (gum && jaw_) {
            const glm::dvec3 q(p);
            const double rigid = glm::length(jaw_->rotation * q + jaw_->translation - q);
            if (rigid >= 1.0) carried = glm::length(glm::dvec3(toGlm(in_.shapes.at("jawOpen")[v]))) / rigid > 0.5;
        }
        // Else by distance: the upper gums rise higher above their crowns than the lower gums
        // fall below theirs.
        if (carried)
            r = *carried ? lowerTeeth : upperTeeth;
        else if (du < 8.f && du < dl + 4.f)
            r = upperTeeth;
        else if (dl < 4.f)
            r = lowerTeeth;
        else if (p.y > occlusalY && !(glm::length(normals[v]) > 0.f && glm::normalize(normals[v]).y > 0.3f))
            r = upperTeeth;  // the palate and the upper gums' inner side
        else
            r = tongue;
        d_.vertexRegion[v] = r;
        ++counts[r == upperTeeth ? 0 : r == lowerTeeth ? 1 : 2];
    }
    sum_.derived.push_back("gums and tongue: " + std::to_string(counts[0]) + " upper gum and palate, " +
                           std::to_string(counts[1]) + " lower gum and " + std::to_string(counts[2]) +
                           " tongue vertices (distance to the teeth and, for the gums, jawOpen; side of the "
                           "occlusal plane, facing)");
}

void Rigger::placeTongue() {
    const int tongue = d_.findRegion("tongue");
    glm::vec3 c(0.f);
    int count = 0;
    for (size_t v = 0; v < kinds_.size(); ++v)
        if (d_.vertexRegion[v] == tongue && drawn_[v]) {
            c += pos(int32_t(v));
            ++count;
        }
    if (count < 10) return;
    c /= float(count);
    auto onTongue = [&](auto score) { return bestIn(tongue, score); };
    // The floor of the mouth reaches further forward than the tip, below it.
    set("6.1", onTongue([&](glm::vec3 p) { return p.y > c.y ? p.z : -1e30f; }),
        "geometry: frontmost point of the tongue's upper half");
    set("6.2", onTongue([&](glm::vec3 p) { return std::fabs(p.x) < 2.f && std::fabs(p.z - c.z) < 6.f ? p.y : -1e30f; }),
        "geometry: top of the tongue on the midline above its centroid");
    // The borders at the height of the body (just under 6.2), not of the floor of the mouth.
    if (!known("6.2")) return;
    const glm::vec3 body = at("6.2");
    auto border = [&](float sign) {
        return onTongue([&, sign](glm::vec3 p) {
            return std::fabs(p.y - (body.y - 4.f)) < 4.f && std::fabs(p.z - body.z) < 12.f ? sign * p.x : -1e30f;
        });
    };
    int32_t left = border(1.f), right = border(-1.f);
    // A side whose border falls near the midline (a speaker's tongue side there taken for gum,
    // by its distance to the lower teeth) takes the mirror of the other side's: FAP 47 rolls the
    // tongue by its border's distance from the midline.
    std::string leftHow = "geometry: leftmost point of the tongue body at the height of 6.2",
                rightHow = "geometry: rightmost point of the tongue body at the height of 6.2";
    if (left >= 0 && right >= 0) {
        const glm::vec3 l = pos(left), r = pos(right);
        const float reachL = l.x - body.x, reachR = body.x - r.x;
        auto mirrored = [&](glm::vec3 q) {
            const glm::vec3 m(2.f * body.x - q.x, q.y, q.z);
            return onTongue([&](glm::vec3 p) { return -glm::length(p - m); });
        };
        if (reachL < 0.5f * reachR) {
            left = mirrored(r);
            leftHow =
                "geometry: the tongue vertex nearest the mirror of 6.4 (the leftmost at 6.2's height lay near the "
                "midline)";
        } else if (reachR < 0.5f * reachL) {
            right = mirrored(l);
            rightHow =
                "geometry: the tongue vertex nearest the mirror of 6.3 (the rightmost at 6.2's height lay near the "
                "midline)";
        }
    }
    set("6.3", left, leftHow);
    set("6.4", right, rightHow);
}

// The upper lid closes along the path eyeBlink gives it: the rotation that best carries its
// most-moving vertices (the margin) there, about an axis near x through the eye's mid-plane.
// Rotating about the eyeball centre instead lets the cornea's bulge through the closing lid.
void Rigger::fitLids() {
    for (auto [shape, lid, pivotName, eyeName] :
         {std::tuple{"eyeBlink_L", "upper_eyelid_l", "upper_lid_l", "eyeball_l"},
          {"eyeBlink_R", "upper_eyelid_r", "upper_lid_r", "eyeball_r"}}) {
        auto it = in_.shapes.find(shape);
        if (it == in_.shapes.end() || it->second.size() != kinds_.size() || !d_.pivots.count(eyeName)) continue;
        const int region = d_.findRegion(lid);
        float most = 0.f;
        for (size_t v = 0; v < kinds_.size(); ++v)
            if (d_.vertexRegion[v] == region && kinds_[v] == Kind::Skin)
                most = std::max(most, glm::length(toGlm(it->second[v])));
        std::vector<glm::dvec3> from, to;
        for (size_t v = 0; v < kinds_.size(); ++v)
            if (d_.vertexRegion[v] == region && kinds_[v] == Kind::Skin &&
                glm::length(toGlm(it->second[v])) > 0.6f * most) {
                from.push_back(glm::dvec3(pos(int32_t(v))));
                to.push_back(from.back() + glm::dvec3(toGlm(it->second[v])));
            }
        if (from.size() < 6) continue;
        const RigidFit fit = fitRigid(from, to);
        const auto pivot = pivotOnPlaneX(fit, double(d_.pivots[eyeName].x));
        if (!pivot) continue;
        d_.pivots[pivotName] = toVec3(glm::vec3(*pivot));
        char line[200];
        std::snprintf(line, sizeof line,
                      "%s: the lid margin (%zu vertices) closes about (y, z) = (%.1f, %.1f) mm, residual %.2f mm RMS",
                      shape, from.size(), pivot->y, pivot->z, fit.rmsMm);
        sum_.derived.push_back(line);
    }
}

// The pupils' centres from PupilDilate_L/R: the rim moves out from the centre, so the centre is
// the mean of the moved vertices weighted by how far each moves. A scan's pupil may be a ring
// with no vertex at its centre (the ICT iris: 2.7 mm across); 3.5 and 3.6 then lie on the ring,
// and the pupil FAPs' zones are moved onto the centre (Rigger::run, after the zones are set).
void Rigger::fitPupils() {
    for (auto [shape, name] : {std::pair{"PupilDilate_L", "pupil_l"}, {"PupilDilate_R", "pupil_r"}}) {
        auto it = in_.shapes.find(shape);
        if (it == in_.shapes.end() || it->second.size() != kinds_.size()) continue;
        glm::dvec3 sum(0.0);
        double weight = 0.0;
        for (size_t v = 0; v < kinds_.size(); ++v) {
            const double moves = glm::length(glm::dvec3(toGlm(it->second[v])));
            if (moves < 0.05) continue;
            sum += moves * glm::dvec3(pos(int32_t(v)));
            weight += moves;
        }
        if (weight <= 0.0) continue;
        const glm::vec3 centre(sum / weight);
        d_.pivots[name] = toVec3(centre);
        char line[160];
        std::snprintf(line, sizeof line, "%s: the pupil's centre at (%.1f, %.1f, %.1f) mm", shape, centre.x, centre.y,
                      centre.z);
        sum_.derived.push_back(line);
    }
}

void Rigger::fitEyeballs() {
    for (int side = 0; side < 2; ++side) {
        std::vector<glm::dvec3> points;
        for (size_t v = 0; v < kinds_.size(); ++v)
            if (kinds_[v] == (side == 0 ? Kind::ScleraL : Kind::ScleraR)) points.push_back(glm::dvec3(pos(int32_t(v))));
        auto sphere = fitSphere(points);
        if (!sphere) continue;
        sum_.eyeballsFitted = true;
        sum_.eyeballCentreMm[size_t(side)] = toVec3(glm::vec3(sphere->centre));
        sum_.eyeballRadiusMm[size_t(side)] = float(sphere->radius);
        sum_.eyeballFitRmsMm[size_t(side)] = float(sphere->rmsMm);
        d_.pivots[side == 0 ? "eyeball_l" : "eyeball_r"] = toVec3(glm::vec3(sphere->centre));
        char line[160];
        std::snprintf(
            line, sizeof line,
            "eyeball %s: sphere fitted to the sclera, centre (%.1f, %.1f, %.1f) mm, radius %.1f mm, RMS %.2f mm",
            side == 0 ? "left" : "right", sphere->centre.x, sphere->centre.y, sphere->centre.z, sphere->radius,
            sphere->rmsMm);
        sum_.derived.push_back(line);
    }
}

Result<Face> Rigger::run(const AutoRigOptions& options) {
    const size_t n = in_.mesh.vertexCount();
    if (n == 0) return makeError(in_.name + ": the mesh has no vertices");
    if (!in_.vertexPart.empty() && in_.vertexPart.size() != n)
        return makeError(in_.name + ": parts cover " + std::to_string(in_.vertexPart.size()) +
                         " vertices, the mesh has " + std::to_string(n));
    if (!in_.landmarks68.empty() && in_.landmarks68.size() != 68)
        return makeError(in_.name + ": " + std::to_string(in_.landmarks68.size()) + " landmarks, 68 expected");
    for (int32_t l : in_.landmarks68)
        if (l < 0 || size_t(l) >= n)
            return makeError(in_.name + ": landmark vertex " + std::to_string(l) + " is out of range");
    for (int32_t v : in_.featurePointVertex)
        if (v >= 0 && size_t(v) >= n)
            return makeError(in_.name + ": feature point vertex " + std::to_string(v) + " is out of range");
    classifyVertices();
    fpv_ = in_.featurePointVertex;
    for (int k = 0; k < kFeaturePointCount; ++k)
        if (fpv_[k] >= 0) how_[size_t(k)] = "given";
    placeFromLandmarks();
    placeByGeometry();
    if (auto st = warpRegions(); !st) return makeError(in_.name + ": " + st.error().message);
    fitJaw();
    refineByShapes();
    placeEars();
    splitGumsAndTongue();
    placeTongue();
    fitEyeballs();
    fitLids();
    fitPupils();
    // What is still missing comes from the template through the warp, snapped to the nearest
    // vertex of the same region.
    size_t warped = 0;
    std::string warpedList;
    for (int k = 0; k < kFeaturePointCount; ++k) {
        const FeaturePointId id = FeaturePointId::fromDenseIndex(k);
        if (fpv_[k] >= 0 || !tmpl_.hasFeaturePoint(id)) continue;
        const glm::vec3 q((*fromTemplate_)(glm::dvec3(toGlm(tmpl_.featurePoint(id)))));
        const std::string& regionName =
            tmpl_.description
                .regionNames[tmpl_.description.vertexRegion[size_t(tmpl_.description.featurePointVertex[k])]];
        const int region = d_.findRegion(regionName);
        float bestD = 1e30f;
        int32_t bestVertex = -1;
        for (size_t v = 0; v < n; ++v) {
            if (!drawn_[v] || (region >= 0 && d_.vertexRegion[v] != region)) continue;
            const float e = glm::length(pos(int32_t(v)) - q);
            if (e < bestD) {
                bestD = e;
                bestVertex = int32_t(v);
            }
        }
        if (bestVertex < 0) {
            // The region is not on this head: the nearest drawn vertex.
            for (size_t v = 0; v < n; ++v) {
                if (!drawn_[v]) continue;
                const float e = glm::length(pos(int32_t(v)) - q);
                if (e < bestD) {
                    bestD = e;
                    bestVertex = int32_t(v);
                }
            }
        }
        if (bestVertex < 0) continue;
        fpv_[k] = bestVertex;
        how_[size_t(k)] = "warped from the template";
        warpedList += (warped++ ? " " : "") + id.toString();
    }
    if (warped)
        sum_.derived.push_back(std::to_string(warped) +
                               " feature points placed by the warp from the template: " + warpedList);
    for (const auto& [name, pivot] : tmpl_.description.pivots)
        if (!d_.pivots.count(name)) {
            d_.pivots[name] = toVec3(glm::vec3((*fromTemplate_)(glm::dvec3(toGlm(pivot)))));
            sum_.derived.push_back("pivot " + name + " warped from the template");
        }
    // Pivots on a 1/1024 mm grid, as face descriptions write them: a face exported and imported
    // back has the very same rig.
    for (auto& [name, pivot] : d_.pivots) {
        auto r = [](float v) { return std::round(v * 1024.f) / 1024.f; };
        pivot = Vec3{r(pivot.x), r(pivot.y), r(pivot.z)};
    }
    d_.featurePointVertex = fpv_;
    sum_.featurePoints.clear();
    for (const FeaturePointInfo& info : featurePointTable()) {
        const int k = info.id.denseIndex();
        sum_.featurePoints.push_back({info.id, fpv_[k], how_[size_t(k)]});
    }

    Face face;
    face.name = in_.name;
    face.mesh = std::move(in_.mesh);
    face.description = std::move(d_);
    auto fapu = measureFapu(face.mesh, face.description);
    if (!fapu) return makeError(face.name + ": " + fapu.error().message);
    face.fapu = fapu.value();
    if (!options.zonesJson.empty()) {
        auto zones = parseZoneSet(options.zonesJson, options.zonesSourceName, face.description);
        if (!zones) return zones.error();
        face.zones = std::move(zones.value());
    } else {
        face.zones = tmpl_.zones;
        const Fapu& a = face.fapu;
        const Fapu& b = tmpl_.fapu;
        const float s = (a.esMm / b.esMm + a.mnsMm / b.mnsMm + a.mwMm / b.mwMm + a.ensMm / b.ensMm) / 4.f;
        scaleZoneSet(face.zones, s);
        char line[120];
        std::snprintf(line, sizeof line, "zones of all 66 FAPs from the template, scaled by %.3f (mean FAPU ratio)", s);
        sum_.derived.push_back(line);
    }
    // The upper lids close about their fitted pivots (fitLids), when the head has them.
    for (auto [number, pivotName] : {std::pair{19, "upper_lid_l"}, {20, "upper_lid_r"}})
        if (face.zones.faps[size_t(number - 1)] && face.description.pivots.count(pivotName))
            face.zones.faps[size_t(number - 1)]->pivot = pivotName;
    // The pupils dilate about their fitted centres (fitPupils).
    for (auto [number, pivotName] : {std::pair{29, "pupil_l"}, {30, "pupil_r"}}) {
        auto& rig = face.zones.faps[size_t(number - 1)];
        auto centre = face.description.pivots.find(pivotName);
        if (!rig || centre == face.description.pivots.end()) continue;
        for (Zone& zone : rig->zones) zone.offsetMm = centre->second - face.featurePoint(zone.centre);
    }
    keepFeaturePointsAtFullWeight(face);
    measureFapMotions(face);
    if (auto st = validateFace(face); !st) return st.error();
    if (auto st = sealLips(face); !st) return st.error();
    return face;
}

// The lips' protrusion FAPs measured from the head's shapes, where it has them (face.h,
// MeasuredFapMotion). ARKit's mouthRollLower and mouthRollUpper turn a lip in over the teeth:
// its midpoint goes back, its outer border up (the lower lip) or down (the upper), the inner
// edge most of all. Retraction along that path is what /f v/ needs (the lower lip's vermilion
// tucked under the upper incisors, not a full lip pushed back whole), and the same path run
// forward turns the lip out as it protrudes, as the scan's mouthFunnel does (its lower outer
// border drops 2.1 mm a millimetre forward, the rolled-out lower lip 2.0).
void Rigger::measureFapMotions(Face& face) {
    struct Source {
        int fapNumber;
        const char* shape;
        float sign;  // the shape's motion is this sign of the FAP's (+ forward)
    };
    // The scan's quantisation is 0.01 mm: smaller motions are noise, not a measured falloff.
    constexpr float kNoiseMm = 0.02f, kLeastMotionMm = 1.f;
    // And the jaw's: jawOpen shows how much of the mandible's turn each vertex of the skin
    // follows (the chin and the lower lip nearly all of it, the cheeks and the neck less), which
    // the rig takes as the rotation's weights there (deform.cpp, shareOfMeasuredRotation) instead
    // of the template's zone, an ellipsoid's falloff.
    for (const Source& source :
         {Source{16, "mouthRollLower", -1.f}, Source{17, "mouthRollUpper", -1.f}, Source{3, "jawOpen", 1.f}}) {
        auto it = in_.shapes.find(source.shape);
        if (it == in_.shapes.end() || it->second.size() != face.mesh.vertexCount()) continue;
        if (!face.implementsFap(source.fapNumber)) continue;
        const FapInfo& info = fapInfo(source.fapNumber);
        const int32_t fv = face.description.featurePointVertex[size_t(info.featurePoint.denseIndex())];
        if (fv < 0) continue;
        const glm::vec3 dir = toGlm(directionVector(info.direction));
        const float along = source.sign * glm::dot(toGlm(it->second[size_t(fv)]), dir);
        char line[200];
        if (along < kLeastMotionMm) {
            std::snprintf(line, sizeof line,
                          "FAP %d (%s): %s moves feature point %s only %.2f mm along the FAP; its zones are kept",
                          source.fapNumber, std::string(info.name).c_str(), source.shape,
                          info.featurePoint.toString().c_str(), along);
            sum_.derived.push_back(line);
            continue;
        }
        MeasuredFapMotion m;
        m.fapNumber = source.fapNumber;
        m.shape = source.shape;
        m.perMm.resize(face.mesh.vertexCount(), Vec3{0.f});
        size_t moved = 0;
        for (size_t v = 0; v < m.perMm.size(); ++v) {
            const glm::vec3 d = toGlm(it->second[v]);
            if (glm::length(d) < kNoiseMm) continue;
            m.perMm[v] = toVec3(d * (source.sign / along));
            ++moved;
        }
        face.measuredMotions.push_back(std::move(m));
        std::snprintf(line, sizeof line, "FAP %d (%s): motion measured from %s (%zu vertices; %s moves %.2f mm)",
                      source.fapNumber, std::string(info.name).c_str(), source.shape, moved,
                      info.featurePoint.toString().c_str(), along);
        sum_.derived.push_back(line);
    }
}

// MPEG-4's neutral face has the lips in contact (ISO/IEC 14496-2, the neutral face); a scan may
// not (the ICT neutral's inner lips are 0.8 mm apart). The rig closes the gap with the lips' own
// FAPs (4, 5 at the middle, 8, 10 and 9, 11 between middle and corners), half from each lip, and
// the closed shape becomes the neutral mesh.
Status Rigger::sealLips(Face& face) {
    struct Pair {
        const char* upper;
        const char* lower;
        int upperFap, lowerFap;
    };
    const Pair pairs[] = {{"2.2", "2.3", 4, 5}, {"2.6", "2.8", 8, 10}, {"2.7", "2.9", 9, 11}};
    auto vertexOf = [&](const char* p) { return size_t(face.description.featurePointVertex[fp(p).denseIndex()]); };
    float worst = 0.f;
    for (const Pair& pr : pairs) {
        if (!face.implementsFap(pr.upperFap) || !face.implementsFap(pr.lowerFap)) return {};
        worst = std::max(worst, face.mesh.positions[vertexOf(pr.upper)].y - face.mesh.positions[vertexOf(pr.lower)].y);
    }
    if (worst < 0.05f) return {};
    auto rig = buildRig(face);
    if (!rig) return rig.error();
    const float mns = face.fapu.unitSize(FapUnit::MNS);
    FapFrame frame;
    std::vector<Vec3> positions, normals;
    for (int iteration = 0; iteration < 4; ++iteration) {
        deform(*rig, frame, positions, normals);
        for (const Pair& pr : pairs) {
            const float gap = positions[vertexOf(pr.upper)].y - positions[vertexOf(pr.lower)].y;
            frame[pr.upperFap] += 0.5f * gap / mns;  // lower_t_*: the upper lip down
            frame[pr.lowerFap] += 0.5f * gap / mns;  // raise_b_*: the lower lip up
        }
    }
    deform(*rig, frame, positions, normals);
    float left = 0.f;
    for (const Pair& pr : pairs)
        left = std::max(left, std::fabs(positions[vertexOf(pr.upper)].y - positions[vertexOf(pr.lower)].y));
    face.mesh.positions = positions;
    auto fapu = measureFapu(face.mesh, face.description);
    if (!fapu) return fapu.error();
    face.fapu = fapu.value();
    char line[160];
    std::snprintf(line, sizeof line,
                  "lips sealed for the MPEG-4 neutral face: a gap of %.2f mm closed to %.3f mm by FAPs 4, 5, 8-11",
                  worst, left);
    sum_.derived.push_back(line);
    return {};
}

// A translational FAP moves its feature point by value x FAPU (ISO/IEC 14496-2) only if the point
// keeps its region's full weight. Region weights ramp down over a blend distance toward regions of
// lower weight (deform.cpp); where a feature point sits closer than that to such a region (the
// inner lip contour to the mouth cavity, the tongue tip to the gums), its zones blend over less.
void Rigger::keepFeaturePointsAtFullWeight(Face& face) {
    const FaceMesh& m = face.mesh;
    const size_t n = m.vertexCount();
    std::vector<std::vector<uint32_t>> neighbours(n);
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3)
        for (int k = 0; k < 3; ++k) {
            neighbours[m.indices[t + k]].push_back(m.indices[t + (k + 1) % 3]);
            neighbours[m.indices[t + (k + 1) % 3]].push_back(m.indices[t + k]);
        }
    size_t narrowed = 0;
    for (int number = kFirstLowLevelFap; number <= kFapCount; ++number) {
        auto& rig = face.zones.faps[size_t(number - 1)];
        if (!rig || rig->motion != FapMotion::Translate) continue;
        const FeaturePointId id = fapInfo(number).featurePoint;
        if (!face.hasFeaturePoint(id)) continue;
        const uint32_t source = uint32_t(face.description.featurePointVertex[id.denseIndex()]);
        for (Zone& zone : rig->zones) {
            if (!(zone.centre == id) && zone.core > 0.f) {
                // A zone centred elsewhere (the tongue roll's, at the body): widen it until the
                // FAP's own point is inside its core, where the falloff is 1.
                const glm::vec3 q =
                    (toGlm(m.positions[source]) - toGlm(face.featurePoint(zone.centre) + zone.offsetMm)) /
                    toGlm(zone.radiiMm);
                const float reach = glm::length(q) / zone.core;
                if (reach > 1.f) {
                    zone.radiiMm *= reach * 1.02f;
                    ++narrowed;
                }
            }
            std::vector<float> weight(face.description.regionNames.size(), 0.f);
            for (const auto& [name, w] : zone.regionWeights) {
                const int r = face.description.findRegion(name);
                if (r >= 0) weight[size_t(r)] = w;
            }
            const float own = weight[face.description.vertexRegion[source]];
            const float blend = zone.blendMm >= 0.f ? zone.blendMm : face.zones.blendDistanceMm;
            if (own <= 0.f || blend <= 0.f) continue;
            // Dijkstra over the edges from the feature point, up to the blend distance.
            std::map<uint32_t, float> dist{{source, 0.f}};
            std::priority_queue<std::pair<float, uint32_t>, std::vector<std::pair<float, uint32_t>>, std::greater<>>
                queue;
            queue.push({0.f, source});
            float nearestLower = blend;
            while (!queue.empty()) {
                auto [d, u] = queue.top();
                queue.pop();
                if (d > dist[u] || d >= nearestLower) continue;
                if (weight[face.description.vertexRegion[u]] < own) {
                    nearestLower = d;
                    break;
                }
                for (uint32_t v : neighbours[u]) {
                    const float nd = d + glm::length(toGlm(m.positions[u]) - toGlm(m.positions[v]));
                    auto it = dist.find(v);
                    if (nd < nearestLower && (it == dist.end() || nd < it->second)) {
                        dist[v] = nd;
                        queue.push({nd, v});
                    }
                }
            }
            if (nearestLower < blend) {
                zone.blendMm = std::max(0.9f * nearestLower, 0.f);
                ++narrowed;
            }
        }
    }
    if (narrowed)
        sum_.derived.push_back(std::to_string(narrowed) +
                               " zones blend their region borders over less or reach further, so their FAP's feature "
                               "point keeps full weight");
}

}  // namespace

std::vector<std::string> autoRigRegionNames() {
    auto names = json::parseText(embedded::default_head_regions_json(), "engine/data/default_head/regions.json");
    std::vector<std::string> out;
    if (names && names->contains("regions"))
        for (const auto& r : (*names)["regions"]) out.push_back(r.get<std::string>());
    return out;
}

void scaleZoneSet(ZoneSet& zones, float s) {
    auto scaleZone = [&](Zone& z) {
        z.offsetMm *= s;
        z.radiiMm *= s;
        if (z.blendMm > 0) z.blendMm *= s;
    };
    zones.blendDistanceMm *= s;
    for (auto& rig : zones.faps) {
        if (!rig) continue;
        for (Zone& z : rig->zones) scaleZone(z);
        for (Bulge& b : rig->bulges) {
            scaleZone(b.zone);
            b.borderPointOffsetMm *= s;
            b.widthMm *= s;
        }
    }
}

std::string AutoRigSummary::featurePointTableMarkdown() const {
    std::string out = "| point | vertex | how chosen |\n|---|---|---|\n";
    for (const FeaturePointChoice& c : featurePoints)
        out += "| " + c.id.toString() + " | " + (c.vertex >= 0 ? std::to_string(c.vertex) : "-") + " | " +
               (c.how.empty() ? "missing" : c.how) + " |\n";
    return out;
}

std::string AutoRigSummary::briefReport() const {
    size_t placed = 0;
    for (const FeaturePointChoice& c : featurePoints) placed += c.vertex >= 0;
    std::string out = "rig: " + std::to_string(placed) + " of 84 feature points";
    for (const std::string& line : derived) out += "\n  " + line;
    return out;
}

Result<Face> autoRig(AutoRigInput input, const AutoRigOptions& options, AutoRigSummary* summary) {
    auto tmpl = loadRigTemplate();  // the region template (the procedural head's, vendored)
    if (!tmpl) return tmpl.error();
    AutoRigSummary local;
    Rigger rigger(input, tmpl.value(), summary ? *summary : local);
    return rigger.run(options);
}

}  // namespace labbra
