// Procedural default head. Deterministic: only float arithmetic on fixed inputs, no randomness
// other than a fixed-seed hash for skin tint variation.
//
// Construction (docs/procedural_head.md):
//  * The skin is a (theta, y) grid: columns go around a vertical axis, rows are horizontal
//    slices; each vertex is found by casting a horizontal ray from the axis onto an implicit
//    head surface (cranium, lower face, neck, smoothly united, cut in front by the face profile
//    height field that carries brow, eye sockets, nose, cheeks and chin).
//  * The mouth and the two eyes are O-grids embedded in rectangles of that grid: rings from the
//    opening (lip contact line, eyelid margins) out to the rectangle, so the lip and lid contours
//    are vertex rings. The mouth ring continues inwards into inner lips and a closed cavity.
//  * Teeth, tongue, eyeballs and ears are separate closed or embedded meshes.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/glm.hpp>

#include "labbra/face/head.h"
#include "util/glm_bridge.h"

namespace labbra {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

float clamp01(float v) { return std::clamp(v, 0.f, 1.f); }
float smoothstep(float e0, float e1, float x) {
    const float t = clamp01((x - e0) / (e1 - e0));
    return t * t * (3.f - 2.f * t);
}
float lerp(float a, float b, float t) { return a + (b - a) * t; }
glm::vec3 srgb(int r, int g, int b) {
    auto lin = [](int c) { return std::pow(static_cast<float>(c) / 255.f, 2.2f); };
    return {lin(r), lin(g), lin(b)};
}
float gauss2(float dx, float dy, float rx, float ry) {
    return std::exp(-(dx * dx) / (rx * rx) - (dy * dy) / (ry * ry));
}
// Polynomial smooth minimum (k in mm).
float smin(float a, float b, float k) {
    const float h = clamp01(0.5f + 0.5f * (b - a) / k);
    return lerp(b, a, h) - k * h * (1.f - h);
}
float smax(float a, float b, float k) { return -smin(-a, -b, k); }

// Monotone piecewise-cubic (Catmull-Rom through knots sorted by x).
struct Curve {
    std::vector<glm::vec2> knots;
    float operator()(float x) const {
        if (x <= knots.front().x) return knots.front().y;
        if (x >= knots.back().x) return knots.back().y;
        size_t i = 1;
        while (knots[i].x < x) ++i;
        const glm::vec2 p1 = knots[i - 1], p2 = knots[i];
        const glm::vec2 p0 = i >= 2 ? knots[i - 2] : p1 - (p2 - p1);
        const glm::vec2 p3 = i + 1 < knots.size() ? knots[i + 1] : p2 + (p2 - p1);
        const float h = p2.x - p1.x;
        const float t = (x - p1.x) / h;
        const float m1 = (p2.y - p0.y) / (p2.x - p0.x) * h;
        const float m2 = (p3.y - p1.y) / (p3.x - p1.x) * h;
        const float t2 = t * t, t3 = t2 * t;
        return (2 * t3 - 3 * t2 + 1) * p1.y + (t3 - 2 * t2 + t) * m1 + (-2 * t3 + 3 * t2) * p2.y +
               (t3 - t2) * m2;
    }
};

uint32_t hash32(uint32_t x) {
    x ^= x >> 16; x *= 0x7feb352dU; x ^= x >> 15; x *= 0x846ca68bU; x ^= x >> 16;
    return x;
}
float hashUnit(float a, float b) {
    const auto ia = static_cast<uint32_t>(static_cast<int32_t>(std::floor(a * 3.f)));
    const auto ib = static_cast<uint32_t>(static_cast<int32_t>(std::floor(b * 3.f)));
    return static_cast<float>(hash32(ia * 73856093u ^ ib * 19349663u) & 0xffffu) / 65535.f;
}

// Landmarks of the head in the face frame (mm). Origin on the midline at tragion height,
// halfway between the ears; see docs/procedural_head.md for the sources of each value.
struct Landmarks {
    float pupilY = 13.f, pupilX = 32.f, eyeCentreZ = 72.5f;
    float nasionY = 22.f, subnasaleY = -33.f, stomionY = -55.f, mentonY = -104.f;
    float noseTipY = -25.f;
    float mouthHalfWidth = 26.f;
    float upperVermilion = 8.f, lowerVermilion = 9.2f;
    float innerCanthusX = 16.5f, outerCanthusX = 45.5f;
    float innerCanthusY = 12.3f, outerCanthusY = 14.3f;
    float irisRadius = 5.85f, eyeballRadius = 12.f;
    float noseHalfWidth = 17.5f;
};

// ---------------------------------------------------------------------------------------------
// The implicit skin surface.
class SkinShape {
public:
    explicit SkinShape(const Landmarks& lm) : lm_(lm) {
        // Midsagittal profile without the nose: z of the face front as a function of y.
        profile_.knots = {{-140.f, 30.f}, {-120.f, 48.f}, {-110.f, 62.f}, {-104.f, 74.f},
                          {-98.f, 84.f},  {-88.f, 88.5f}, {-80.f, 86.5f}, {-74.f, 85.5f},
                          {-66.f, 91.5f}, {-60.f, 93.5f}, {-55.f, 93.f},  {-49.f, 96.f},
                          {-42.f, 95.f},  {-34.f, 92.5f}, {-28.f, 91.5f}, {-10.f, 90.f},
                          {5.f, 89.5f},   {18.f, 91.f},   {24.f, 93.5f},  {32.f, 97.5f},
                          {45.f, 97.f},   {65.f, 94.f},   {85.f, 86.f},   {100.f, 76.f},
                          {115.f, 60.f},  {128.f, 35.f},  {140.f, 0.f}};
        // Half-width over which the face front stays near the profile, by height.
        frontHalfWidth_.knots = {{-130.f, 20.f}, {-104.f, 22.f}, {-90.f, 30.f}, {-70.f, 40.f},
                                 {-55.f, 42.f},  {-30.f, 46.f},  {-5.f, 54.f},  {15.f, 56.f},
                                 {40.f, 56.f},   {80.f, 50.f},   {120.f, 40.f}};
        // How far the face falls back at frontHalfWidth (mm).
        frontFall_.knots = {{-130.f, 40.f}, {-104.f, 40.f}, {-90.f, 36.f}, {-70.f, 32.f},
                            {-55.f, 28.f},  {-30.f, 24.f},  {0.f, 26.f},   {15.f, 26.f},
                            {40.f, 22.f},   {80.f, 24.f},   {120.f, 30.f}};
    }

    // Height field of the face front (no lips, which the mouth O-grid adds).
    float frontZ(float x, float y) const {
        const float ax = std::fabs(x);
        const float w = frontHalfWidth_(y);
        const float u = ax / w;
        float z = profile_(y) - frontFall_(y) * std::pow(u, 2.2f);
        // Eye sockets: the orbit is deeper than the brow and the cheek.
        z -= 11.f * gauss2(ax - lm_.pupilX, y - (lm_.pupilY + 1.f), 17.f, 12.f);
        // Brow ridge above the sockets, strongest laterally of the glabella.
        z += 3.f * gauss2(ax - 28.f, y - 29.f, 24.f, 7.f);
        // Nasal root: the sides of the nose bridge sink into the inner orbit.
        z -= 3.f * gauss2(ax - 17.f, y - 15.f, 6.f, 10.f) * (1.f - gauss2(x, 0.f, 8.f, 1e3f));
        // Cheekbones (zygoma) below and lateral of the eyes.
        z += 6.f * gauss2(ax - 46.f, y + 5.f, 17.f, 11.f);
        // Cheek fullness beside the mouth, and the hollow below the cheekbone.
        z += 3.f * gauss2(ax - 36.f, y + 45.f, 12.f, 14.f);
        z -= 2.5f * gauss2(ax - 48.f, y + 30.f, 10.f, 12.f);
        // Nasolabial fold: a shallow crease from the alar wing down to beside the mouth corner.
        {
            const float t = clamp01((y - (lm_.subnasaleY + 2.f)) / (-52.f - (lm_.subnasaleY + 2.f)));
            const float foldX = lerp(lm_.noseHalfWidth + 2.f, lm_.mouthHalfWidth + 5.f, t);
            const float inRange = smoothstep(lm_.subnasaleY + 6.f, lm_.subnasaleY, y) *
                                  smoothstep(-70.f, -58.f, y);
            z -= 1.6f * inRange * gauss2(ax - foldX, 0.f, 3.5f, 1.f);
        }
        // Philtrum: a shallow groove between two ridges under the nose.
        {
            const float band = smoothstep(lm_.subnasaleY, lm_.subnasaleY - 4.f, y) *
                               smoothstep(lm_.stomionY + 7.f, lm_.stomionY + 10.f, y);
            z -= 0.7f * band * gauss2(x, 0.f, 3.5f, 1.f);
            z += 0.4f * band * gauss2(ax - 5.5f, 0.f, 2.f, 1.f);
        }
        // The socket skin never sinks into the globe: it hugs the eyeball with some clearance.
        for (float side : {1.f, -1.f}) {
            const float dx = x - side * lm_.pupilX, dy = y - lm_.pupilY;
            const float r = lm_.eyeballRadius + 2.2f;
            const float d2 = dx * dx + dy * dy;
            if (d2 < r * r) z = std::max(z, lm_.eyeCentreZ + std::sqrt(r * r - d2));
        }
        // Chin boss and its lateral tubercles.
        z += 2.5f * gauss2(x, y + 90.f, 14.f, 8.f);
        z += nose(x, y);
        return z;
    }

    // The nose as a height field above the profile.
    float nose(float x, float y) const {
        const float top = lm_.nasionY, tip = lm_.noseTipY, base = lm_.subnasaleY;
        if (y > top + 4.f || y < base - 2.f) return 0.f;
        // Dorsum height over the base profile, rising from the nasion to the tip.
        float h;
        if (y >= tip) {
            const float t = clamp01((top - y) / (top - tip));  // 0 at nasion, 1 at tip
            h = 20.f * std::pow(t, 1.35f) + 2.f * smoothstep(0.3f, 0.55f, t) * (1.f - t) * 4.f;
        } else {
            // Underside: the columella drops steeply from the tip to the subnasale.
            const float t = clamp01((tip - y) / (tip - base));
            h = 20.f * std::sqrt(std::max(0.f, 1.f - t * t)) * (1.f - 0.25f * t);
        }
        // Cross-section: narrow bridge, wide tip and alae.
        const float t = clamp01((top - y) / (top - base));
        const float halfW = lerp(6.f, 11.f, smoothstep(0.f, 0.8f, t));
        const float u = std::fabs(x) / halfW;
        float cross = std::exp(-std::pow(u, 2.4f));
        float hn = h * cross;
        // Alar wings: rounded bulbs beside the tip, their crease behind.
        const float ax = std::fabs(x);
        const float alaY = lerp(tip, base, 0.55f);
        hn += 7.5f * gauss2(ax - (lm_.noseHalfWidth - 5.5f), y - alaY, 5.5f, 4.5f) *
              smoothstep(base - 1.f, base + 2.f, y);
        hn -= 1.2f * gauss2(ax - (lm_.noseHalfWidth - 0.5f), y - alaY, 1.6f, 5.f);
        return std::max(hn, 0.f) * smoothstep(base - 2.f, base + 0.5f, y);
    }

