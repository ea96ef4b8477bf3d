#version 450
#extension GL_GOOGLE_include_directive : require
// Seed paper equations (1) and (2) and the weighted rotations, per vertex, from the flat rig
// (engine/src/face/deform.cpp builds it). The arithmetic mirrors deformPositions() operation for
// operation; every float intermediate is `precise` so that lavapipe neither fuses nor
// reassociates (docs/bit_exactness.md): the result equals the CPU reference bit for bit.
#include "labbra/face/gpu_shared.h"

layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Rest { float rest[]; };
layout(std430, binding = 1) readonly buffer TOffsets { uint translationOffsets[]; };
layout(std430, binding = 2) readonly buffer TInfluences { TranslationInfluence translations[]; };
layout(std430, binding = 3) readonly buffer ROffsets { uint rotationOffsets[]; };
layout(std430, binding = 4) readonly buffer RInfluences { RotationInfluence rotations[]; };
layout(std140, binding = 5) uniform Frame { FrameData frame; };
layout(std430, binding = 6) writeonly buffer Out { float outVertices[]; };  // position, normal

layout(push_constant) uniform Push { uint vertexCount; uint firstVertex; } push;

void main() {
    uint v = gl_GlobalInvocationID.x + push.firstVertex;
    if (v >= push.vertexCount) return;
    precise float px = rest[v * 3u];
    precise float py = rest[v * 3u + 1u];
    precise float pz = rest[v * 3u + 2u];
    for (uint k = translationOffsets[v]; k < translationOffsets[v + 1u]; ++k) {
        TranslationInfluence t = translations[k];
        precise float value = frame.fapValues[t.fapIndex >> 2u][t.fapIndex & 3u];
        if (value == 0.0) continue;  // as the CPU reference
        precise float mx = value * t.dx;
        precise float my = value * t.dy;
        precise float mz = value * t.dz;
        px = px + mx;
        py = py + my;
        pz = pz + mz;
    }
    for (uint k = rotationOffsets[v]; k < rotationOffsets[v + 1u]; ++k) {
        RotationInfluence r = rotations[k];
        RotationChannel c = frame.channels[r.channel];
        if (c.pivot.w == 0.0) continue;  // idle channel, as the CPU reference
        precise float qx = px - c.pivot.x;
        precise float qy = py - c.pivot.y;
        precise float qz = pz - c.pivot.z;
        precise float ax = c.row0.x * qx;
        precise float bx = c.row0.y * qy;
        precise float cx = c.row0.z * qz;
        precise float dx = ((ax + bx) + cx) + c.row0.w;
        precise float ay = c.row1.x * qx;
        precise float by = c.row1.y * qy;
        precise float cy = c.row1.z * qz;
        precise float dy = ((ay + by) + cy) + c.row1.w;
        precise float az = c.row2.x * qx;
        precise float bz = c.row2.y * qy;
        precise float cz = c.row2.z * qz;
        precise float dz = ((az + bz) + cz) + c.row2.w;
        precise float wx = r.weight * dx;
        precise float wy = r.weight * dy;
        precise float wz = r.weight * dz;
        px = px + wx;
        py = py + wy;
        pz = pz + wz;
    }
    outVertices[v * 6u] = px;
    outVertices[v * 6u + 1u] = py;
    outVertices[v * 6u + 2u] = pz;
}
