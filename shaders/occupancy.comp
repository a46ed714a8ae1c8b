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
    // The Frame and Stats values before any branch: llvmpipe loads a storage buffer's
    // value lane by lane inside control flow.
    ivec2 size = ivec2(int(pc.width), int(pc.height));
    vec3 eye = pc.eye;
    vec3 forward = pc.forward;
    uint slices = pc.slices;
    uvec2 tiles = uvec2(pc.tiles_x, pc.tiles_y);
    float zmin = uintBitsToFloat(stats.depth_min);
    float zmax = uintBitsToFloat(stats.depth_max);
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= size.x || px.y >= size.y) {
        return;
    }
    vec4 p = imageLoad(g_position, px);
    if (p.w == 0.0) {
        return;
    }
    float z = max(dot(p.xyz - eye, forward), 1e-6);
    uint slice = depth_slice(z, zmin, zmax, slices);
    uint tile = (uint(px.y) / TILE_SIZE) * tiles.x + uint(px.x) / TILE_SIZE;
    occupied[slice * tiles.x * tiles.y + tile] = 1u;
}