    // The lower border of the mandible is parametrised by the angle around a point behind the
    // chin: 0 at the menton, 1 (90 degrees) at the jaw angle.
    static float mandibleAngle(glm::vec3 p) {
        return std::atan2(std::fabs(p.x), std::max(p.z + 10.f, 1e-3f)) / (0.5f * kPi);
    }
    // Height of that border: from the menton it rises toward the jaw angles (gonion) and back
    // toward the throat.
    static float mandibleBorderY(glm::vec3 p) {
        const float phi = mandibleAngle(p);
        return -107.f + 42.f * phi * phi + 8.f * smoothstep(40.f, -12.f, p.z);
    }

    // Signed distance-like field: negative inside the head.
    float field(glm::vec3 p) const {
        // Cranium: ellipsoid.
        const glm::vec3 cc{0.f, 26.f, -6.f}, cr{76.f, 106.f, 103.f};
        const glm::vec3 q = (p - cc) / cr;
        const float cranium = (glm::length(q) - 1.f) * 76.f;
        // Lower face and jaw: ellipsoid, narrower, reaching forward to the chin.
        const glm::vec3 jc{0.f, -36.f, 4.f}, jr{62.f, 95.f, 104.f};
        const float jawBody = (glm::length((p - jc) / jr) - 1.f) * 64.f;
        // The lower border of the mandible: from the menton it rises toward the jaw angles
        // (gonion) and back toward the throat; below it the neck takes over.
        // Parametrised by the angle around a point behind the chin: 0 at the menton, ~90 degrees
        // at the jaw angle.
        const float phi = mandibleAngle(p);
        const float floorY = mandibleBorderY(p);
        const float jaw = smax(jawBody, floorY - p.y, 12.f);
        // Neck: vertical elliptic cylinder.
        // Neck: an elliptic column leaning forward toward the chest and widening toward the
        // shoulders.
        const float nz = p.z - lerp(-2.f, -20.f, smoothstep(-200.f, -105.f, p.y));
        const float nrx = lerp(66.f, 56.f, smoothstep(-200.f, -115.f, p.y));
        const float neck = (std::sqrt(p.x * p.x / (nrx * nrx) + nz * nz / (60.f * 60.f)) - 1.f) * 58.f;
        const float neckCut = std::max(neck, p.y - 20.f);
        float head = smin(cranium, jaw, 18.f);
        head = smin(head, neckCut, 30.f);
        // The face front: the profile height field where the face is.
        const float front = p.z - frontZ(p.x, p.y);
        // Only the top and bottom of the mask fade: a mask across x would leave ridges where
        // the height field stops. Laterally the falloff meets the sides of the head smoothly.
        // The bottom follows the lower border of the mandible: the face ends there, and below it
        // (at the sides from the jaw angle down) the neck keeps its own column. A horizontal cut
        // at the menton's height carved a waist between neck and jaw.
        // The ramp widens from the chin (where the profile shapes the menton) toward the jaw
        // angles, so that the neck flows into the cheek instead of meeting it at a step.
        const float rampMm = lerp(10.f, 34.f, std::min(phi, 1.f));
        const float faceMask = smoothstep(floorY + 1.f - rampMm, floorY + 1.f, p.y) * smoothstep(135.f, 110.f, p.y);
        const float frontLimited = smax(head, front, 12.f);
        return lerp(head, frontLimited, faceMask);
    }

    // z of the vertical axis the rays are cast from.
    static float axisZ(float y) { return lerp(-14.f, -4.f, smoothstep(-110.f, -60.f, y)); }

    // Surface point of the horizontal ray at angle theta (0 = forward, + toward +x) and height y.
    glm::vec3 surface(float theta, float y) const {
        const glm::vec3 o{0.f, y, axisZ(y)};
        const glm::vec3 d{std::sin(theta), 0.f, std::cos(theta)};
        float lo = 0.f, hi = 170.f;
        // March inwards from outside to the first inside sample, then bisect.
        for (float r = hi; r > 0.f; r -= 3.f) {
            if (field(o + d * r) < 0.f) { lo = r; hi = r + 3.f; break; }
        }
        for (int i = 0; i < 22; ++i) {  // 3 mm / 2^22: well below a micrometre
            const float mid = 0.5f * (lo + hi);
            if (field(o + d * mid) < 0.f) lo = mid; else hi = mid;
        }
        return o + d * (0.5f * (lo + hi));
    }

    // Angle theta whose surface point has the given x at height y (front half of the head).
    float thetaForX(float x, float y) const {
        // The face is 80-110 mm from the axis: the answer lies within 0.35 rad of asin(x / 95).
        const float guess = std::asin(std::clamp(x / 95.f, -1.f, 1.f));
        float lo = std::max(-kPi * 0.5f, guess - 0.35f), hi = std::min(kPi * 0.5f, guess + 0.35f);
        if (surface(lo, y).x > x) lo = -kPi * 0.5f;
        if (surface(hi, y).x < x) hi = kPi * 0.5f;
        for (int i = 0; i < 22; ++i) {
            const float mid = 0.5f * (lo + hi);
            if (surface(mid, y).x < x) lo = mid; else hi = mid;
        }
        return 0.5f * (lo + hi);
    }

    glm::vec3 normal(float theta, float y) const {
        const float e = 0.02f, ey = 0.5f;
        const glm::vec3 a = surface(theta + e, y) - surface(theta - e, y);
        const glm::vec3 b = surface(theta, y + ey) - surface(theta, y - ey);
        glm::vec3 n = glm::cross(a, b);  // d/dtheta (toward +x) x d/dy (up) points outward
        const float len = glm::length(n);
        return len > 0.f ? n / len : glm::vec3(0, 0, 1);
    }

private:
    Landmarks lm_;
    Curve profile_, frontHalfWidth_, frontFall_;
};

// ---------------------------------------------------------------------------------------------
enum Region : uint16_t {
    kScalp, kForehead, kBrowL, kBrowR, kUpperLidL, kUpperLidR, kLowerLidL, kLowerLidR,
    kNose, kCheekL, kCheekR, kUpperLip, kLowerLip, kChin, kJawL, kJawR, kNeck, kEarL, kEarR,
    kEyeballL, kEyeballR, kUpperTeeth, kLowerTeeth, kTongue, kMouthRoof, kMouthFloor,
    kRegionCount
};
const char* const kRegionNames[kRegionCount] = {
    "scalp", "forehead", "brow_l", "brow_r", "upper_eyelid_l", "upper_eyelid_r",
    "lower_eyelid_l", "lower_eyelid_r", "nose", "cheek_l", "cheek_r", "upper_lip", "lower_lip",
    "chin", "jaw_l", "jaw_r", "neck", "ear_l", "ear_r", "eyeball_l", "eyeball_r", "upper_teeth",
    "lower_teeth", "tongue", "mouth_roof", "mouth_floor"};

struct Builder {
    FaceMesh mesh;
    std::vector<uint16_t> region;
    uint32_t add(glm::vec3 p, glm::vec4 c, uint16_t r, glm::vec4 detail = {-100.f, 0.f, 9.f, 0.f}) {
        mesh.positions.push_back(toVec3(p));
        mesh.colors.push_back(toVec4(c));
        mesh.details.push_back(toVec4(detail));
        region.push_back(r);
        return static_cast<uint32_t>(mesh.positions.size() - 1);
    }
    void tri(uint32_t a, uint32_t b, uint32_t c) {
        mesh.indices.insert(mesh.indices.end(), {a, b, c});
    }
    // Quad a-b-c-d counter-clockwise seen from outside; split along the shorter diagonal.
    void quad(uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
        const auto& P = mesh.positions;
        if (glm::length(toGlm(P[a]) - toGlm(P[c])) <= glm::length(toGlm(P[b]) - toGlm(P[d]))) {
            tri(a, b, c); tri(a, c, d);
        } else {
            tri(a, b, d); tri(b, c, d);
        }
    }
};

// Colours (linear RGB, alpha = specular weight).
struct Palette {
    glm::vec3 skin = srgb(222, 170, 146);
    glm::vec3 skinRed = srgb(214, 140, 122);
    glm::vec3 lip = srgb(178, 92, 88);
    glm::vec3 lipInner = srgb(168, 74, 76);
    glm::vec3 mouth = srgb(72, 22, 26);
    glm::vec3 hair = srgb(62, 44, 34);
    glm::vec3 brow = srgb(58, 40, 30);
    glm::vec3 teeth = srgb(236, 230, 212);
    glm::vec3 gum = srgb(196, 104, 104);
    glm::vec3 tongue = srgb(190, 96, 96);
    glm::vec3 sclera = srgb(238, 234, 228);
    glm::vec3 iris = srgb(96, 66, 40);
    glm::vec3 irisDark = srgb(52, 36, 24);
    glm::vec3 pupil = srgb(8, 6, 6);
    glm::vec3 lidMargin = srgb(200, 124, 116);
    glm::vec3 nostril = srgb(60, 30, 28);
};

class HeadGenerator {
public:
    HeadGenerator(const HeadOptions& o) : opt_(o), shape_(makeLandmarks(o)), lm_(makeLandmarks(o)) {}

    Result<GeneratedHead> run() {
        buildColumns();
        buildRows();
        buildSkinGrid();
        buildMouth();
        buildEye(+1);
        buildEye(-1);
        stitchSkin();
        buildTeeth(true);
        buildTeeth(false);
        buildTongue();
        buildEyeball(+1);
        buildEyeball(-1);
        buildEar(+1);
        buildEar(-1);
        setFeaturePoints();
        bakeAmbientOcclusion();
        GeneratedHead head;
        head.summary.vertexCount = b_.mesh.vertexCount();
        head.summary.triangleCount = b_.mesh.triangleCount();
        head.summary.innerLipContourVertices = mouthRing_.size();
        head.summary.outerLipContourVertices = mouthRing_.size();
        head.mesh = std::move(b_.mesh);
        head.description.regionNames.assign(kRegionNames, kRegionNames + kRegionCount);
        head.description.vertexRegion = std::move(b_.region);
        head.description.featurePointVertex = fpVertex_;
        for (const auto& [name, pivot] : pivots_) head.description.pivots[name] = toVec3(pivot);
        return head;
    }

private:
    static Landmarks makeLandmarks(const HeadOptions& o) {
        Landmarks lm;
        lm.pupilX = o.interpupillaryMm * 0.5f;
        lm.innerCanthusX = o.intercanthalMm * 0.5f;
        lm.outerCanthusX = lm.innerCanthusX + o.fissureLengthMm;
        lm.irisRadius = o.irisDiameterMm * 0.5f;
        lm.eyeballRadius = o.eyeballRadiusMm;
        lm.mouthHalfWidth = o.mouthWidthMm * 0.5f;
        lm.upperVermilion = o.upperVermilionMm;
        lm.lowerVermilion = o.lowerVermilionMm;
        lm.noseHalfWidth = o.noseWidthMm * 0.5f;
        return lm;
    }

