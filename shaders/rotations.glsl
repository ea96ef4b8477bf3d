// The weighted rotations of the flat rig (jaw, eyelids, eyeballs, head), per vertex, after its
// translations: p += w ((R - I)(p - pivot) + t), in the rig's channel order. Mirrors
// deformPositions() operation for operation; every intermediate is `precise` (docs/bit_exactness.md).
// The including shader declares `rotationOffsets`, `rotations` (uniform texel buffers: a
// RotationInfluence a texel, channel and weight bits) and the frame's uniform block `frame`.
vec3 rotated(uint v, vec3 p) {
    precise float px = p.x;
    precise float py = p.y;
    precise float pz = p.z;
    uint rEnd = texelFetch(rotationOffsets, int(v + 1u)).x;
    for (uint k = texelFetch(rotationOffsets, int(v)).x; k < rEnd; ++k) {
        uvec2 r = texelFetch(rotations, int(k)).xy;  // channel, weight
        RotationChannel c = frame.channels[r.x];
        precise float weight = uintBitsToFloat(r.y);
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
        precise float wx = weight * dx;
        precise float wy = weight * dy;
        precise float wz = weight * dz;
        px = px + wx;
        py = py + wy;
        pz = pz + wz;
    }
    return vec3(px, py, pz);
}
