// The pseudo-muscular deformer (seed paper section 3): the per-face rig compiled into flat,
// GPU-shaped data, and the CPU reference that evaluates it. The Vulkan compute path runs the
// same arithmetic in the same order on the same data (gpu_shared.h).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "labbra/util/vec.h"

#include "labbra/face/face.h"
#include "labbra/face/gpu_shared.h"
#include "labbra/mpeg4/mpeg4.h"
#include "labbra/util/result.h"

namespace labbra {

// How a rotating FAP turns its value into an angle.
struct RotationChannelDef {
    int fapNumber = 0;
    Vec3 pivot{0.f};
    int axis = 0;  // 0 = x, 1 = y, 2 = z (face frame)
    // AU FAPs: angle = value * 1e-5 rad. Distance FAPs: the angle that moves the feature point
    // vertically by value * FAPU (solved per frame), so the FAP keeps its MPEG-4 meaning.
    bool solveFromFeaturePoint = false;
    Vec3 featurePoint{0.f};  // neutral position, for solving
    // The feature point's own translation per unit of this FAP, applied before the rotation
    // (a lid's push off the cornea): the solve starts from where it puts the point.
    Vec3 featurePointShiftPerUnit{0.f};
    float signedUnitMm = 0.f;  // vertical mm per FAP unit (+ up)
    // How much of the rotation the feature point follows (its rotation weight; < 1 where a
    // measured motion gives the skin there a share of the jaw's, MeasuredFapMotion): the solve
    // turns the rest by 1 / share, so that the point still moves by value * FAPU.
    float featurePointShare = 1.f;
    // Beyond this angle the motion continues as a vertical translation of the whole rotating part
    // (the jaw: pure hinge rotation first, then the condyles glide; Posselt).
    float maxAngleRad = 0.45f;
};

// The compiled rig: per-vertex influence lists in CSR form (offsets -> entries), built once.
struct DeformRig {
    uint32_t vertexCount = 0;
    std::vector<float> restPositions;          // 3 per vertex, mm
    std::vector<float> restNormals;            // 3 per vertex
    std::vector<uint32_t> translationOffsets;  // vertexCount + 1
    std::vector<gpu::TranslationInfluence> translations;
    std::vector<uint32_t> rotationOffsets;  // vertexCount + 1
    std::vector<gpu::RotationInfluence> rotations;
    std::vector<uint32_t> triangles;           // 3 per triangle
    std::vector<uint32_t> adjacencyOffsets;    // vertexCount + 1
    std::vector<uint32_t> adjacentTriangles;   // ascending per vertex
    std::vector<RotationChannelDef> channels;  // in FAP order
    std::array<bool, kFapCount> fapDriven{};   // the rig moves something for FAP n
    // FAP n moves some vertex differently by its value's sign: those influences read the value's
    // halves (gpu_shared.h; a lip sliding on the teeth), so the FAP is linear in each half only.
    std::array<bool, kFapCount> signDependent{};
};

struct RigSummary {
    size_t translationInfluences = 0;
    size_t rotationInfluences = 0;
    size_t channels = 0;
    size_t bulgeVertices = 0;
};

// The FAP index (FAP number - 1) that a translation influence's slot follows, whole or one of its
// halves (gpu_shared.h); -1 for the slot of a face's own morph target.
inline int fapIndexOfSlot(uint32_t slot) {
    if (slot < kFapCount) return int(slot);
    if (slot >= gpu::kPositiveHalfSlots && slot < gpu::kPositiveHalfSlots + kFapCount)
        return int(slot - gpu::kPositiveHalfSlots);
    if (slot >= gpu::kNegativeHalfSlots && slot < gpu::kNegativeHalfSlots + kFapCount)
        return int(slot - gpu::kNegativeHalfSlots);
    return -1;
}

// Compiles a validated face into a rig: equation (1) weights, equation (2) bulges, rotations.
Result<DeformRig> buildRig(const Face& face, RigSummary* summary = nullptr);

// Adds the face's own morph targets (Face::morphTargets) to a rig built from it: target t becomes
// translation influences reading slot kFapSlots + t (gpu_shared.h), its displacement at weight 1,
// after each vertex's FAP influences; FapFrame::morphWeights drives them. The FAP deformation is
// unchanged, so FAPs and blendshapes can move the same head (the head's rotation then turns both:
// morph targets first, then the joints, as a game engine skins). The rotations are kept. A head
// driven only by FAPs leaves them out: each influence costs per frame, used or not.
Status addMorphTargets(DeformRig& rig, const Face& face);

// Per-frame data for a FAP frame: values and rotation matrices (trigonometry happens here,
// once per frame on the CPU, so the per-vertex work is exact on every device).
gpu::FrameData makeFrameData(const DeformRig& rig, const FapFrame& frame);

// CPU reference, in three passes: positions of vertices [begin, end); the (area-weighted) normal
// of triangles [begin, end) from all positions; the normal of vertices [begin, end) from all face
// normals, summed in ascending triangle order and normalised. Each is a pure function of its
// inputs; safe to call from several threads on disjoint ranges.
void deformPositions(const DeformRig& rig, const gpu::FrameData& frame, std::span<Vec3> positions, uint32_t begin,
                     uint32_t end);
// The rotations alone (jaw, lids, eyes, head), applied in place to vertices [begin, end) that are
// already translated: what deformPositions does after its translations, the same bits. A dense
// morph-target path (benchmarks/labbra_bench.cpp) blends its own shapes and then calls this.
void rotatePositions(const DeformRig& rig, const gpu::FrameData& frame, std::span<Vec3> positions, uint32_t begin,
                     uint32_t end);
void computeFaceNormals(const DeformRig& rig, std::span<const Vec3> positions, std::span<Vec3> faceNormals,
                        uint32_t begin, uint32_t end);
void gatherVertexNormals(const DeformRig& rig, std::span<const Vec3> faceNormals, std::span<Vec3> normals,
                         uint32_t begin, uint32_t end);

struct DeformOptions {
    int threads = 1;  // worker threads for the CPU reference (>= 1)
};

// Convenience: the whole mesh for one FAP frame.
void deform(const DeformRig& rig, const FapFrame& frame, std::vector<Vec3>& positions, std::vector<Vec3>& normals,
            const DeformOptions& options = {});
// Normals of the whole mesh from positions (both passes).
void computeNormals(const DeformRig& rig, std::span<const Vec3> positions, std::vector<Vec3>& normals,
                    const DeformOptions& options = {});

}  // namespace labbra
