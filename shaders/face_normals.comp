#version 450
#extension GL_GOOGLE_include_directive : require
// Per-triangle (area-weighted) normals of the deformed mesh, each triangle once. Mirrors
// computeFaceNormals(); every intermediate is `precise` (docs/bit_exactness.md).
#include "labbra/face/gpu_shared.h"

layout(local_size_x = 64) in;

// Read through texel buffers, as deform.comp reads the rig: the vertex buffer deform.comp wrote
// (binding 6) through its view at binding 11.
layout(binding = 11) uniform samplerBuffer vertices;  // position, normal
layout(binding = 7) uniform usamplerBuffer triangles;
layout(binding = 10, rgba32f) uniform writeonly imageBuffer faceNormals;  // xyz, a texel a triangle

layout(push_constant) uniform Push { uint count; uint first; } push;

vec3 positionOf(uint i) {
    return vec3(texelFetch(vertices, int(i * 6u)).x, texelFetch(vertices, int(i * 6u + 1u)).x,
                texelFetch(vertices, int(i * 6u + 2u)).x);
}

void main() {
    uint t = gl_GlobalInvocationID.x + push.first;
    if (t >= push.count) return;
    vec3 a = positionOf(texelFetch(triangles, int(t * 3u)).x);
    vec3 b = positionOf(texelFetch(triangles, int(t * 3u + 1u)).x);
    vec3 c = positionOf(texelFetch(triangles, int(t * 3u + 2u)).x);
    precise float e1x = b.x - a.x;
    precise float e1y = b.y - a.y;
    precise float e1z = b.z - a.z;
    precise float e2x = c.x - a.x;
    precise float e2y = c.y - a.y;
    precise float e2z = c.z - a.z;
    precise float p1 = e1y * e2z;
    precise float p2 = e1z * e2y;
    precise float p3 = e1z * e2x;
    precise float p4 = e1x * e2z;
    precise float p5 = e1x * e2y;
    precise float p6 = e1y * e2x;
    precise float cx = p1 - p2;
    precise float cy = p3 - p4;
    precise float cz = p5 - p6;
    imageStore(faceNormals, int(t), vec4(cx, cy, cz, 0.0));
}