    // ---- skin grid -------------------------------------------------------------------------
    void buildColumns() {
        // Angular spacing: dense across the mouth and eyes, coarse at the back of the head.
        auto spacing = [&](float th) {
            const float a = std::fabs(th);
            const float dense = 2.3f / 95.f;               // ~2.3 mm across the mouth and nose
            const float mid = 3.2f / 95.f;                 // eyes, cheeks
            const float coarse = opt_.skinSpacingMm * 2.3f / 80.f;  // the smooth back of the head
            if (a < 0.30f) return dense;
            if (a < 0.62f) return lerp(dense, mid, smoothstep(0.30f, 0.40f, a));
            return lerp(mid, coarse, smoothstep(0.62f, 1.1f, a));
        };
        std::vector<float> pos{0.f};
        float th = 0.f;
        while (th < kPi) { th += spacing(th); pos.push_back(th); }
        // Rescale so the last column lands exactly on pi (the seam at the back).
        const float scale = kPi / pos.back();
        std::vector<float> cols;
        for (size_t i = pos.size() - 1; i > 0; --i) cols.push_back(-pos[i] * scale);
        for (size_t i = 0; i + 1 < pos.size(); ++i) cols.push_back(pos[i] * scale);
        cols_ = cols;  // [-pi, pi), column 0 = -pi, wraps around
        zeroCol_ = static_cast<int>(pos.size() - 1);
    }

    void buildRows() {
        // Rows from top to bottom: spacing by region, refined where the surface turns fast.
        auto target = [&](float y) {
            if (y > lm_.stomionY - 17.f && y < lm_.stomionY + 14.f) return 1.9f;
            if (y > lm_.pupilY - 12.f && y < lm_.pupilY + 14.f) return 1.9f;
            if (y >= lm_.pupilY + 14.f && y < lm_.pupilY + 24.f) return 3.f;  // the brows
            if (y > lm_.stomionY + 13.f && y < lm_.nasionY) return 2.2f;
            if (y > lm_.mentonY - 16.f && y < lm_.stomionY) return 2.8f;
            if (y < -150.f) return 12.f;
            if (y < lm_.mentonY - 16.f) return opt_.skinSpacingMm * 1.3f;
            if (y > 70.f) return opt_.skinSpacingMm * 1.25f;
            return opt_.skinSpacingMm;
        };
        std::vector<float> rows;
        float y = 131.f;
        rows.push_back(y);
        while (y > -205.f) {
            float step = target(y);
            // Limit the 3-D distance between consecutive rows on the front midline.
            for (int it = 0; it < 6; ++it) {
                const glm::vec3 a = shape_.surface(0.f, y), bb = shape_.surface(0.f, y - step);
                const glm::vec3 s1 = shape_.surface(1.2f, y), s2 = shape_.surface(1.2f, y - step);
                const float d = std::max(glm::length(a - bb), glm::length(s1 - s2));
                if (d <= target(y) * 1.35f || step < 0.6f) break;
                step *= 0.7f;
            }
            y -= step;
            rows.push_back(y);
        }
        rows_ = rows;
    }

    int colIndex(float theta) const {  // nearest column
        int best = 0;
        for (int i = 0; i < static_cast<int>(cols_.size()); ++i)
            if (std::fabs(cols_[i] - theta) < std::fabs(cols_[best] - theta)) best = i;
        return best;
    }
    int rowIndex(float y) const {
        int best = 0;
        for (int i = 0; i < static_cast<int>(rows_.size()); ++i)
            if (std::fabs(rows_[i] - y) < std::fabs(rows_[best] - y)) best = i;
        return best;
    }

    uint16_t skinRegion(glm::vec3 p) const {
        const float ax = std::fabs(p.x);
        const bool left = p.x > 0.f;
        // Below the jaw: the neck, except the skin under the chin, which follows the mandible.
        if ((p.y < lm_.mentonY - 6.f && p.z < 38.f) || (p.y < -70.f && p.z < 8.f)) return kNeck;
        if (p.y > 60.f || p.z < -6.f) return kScalp;
        // Above the eyes: the brows (the eyelids themselves are labelled by the eye O-grid).
        if (p.y > lm_.pupilY + 6.f && ax < 58.f && p.z > 30.f && ax > 8.f && ax < 60.f && p.y < lm_.pupilY + 24.f)
            return left ? kBrowL : kBrowR;
        if (p.y > lm_.pupilY + 11.f && ax < 56.f && p.z > 30.f) {
            return kForehead;
        }
        if (p.z < 30.f) {
            if (p.y < -45.f) return left ? kJawL : kJawR;
            return kScalp;
        }
        if (ax < lm_.noseHalfWidth + 1.f && p.y > lm_.subnasaleY - 1.f && p.y < lm_.nasionY)
            return kNose;
        if (p.y < lm_.stomionY - 13.f) {
            if (ax < 30.f) return kChin;
            return left ? kJawL : kJawR;
        }
        if (p.y < lm_.subnasaleY - 1.f && ax < lm_.mouthHalfWidth + 6.f)
            return p.y > lm_.stomionY ? kUpperLip : kLowerLip;
        return left ? kCheekL : kCheekR;
    }

    glm::vec4 skinColor(glm::vec3 p, uint16_t region) const {
        glm::vec3 c = pal_.skin;
        const float ax = std::fabs(p.x);
        // Warmer cheeks, nose tip and ears: a little more blood near the surface.
        const float flush = 0.55f * gauss2(ax - 40.f, p.y + 12.f, 16.f, 14.f) +
                            0.45f * gauss2(p.x, p.y - lm_.noseTipY, 9.f, 8.f);
        c = glm::mix(c, pal_.skinRed, clamp01(flush));
        // Faint mottling so the skin does not look like plastic.
        c *= 0.97f + 0.05f * hashUnit(p.x + p.z, p.y);
        float spec = 0.25f;
        if (region == kNose) spec = 0.35f;
        return {c, spec};
    }

    // Hair (a short crop above the hairline) and eyebrows, resolved in the fragment shader.
    glm::vec4 skinDetail(glm::vec3 p) const {
        return {p.y - hairlineY(p), browMask(p), nostrilMetric(p), 0.f};
    }

    float hairlineY(glm::vec3 p) const {
        // Front hairline at 89 mm (tr-n 67 mm above the nasion), receding at the temples,
        // dropping behind the ears to the nape.
        const float ang = std::atan2(p.x, p.z);  // 0 front
        const float a = std::fabs(ang);
        float y = 89.f + 4.f * std::cos(a * 2.f) - 6.f * smoothstep(0.25f, 0.6f, a);
        y = lerp(y, 35.f, smoothstep(0.9f, 1.35f, a));   // temple / sideburn
        y = lerp(y, 24.f, smoothstep(1.35f, 1.6f, a));   // above the ear
        y = lerp(y, -62.f, smoothstep(1.75f, 2.6f, a));  // behind the ear to the nape
        return y;
    }

    float browMask(glm::vec3 p) const {
        const float ax = std::fabs(p.x);
        if (p.z < 40.f) return 0.f;
        // Brow: medial third on the rim, apex over the lateral limbus, tail above the canthus.
        const float t = (ax - (lm_.innerCanthusX - 2.f)) / (lm_.outerCanthusX + 6.f - (lm_.innerCanthusX - 2.f));
        if (t < -0.05f || t > 1.05f) return 0.f;
        const float centreY = lm_.pupilY + 15.5f + 3.f * std::sin(kPi * std::min(1.f, t * 1.1f)) - 2.f * t;
        const float halfH = lerp(3.4f, 1.6f, clamp01(t));
        const float d = std::fabs(p.y - centreY) / halfH;
        const float along = smoothstep(-0.05f, 0.06f, t) * smoothstep(1.05f, 0.9f, t);
        return 0.85f * along * smoothstep(1.2f, 0.7f, d);
    }

    // Nostrils: an elliptic metric on the underside of the nose (< 1 inside an opening),
    // thresholded per fragment so the openings keep a smooth outline.
    float nostrilMetric(glm::vec3 p) const {
        const float ax = std::fabs(p.x);
        const float dz = p.z - 96.f;
        const float dx = ax - 6.5f;
        const float dy = p.y - (lm_.subnasaleY + 2.5f);
        if (std::fabs(dy) > 4.5f) return 9.f;
        return dx * dx / (4.f * 4.f) + dz * dz / (5.5f * 5.5f) + dy * dy / (3.5f * 3.5f);
    }

    uint32_t skinVertex(float theta, float y) {
        const glm::vec3 p = shape_.surface(theta, y);
        const uint16_t r = skinRegion(p);
        return b_.add(p, skinColor(p, r), r, skinDetail(p));
    }

    void buildSkinGrid() {
        const int nc = static_cast<int>(cols_.size()), nr = static_cast<int>(rows_.size());
        grid_.assign(static_cast<size_t>(nc) * nr, UINT32_MAX);
        // Rectangles for the O-grids.
        mouthC0_ = colIndex(-shape_.thetaForX(lm_.mouthHalfWidth + 8.f, lm_.stomionY));
        mouthC1_ = 2 * zeroCol_ - mouthC0_;
        mouthR0_ = rowIndex(lm_.subnasaleY - 5.f);
        mouthR1_ = rowIndex(lm_.stomionY - 14.5f);
        for (int side : {+1, -1}) {
            const float x0 = lm_.innerCanthusX - 6.f, x1 = lm_.outerCanthusX + 7.f;
            int ca = colIndex(shape_.thetaForX(x0, lm_.pupilY));
            int cb = colIndex(shape_.thetaForX(x1, lm_.pupilY));
            if (side < 0) { ca = 2 * zeroCol_ - ca; cb = 2 * zeroCol_ - cb; std::swap(ca, cb); }
            EyeRect r{ca, cb, rowIndex(lm_.pupilY + 11.f), rowIndex(lm_.pupilY - 10.f)};
            (side > 0 ? eyeRectL_ : eyeRectR_) = r;
        }
        for (int r = 0; r < nr; ++r) {
            for (int c = 0; c < nc; ++c) {
                if (insideOpen(c, r)) continue;
                grid_[static_cast<size_t>(r) * nc + c] = skinVertex(cols_[c], rows_[r]);
            }
        }
    }

    struct EyeRect { int c0, c1, r0, r1; };
    bool insideRect(int c, int r, int c0, int c1, int r0, int r1) const {
        return c > c0 && c < c1 && r > r0 && r < r1;
    }
    bool insideOpen(int c, int r) const {
        return insideRect(c, r, mouthC0_, mouthC1_, mouthR0_, mouthR1_) ||
               insideRect(c, r, eyeRectL_.c0, eyeRectL_.c1, eyeRectL_.r0, eyeRectL_.r1) ||
               insideRect(c, r, eyeRectR_.c0, eyeRectR_.c1, eyeRectR_.r0, eyeRectR_.r1);
    }
    bool cellInsideOpen(int c, int r) const {  // cell (c..c+1, r..r+1)
        auto in = [&](int c0, int c1, int r0, int r1) {
            return c >= c0 && c < c1 && r >= r0 && r < r1;
        };
        return in(mouthC0_, mouthC1_, mouthR0_, mouthR1_) ||
               in(eyeRectL_.c0, eyeRectL_.c1, eyeRectL_.r0, eyeRectL_.r1) ||
               in(eyeRectR_.c0, eyeRectR_.c1, eyeRectR_.r0, eyeRectR_.r1);
    }
    uint32_t g(int c, int r) const {
        const int nc = static_cast<int>(cols_.size());
        c = (c % nc + nc) % nc;
        return grid_[static_cast<size_t>(r) * nc + c];
    }

