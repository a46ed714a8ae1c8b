#version 460
// Clustered culling: marks the clusters that hold at least one pixel, so lights are
// binned only where there is geometry to light.
#include "types.glsl"
#include "cull.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D g_position;
layout(std430, set = 0, binding = 1) buffer Occupied { uint occupied[]; };
layout(std430, set = 0, binding = 2) readonly buffer Stats { CullStats stats; };

layout(std430, set = 0, binding = 3) readonly buffer Frame { CullFrame pc; };

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= int(pc.width) || px.y >= int(pc.height)) {
        return;
    }
    vec4 p = imageLoad(g_position, px);
    if (p.w == 0.0) {
        return;
    }
    float z = max(dot(p.xyz - pc.eye, pc.forward), 1e-6);
    uint slice = depth_slice(z, uintBitsToFloat(stats.depth_min), uintBitsToFloat(stats.depth_max), pc.slices);
    uint tile = (uint(px.y) / TILE_SIZE) * pc.tiles_x + uint(px.x) / TILE_SIZE;
    occupied[slice * pc.tiles_x * pc.tiles_y + tile] = 1u;
}
