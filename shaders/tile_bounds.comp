#version 460
// Per tile: the view-depth bounds of its covered pixels; per frame: the depth range.
#include "types.glsl"
#include "cull.glsl"

layout(local_size_x = 16, local_size_y = 16, local_size_z = 1) in;

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D g_position;
layout(std430, set = 0, binding = 1) buffer Tiles { uvec2 tile_bounds[]; };
layout(std430, set = 0, binding = 2) buffer Stats { CullStats stats; };

layout(std430, set = 0, binding = 3) readonly buffer Frame { CullFrame pc; };

shared uint tile_min;
shared uint tile_max;

void main() {
    if (gl_LocalInvocationIndex == 0u) {
        tile_min = EMPTY_MIN;
        tile_max = EMPTY_MAX;
    }
    barrier();
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x < int(pc.width) && px.y < int(pc.height)) {
        vec4 p = imageLoad(g_position, px);
        if (p.w != 0.0) {
            // Depths are positive in front of the camera, so their bits order like them.
            float z = max(dot(p.xyz - pc.eye, pc.forward), 1e-6);
            atomicMin(tile_min, floatBitsToUint(z));
            atomicMax(tile_max, floatBitsToUint(z));
        }
    }
    barrier();
    if (gl_LocalInvocationIndex == 0u) {
        uint tile = gl_WorkGroupID.y * pc.tiles_x + gl_WorkGroupID.x;
        tile_bounds[tile] = uvec2(tile_min, tile_max);
        if (tile_min <= tile_max) {
            atomicMin(stats.depth_min, tile_min);
            atomicMax(stats.depth_max, tile_max);
        }
    }
}