    void stitchSkin() {
        const int nc = static_cast<int>(cols_.size()), nr = static_cast<int>(rows_.size());
        for (int r = 0; r + 1 < nr; ++r) {
            for (int c = 0; c < nc; ++c) {
                if (cellInsideOpen(c, r)) continue;
                // Outside view: columns increase toward +x; rows go down. Counter-clockwise seen
                // from outside: (c,r) -> (c,r+1) -> (c+1,r+1) -> (c+1,r).
                b_.quad(g(c, r), g(c, r + 1), g(c + 1, r + 1), g(c + 1, r));
            }
        }
        // Top pole and bottom cap.
        const glm::vec3 top = shape_.surface(0.f, rows_.front() + 0.8f) * glm::vec3(0, 1, 0) +
                              glm::vec3(0, 0.8f, SkinShape::axisZ(rows_.front()));
        const uint32_t pole = b_.add(glm::vec3(0.f, top.y, top.z), skinColor(top, kScalp), kScalp, {50.f, 0.f, 9.f, 0.f});
        for (int c = 0; c < nc; ++c) b_.tri(pole, g(c, 0), g(c + 1, 0));
        const float yb = rows_.back();
        const glm::vec3 bc{0.f, yb, SkinShape::axisZ(yb)};
        const uint32_t bottom = b_.add(bc, skinColor(bc, kNeck), kNeck, skinDetail(bc));
        for (int c = 0; c < nc; ++c) b_.tri(bottom, g(c + 1, nr - 1), g(c, nr - 1));
    }

    // Perimeter of a grid rectangle, clockwise in (column, row) starting at the top-left corner:
    // top side left to right, right side down, bottom side right to left, left side up.
    struct PerimeterVertex { uint32_t index; float theta, y; int side; float along; };
    std::vector<PerimeterVertex> perimeter(int c0, int c1, int r0, int r1) const {
        std::vector<PerimeterVertex> out;
        const int nc = c1 - c0, nr = r1 - r0;
        for (int i = 0; i < nc; ++i)
            out.push_back({g(c0 + i, r0), cols_[c0 + i], rows_[r0], 0, float(i) / nc});
        for (int i = 0; i < nr; ++i)
            out.push_back({g(c1, r0 + i), cols_[c1], rows_[r0 + i], 1, float(i) / nr});
        for (int i = 0; i < nc; ++i)
            out.push_back({g(c1 - i, r1), cols_[c1 - i], rows_[r1], 2, float(i) / nc});
        for (int i = 0; i < nr; ++i)
            out.push_back({g(c0, r1 - i), cols_[c0], rows_[r1 - i], 3, float(i) / nr});
        return out;
    }

    // ---- mouth -----------------------------------------------------------------------------
    float upperBorderY(float x) const {  // vermilion border of the upper lip (Cupid's bow)
        const float a = lm_.mouthHalfWidth + 0.8f;
        const float u = clamp01(std::fabs(x) / a);
        const float bow = 0.9f * gauss2(std::fabs(x) - 5.5f, 0.f, 3.f, 1.f) - 0.6f * gauss2(x, 0.f, 2.f, 1.f);
        return lm_.stomionY + (lm_.upperVermilion * std::pow(1.f - std::pow(u, 2.2f), 0.75f)) + bow * (1.f - u);
    }
    float lowerBorderY(float x) const {
        const float a = lm_.mouthHalfWidth + 0.8f;
        const float u = clamp01(std::fabs(x) / a);
        return lm_.stomionY - lm_.lowerVermilion * std::pow(1.f - std::pow(u, 2.f), 0.62f);
    }
    // Lip contact line: nearly straight, the corners a little lower.
    float slitY(float x) const {
        const float u = std::fabs(x) / lm_.mouthHalfWidth;
        return lm_.stomionY - 0.9f * u * u;
    }

    void buildMouth() {
        const auto per = perimeter(mouthC0_, mouthC1_, mouthR0_, mouthR1_);
        const int M = static_cast<int>(per.size());
        const float a = lm_.mouthHalfWidth;
        // For each perimeter vertex: the slit point (ring 0) and the vermilion border point, in
        // (x, y), plus whether it belongs to the upper or the lower lip.
        struct Spoke { float sx, sy, vx, vy; bool upper; float cornerT; };
        std::vector<Spoke> spokes(static_cast<size_t>(M));
        for (int i = 0; i < M; ++i) {
            const auto& pv = per[static_cast<size_t>(i)];
            Spoke s{};
            auto lipX = [&](float along) {
                // Cosine spacing: vertices cluster slightly toward the corners.
                const float t = 0.5f - 0.5f * std::cos(kPi * along);
                return lerp(-a, a, t);
            };
            if (pv.side == 0) {  // top: upper lip, x from -a to +a
                s.sx = lipX(pv.along);
                s.upper = true;
            } else if (pv.side == 2) {  // bottom: lower lip, x from +a to -a
                s.sx = lipX(1.f - pv.along);
                s.upper = false;
            } else {  // corners: a small fold beyond the commissure
                const float sign = pv.side == 1 ? 1.f : -1.f;
                s.cornerT = pv.along;
                s.sx = sign * (a + 0.25f * std::sin(kPi * pv.along));
                s.upper = pv.side == 1 ? pv.along < 0.5f : pv.along >= 0.5f;
            }
            s.sy = slitY(std::min(std::fabs(s.sx), a));
            if (pv.side == 0 || pv.side == 2) {
                s.vx = s.sx * (a + 0.8f) / a;
                s.vy = s.upper ? upperBorderY(s.vx) : lowerBorderY(s.vx);
            } else {
                const float sign = pv.side == 1 ? 1.f : -1.f;
                const float t = pv.along;  // 0 top .. 1 bottom
                s.vx = sign * (a + 1.3f + 0.5f * std::sin(kPi * t));
                s.vy = slitY(a) + lerp(1.6f, -1.8f, t);
            }
            spokes[static_cast<size_t>(i)] = s;
        }
        // Ring parameters s: 0 = contact line, kVermilion = border, 1 = rectangle.
        const std::vector<float> ringS = {0.f, 0.06f, 0.14f, 0.24f, 0.36f, 0.48f, 0.58f, 0.655f,
                                          0.665f, 0.72f, 0.79f, 0.86f, 0.93f};
        constexpr float kVermilionS = 0.66f;
        std::vector<std::vector<uint32_t>> rings(ringS.size() + 1);
        mouthRing_.clear();
        for (size_t k = 0; k < ringS.size(); ++k) {
            const float s = ringS[k];
            for (int i = 0; i < M; ++i) {
                const Spoke& sp = spokes[static_cast<size_t>(i)];
                const auto& pv = per[static_cast<size_t>(i)];
                const float qx = shape_.surface(pv.theta, pv.y).x;
                float x, y;
                if (s <= kVermilionS) {
                    const float t = s / kVermilionS;
                    x = lerp(sp.sx, sp.vx, t);
                    y = lerp(sp.sy, sp.vy, t);
                } else {
                    const float t = (s - kVermilionS) / (1.f - kVermilionS);
                    x = lerp(sp.vx, qx, t);
                    y = lerp(sp.vy, pv.y, t);
                }
                const float theta = shape_.thetaForX(x, y);
                glm::vec3 p = shape_.surface(theta, y);
                const glm::vec3 n = shape_.normal(theta, y);
                // Lip volume: the vermilion bulges out and rolls in toward the contact line.
                float off = 0.f;
                const float along = std::fabs(x) / (a + 1.f);
                const float fullness = std::pow(clamp01(1.f - along * along), 0.5f);
                if (s <= kVermilionS) {
                    const float t = s / kVermilionS;  // 0 contact .. 1 border
                    const float peak = sp.upper ? 2.6f : 3.6f;
                    off = fullness * (peak * std::sin(kPi * std::pow(t, 0.8f)) * (1.f - 0.25f * t)) -
                          (1.f - t) * (1.f - t) * 2.4f;
                    off += 0.6f * t * fullness;
                    if (sp.upper) off += 2.f * t * (1.f - t) * fullness;  // zero on the contact line
                } else {
                    const float t = (s - kVermilionS) / (1.f - kVermilionS);
                    off = 0.5f * fullness * std::pow(1.f - t, 6.f);  // the white roll just outside the border
                }
                p += n * off;
                const uint16_t reg = sp.upper ? kUpperLip : kLowerLip;
                glm::vec4 col;
                if (s <= kVermilionS + 0.001f) {
                    const float t = s / kVermilionS;
                    col = {glm::mix(pal_.lipInner, pal_.lip, smoothstep(0.f, 0.4f, t)) *
                               (0.97f + 0.04f * hashUnit(x * 3.f, y * 3.f)),
                           0.55f};
                } else {
                    col = skinColor(p, reg);
                }
                rings[k].push_back(b_.add(p, col, reg, skinDetail(p)));
            }
            if (k == 0) mouthRing_ = rings[0];
            if (std::fabs(s - 0.655f) < 1e-4f) outerLipRing_ = rings[k];
        }
        for (int i = 0; i < M; ++i) rings.back().push_back(per[static_cast<size_t>(i)].index);
        // Quads between rings: ring k (inner) to k+1 (outer). Seen from outside the perimeter
        // runs clockwise on screen (top side left to right), so inner->outer order is CCW as
        // (k,i) -> (k,i+1) -> (k+1,i+1) -> (k+1,i) ... checked by the normal test.
        for (size_t k = 0; k + 1 < rings.size(); ++k)
            for (int i = 0; i < M; ++i) {
                const int j = (i + 1) % M;
                b_.quad(rings[k][i], rings[k][j], rings[k + 1][j], rings[k + 1][i]);
            }
        mouthSpokesUpper_.clear();
        for (const Spoke& sp : spokes) mouthSpokesUpper_.push_back(sp.upper);
        mouthSlitX_.clear();
        for (const Spoke& sp : spokes) mouthSlitX_.push_back(sp.sx);
        buildMouthInterior(rings[0], spokes.size());
    }

