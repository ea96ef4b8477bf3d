#version 450
#extension GL_GOOGLE_include_directive : require
// Baseline for the benchmarks: dense morph targets as game engines and three.js do them, every
// FAP a full-mesh blend shape (two, one per half, where its motion depends on its sign:
// gpu_shared.h), p = rest + sum_s value_s * delta_s over the shapes whose value is not 0, then the
// rig's rotations (jaw, lids, eyes, head), as an engine's bones would turn the blended mesh.
// Positions only.
#include "labbra/face/gpu_shared.h"

layout(local_size_x = 64) in;

layout(binding = 0) uniform samplerBuffer rest;  // as deform.comp reads it
layout(binding = 3) uniform usamplerBuffer rotationOffsets;
layout(binding = 4) uniform usamplerBuffer rotations;
// A storage buffer: at 1M vertices the deltas pass maxTexelBufferElements.
layout(std430, binding = 13) readonly buffer Deltas {
    DenseShapeTable table;
    float deltas[];  // [shape][vertex * 3]
};
layout(std140, binding = 5) uniform Frame { FrameData frame; };
layout(binding = 6, r32f) uniform writeonly imageBuffer outVertices;

layout(push_constant) uniform Push { uint vertexCount; uint firstVertex; } push;

#include "rotations.glsl"

void main() {
    uint v = gl_GlobalInvocationID.x + push.firstVertex;
    if (v >= push.vertexCount) return;
    precise float px = texelFetch(rest, int(v * 3u)).x;
    precise float py = texelFetch(rest, int(v * 3u + 1u)).x;
    precise float pz = texelFetch(rest, int(v * 3u + 2u)).x;
    for (uint s = 0u; s < table.shapeCount; ++s) {
        uint slot = table.shapeSlots[s];
        precise float value = frame.values[slot >> 2u][slot & 3u];
        if (value == 0.0) continue;  // a shape at rest moves nothing
        uint base = (s * push.vertexCount + v) * 3u;
        px = px + value * deltas[base];
        py = py + value * deltas[base + 1u];
        pz = pz + value * deltas[base + 2u];
    }
    vec3 moved = rotated(v, vec3(px, py, pz));
    imageStore(outVertices, int(v * 6u), vec4(moved.x));
    imageStore(outVertices, int(v * 6u + 1u), vec4(moved.y));
    imageStore(outVertices, int(v * 6u + 2u), vec4(moved.z));
}
