#version 450
// The STREAM triad a = b + s * c on the device (benchmarks/gpu_triad.cpp): its memory bandwidth,
// the ceiling the deformation kernels are compared against. One vec4 per invocation, 48 bytes
// moved (two reads, one write).
layout(local_size_x = 256) in;
layout(std430, set = 0, binding = 0) writeonly buffer A { vec4 a[]; };
layout(std430, set = 0, binding = 1) readonly buffer B { vec4 b[]; };
layout(std430, set = 0, binding = 2) readonly buffer C { vec4 c[]; };
layout(push_constant) uniform Push {
    uint count;  // vec4s in each array
    uint first;  // of this dispatch (a dispatch covers at most 65535 groups)
    float scalar;
};

void main() {
    const uint i = first + gl_GlobalInvocationID.x;
    if (i < count) a[i] = b[i] + scalar * c[i];
}
