#version 450
#extension GL_GOOGLE_include_directive : require
// Vertex normals: the sum of the adjacent face normals in ascending triangle order (no atomics),
// normalised. Mirrors gatherVertexNormals(); every intermediate is `precise`.
#include "labbra/face/gpu_shared.h"

layout(local_size_x = 64) in;

layout(binding = 6, r32f) uniform writeonly imageBuffer vertices;  // normal (written)
// Read through texel buffers, as deform.comp reads the rig; the face normals through the view
// (binding 12) of what face_normals.comp wrote at binding 10.
layout(binding = 8) uniform usamplerBuffer adjacencyOffsets;
layout(binding = 9) uniform usamplerBuffer adjacentTriangles;
layout(binding = 12) uniform samplerBuffer faceNormals;  // xyz, a texel a triangle

layout(push_constant) uniform Push { uint vertexCount; uint firstVertex; } push;

void main() {
    uint v = gl_GlobalInvocationID.x + push.firstVertex;
    if (v >= push.vertexCount) return;
    uint k0 = texelFetch(adjacencyOffsets, int(v)).x;
    uint k1 = texelFetch(adjacencyOffsets, int(v + 1u)).x;
    if (k0 == k1) {
        imageStore(vertices, int(v * 6u + 3u), vec4(0.0));
        imageStore(vertices, int(v * 6u + 4u), vec4(0.0));
        imageStore(vertices, int(v * 6u + 5u), vec4(1.0));
        return;
    }
    uint t0 = texelFetch(adjacentTriangles, int(k0)).x;
    vec4 n0 = texelFetch(faceNormals, int(t0));
    precise float nx = n0.x;
    precise float ny = n0.y;
    precise float nz = n0.z;
    for (uint k = k0 + 1u; k < k1; ++k) {
        uint t = texelFetch(adjacentTriangles, int(k)).x;
        vec4 n = texelFetch(faceNormals, int(t));
        nx = nx + n.x;
        ny = ny + n.y;
        nz = nz + n.z;
    }
    precise float sx = nx * nx;
    precise float sy = ny * ny;
    precise float sz = nz * nz;
    precise float len2 = (sx + sy) + sz;
    if (len2 > 0.0) {
        precise float len = sqrt(len2);
        imageStore(vertices, int(v * 6u + 3u), vec4(nx / len));
        imageStore(vertices, int(v * 6u + 4u), vec4(ny / len));
        imageStore(vertices, int(v * 6u + 5u), vec4(nz / len));
    } else {
        imageStore(vertices, int(v * 6u + 3u), vec4(0.0));
        imageStore(vertices, int(v * 6u + 4u), vec4(0.0));
        imageStore(vertices, int(v * 6u + 5u), vec4(1.0));
    }
}
