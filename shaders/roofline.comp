#version 460
// The roofline reference: an FMA-bound kernel. Each invocation runs ITERATIONS
// rounds of 8 independent vec4 fused multiply-adds (64 FLOP per round) and writes
// one value so the work cannot be optimised away.
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) writeonly buffer Out { vec4 sink[]; };
layout(push_constant) uniform Push { uint iterations; float seed; } pc;

void main() {
    float s = pc.seed + float(gl_GlobalInvocationID.x) * 1e-7;
    vec4 a0 = vec4(s), a1 = vec4(s + 1.0), a2 = vec4(s + 2.0), a3 = vec4(s + 3.0);
    vec4 a4 = vec4(s + 4.0), a5 = vec4(s + 5.0), a6 = vec4(s + 6.0), a7 = vec4(s + 7.0);
    const vec4 m = vec4(0.999999);
    const vec4 c = vec4(1e-6);
    for (uint i = 0u; i < pc.iterations; ++i) {
        a0 = fma(a0, m, c); a1 = fma(a1, m, c); a2 = fma(a2, m, c); a3 = fma(a3, m, c);
        a4 = fma(a4, m, c); a5 = fma(a5, m, c); a6 = fma(a6, m, c); a7 = fma(a7, m, c);
    }
    sink[gl_GlobalInvocationID.x] = a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7;
}
