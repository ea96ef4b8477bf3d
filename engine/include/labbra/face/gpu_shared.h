// One definition of every struct and constant shared by the C++ side (the CPU reference deformer,
// the renderer) and the GLSL shaders. Included by C++ (with static_asserts on layout) and by GLSL
// (std430/std140).
#ifndef LABBRA_GPU_SHARED_H
#define LABBRA_GPU_SHARED_H

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>
namespace labbra::gpu {
using uint = uint32_t;
struct vec4 {
    float x, y, z, w;
    // GLSL's v[i], i < 4.
    float& operator[](uint i) { return i == 0 ? x : i == 1 ? y : i == 2 ? z : w; }
    float operator[](uint i) const { return i == 0 ? x : i == 1 ? y : i == 2 ? z : w; }
};
struct mat4 {
    vec4 columns[4];  // column-major, as GLSL's mat4 and glm::mat4
};
#define LABBRA_CONST inline constexpr
#else
#define LABBRA_CONST const
#endif

// The per-frame values a translation influence reads: FAP n in slot n - 1 (68 FAPs padded to a
// multiple of 4), then the weights of the face's own morph targets (Face::morphTargets, a head
// driven through its ARKit blendshapes): target t in slot kFapSlots + t.
LABBRA_CONST uint kFapSlots = 72u;
LABBRA_CONST uint kMorphTargetSlots = 96u;
// Then the two halves of each FAP's value, for a motion that depends on its sign (a lip slides
// on the teeth when it moves into them, and moves freely away from them: deform.cpp,
// slideLipsOnTeeth): max(value, 0) in slot kPositiveHalfSlots + n - 1, min(value, 0) in slot
// kNegativeHalfSlots + n - 1. The sum stays linear per half, so the per-vertex work is the same.
LABBRA_CONST uint kPositiveHalfSlots = kFapSlots + kMorphTargetSlots;
LABBRA_CONST uint kNegativeHalfSlots = kPositiveHalfSlots + kFapSlots;
LABBRA_CONST uint kValueSlots = kNegativeHalfSlots + kFapSlots;
// The dense morph-target baseline (shaders/morph.comp, benchmarks only): a full-mesh blend shape
// per FAP, two (one per half) for a FAP whose motion depends on its sign, each reading one slot.
LABBRA_CONST uint kMaxDenseShapes = 132u;  // 66 FAPs, each at most two halves
struct DenseShapeTable {
    uint shapeCount;
    uint shapeSlots[kMaxDenseShapes];  // the value slot each shape scales
};
// Rotation channels: one per rotating FAP (jaw, eyelids, eyeballs, head).
LABBRA_CONST uint kMaxRotationChannels = 16u;

// One translational influence of equation (1) or (2) on a vertex: the displacement of the vertex
// per FAP unit, already multiplied by the falloff W_j, the region weight W_ki, the FAPU and the
// direction (or, for a bulge, by K_i * W1_j * W2_j * FAPU along the rest normal). A morph
// target's influence is its displacement at weight 1.
struct TranslationInfluence {
    uint slot;         // the value it scales: FAP number - 1, kFapSlots + morph target, or a half
    float dx, dy, dz;  // mm per FAP unit (per unit of weight)
};

// One rotational influence: the vertex moves by weight * ((R - I)(p - pivot) + t).
struct RotationInfluence {
    uint channel;
    float weight;
};

// A rotation channel for one frame, stored as D = R - I by rows so that a zero angle gives
// exactly zero displacement (R (p - c) + c - p would not round back to p).
struct RotationChannel {
    vec4 row0;   // xyz: first row of R - I; w: x of the translation t (the condylar glide)
    vec4 row1;   // w: y of t
    vec4 row2;   // w: z of t
    vec4 pivot;  // xyz: pivot in mm; w: 1 when the channel turns this frame, 0 when it is idle
};

// Everything that changes per frame: a uniform buffer (std140), since lavapipe reads a storage
// buffer lane by lane and a uniform buffer with one gather (benchmarks/results, 2026-12-21). The
// values are packed four to a vec4, as std140 would pad a float array to 16 bytes an element:
// slot s is values[s / 4][s % 4].
struct FrameData {
    vec4 values[kValueSlots / 4u];  // FAP values in FAP units, morph target weights, the FAPs' halves
    RotationChannel channels[kMaxRotationChannels];
    uint channelCount;
    uint pad0, pad1, pad2;
};

// The push constants of the raster pass (shaders/face.vert, shaders/face.frag), in the face
// frame (mm). Only vec4 and mat4 members: std140 and std430 lay them out alike, with no padding.
struct RasterPushConstants {
    mat4 viewProjection;  // face frame to Vulkan clip space
    vec4 eyePosition;     // xyz; w: mm per target pixel at the point looked at
    vec4 keyLight;        // xyz unit direction toward the light, w intensity
    vec4 fillLight;       // as keyLight
    vec4 background;      // rgb: the linear background colour (faded surfaces end in it), w = 1
};

// The key light's shadow map, as the raster pass samples it (shaders/face.frag, set 0 binding 1,
// std140: a mat4 and a vec4 lay out as in C++).
struct ShadowUniforms {
    mat4 lightViewProjection;  // face frame to the shadow map's clip space (orthographic, Vulkan depth 0..1)
    vec4 sampling;             // x: one texel in map coordinates, y: one texel in mm, z: strength 0..1,
                               // w: the depth range (mm) that 0..1 spans
};

// The shadow map's side in texels.
LABBRA_CONST uint kShadowMapSize = 1024u;
// Above this size of a target pixel (mm, where the camera looks), face.frag leaves out the skin's
// fine texture: pores and mottle finer than two pixels could only alias.
LABBRA_CONST float kSkinTextureCoarsestMm = 0.4f;

#ifdef __cplusplus
static_assert(sizeof(vec4) == 16 && offsetof(vec4, w) == 12);
static_assert(sizeof(ShadowUniforms) == 80);
static_assert(sizeof(TranslationInfluence) == 16);
static_assert(sizeof(RotationInfluence) == 8);
static_assert(sizeof(RotationChannel) == 64);
static_assert(sizeof(DenseShapeTable) == 4 * (1 + kMaxDenseShapes));
static_assert(sizeof(FrameData) == kValueSlots * 4 + kMaxRotationChannels * 64 + 16);
static_assert(offsetof(RasterPushConstants, eyePosition) == 64);
static_assert(offsetof(RasterPushConstants, keyLight) == 80);
static_assert(offsetof(RasterPushConstants, fillLight) == 96);
static_assert(offsetof(RasterPushConstants, background) == 112);
static_assert(sizeof(RasterPushConstants) == 128);
// 128 bytes is the least maxPushConstantsSize a Vulkan device may have: every device takes it.
static_assert(sizeof(RasterPushConstants) <= 128);
}  // namespace labbra::gpu
#undef LABBRA_CONST
#endif

#endif