    void buildMouthInterior(const std::vector<uint32_t>& slit, size_t M) {
        // Extrude the contact line into the mouth: inner lips, then a cavity closed at the back.
        struct Step { float back, rise, widen; };
        // The lining stays in front of the incisors while it rises to the vestibule above the
        // gums, then runs back over the palate and under the tongue.
        const std::vector<Step> steps = {{1.2f, 0.3f, 0.f},  {2.6f, 1.2f, -0.3f}, {4.f, 3.f, -0.6f},
                                         {5.f, 6.f, -0.8f},   {5.5f, 10.f, -0.6f}, {6.f, 13.5f, 0.f},
                                         {10.f, 16.5f, 2.f},  {18.f, 17.f, 3.5f},  {28.f, 16.f, 4.5f},
                                         {40.f, 13.f, 4.f},   {52.f, 9.f, 2.f},    {58.f, 4.f, -4.f}};
        std::vector<uint32_t> prev = slit;
        for (size_t k = 0; k < steps.size(); ++k) {
            std::vector<uint32_t> ring;
            for (size_t i = 0; i < M; ++i) {
                const glm::vec3 s0 = toGlm(b_.mesh.positions[slit[i]]);
                const bool up = mouthSpokesUpper_[i];
                const float ax = std::fabs(mouthSlitX_[i]);
                const float u = clamp01(ax / lm_.mouthHalfWidth);
                // Near the corners the cavity wall is the inside of the cheek.
                const float cornerShrink = std::pow(u, 4.f);
                const float riseScale = (1.f - 0.85f * cornerShrink);
                const Step& st = steps[k];
                glm::vec3 p = s0;
                // The lip midline sits forward of the corners; the inner surface runs back
                // toward a common depth so the cavity is roughly box-shaped behind the teeth.
                p.z = s0.z - st.back * (1.f - 0.35f * cornerShrink);
                if (k >= 6) p.z = std::min(p.z, (lm_.eyeCentreZ + 13.f) - st.back * 0.9f);
                p.y = s0.y + (up ? 1.f : -1.15f) * st.rise * riseScale;
                const float widen = st.widen * (mouthSlitX_[i] >= 0.f ? 1.f : -1.f) * u;
                p.x = s0.x + widen;
                const bool lipLining = k < 6;
                const glm::vec3 c = lipLining ? glm::mix(pal_.lipInner, pal_.mouth, float(k) / 6.f) : pal_.mouth;
                const uint16_t reg = lipLining ? (up ? kUpperLip : kLowerLip) : (up ? kMouthRoof : kMouthFloor);
                ring.push_back(b_.add(p, {c, lipLining ? 0.5f : 0.1f}, reg));
            }
            // prev (toward the lips) -> ring (deeper): the surface continues through the lip
            // contact line, so its normals keep pointing into the air of the mouth.
            for (size_t i = 0; i < M; ++i) {
                const size_t j = (i + 1) % M;
                b_.quad(ring[i], ring[j], prev[j], prev[i]);
            }
            prev = ring;
        }
        // Close the back of the throat with a fan.
        glm::vec3 centre{0.f};
        for (uint32_t v : prev) centre += toGlm(b_.mesh.positions[v]);
        centre /= static_cast<float>(prev.size());
        const uint32_t back = b_.add(centre, {pal_.mouth * 0.6f, 0.f}, kMouthFloor);
        for (size_t i = 0; i < M; ++i) b_.tri(prev[(i + 1) % M], prev[i], back);
        mouthBackZ_ = centre.z;
    }

    // ---- eyes ------------------------------------------------------------------------------
    glm::vec3 eyeCentre(int side) const {
        return {side * lm_.pupilX, lm_.pupilY, lm_.eyeCentreZ};
    }
    // The lids rest on an ellipsoid slightly larger than the globe (lid thickness), wider than
    // the globe toward the canthi, which wrap around its sides.
    float lidEnvelopeZ(int side, float x, float y) const {
        const glm::vec3 c = eyeCentre(side);
        const float dx = (x - c.x) * side;  // + toward the outer canthus
        const float rx = dx > 0.f ? 15.2f : 17.f;
        const float ry = 12.9f, rz = 13.9f;
        const float q = 1.f - (dx * dx) / (rx * rx) - (y - c.y) * (y - c.y) / (ry * ry);
        return c.z + rz * std::sqrt(std::max(q, 0.f));
    }

    void buildEye(int side) {
        const EyeRect& r = side > 0 ? eyeRectL_ : eyeRectR_;
        auto per = perimeter(r.c0, r.c1, r.r0, r.r1);
        const int M = static_cast<int>(per.size());
        const float inX = side * lm_.innerCanthusX, outX = side * lm_.outerCanthusX;
        const float topY = lm_.pupilY + lm_.irisRadius;  // upper lid tangent to the iris
        const float botY = lm_.pupilY - lm_.irisRadius;
        // Lid margin as a function of t (0 inner canthus .. 1 outer canthus).
        const float tp = (lm_.pupilX - lm_.innerCanthusX) / (lm_.outerCanthusX - lm_.innerCanthusX);
        const float gamma = std::log(0.5f) / std::log(tp);
        auto baseY = [&](float t) { return lerp(lm_.innerCanthusY, lm_.outerCanthusY, t); };
        auto bump = [&](float t) { return std::max(0.f, std::sin(kPi * std::pow(clamp01(t), gamma))); };
        auto upperY = [&](float t) { return baseY(t) + (topY - baseY(tp)) * std::pow(bump(t), 0.85f); };
        auto lowerY = [&](float t) { return baseY(t) - (baseY(tp) - botY) * std::pow(bump(t), 0.9f); };
        struct Spoke { float mx, my; bool upper; };
        std::vector<Spoke> spokes;
        for (int i = 0; i < M; ++i) {
            const auto& pv = per[static_cast<size_t>(i)];
            Spoke s{};
            // Map the perimeter to the margin: top side = upper lid, bottom = lower lid,
            // the two short sides = the canthi. Sides are in screen order (x increasing).
            const float xLeftScreen = std::min(inX, outX), xRightScreen = std::max(inX, outX);
            auto tOfX = [&](float x) { return std::fabs(x - inX) / std::fabs(outX - inX); };
            if (pv.side == 0 || pv.side == 2) {
                const float along = pv.side == 0 ? pv.along : 1.f - pv.along;
                const float tt = 0.5f - 0.5f * std::cos(kPi * along);
                const float x = lerp(xLeftScreen, xRightScreen, tt);
                s.mx = x;
                s.upper = pv.side == 0;
                s.my = s.upper ? upperY(tOfX(x)) : lowerY(tOfX(x));
            } else {
                const float x = pv.side == 1 ? xRightScreen : xLeftScreen;
                const float t = tOfX(x);
                s.upper = pv.along < 0.5f;
                const float wob = std::sin(kPi * pv.along) * 0.5f;
                s.mx = x + (pv.side == 1 ? wob : -wob);
                s.my = baseY(t) + lerp(0.25f, -0.25f, pv.along);
            }
            spokes.push_back(s);
        }
        const std::vector<float> ringS = {0.f, 0.05f, 0.12f, 0.22f, 0.34f, 0.48f, 0.63f, 0.8f};
        std::vector<std::vector<uint32_t>> rings(ringS.size() + 1);
        const uint16_t upperReg = side > 0 ? kUpperLidL : kUpperLidR;
        const uint16_t lowerReg = side > 0 ? kLowerLidL : kLowerLidR;
        for (size_t k = 0; k < ringS.size(); ++k) {
            const float s = ringS[k];
            for (int i = 0; i < M; ++i) {
                const Spoke& sp = spokes[static_cast<size_t>(i)];
                const auto& pv = per[static_cast<size_t>(i)];
                const glm::vec3 q = shape_.surface(pv.theta, pv.y);
                const float x = lerp(sp.mx, q.x, s);
                float y = lerp(sp.my, q.y, s);
                // The upper lid skin folds up under the brow: a crease about 8 mm above the margin.
                const float theta = shape_.thetaForX(x, y);
                glm::vec3 p = shape_.surface(theta, y);
                const float env = lidEnvelopeZ(side, x, y);
                const float w = smoothstep(0.f, sp.upper ? 0.75f : 0.6f, s);
                float z = lerp(std::max(env, p.z - 30.f), p.z, w);
                if (k == 0) z = env + 0.3f;
                if (sp.upper) z -= 1.1f * gauss2(s - 0.3f, 0.f, 0.09f, 1.f);  // lid crease
                else z += 0.5f * gauss2(s - 0.1f, 0.f, 0.06f, 1.f);           // lower lid roll
                p.z = z;
                p.x = x;
                // The lids lie on the globe: keep every lid vertex at least 1.1 mm outside it.
                {
                    const glm::vec3 c = eyeCentre(side);
                    const float dxy2 = (p.x - c.x) * (p.x - c.x) + (p.y - c.y) * (p.y - c.y);
                    const float clear = lm_.eyeballRadius + 1.8f;
                    if (dxy2 < clear * clear) p.z = std::max(p.z, c.z + std::sqrt(clear * clear - dxy2));
                }
                const uint16_t reg = s < 0.56f ? (sp.upper ? upperReg : lowerReg) : skinRegion(p);
                glm::vec4 col = skinColor(p, reg);
                if (k == 0) col = {pal_.lidMargin, 0.5f};
                if (sp.upper && s < 0.2f && k > 0) col = {glm::mix(glm::vec3(col) * 0.55f, glm::vec3(col), s / 0.2f), col.a};
                rings[k].push_back(b_.add(p, col, reg, k == 0 ? glm::vec4(-100.f, 0.f, 9.f, 0.f) : skinDetail(p)));
            }
        }
        for (int i = 0; i < M; ++i) rings.back().push_back(per[static_cast<size_t>(i)].index);
        for (size_t k = 0; k + 1 < rings.size(); ++k)
            for (int i = 0; i < M; ++i) {
                const int j = (i + 1) % M;
                b_.quad(rings[k][i], rings[k][j], rings[k + 1][j], rings[k + 1][i]);
            }
        // Margin thickness: two rings rolling back behind the margin into the socket, so no gap
        // shows between the lids and the globe.
        std::vector<uint32_t> prev = rings[0];
        const glm::vec3 c = eyeCentre(side);
        for (int k = 0; k < 2; ++k) {
            std::vector<uint32_t> ring;
            for (int i = 0; i < M; ++i) {
                const glm::vec3 m = toGlm(b_.mesh.positions[rings[0][static_cast<size_t>(i)]]);
                const float f = k == 0 ? 0.93f : 0.7f;
                glm::vec3 p = c + (m - c) * f;
                p.z -= k == 0 ? 0.8f : 2.f;
                const uint16_t reg = spokes[static_cast<size_t>(i)].upper ? upperReg : lowerReg;
                ring.push_back(b_.add(p, {pal_.lidMargin * (k == 0 ? 0.8f : 0.5f), 0.3f}, reg));
            }
            for (int i = 0; i < M; ++i) {
                const int j = (i + 1) % M;
                b_.quad(ring[i], ring[j], prev[j], prev[i]);
            }
            prev = ring;
        }
        if (side > 0) { eyeRingL_ = rings[0]; eyeSpokesUpperL_.clear(); for (auto& s : spokes) eyeSpokesUpperL_.push_back(s.upper); }
        else { eyeRingR_ = rings[0]; eyeSpokesUpperR_.clear(); for (auto& s : spokes) eyeSpokesUpperR_.push_back(s.upper); }
        pivots_[side > 0 ? "eyeball_l" : "eyeball_r"] = c;
    }

