#version 460
// Exclusive prefix sum of the per-(cell, kind) counts into offsets, in one workgroup:
// each invocation scans a contiguous block, the block sums are scanned in shared
// memory. O(cells); no invocation loops more than n / 1024 times.
#include "types.glsl"
#include "cull.glsl"

layout(local_size_x = 1024, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Counts { uint counts[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Offsets { uint offsets[]; };
layout(std430, set = 0, binding = 2) buffer Stats { CullStats stats; };

layout(std430, set = 0, binding = 3) readonly buffer Frame { CullFrame pc; };

shared uint partial[1024];

void main() {
    uint n = pc.slots;
    uint t = gl_LocalInvocationID.x;
    uint block = (n + 1023u) / 1024u;
    uint begin = min(n, t * block);
    uint end = min(n, begin + block);
    uint sum = 0u;
    uint longest = 0u;
    for (uint i = begin; i < end; ++i) {
        sum += counts[i];
        longest = max(longest, counts[i]);
    }
    partial[t] = sum;
    barrier();
    // Hillis-Steele inclusive scan of the 1024 block sums.
    for (uint d = 1u; d < 1024u; d <<= 1u) {
        uint add = t >= d ? partial[t - d] : 0u;
        barrier();
        partial[t] += add;
        barrier();
    }
    uint running = t == 0u ? 0u : partial[t - 1u];
    for (uint i = begin; i < end; ++i) {
        offsets[i] = running;
        running += counts[i];
    }
    atomicMax(stats.max_count, longest);
    if (t == 1023u) {
        stats.total = partial[1023];
    }
}
