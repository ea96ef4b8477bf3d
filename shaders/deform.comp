#version 450
#extension GL_GOOGLE_include_directive : require
// Seed paper equations (1) and (2) and the weighted rotations, per vertex, from the flat rig
// (engine/src/face/deform.cpp builds it). The arithmetic mirrors deformPositions() operation for
// operation; every float intermediate is `precise` so that lavapipe neither fuses nor
// reassociates (docs/bit_exactness.md): the result equals the CPU reference bit for bit.
#include "labbra/face/gpu_shared.h"

layout(local_size_x = 64) in;

// The rig is read through uniform texel buffers (gpu/deform_pass.h: lavapipe gathers them; it
// would read a storage buffer lane by lane). The influences are the structs of gpu_shared.h, a
// texel each: TranslationInfluence as (slot, dx, dy, dz bits), RotationInfluence as
// (channel, weight bits).
layout(binding = 0) uniform samplerBuffer rest;
layout(binding = 1) uniform usamplerBuffer translationOffsets;
layout(binding = 2) uniform usamplerBuffer translations;
layout(binding = 3) uniform usamplerBuffer rotationOffsets;
layout(binding = 4) uniform usamplerBuffer rotations;
layout(std140, binding = 5) uniform Frame { FrameData frame; };
layout(binding = 6, r32f) uniform writeonly imageBuffer outVertices;  // position, normal

layout(push_constant) uniform Push { uint vertexCount; uint firstVertex; } push;

#include "rotations.glsl"

void main() {
    uint v = gl_GlobalInvocationID.x + push.firstVertex;
    if (v >= push.vertexCount) return;
    precise float px = texelFetch(rest, int(v * 3u)).x;
    precise float py = texelFetch(rest, int(v * 3u + 1u)).x;
    precise float pz = texelFetch(rest, int(v * 3u + 2u)).x;
    uint tEnd = texelFetch(translationOffsets, int(v + 1u)).x;
    for (uint k = texelFetch(translationOffsets, int(v)).x; k < tEnd; ++k) {
        uvec4 t = texelFetch(translations, int(k));  // slot, dx, dy, dz
        precise float value = frame.values[t.x >> 2u][t.x & 3u];
        if (value == 0.0) continue;  // as the CPU reference
        precise float mx = value * uintBitsToFloat(t.y);
        precise float my = value * uintBitsToFloat(t.z);
        precise float mz = value * uintBitsToFloat(t.w);
        px = px + mx;
        py = py + my;
        pz = pz + mz;
    }
    vec3 moved = rotated(v, vec3(px, py, pz));
    imageStore(outVertices, int(v * 6u), vec4(moved.x));
    imageStore(outVertices, int(v * 6u + 1u), vec4(moved.y));
    imageStore(outVertices, int(v * 6u + 2u), vec4(moved.z));
}