    void buildEyeball(int side) {
        const glm::vec3 c = eyeCentre(side);
        const float R = lm_.eyeballRadius;
        const float limbusA = std::asin(lm_.irisRadius / R);
        const float pupilR = lm_.irisRadius / 3.f;  // neutral pupil: a third of the iris
        const float pupilA = std::asin(pupilR / R);
        // Polar angles of the rings from the gaze axis; doubled rings make crisp colour edges.
        const std::vector<float> alphas = {
            0.f, pupilA * 0.5f, pupilA * 0.97f, pupilA * 1.03f, pupilA * 1.5f, lerp(pupilA, limbusA, 0.5f),
            lerp(pupilA, limbusA, 0.8f), limbusA * 0.97f, limbusA * 1.03f, limbusA * 1.25f, 0.85f, 1.15f,
            1.5f, 1.9f, 2.4f, 2.9f};
        constexpr int kSeg = 28;
        const uint16_t reg = side > 0 ? kEyeballL : kEyeballR;
        std::vector<uint32_t> apex;
        std::vector<std::vector<uint32_t>> rings;
        for (size_t k = 0; k < alphas.size(); ++k) {
            const float al = alphas[k];
            const float cornea = al < limbusA ? 0.35f * (1.f - (std::sin(al) / std::sin(limbusA)) * (std::sin(al) / std::sin(limbusA))) : 0.f;
            const float rr = R + cornea;
            glm::vec3 col;
            float spec = 0.9f;
            if (al < pupilA) col = pal_.pupil;
            else if (al < limbusA) {
                const float t = (al - pupilA) / (limbusA - pupilA);
                col = glm::mix(pal_.iris * 1.25f, pal_.irisDark, smoothstep(0.55f, 1.f, t));
            } else {
                col = pal_.irisDark * 0.9f;
                if (al > limbusA * 1.1f) col = glm::mix(pal_.sclera, srgb(214, 196, 190), smoothstep(0.9f, 1.9f, al));
            }
            std::vector<uint32_t> ring;
            const int segs = k == 0 ? 1 : kSeg;
            for (int sgi = 0; sgi < segs; ++sgi) {
                const float ph = 2.f * kPi * float(sgi) / kSeg;
                glm::vec3 local{std::sin(al) * std::cos(ph) * rr, std::sin(al) * std::sin(ph) * rr, std::cos(al) * rr};
                glm::vec3 cc = col;
                if (al >= pupilA && al < limbusA) cc *= 0.85f + 0.3f * hashUnit(float(sgi) * 7.f, float(k));
                ring.push_back(b_.add(c + local, {cc, spec}, reg));
            }
            rings.push_back(ring);
            if (k == 0) pupilCentre_[side > 0 ? 0 : 1] = ring[0];
            if (k == 2 || k == 3) {
                // Pupil boundary rings: record for pupil dilation (description only via region).
            }
        }
        // Apex fan.
        for (int sgi = 0; sgi < kSeg; ++sgi)
            b_.tri(rings[0][0], rings[1][sgi], rings[1][(sgi + 1) % kSeg]);
        for (size_t k = 1; k + 1 < rings.size(); ++k)
            for (int sgi = 0; sgi < kSeg; ++sgi) {
                const int j = (sgi + 1) % kSeg;
                b_.quad(rings[k][sgi], rings[k + 1][sgi], rings[k + 1][j], rings[k][j]);
            }
        // Back cap.
        const uint32_t backV = b_.add(c + glm::vec3(0, 0, -R), {pal_.sclera * 0.8f, 0.2f}, reg);
        const auto& last = rings.back();
        for (int sgi = 0; sgi < kSeg; ++sgi) b_.tri(last[(sgi + 1) % kSeg], last[sgi], backV);
    }

    // ---- teeth and tongue --------------------------------------------------------------------
    glm::vec3 archPoint(float u, bool upper) const {
        // u in [-1.25, 1.25] rad along a U-shaped dental arch; incisors at u = 0.
        const float w = upper ? 24.5f : 21.5f;
        const float d = upper ? 30.f : 28.f;
        const float zInc = incisorZ(upper);
        return {w * std::sin(u), 0.f, zInc - d * (1.f - std::cos(u))};
    }
    float incisorZ(bool upper) const {
        // Labial face of the incisors, behind the inner lip lining (overjet 2 mm).
        return upper ? lm_.eyeCentreZ + 10.6f : lm_.eyeCentreZ + 8.8f;
    }

    void buildTeeth(bool upper) {
        // Widths along the arch (mm) from the midline: central, lateral, canine, two premolars,
        // first molar (Orozco-Varo 2015 for the upper; lower narrower).
        const std::vector<float> widths = upper ? std::vector<float>{8.6f, 6.8f, 7.8f, 7.f, 6.6f, 10.f}
                                                : std::vector<float>{5.4f, 5.9f, 6.9f, 7.f, 7.1f, 11.f};
        const std::vector<float> heights = upper ? std::vector<float>{10.2f, 8.6f, 9.9f, 8.f, 7.5f, 7.f}
                                                 : std::vector<float>{9.f, 9.3f, 10.5f, 8.5f, 8.f, 7.5f};
        const uint16_t reg = upper ? kUpperTeeth : kLowerTeeth;
        // Incisal line: upper edges 1 mm below the lip contact line, overlapping the lowers by
        // a 2 mm overbite (teeth touching in the neutral face).
        const float edgeY = upper ? lm_.stomionY - 2.2f : lm_.stomionY + 0.8f;
        const float dir = upper ? 1.f : -1.f;  // from the incisal edge toward the gum
        // Arc length -> u lookup.
        std::vector<float> us, arc;
        float acc = 0.f;
        for (int i = 0; i <= 400; ++i) {
            const float u = 1.3f * float(i) / 400.f;
            if (i > 0) acc += glm::length(archPoint(u, upper) - archPoint(1.3f * float(i - 1) / 400.f, upper));
            us.push_back(u);
            arc.push_back(acc);
        }
        auto uAt = [&](float s) {
            for (size_t i = 1; i < arc.size(); ++i)
                if (arc[i] >= s) return lerp(us[i - 1], us[i], (s - arc[i - 1]) / (arc[i] - arc[i - 1]));
            return us.back();
        };
        for (int sideSign : {+1, -1}) {
            float s0 = 0.f;
            for (size_t t = 0; t < widths.size(); ++t) {
                const float s1 = s0 + widths[t];
                const float thick = upper ? lerp(7.f, 10.f, float(t) / 5.f) : lerp(6.f, 10.f, float(t) / 5.f);
                buildTooth(sideSign, uAt(s0 + 0.25f), uAt(s1 - 0.25f), heights[t], thick, edgeY, dir, upper, reg, t);
                s0 = s1;
            }
        }
        float total = 0.f;
        for (float w : widths) total += w;
        buildGum(upper, edgeY, dir, uAt(total - 4.f));
    }

    void buildTooth(int sideSign, float u0, float u1, float height, float thick, float edgeY, float dir,
                    bool upper, uint16_t reg, size_t toothIndex) {
        // Cross-section loop around the tooth (labial -> incisal -> lingual), swept along the arch.
        constexpr int kAlong = 4;
        const std::vector<glm::vec2> loop = {  // (inward depth from labial face, height from edge)
            {0.f, 1.f}, {-0.15f, 0.55f}, {0.05f, 0.12f}, {0.45f, 0.f}, {0.85f, 0.12f},
            {1.05f, 0.6f}, {1.0f, 1.f}};
        std::vector<std::vector<uint32_t>> cols;
        for (int a = 0; a <= kAlong; ++a) {
            const float f = float(a) / kAlong;
            const float u = lerp(u0, u1, f) * float(sideSign);
            const glm::vec3 base = archPoint(u, upper);
            // Outward normal of the arch at u.
            const glm::vec3 dpdu = archPoint(u + 0.01f, upper) - archPoint(u - 0.01f, upper);
            glm::vec3 out = glm::normalize(glm::vec3(dpdu.z, 0.f, -dpdu.x));
            if (out.z < 0.f && std::fabs(u) < 1.f) out = -out;
            if (glm::dot(out, glm::vec3(base.x, 0.f, base.z - incisorZ(upper) + 20.f)) < 0.f) out = -out;
            const float round = std::sin(kPi * (0.08f + 0.84f * f));  // rounded mesial/distal ends
            std::vector<uint32_t> col;
            for (const glm::vec2& q : loop) {
                const float depth = q.x * thick * (0.6f + 0.4f * round);
                float h = q.y * height;
                // Incisal edges are slightly rounded at the corners of each tooth.
                if (q.y < 0.3f) h += (1.f - round) * 1.2f;
                glm::vec3 p = base - out * depth;
                p.y = edgeY + dir * h;
                // Bulge the labial face a little.
                if (q.x <= 0.f) p += out * (0.4f * round);
                const float shade = 0.93f + 0.07f * round - (toothIndex >= 3 ? 0.04f : 0.f);
                col.push_back(b_.add(p, {pal_.teeth * shade, 0.7f}, reg));
            }
            cols.push_back(col);
        }
        const bool flip = (sideSign > 0) != upper;
        for (int a = 0; a < kAlong; ++a)
            for (size_t i = 0; i + 1 < loop.size(); ++i) {
                if (flip) b_.quad(cols[a][i], cols[a][i + 1], cols[a + 1][i + 1], cols[a + 1][i]);
                else b_.quad(cols[a][i], cols[a + 1][i], cols[a + 1][i + 1], cols[a][i + 1]);
            }
    }

    void buildGum(bool upper, float edgeY, float dir, float uEnd) {
        // A band over the tooth necks following the arch, front and back.
        constexpr int kN = 40;
        const uint16_t reg = upper ? kUpperTeeth : kLowerTeeth;
        const float h0 = upper ? 8.2f : 7.6f, h1 = upper ? 14.f : 13.f;
        const std::vector<glm::vec2> loop = {{-0.6f, h0}, {-0.5f, h1}, {5.f, h1 + 1.f}, {11.f, h0}};
        std::vector<std::vector<uint32_t>> cols;
        for (int a = 0; a <= kN; ++a) {
            const float u = lerp(-uEnd, uEnd, float(a) / kN);
            const glm::vec3 base = archPoint(u, upper);
            const glm::vec3 dpdu = archPoint(u + 0.01f, upper) - archPoint(u - 0.01f, upper);
            glm::vec3 out = glm::normalize(glm::vec3(dpdu.z, 0.f, -dpdu.x));
            if (glm::dot(out, glm::vec3(base.x, 0.f, base.z - incisorZ(upper) + 20.f)) < 0.f) out = -out;
            std::vector<uint32_t> col;
            for (const glm::vec2& q : loop) {
                glm::vec3 p = base - out * q.x;
                // Scalloped gum line: higher between the teeth is approximated by a gentle wave.
                p.y = edgeY + dir * q.y;
                col.push_back(b_.add(p, {pal_.gum, 0.45f}, reg));
            }
            cols.push_back(col);
        }
        for (int a = 0; a < kN; ++a)
            for (size_t i = 0; i + 1 < loop.size(); ++i) {
                if (upper) b_.quad(cols[a][i], cols[a + 1][i], cols[a + 1][i + 1], cols[a][i + 1]);
                else b_.quad(cols[a][i], cols[a][i + 1], cols[a + 1][i + 1], cols[a + 1][i]);
            }
    }

