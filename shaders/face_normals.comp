#version 450
#extension GL_GOOGLE_include_directive : require
// Per-triangle (area-weighted) normals of the deformed mesh, each triangle once. Mirrors
// computeFaceNormals(); every intermediate is `precise` (docs/bit_exactness.md).
#include "labbra/face/gpu_shared.h"

layout(local_size_x = 64) in;

layout(std430, binding = 6) readonly buffer Out { float vertices[]; };  // position, normal
layout(std430, binding = 7) readonly buffer Triangles { uint triangles[]; };
layout(std430, binding = 10) writeonly buffer FaceNormals { float faceNormals[]; };

layout(push_constant) uniform Push { uint count; uint first; } push;

vec3 positionOf(uint i) { return vec3(vertices[i * 6u], vertices[i * 6u + 1u], vertices[i * 6u + 2u]); }

void main() {
    uint t = gl_GlobalInvocationID.x + push.first;
    if (t >= push.count) return;
    vec3 a = positionOf(triangles[t * 3u]);
    vec3 b = positionOf(triangles[t * 3u + 1u]);
    vec3 c = positionOf(triangles[t * 3u + 2u]);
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
    faceNormals[t * 3u] = cx;
    faceNormals[t * 3u + 1u] = cy;
    faceNormals[t * 3u + 2u] = cz;
}
