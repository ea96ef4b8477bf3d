#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "labbra/bridge/articulation_faps.h"

namespace labbra {
namespace {

FeaturePointId fpId(int g, int i) { return FeaturePointId{uint8_t(g), uint8_t(i)}; }

struct FpVertices {
    uint32_t upper, lower, left, right, chin, innerUpper, innerLower;
    // The inner contour's side points (2.6 / 2.8 on the left, 2.7 / 2.9 on the right).
    uint32_t innerUpperL, innerUpperR, innerLowerL, innerLowerR;
    // The lower incisors' (9.11), where the face has teeth (kNoVertex otherwise): the lower lip's
    // protrusion is its own, beyond what the jaw carries.
    uint32_t lowerIncisor;
};
constexpr uint32_t kNoVertex = ~0u;

FpVertices fpVertices(const Face& face) {
    auto v = [&](int g, int i) {
        return static_cast<uint32_t>(face.description.featurePointVertex[fpId(g, i).denseIndex()]);
    };
    const uint32_t incisor = face.hasFeaturePoint(fpId(9, 11)) ? v(9, 11) : kNoVertex;
    return {v(8, 1), v(8, 2), v(8, 3), v(8, 4), v(2, 1), v(2, 2), v(2, 3), v(2, 6), v(2, 7), v(2, 8), v(2, 9), incisor};
}

ArticulatoryState measure(const Face& face, const FpVertices& fp, std::span<const Vec3> positions) {
    const auto& rest = face.mesh.positions;
    const auto moved = [&](uint32_t v) { return positions[v] - rest[v]; };
    ArticulatoryState s;
    s[Articulator::UL] = moved(fp.upper).y;
    s[Articulator::LL] = -moved(fp.lower).y;
    s[Articulator::LH] = s[Articulator::UL] + s[Articulator::LL];
    s[Articulator::LW] = moved(fp.left).x - moved(fp.right).x;
    // Protrusion of the lip body: the mean forward motion of its outer and inner midpoints (a marker
    // on the vermilion sits between the two; the border alone would let the lip fold over it).
    s[Articulator::UP] = 0.5f * (moved(fp.upper).z + moved(fp.innerUpper).z);
    // The lower lip's is its own: beyond the lower incisors' forward motion, which the jaw gives
    // it (turning about the condyles, the jaw takes the lower lip 2.5 mm back for a 6.6 mm drop on
    // the scanned head). The lip data's LP is the lip's (Greta's table has -0.1 mm at /a/ with a
    // 12 mm drop): measured against the face's rest, the solve pushed the lip 4 mm forward off
    // the teeth at every open vowel, a shelf in profile.
    const float carried = fp.lowerIncisor == kNoVertex ? 0.f : moved(fp.lowerIncisor).z;
    s[Articulator::LP] = 0.5f * (moved(fp.lower).z + moved(fp.innerLower).z) - carried;
    s[Articulator::JAW] = -moved(fp.chin).y;
    return s;
}

// The six controls and the FAPs each drives (unit weight; inner and outer contours move together).
constexpr int kControls = 6;  // jaw, upper vertical, lower vertical, width, upper protrusion, lower protrusion
// `compression`: the lips press together (LH < 0). The rest face has the inner lips in contact,
// so the inner contour does not close further (its FAPs only open); the outer contour takes the
// rest of the motion: the vermilion is compressed, the lips do not pass through each other.
// `innerOpen` opens the inner contour by that many FAP units more (what the outer contour's
// zones drag of it past contact), at the midpoints and at the sides.
struct InnerOpening {
    double mid = 0.0, side = 0.0;
};
// `upperSides`: the share of the upper lip's motion its sides take, between the midpoint and the
// corners (1: all of it, an almond; less: the rounded opening of protruded lips).
FapFrame framesOf(const std::array<double, kControls>& u, bool compression, InnerOpening innerOpen = {},
                  double upperSides = 1.0) {
    FapFrame f;
    f[3] = static_cast<float>(std::max(0.0, u[0]));
    const double innerUpper = compression ? std::min(0.0, u[1]) : u[1];
    const double innerLower = compression ? std::min(0.0, u[2]) : u[2];
    const double sides = u[1] < 0.0 ? upperSides : 1.0;     // only a rising upper lip is rounded
    f[4] = static_cast<float>(innerUpper - innerOpen.mid);  // + down
    for (int n : {8, 9}) f[n] = static_cast<float>(innerUpper * sides - innerOpen.side);
    f[51] = static_cast<float>(u[1]);
    for (int n : {55, 56}) f[n] = static_cast<float>(u[1] * sides);
    f[5] = static_cast<float>(innerLower - innerOpen.mid);  // + up
    for (int n : {10, 11}) f[n] = static_cast<float>(innerLower - innerOpen.side);
    for (int n : {52, 57, 58}) f[n] = static_cast<float>(u[2]);
    for (int n : {6, 7, 53, 54}) f[n] = static_cast<float>(u[3]);  // + outward
    f[17] = static_cast<float>(u[4]);
    f[16] = static_cast<float>(u[5]);
    return f;
}

// How far the lower lip drops against the lower teeth for a lower-lip opening LL (mm): nothing
// below 2 mm, then 15 % of the rest, at most 2 mm (the incisal edges of the lower teeth show by
// a millimetre or two in an open vowel).
float lowerLipDropMm(float lowerLipOpeningMm) { return std::clamp(0.15f * (lowerLipOpeningMm - 2.f), 0.f, 2.f); }

bool solve(std::array<std::array<double, kControls>, kControls> a, std::array<double, kControls>& x) {
    // Gaussian elimination with partial pivoting; a * x = x (in place).
    for (int c = 0; c < kControls; ++c) {
        int p = c;
        for (int r = c + 1; r < kControls; ++r)
            if (std::fabs(a[r][c]) > std::fabs(a[p][c])) p = r;
        if (std::fabs(a[p][c]) < 1e-12) return false;
        std::swap(a[p], a[c]);
        std::swap(x[p], x[c]);
        for (int r = c + 1; r < kControls; ++r) {
            const double f = a[r][c] / a[c][c];
            for (int k = c; k < kControls; ++k) a[r][k] -= f * a[c][k];
            x[r] -= f * x[c];
        }
    }
    for (int c = kControls - 1; c >= 0; --c) {
        for (int k = c + 1; k < kControls; ++k) x[c] -= a[c][k] * x[k];
        x[c] /= a[c][c];
    }
    return true;
}

}  // namespace

ArticulatoryState measureArticulation(const Face& face, std::span<const Vec3> positions) {
    const FpVertices fp = fpVertices(face);
    return measure(face, fp, positions);
}

Result<FapFrame> articulationToFaps(const Face& face, const DeformRig& rig, const ArticulatoryState& target,
                                    const ArticulationFapOptions& options, const JawTarget& jaw) {
    for (auto [g, i] :
         {std::pair{8, 1}, {8, 2}, {8, 3}, {8, 4}, {2, 1}, {2, 2}, {2, 3}, {2, 6}, {2, 7}, {2, 8}, {2, 9}})
        if (!face.hasFeaturePoint(fpId(g, i)))
            return makeError(face.name + ": articulation needs feature point " + std::to_string(g) + "." +
                             std::to_string(i));
    for (int n : {3, 4, 5, 6, 7, 8, 9, 10, 11, 16, 17, 51, 52, 53, 54, 55, 56, 57, 58})
        if (!face.implementsFap(n)) return makeError(face.name + ": articulation needs FAP " + std::to_string(n));
    const FpVertices fp = fpVertices(face);
    std::vector<Vec3> positions(rig.vertexCount);
    const bool compression = target[Articulator::LH] < 0.f;
    // Rounding: protruded lips open as a rounded aperture, not an almond. The scan's mouthFunnel
    // raises the upper lip's sides (2.6 and 8.5) by 45-50 % of its midpoints, while the rig's
    // zones, with the sides' FAPs equal to the midpoint's, raise them by 109 % (/a/); the lower
    // lip, carried by the jaw, already opens its sides by 80 %, as mouthFunnel does. Full
    // rounding at 1.3 mm of mean protrusion (the table's /ˈu/ has 1.34 mm, /o/ 0.6, /ʃ/ 1.2).
    const double rounding = std::clamp(0.5 * double(target[Articulator::UP] + target[Articulator::LP]) / 1.3, 0.0, 1.0);
    const double upperSides = 1.0 - 0.55 * rounding;
    InnerOpening innerOpen;
    // The consonant's own jaw (JawTarget): only where the jaw opens, on a face with the lower
    // incisors' feature point.
    const bool jawCarries = target[Articulator::LL] >= 0.f;
    const FeaturePointId incisorId = fpId(9, 11);
    const bool jawHeld = jawCarries && jaw.raise > 0.f && face.hasFeaturePoint(incisorId);
    const uint32_t incisor =
        jawHeld ? static_cast<uint32_t>(face.description.featurePointVertex[incisorId.denseIndex()]) : 0u;
    // Only the feature-point vertices are evaluated: deformPositions works on vertex ranges.
    auto state = [&](const std::array<double, kControls>& u) {
        const gpu::FrameData data = makeFrameData(rig, framesOf(u, compression, innerOpen, upperSides));
        for (uint32_t v : {fp.upper, fp.lower, fp.left, fp.right, fp.chin, fp.innerUpper, fp.innerLower, fp.innerUpperL,
                           fp.innerUpperR, fp.innerLowerL, fp.innerLowerR, fp.lowerIncisor})
            if (v != kNoVertex) deformPositions(rig, data, positions, v, v + 1);
        return measure(face, fp, positions);
    };
    // The jaw carries the lower lip: when the lips open (LL >= 0) the jaw is solved from LL and
    // the lower-lip FAPs stay at rest; for compression (LL < 0: the lower lip presses up) the jaw
    // rests and the lower-lip FAPs raise the lip. JAW is therefore an output here (measured at
    // 2.1): the table's JAW column is not a chin displacement that a real mandible reaches together
    // with its LL (docs/lip_model.md).
    std::array<int, 5> active = jawCarries ? std::array<int, 5>{0, 1, 3, 4, 5} : std::array<int, 5>{2, 1, 3, 4, 5};
    constexpr Articulator kEquations[5] = {Articulator::LL, Articulator::UL, Articulator::LW, Articulator::UP,
                                           Articulator::LP};
    std::array<double, kControls> u{};
    if (jawCarries) u[0] = std::max(0.0, double(target[Articulator::LL]) / face.fapu.mnsMm * 0.6);
    // As the mouth opens, the lower lip drops a little against the lower teeth (depressor labii
    // inferioris): the incisal edges show clear of its inner edge instead of grazing it. The lower
    // lip's own FAPs take that share of LL, fixed; the jaw is solved for the rest.
    if (jawCarries) u[2] = -double(lowerLipDropMm(target[Articulator::LL])) / face.fapu.mnsMm;
    // Newton steps on the controls in `active` (the others stay as they are).
    auto newton = [&]() -> Status {
        for (int it = 0; it < options.iterations; ++it) {
            const ArticulatoryState s = state(u);
            std::array<double, kControls> residual{};
            double worst = 0.0;
            for (int k = 0; k < 5; ++k) {
                residual[static_cast<size_t>(k)] = target[kEquations[k]] - s[kEquations[k]];
                worst = std::max(worst, std::fabs(residual[static_cast<size_t>(k)]));
            }
            if (worst < options.toleranceMm) break;
            // Jacobian by finite differences on the face's own deformation (50 FAP units per control).
            std::array<std::array<double, kControls>, kControls> j{};
            for (int k = 0; k < kControls; ++k)
                j[static_cast<size_t>(k)][static_cast<size_t>(k)] = 1.0;  // unused rows: identity
            for (int c = 0; c < 5; ++c) {
                auto v = u;
                const int control = active[static_cast<size_t>(c)];
                v[static_cast<size_t>(control)] += 50.0;
                const ArticulatoryState sv = state(v);
                for (int k = 0; k < 5; ++k)
                    j[static_cast<size_t>(k)][static_cast<size_t>(c)] = (sv[kEquations[k]] - s[kEquations[k]]) / 50.0;
            }
            for (int k = 5; k < kControls; ++k) {
                for (int c = 0; c < kControls; ++c)
                    j[static_cast<size_t>(k)][static_cast<size_t>(c)] = c == k ? 1.0 : 0.0;
                residual[static_cast<size_t>(k)] = 0.0;
            }
            for (int k = 0; k < 5; ++k) j[static_cast<size_t>(k)][5] = 0.0;
            if (!solve(j, residual))
                return makeError(face.name + ": the lip FAPs cannot reach this articulation (singular)");
            for (int c = 0; c < 5; ++c)
                u[static_cast<size_t>(active[static_cast<size_t>(c)])] += residual[static_cast<size_t>(c)];
            u[0] = std::max(0.0, u[0]);
        }
        return Status{};
    };
    // In compression the inner lips end in contact: the outer contour is solved for the target,
    // then the inner one opened by what it was dragged past contact, and the outer solved again.
    for (int round = 0; round < (compression ? 4 : 1); ++round) {
        if (round > 0) {
            auto gap = [&](uint32_t upper, uint32_t lower) {  // < 0: overlap
                return double(positions[upper].y - positions[lower].y);
            };
            // Contact is the lips pressed 0.8 mm into each other at the three inner points: soft
            // tissue meets along the whole line, with no sliver of the cavity between the points
            // (0.3 mm left a few dark pixels at a closure).
            constexpr double kContactMm = -0.8;
            const double mid = gap(fp.innerUpper, fp.innerLower) - kContactMm,
                         side = 0.5 * (gap(fp.innerUpperL, fp.innerLowerL) + gap(fp.innerUpperR, fp.innerLowerR)) -
                                kContactMm;
            if (std::fabs(mid) < 0.05 && std::fabs(side) < 0.05) break;
            // Half from each lip; never closing the inner contour past where it rests.
            innerOpen.mid = std::max(0.0, innerOpen.mid - 0.5 * mid / face.fapu.mnsMm);
            innerOpen.side = std::max(0.0, innerOpen.side - 0.5 * side / face.fapu.mnsMm);
        }
        if (auto st = newton(); !st) return st.error();
        if (compression) (void)state(u);  // the positions of the solution, for the inner gap
    }
    if (jawHeld) {
        // How far the jaw takes the lower incisors down for FAP 3 = `open` (the rest of the
        // frame as solved).
        auto incisorDrop = [&](double open) {
            auto v = u;
            v[0] = open;
            const gpu::FrameData data = makeFrameData(rig, framesOf(v, compression, innerOpen, upperSides));
            deformPositions(rig, data, positions, incisor, incisor + 1);
            return double(face.mesh.positions[incisor].y - positions[incisor].y);
        };
        const double carried = incisorDrop(u[0]);
        const double raise = std::clamp(double(jaw.raise), 0.0, 1.0);
        const double allowed =
            (1.0 - raise) * carried + raise * std::min(carried, std::max(0.0, double(jaw.incisorDropMm)));
        if (carried > allowed + 0.01 && u[0] > 0.0) {
            // The jaw stops at the allowed drop (regula falsi on FAP 3, the bracket's low end
            // if it has not converged: never further down), and the lower lip's own FAPs, kept
            // so far at their fixed share, are solved for LL in its place. Those FAPs do not
            // move 9.11, which rides on the jaw alone.
            double lo = 0.0, dropLo = incisorDrop(0.0), hi = u[0], dropHi = carried, open = lo;
            bool converged = false;
            for (int it = 0; it < 12; ++it) {
                open = std::max(0.0, lo + (allowed - dropLo) * (hi - lo) / std::max(1e-9, dropHi - dropLo));
                const double drop = incisorDrop(open);
                converged = std::fabs(drop - allowed) <= 0.005;
                if (converged) break;
                if (drop > allowed) {
                    hi = open, dropHi = drop;
                } else {
                    lo = open, dropLo = drop;
                }
            }
            u[0] = converged ? open : lo;
            active = {2, 1, 3, 4, 5};
            if (auto st = newton(); !st) return st.error();
        }
    }
    return framesOf(u, compression, innerOpen, upperSides);
}

float labiodentalWeight(const ArticulatoryState& s) {
    const float back = std::clamp((-s[Articulator::LP] - 1.0f) / 1.2f, 0.0f, 1.0f);
    const float closed = std::clamp(2.0f - s[Articulator::LL], 0.0f, 1.0f);
    return back * closed;
}

Result<FapFrame> withLabiodentalContact(const Face& face, const DeformRig& rig, const FapFrame& faps, float weight) {
    if (weight <= 0.f) return faps;
    for (auto [g, i] : {std::pair{2, 3}, {9, 10}})
        if (!face.hasFeaturePoint(fpId(g, i)))
            return makeError(face.name + ": the labiodental contact needs feature point " + std::to_string(g) + "." +
                             std::to_string(i));
    for (int n : {4, 5, 8, 9, 10, 11, 16})
        if (!face.implementsFap(n))
            return makeError(face.name + ": the labiodental contact needs FAP " + std::to_string(n));
    const auto vertex = [&](int g, int i) {
        return static_cast<uint32_t>(face.description.featurePointVertex[fpId(g, i).denseIndex()]);
    };
    const uint32_t lip = vertex(2, 3), teeth = vertex(9, 10);
    std::vector<Vec3> positions(rig.vertexCount);
    const float mns = face.fapu.unitSize(FapUnit::MNS) * 1024.f;
    // The lower lip meets the upper incisal edge from below: its inner edge under the edge's
    // labial face, 0.05 MNS (1 mm on an adult) down, so that the edge rests on the lip. On a
    // head whose lower-lip protrusion rolls the lip in (a measured mouthRollLower, face.h), the
    // vermilion turns up under the teeth and shows thinner from the front, as it does in /f v/.
    // (Tucked further back, the lip's lining behind the edge went 0.3-0.7 mm into the lower
    // incisors on the scanned head, ScannedHeadContact.)
    const double belowMm = 0.05 * mns;
    auto place = [&](double push, double raise) {
        FapFrame f = faps;
        f[16] += static_cast<float>(push);
        f[5] += static_cast<float>(raise);
        const gpu::FrameData data = makeFrameData(rig, f);
        for (uint32_t v : {lip, teeth}) deformPositions(rig, data, positions, v, v + 1);
        return std::array<double, 2>{double(positions[lip].z - positions[teeth].z),
                                     double(positions[lip].y - (positions[teeth].y - belowMm))};
    };
    constexpr double kMaxPush = 400.0, kMaxRaise = 200.0;  // FAP units (MNS / 1024)
    double push = 0, raise = 0;
    // Levenberg-Marquardt on the two FAPs: Newton where the lip can reach the edge, and the
    // nearest reachable placement where it cannot. On a speaker whose incisors meet edge to edge
    // (identity 24: the upper edge 2.7 mm behind the lip, the lower incisors right under it), the
    // slide on the teeth (buildRig) leaves the inner lip only the lower incisors' labial face to
    // move along: both FAPs move it along that one line, the system is singular, and plain Newton
    // ran to the box's corner with the lip 7.5 mm below the edge.
    double cost = 0;
    for (int it = 0; it < 12; ++it) {
        const auto r = place(push, raise);
        cost = r[0] * r[0] + r[1] * r[1];
        if (std::fabs(r[0]) < 0.05 && std::fabs(r[1]) < 0.05) break;
        const auto a = place(push + 20.0, raise), b = place(push, raise + 20.0);
        const double j00 = (a[0] - r[0]) / 20.0, j10 = (a[1] - r[1]) / 20.0, j01 = (b[0] - r[0]) / 20.0,
                     j11 = (b[1] - r[1]) / 20.0;
        // (J^T J + lambda diag(J^T J)) step = -J^T r
        const double h00 = j00 * j00 + j10 * j10, h11 = j01 * j01 + j11 * j11, h01 = j00 * j01 + j10 * j11;
        const double g0 = j00 * r[0] + j10 * r[1], g1 = j01 * r[0] + j11 * r[1];
        bool improved = false;
        for (double lambda : {1e-4, 1e-2, 1.0, 100.0}) {
            const double a00 = h00 * (1 + lambda) + 1e-12, a11 = h11 * (1 + lambda) + 1e-12;
            const double det = a00 * a11 - h01 * h01;
            if (!(det > 0.0)) continue;
            // Within a lip's reach (FAP units): the other 49 of identities 1-50 need at most 331
            // and 158.
            const double p = std::clamp(push - (a11 * g0 - h01 * g1) / det, -kMaxPush, kMaxPush);
            const double q = std::clamp(raise - (a00 * g1 - h01 * g0) / det, -kMaxRaise, kMaxRaise);
            const auto rn = place(p, q);
            if (rn[0] * rn[0] + rn[1] * rn[1] < cost) {
                push = p, raise = q, improved = true;
                break;
            }
        }
        if (!improved) break;  // the nearest placement the lip can reach
    }
    FapFrame out = faps;
    out[16] += static_cast<float>(weight * push);
    out[5] += static_cast<float>(weight * raise);
    // The upper incisors show resting on the lip: the inner upper lip lifts 0.055 MNS (1.2 mm on
    // an adult) at its midpoint, three quarters of that at its sides, and the lower lip's sides
    // rise 0.02 MNS over the lower teeth there. (At 3 mm, in session 10, the frozen pixel reader
    // took 2 of 30 /f v/ for other groups; docs/lipreading.md has this one's numbers.)
    const float lift = weight * 0.055f * 1024.f, sides = weight * 0.02f * 1024.f;
    out[4] -= lift;  // lower_t_midlip: + down
    out[8] -= 0.75f * lift;
    out[9] -= 0.75f * lift;
    out[10] += sides;  // raise_b_lip_lm / _rm: + up
    out[11] += sides;
    return out;
}

}  // namespace labbra