    void buildTongue() {
        // Flattened body lying in the lower arch; the tip touches the incisors' contact.
        constexpr int kLen = 18, kRound = 20;
        const float tipZ = incisorZ(false) - 4.f;
        const float length = 52.f;
        const float topY = lm_.stomionY - 0.5f;
        std::vector<std::vector<uint32_t>> rings;
        uint32_t tipV = 0;
        for (int i = 0; i <= kLen; ++i) {
            const float t = float(i) / kLen;            // 0 tip .. 1 root
            const float z = tipZ - length * t;
            const float halfW = 19.f * std::sqrt(std::min(1.f, t * 3.f + 0.02f)) * (1.f - 0.15f * t) + 1.f;
            const float halfH = 5.5f * std::sqrt(std::min(1.f, t * 4.f + 0.02f)) + 0.6f;
            const float cy = topY - halfH - 1.5f * t * t + 2.5f * std::sin(kPi * t) * 0.6f;
            std::vector<uint32_t> ring;
            for (int j = 0; j < kRound; ++j) {
                const float ph = 2.f * kPi * float(j) / kRound;
                const float cx = std::cos(ph), sy = std::sin(ph);
                // Flat top, rounder bottom.
                const float yy = sy > 0.f ? std::pow(sy, 0.6f) : -std::pow(-sy, 1.2f);
                glm::vec3 p{halfW * cx, cy + halfH * yy, z};
                if (sy > 0.f) p.y -= 0.8f * std::exp(-(p.x * p.x) / 9.f) * std::min(1.f, t * 5.f);  // median groove
                const glm::vec3 col = pal_.tongue * (0.92f + 0.1f * hashUnit(p.x * 2.f, z * 2.f));
                ring.push_back(b_.add(p, {col, 0.45f}, kTongue));
            }
            rings.push_back(ring);
        }
        tipV = b_.add({0.f, topY - 1.2f, tipZ + 1.2f}, {pal_.tongue, 0.45f}, kTongue);
        for (int j = 0; j < kRound; ++j) b_.tri(tipV, rings[0][(j + 1) % kRound], rings[0][j]);
        for (int i = 0; i < kLen; ++i)
            for (int j = 0; j < kRound; ++j) {
                const int jn = (j + 1) % kRound;
                b_.quad(rings[i][j], rings[i][jn], rings[i + 1][jn], rings[i + 1][j]);
            }
        const glm::vec3 rootC = {0.f, topY - 8.f, tipZ - length - 2.f};
        const uint32_t root = b_.add(rootC, {pal_.tongue * 0.6f, 0.2f}, kTongue);
        for (int j = 0; j < kRound; ++j) b_.tri(root, rings[kLen][j], rings[kLen][(j + 1) % kRound]);
        tongueTip_ = tipV;
        tongueBody_ = rings[kLen / 2][kRound / 4];
        tongueLeft_ = rings[kLen / 2][0];
        tongueRight_ = rings[kLen / 2][kRound / 2];
        pivots_["tongue_root"] = rootC;
    }

    // ---- ears --------------------------------------------------------------------------------
    void buildEar(int side) {
        // A two-sided plate with a rolled helix rim and a concha bowl, tilted back ~15 degrees,
        // standing ~20 mm off the head at its top (ANSUR II ear length 63, breadth 36 mm).
        constexpr int kR = 8, kA = 20;
        const float len = 62.f, bre = 34.f;
        const glm::vec3 centre{side * 66.f, -2.f, -14.f};
        const float tilt = 0.26f;  // ear axis tilt back from vertical (rad)
        const uint16_t reg = side > 0 ? kEarL : kEarR;
        auto outline = [&](float a) {  // radius scale around the ear, a=0 up
            const float r = 1.f - 0.18f * std::pow(std::max(0.f, std::cos(a - kPi)), 3.f);  // narrower lobule
            return r;
        };
        auto point = [&](float rn, float a, bool front) {
            const float ca = std::cos(a), sa = std::sin(a);
            // In the ear plane: v up (tilted), u backward.
            float v = 0.5f * len * rn * ca * outline(a);
            float u = 0.5f * bre * rn * sa * outline(a);
            // Relief on the lateral face: helix rim, scapha groove, antihelix, concha.
            float h = 0.f;
            if (front) {
                h = 3.5f * std::exp(-std::pow((rn - 0.9f) / 0.09f, 2.f)) +
                    1.6f * std::exp(-std::pow((rn - 0.6f) / 0.1f, 2.f)) -
                    4.5f * std::exp(-std::pow(rn / 0.38f, 2.f)) * (ca < 0.4f ? 1.f : 0.5f);
                h += 1.5f;
            } else {
                h = -1.5f - 2.f * (1.f - rn);
            }
            // The front (tragus) edge is fixed to the head; the rest stands off it.
            const float standOff = 6.f + 14.f * clamp01(0.5f + 0.5f * sa) * clamp01(0.6f + 0.6f * ca);
            glm::vec3 p;
            p.y = centre.y + v * std::cos(tilt) + u * std::sin(tilt) * 0.3f;
            p.z = centre.z - u * std::cos(tilt) * 1.f + v * std::sin(tilt);
            p.x = centre.x + float(side) * (standOff * rn + h * 0.9f);
            return p;
        };
        std::vector<std::vector<uint32_t>> front, back;
        for (int ri = 1; ri <= kR; ++ri) {
            const float rn = float(ri) / kR;
            std::vector<uint32_t> fr, bk;
            for (int ai = 0; ai < kA; ++ai) {
                const float a = 2.f * kPi * float(ai) / kA;
                const glm::vec3 pf = point(rn, a, true), pb = point(rn, a, false);
                const float shade = 0.9f + 0.1f * rn;
                fr.push_back(b_.add(pf, {glm::mix(pal_.skin, pal_.skinRed, 0.35f) * shade, 0.25f}, reg));
                bk.push_back(b_.add(pb, {pal_.skin * 0.95f, 0.2f}, reg));
            }
            front.push_back(fr);
            back.push_back(bk);
        }
        const uint32_t cf = b_.add(point(0.f, 0.f, true), {pal_.skinRed * 0.6f, 0.1f}, reg);
        const uint32_t cb = b_.add(point(0.f, 0.f, false), {pal_.skin, 0.1f}, reg);
        const bool flip = side < 0;
        auto q = [&](uint32_t a, uint32_t bq, uint32_t c, uint32_t d) {
            if (flip) b_.quad(a, d, c, bq); else b_.quad(a, bq, c, d);
        };
        auto t = [&](uint32_t a, uint32_t bq, uint32_t c) {
            if (flip) b_.tri(a, c, bq); else b_.tri(a, bq, c);
        };
        for (int ai = 0; ai < kA; ++ai) {
            const int an = (ai + 1) % kA;
            t(cf, front[0][ai], front[0][an]);
            t(cb, back[0][an], back[0][ai]);
            for (int ri = 0; ri + 1 < kR; ++ri) {
                q(front[ri][ai], front[ri + 1][ai], front[ri + 1][an], front[ri][an]);
                q(back[ri][an], back[ri + 1][an], back[ri + 1][ai], back[ri][ai]);
            }
            // Rim joining front and back.
            q(front[kR - 1][ai], back[kR - 1][ai], back[kR - 1][an], front[kR - 1][an]);
        }
        earTop_[side > 0 ? 0 : 1] = front[kR - 2][0];
        earBack_[side > 0 ? 0 : 1] = front[kR - 2][kA / 4];
        earLobe_[side > 0 ? 0 : 1] = front[kR - 2][kA / 2];
        earFrontLow_[side > 0 ? 0 : 1] = back[2][kA * 5 / 8];
        earFrontHigh_[side > 0 ? 0 : 1] = back[2][kA * 7 / 8];
    }

    // ---- ambient occlusion ----------------------------------------------------------------------
    // Darkens creases (eye sockets, under the nose, the mouth corners, under the jaw) by probing
    // the skin field along the vertex normal: where the field is closer than the probe distance,
    // other skin is near. Baked into the albedo of skin vertices once.
    void bakeAmbientOcclusion() {
        auto& m = b_.mesh;
        std::vector<glm::vec3> normals(m.positions.size(), glm::vec3(0.f));
        for (size_t t = 0; t < m.indices.size(); t += 3) {
            const glm::vec3 a = toGlm(m.positions[m.indices[t]]), bb = toGlm(m.positions[m.indices[t + 1]]), c = toGlm(m.positions[m.indices[t + 2]]);
            const glm::vec3 n = glm::cross(bb - a, c - a);
            for (int k = 0; k < 3; ++k) normals[m.indices[t + k]] += n;
        }
        for (size_t v = 0; v < m.positions.size(); ++v) {
            const uint16_t r = b_.region[v];
            const bool skin = r <= kNeck;
            if (!skin) continue;
            const float len = glm::length(normals[v]);
            if (len <= 0.f) continue;
            const glm::vec3 n = normals[v] / len;
            float occlusion = 0.f, weight = 0.5f;
            for (float h : {2.f, 5.f, 10.f, 18.f}) {
                const float d = shape_.field(toGlm(m.positions[v]) + n * h);
                occlusion += weight * std::max(0.f, h - d) / h;
                weight *= 0.55f;
            }
            float ao = std::clamp(1.f - occlusion * 1.1f, 0.35f, 1.f);
            // The jaw shades the neck under its lower border from the key light above (a baked
            // soft shadow), from the chin round to the jaw angles.
            const glm::vec3 p = toGlm(m.positions[v]);
            {
                const float border = SkinShape::mandibleBorderY(p) + (lm_.mentonY + 107.f);
                const float below = smoothstep(border + 2.f, border - 7.f, p.y) *
                                    (1.f - smoothstep(border - 7.f, border - 50.f, p.y));
                ao *= 1.f - 0.42f * below * smoothstep(-40.f, 0.f, p.z);
            }
            m.colors[v] = toVec4(glm::vec4(glm::vec3(toGlm(m.colors[v])) * ao, m.colors[v].w));
        }
    }

    // ---- feature points -----------------------------------------------------------------------
    uint32_t nearestVertex(glm::vec3 p, std::initializer_list<uint16_t> regions) const {
        uint32_t best = UINT32_MAX;
        float bestD = 1e30f;
        for (uint32_t v = 0; v < b_.mesh.positions.size(); ++v) {
            if (regions.size() && std::find(regions.begin(), regions.end(), b_.region[v]) == regions.end()) continue;
            const float d = glm::length(toGlm(b_.mesh.positions[v]) - p);
            if (d < bestD) { bestD = d; best = v; }
        }
        return best;
    }
    uint32_t ringVertexNearestX(const std::vector<uint32_t>& ring, const std::vector<bool>& upperFlags,
                                float x, bool upper, bool extreme = false) const {
        uint32_t best = ring[0];
        float bestD = 1e30f;
        for (size_t i = 0; i < ring.size(); ++i) {
            if (!extreme && upperFlags[i] != upper) continue;
            const glm::vec3 p = toGlm(b_.mesh.positions[ring[i]]);
            const float d = extreme ? -p.x * x : std::fabs(p.x - x);
            if (d < bestD) { bestD = d; best = ring[i]; }
        }
        return best;
    }
    void setFp(int g, int i, uint32_t v) {
        fpVertex_[FeaturePointId{static_cast<uint8_t>(g), static_cast<uint8_t>(i)}.denseIndex()] = static_cast<int32_t>(v);
    }

