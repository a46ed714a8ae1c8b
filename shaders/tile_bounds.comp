#version 460
// Per tile: the view-depth bounds of its covered pixels; per block (BLOCK_SIZE^2
// pixels, the shade pass's workgroup): the world-space bounding box of its covered
// points; per frame: the depth range.
//
// One workgroup per tile, its invocations taken block by block (BLOCK_SIZE^2
// consecutive invocations per block), so that a subgroup normally lies in one block
// and reduces with subgroup operations before one of its invocations touches shared
// memory; a subgroup spanning blocks falls back to one atomic per invocation.
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#include "types.glsl"
#include "cull.glsl"

layout(local_size_x = 256, local_size_y = 1, local_size_z = 1) in;
const uint BLOCK_PIXELS = BLOCK_SIZE * BLOCK_SIZE;
const uint BLOCKS = BLOCKS_PER_SIDE * BLOCKS_PER_SIDE;

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D g_position;
layout(std430, set = 0, binding = 1) buffer Tiles { uvec2 tile_bounds[]; };
layout(std430, set = 0, binding = 2) buffer Stats { CullStats stats; };
layout(std430, set = 0, binding = 3) readonly buffer Frame { CullFrame pc; };
layout(std430, set = 0, binding = 4) writeonly buffer Boxes { BlockBox boxes[]; };

shared uint tile_min;
shared uint tile_max;
shared uint box_lo[BLOCKS * 3u]; // order_preserving() of each block's smallest x, y, z
shared uint box_hi[BLOCKS * 3u];

void reduce_into_shared(uint block, float zlo, float zhi, vec3 lo, vec3 hi) {
    atomicMin(tile_min, floatBitsToUint(zlo));
    atomicMax(tile_max, floatBitsToUint(zhi));
    for (uint c = 0u; c < 3u; ++c) {
        atomicMin(box_lo[block * 3u + c], order_preserving(lo[c]));
        atomicMax(box_hi[block * 3u + c], order_preserving(hi[c]));
    }
}

void main() {
    uint lid = gl_LocalInvocationIndex;
    uint block = lid / BLOCK_PIXELS;
    uint within = lid % BLOCK_PIXELS;
    uvec2 block_xy = uvec2(block % BLOCKS_PER_SIDE, block / BLOCKS_PER_SIDE);
    ivec2 px = ivec2(gl_WorkGroupID.xy * TILE_SIZE + block_xy * BLOCK_SIZE
                     + uvec2(within % BLOCK_SIZE, within / BLOCK_SIZE));
    if (lid == 0u) {
        tile_min = EMPTY_MIN;
        tile_max = EMPTY_MAX;
    }
    if (lid < BLOCKS * 3u) {
        box_lo[lid] = order_preserving(FLOAT_MAX);
        box_hi[lid] = order_preserving(-FLOAT_MAX);
    }
    barrier();

    // Uncovered pixels take each reduction's identity.
    float zlo = uintBitsToFloat(EMPTY_MIN);
    float zhi = 0.0;
    vec3 lo = vec3(FLOAT_MAX);
    vec3 hi = vec3(-FLOAT_MAX);
    if (px.x < int(pc.width) && px.y < int(pc.height)) {
        vec4 p = imageLoad(g_position, px);
        if (p.w != 0.0) {
            // Depths are positive in front of the camera, so their bits order like them.
            float z = max(dot(p.xyz - pc.eye, pc.forward), 1e-6);
            zlo = z;
            zhi = z;
            lo = p.xyz;
            hi = p.xyz;
        }
    }
    if (subgroupAllEqual(block)) {
        zlo = subgroupMin(zlo);
        zhi = subgroupMax(zhi);
        lo = subgroupMin(lo);
        hi = subgroupMax(hi);
        if (subgroupElect()) {
            reduce_into_shared(block, zlo, zhi, lo, hi);
        }
    } else {
        reduce_into_shared(block, zlo, zhi, lo, hi);
    }
    barrier();

    if (lid == 0u) {
        uint tile = gl_WorkGroupID.y * pc.tiles_x + gl_WorkGroupID.x;
        tile_bounds[tile] = uvec2(tile_min, tile_max);
        if (tile_min <= tile_max) {
            atomicMin(stats.depth_min, tile_min);
            atomicMax(stats.depth_max, tile_max);
        }
    }
    if (lid < BLOCKS) {
        uvec2 b = gl_WorkGroupID.xy * BLOCKS_PER_SIDE + uvec2(lid % BLOCKS_PER_SIDE, lid / BLOCKS_PER_SIDE);
        uint index = b.y * pc.tiles_x * BLOCKS_PER_SIDE + b.x;
        boxes[index].lo = vec4(from_order_preserving(box_lo[lid * 3u]), from_order_preserving(box_lo[lid * 3u + 1u]),
                               from_order_preserving(box_lo[lid * 3u + 2u]), 0.0);
        boxes[index].hi = vec4(from_order_preserving(box_hi[lid * 3u]), from_order_preserving(box_hi[lid * 3u + 1u]),
                               from_order_preserving(box_hi[lid * 3u + 2u]), 0.0);
    }
}
