#version 450
#extension GL_GOOGLE_include_directive : require
// Vertex normals of the deformed mesh: the area-weighted sum of the adjacent face normals,
// gathered in ascending triangle order (no atomics), normalised. Mirrors computeNormals().
#include "labbra/gpu_shared.h"

layout(local_size_x = 64) in;

layout(std430, binding = 6) buffer Out { float vertices[]; };  // position (read), normal (written)
layout(std430, binding = 7) readonly buffer Triangles { uint triangles[]; };
layout(std430, binding = 8) readonly buffer AOffsets { uint adjacencyOffsets[]; };
layout(std430, binding = 9) readonly buffer ATriangles { uint adjacentTriangles[]; };

layout(push_constant) uniform Push { uint vertexCount; uint firstVertex; } push;

vec3 positionOf(uint i) { return vec3(vertices[i * 6u], vertices[i * 6u + 1u], vertices[i * 6u + 2u]); }

void main() {
    uint v = gl_GlobalInvocationID.x + push.firstVertex;
    if (v >= push.vertexCount) return;
    precise float nx = 0.0;
    precise float ny = 0.0;
    precise float nz = 0.0;
    bool first = true;
    for (uint k = adjacencyOffsets[v]; k < adjacencyOffsets[v + 1u]; ++k) {
        uint t = adjacentTriangles[k];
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
        precise float cx = p1 - p2;
        precise float p3 = e1z * e2x;
        precise float p4 = e1x * e2z;
        precise float cy = p3 - p4;
        precise float p5 = e1x * e2y;
        precise float p6 = e1y * e2x;
        precise float cz = p5 - p6;
        if (first) {
            nx = cx;
            ny = cy;
            nz = cz;
            first = false;
        } else {
            nx = nx + cx;
            ny = ny + cy;
            nz = nz + cz;
        }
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