    void setFeaturePoints() {
        const auto& P = b_.mesh.positions;
        const float a = lm_.mouthHalfWidth;
        const auto& up = mouthSpokesUpper_;
        // Inner lip contour (ring 0). Corners: the extreme x of the contact ring.
        setFp(2, 2, ringVertexNearestX(mouthRing_, up, 0.f, true));
        setFp(2, 3, ringVertexNearestX(mouthRing_, up, 0.f, false));
        setFp(2, 4, ringVertexNearestX(mouthRing_, up, 1.f, true, true));
        setFp(2, 5, ringVertexNearestX(mouthRing_, up, -1.f, true, true));
        setFp(2, 6, ringVertexNearestX(mouthRing_, up, a * 0.5f, true));
        setFp(2, 7, ringVertexNearestX(mouthRing_, up, -a * 0.5f, true));
        setFp(2, 8, ringVertexNearestX(mouthRing_, up, a * 0.5f, false));
        setFp(2, 9, ringVertexNearestX(mouthRing_, up, -a * 0.5f, false));
        // Outer lip contour (vermilion border ring).
        setFp(8, 1, ringVertexNearestX(outerLipRing_, up, 0.f, true));
        setFp(8, 2, ringVertexNearestX(outerLipRing_, up, 0.f, false));
        setFp(8, 3, ringVertexNearestX(outerLipRing_, up, 1.f, true, true));
        setFp(8, 4, ringVertexNearestX(outerLipRing_, up, -1.f, true, true));
        setFp(8, 5, ringVertexNearestX(outerLipRing_, up, a * 0.5f, true));
        setFp(8, 6, ringVertexNearestX(outerLipRing_, up, -a * 0.5f, true));
        setFp(8, 7, ringVertexNearestX(outerLipRing_, up, a * 0.5f, false));
        setFp(8, 8, ringVertexNearestX(outerLipRing_, up, -a * 0.5f, false));
        setFp(8, 9, ringVertexNearestX(outerLipRing_, up, -5.5f, true));
        setFp(8, 10, ringVertexNearestX(outerLipRing_, up, 5.5f, true));
        // Chin and jaw.
        const float my = lm_.mentonY;
        setFp(2, 1, nearestVertex(shape_.surface(0.f, my - 2.f), {kChin, kNeck}));
        setFp(2, 10, nearestVertex(shape_.surface(0.f, -88.f), {kChin}));
        setFp(2, 11, nearestVertex(shape_.surface(shape_.thetaForX(18.f, -96.f), -96.f), {kChin, kJawL}));
        setFp(2, 12, nearestVertex(shape_.surface(shape_.thetaForX(-18.f, -96.f), -96.f), {kChin, kJawR}));
        setFp(2, 13, nearestVertex(shape_.surface(1.35f, -72.f), {}));
        setFp(2, 14, nearestVertex(shape_.surface(-1.35f, -72.f), {}));
        // Eyes.
        for (int side : {+1, -1}) {
            const auto& ring = side > 0 ? eyeRingL_ : eyeRingR_;
            const auto& upf = side > 0 ? eyeSpokesUpperL_ : eyeSpokesUpperR_;
            const float px = side * lm_.pupilX;
            const int s = side > 0 ? 0 : 1;
            setFp(3, 1 + s, ringVertexNearestX(ring, upf, px, true));
            setFp(3, 3 + s, ringVertexNearestX(ring, upf, px, false));
            setFp(3, 5 + s, pupilCentre_[s]);
            // 3.7 left eye outer (left) corner, 3.8 right eye inner (left) corner,
            // 3.11 left eye inner (right) corner, 3.12 right eye outer (right) corner.
            const uint32_t mostLeft = ringVertexNearestX(ring, upf, 1.f, true, true);
            const uint32_t mostRight = ringVertexNearestX(ring, upf, -1.f, true, true);
            if (side > 0) { setFp(3, 7, mostLeft); setFp(3, 11, mostRight); }
            else { setFp(3, 8, mostLeft); setFp(3, 12, mostRight); }
            // Outer lid points: midway between the pupil and the outer corner.
            const float ox = side * (lm_.pupilX + lm_.outerCanthusX) * 0.5f;
            setFp(3, 9 + s, ringVertexNearestX(ring, upf, ox, false));
            setFp(3, 13 + s, ringVertexNearestX(ring, upf, ox, true));
            // Eyebrows.
            const uint16_t br = side > 0 ? kBrowL : kBrowR;
            const float inner = side * (lm_.innerCanthusX - 1.f), mid = side * (lm_.pupilX + 5.f),
                        outer = side * (lm_.outerCanthusX + 4.f);
            auto browPoint = [&](float x, float y) {
                return shape_.surface(shape_.thetaForX(x, y), y);
            };
            setFp(4, 1 + s, nearestVertex(browPoint(inner, lm_.pupilY + 15.5f), {br, kForehead}));
            setFp(4, 3 + s, nearestVertex(browPoint(mid, lm_.pupilY + 19.f), {br}));
            setFp(4, 5 + s, nearestVertex(browPoint(outer, lm_.pupilY + 14.5f), {br}));
            // Cheeks: 5.1/5.2 centre of the cheek, 5.3/5.4 cheekbone.
            const uint16_t ck = side > 0 ? kCheekL : kCheekR;
            setFp(5, 1 + s, nearestVertex(shape_.surface(shape_.thetaForX(side * 45.f, -42.f), -42.f), {ck}));
            setFp(5, 3 + s, nearestVertex(shape_.surface(shape_.thetaForX(side * 44.f, -6.f), -6.f), {ck}));
            // Ears.
            setFp(10, 1 + s, earTop_[s]);
            setFp(10, 3 + s, earBack_[s]);
            setFp(10, 5 + s, earLobe_[s]);
            setFp(10, 7 + s, earFrontLow_[s]);
            setFp(10, 9 + s, earFrontHigh_[s]);
        }
        // Tongue.
        setFp(6, 1, tongueTip_);
        setFp(6, 2, tongueBody_);
        setFp(6, 3, tongueLeft_);
        setFp(6, 4, tongueRight_);
        // Top of the spine: the head's rotation centre, behind and below the ears.
        const glm::vec3 spine{0.f, -62.f, -22.f};
        setFp(7, 1, nearestVertex(shape_.surface(kPi, -62.f), {kNeck, kScalp, kJawL, kJawR}));
        pivots_["head"] = spine;
        // Nose.
        auto noseAt = [&](float x, float y) { return shape_.surface(shape_.thetaForX(x, y), y); };
        setFp(9, 1, nearestVertex(noseAt(lm_.noseHalfWidth - 1.f, lm_.subnasaleY + 5.f), {kNose}));
        setFp(9, 2, nearestVertex(noseAt(-(lm_.noseHalfWidth - 1.f), lm_.subnasaleY + 5.f), {kNose}));
        setFp(9, 3, nearestVertex(shape_.surface(0.f, lm_.noseTipY), {kNose}));
        setFp(9, 4, nearestVertex(noseAt(-9.f, lm_.subnasaleY + 1.f), {kNose}));
        setFp(9, 5, nearestVertex(noseAt(9.f, lm_.subnasaleY + 1.f), {kNose}));
        setFp(9, 6, nearestVertex(noseAt(-6.f, lm_.nasionY - 6.f), {kNose}));
        setFp(9, 7, nearestVertex(noseAt(6.f, lm_.nasionY - 6.f), {kNose}));
        setFp(9, 12, nearestVertex(shape_.surface(0.f, -2.f), {kNose}));
        setFp(9, 13, nearestVertex(noseAt(6.f, -4.f), {kNose}));
        setFp(9, 14, nearestVertex(noseAt(-6.f, -4.f), {kNose}));
        setFp(9, 15, nearestVertex(shape_.surface(0.f, lm_.subnasaleY), {kNose, kUpperLip}));
        // Teeth: 9.8 top of the upper teeth (gum line), 9.9 bottom of the lower teeth,
        // 9.10 bottom of the upper teeth (incisal edge), 9.11 top of the lower teeth.
        const float upZ = incisorZ(true), loZ = incisorZ(false);
        setFp(9, 8, nearestVertex({0.f, lm_.stomionY - 1.f + 10.f, upZ}, {kUpperTeeth}));
        setFp(9, 9, nearestVertex({0.f, lm_.stomionY + 1.f - 9.f, loZ}, {kLowerTeeth}));
        setFp(9, 10, nearestVertex({0.f, lm_.stomionY - 1.f, upZ - 3.f}, {kUpperTeeth}));
        setFp(9, 11, nearestVertex({0.f, lm_.stomionY + 1.f, loZ - 3.f}, {kLowerTeeth}));
        // Hairline and skull.
        setFp(11, 1, nearestVertex(shape_.surface(0.f, 89.f), {kScalp, kForehead}));
        setFp(11, 2, nearestVertex(shape_.surface(-0.55f, 82.f), {kScalp, kForehead}));
        setFp(11, 3, nearestVertex(shape_.surface(0.55f, 82.f), {kScalp, kForehead}));
        setFp(11, 4, static_cast<uint32_t>(P.size()) > 0 ? nearestVertex({0.f, 140.f, -6.f}, {kScalp}) : 0u);
        setFp(11, 5, nearestVertex({0.f, 140.f, -6.f}, {kScalp}));
        setFp(11, 6, nearestVertex(shape_.surface(kPi, 20.f), {kScalp}));
        // Jaw hinge: between the condyles, ~12 mm in front of the tragus, just below it.
        pivots_["jaw_hinge"] = glm::vec3(0.f, -6.f, 10.f);
    }

    HeadOptions opt_;
    SkinShape shape_;
    Landmarks lm_;
    Palette pal_;
    Builder b_;
    std::vector<float> cols_, rows_;
    int zeroCol_ = 0;
    std::vector<uint32_t> grid_;
    int mouthC0_ = 0, mouthC1_ = 0, mouthR0_ = 0, mouthR1_ = 0;
    EyeRect eyeRectL_{}, eyeRectR_{};
    std::vector<uint32_t> mouthRing_, outerLipRing_, eyeRingL_, eyeRingR_;
    std::vector<bool> mouthSpokesUpper_, eyeSpokesUpperL_, eyeSpokesUpperR_;
    std::vector<float> mouthSlitX_;
    float mouthBackZ_ = 0.f;
    uint32_t pupilCentre_[2]{}, tongueTip_ = 0, tongueBody_ = 0, tongueLeft_ = 0, tongueRight_ = 0;
    uint32_t earTop_[2]{}, earBack_[2]{}, earLobe_[2]{}, earFrontLow_[2]{}, earFrontHigh_[2]{};
    std::array<int32_t, kFeaturePointCount> fpVertex_{};
    std::map<std::string, glm::vec3, std::less<>> pivots_;
};

}  // namespace

bool HeadOptions::isValid(std::string* why) const {
    auto fail = [&](const char* m) { if (why) *why = m; return false; };
    if (!(interpupillaryMm > 40.f && interpupillaryMm < 90.f)) return fail("interpupillaryMm must be in (40, 90)");
    if (!(intercanthalMm > 20.f && intercanthalMm < interpupillaryMm - 10.f)) return fail("intercanthalMm out of range");
    if (!(fissureLengthMm > 20.f && fissureLengthMm < 40.f)) return fail("fissureLengthMm must be in (20, 40)");
    if (!(irisDiameterMm > 9.f && irisDiameterMm < 14.f)) return fail("irisDiameterMm must be in (9, 14)");
    if (!(eyeballRadiusMm > 10.f && eyeballRadiusMm < 14.f)) return fail("eyeballRadiusMm must be in (10, 14)");
    if (!(mouthWidthMm > 40.f && mouthWidthMm < 64.f)) return fail("mouthWidthMm must be in (40, 64)");
    if (!(upperVermilionMm > 4.f && upperVermilionMm < 14.f)) return fail("upperVermilionMm must be in (4, 14)");
    if (!(lowerVermilionMm > 4.f && lowerVermilionMm < 16.f)) return fail("lowerVermilionMm must be in (4, 16)");
    if (!(noseWidthMm > 25.f && noseWidthMm < 45.f)) return fail("noseWidthMm must be in (25, 45)");
    if (lipContourVertices < 64) return fail("lipContourVertices must be >= 64");
    if (!(skinSpacingMm >= 2.f && skinSpacingMm <= 10.f)) return fail("skinSpacingMm must be in [2, 10]");
    return true;
}

Result<GeneratedHead> generateHeadGeometry(const HeadOptions& options) {
    std::string why;
    if (!options.isValid(&why)) return makeError("HeadOptions: " + why);
    HeadGenerator generator(options);
    return generator.run();
}

}  // namespace labbra
