#version 450
#extension GL_GOOGLE_include_directive : require
// Vertex normals: the sum of the adjacent face normals in ascending triangle order (no atomics),
// normalised. Mirrors gatherVertexNormals(); every intermediate is `precise`.
#include "labbra/face/gpu_shared.h"

layout(local_size_x = 64) in;

layout(std430, binding = 6) buffer Out { float vertices[]; };  // normal (written)
layout(std430, binding = 8) readonly buffer AOffsets { uint adjacencyOffsets[]; };
layout(std430, binding = 9) readonly buffer ATriangles { uint adjacentTriangles[]; };
layout(std430, binding = 10) readonly buffer FaceNormals { float faceNormals[]; };

layout(push_constant) uniform Push { uint vertexCount; uint firstVertex; } push;

void main() {
    uint v = gl_GlobalInvocationID.x + push.firstVertex;
    if (v >= push.vertexCount) return;
    uint k0 = adjacencyOffsets[v];
    uint k1 = adjacencyOffsets[v + 1u];
    if (k0 == k1) {
        vertices[v * 6u + 3u] = 0.0;
        vertices[v * 6u + 4u] = 0.0;
        vertices[v * 6u + 5u] = 1.0;
        return;
    }
    uint t0 = adjacentTriangles[k0];
    precise float nx = faceNormals[t0 * 3u];
    precise float ny = faceNormals[t0 * 3u + 1u];
    precise float nz = faceNormals[t0 * 3u + 2u];
    for (uint k = k0 + 1u; k < k1; ++k) {
        uint t = adjacentTriangles[k];
        nx = nx + faceNormals[t * 3u];
        ny = ny + faceNormals[t * 3u + 1u];
        nz = nz + faceNormals[t * 3u + 2u];
    }
    precise float sx = nx * nx;
    precise float sy = ny * ny;
    precise float sz = nz * nz;
    precise float len2 = (sx + sy) + sz;
    if (len2 > 0.0) {
        precise float len = sqrt(len2);
        vertices[v * 6u + 3u] = nx / len;
        vertices[v * 6u + 4u] = ny / len;
        vertices[v * 6u + 5u] = nz / len;
    } else {
        vertices[v * 6u + 3u] = 0.0;
        vertices[v * 6u + 4u] = 0.0;
        vertices[v * 6u + 5u] = 1.0;
    }
}
