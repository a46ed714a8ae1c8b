#version 460
// Per block (BLOCK_SIZE^2 pixels, the shade pass's workgroup) and per tile: the
// world-space bounding box of the covered pixels' surface points; per frame: the
// view-depth range of those points; and, for tiled frames with long lists, the
// bounds of each block's normals. Dispatches of this shader (STAGE):
//
// STAGE_BLOCKS: BLOCK_SIZE invocations per block, one per column, each walking its
// column's BLOCK_SIZE pixels, then the block's minimum and maximum; a workgroup is
// one block, or GROUP_BLOCKS blocks of one subgroup each. Where a subgroup holds a
// block (SUBGROUP_HOLDS_BLOCK: a subgroup of at least BLOCK_SIZE invocations),
// subgroup operations reduce it; smaller subgroups go through shared memory. Writes
// the box of the block's surface (cull.glsl's BlockSurface.box), with its view depth
// range in lo.w and hi.w.
//
// STAGE_TILES: one invocation per tile: the union of its blocks' boxes, and the
// frame's depth range.
//
// STAGE_FACING: as STAGE_BLOCKS, the bounds of the block's normals, from the normal
// image alone, and their reach over the block's box (BlockSurface.n_lo, n_hi) that
// refine.comp's may_face tests lights against. The host dispatches it, after the
// count pass, only where the lists are long enough for the lights it drops to pay
// for it (frame.rs, `facing`).
//
// On llvmpipe one invocation per tile walking all its pixels in a loop cost 15 ms
// at 960×540, this 2 ms: a short loop unrolls into straight code, and the lanes
// of a batch read one row's neighbouring pixels.
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#include "types.glsl"
#include "cull.glsl"
#include "gbuffer_pack.glsl"

layout(local_size_x = BLOCK_SIZE, local_size_y_id = 2, local_size_z = 1) in;

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D g_position;
layout(std430, set = 0, binding = 1) writeonly buffer Tiles { BlockBox tile_boxes[]; };
layout(std430, set = 0, binding = 2) buffer Stats { CullStats stats; };
layout(std430, set = 0, binding = 3) readonly buffer Frame { CullFrame pc; };
layout(std430, set = 0, binding = 4) buffer Boxes { BlockSurface boxes[]; };
layout(set = 0, binding = 5, r32ui) uniform readonly uimage2D g_normal;

const uint STAGE_BLOCKS = 0u;
const uint STAGE_TILES = 1u;
const uint STAGE_FACING = 2u;
layout(constant_id = 0) const uint STAGE = STAGE_BLOCKS;
layout(constant_id = 1) const bool SUBGROUP_HOLDS_BLOCK = true;
// GROUP_BLOCKS: blocks per workgroup in STAGE_BLOCKS and STAGE_FACING, side by side
// along x, one subgroup each (gl_SubgroupID picks the block, gl_SubgroupInvocationID
// the column). The host asks for more than 1 only where a subgroup is exactly a
// block's width and llvmpipe runs the workgroup (CPU devices: there a workgroup of
// one block cost about as much in its start as in its pixels); else 1, the workgroup
// being the block. STAGE_TILES takes 1.
layout(constant_id = 2) const uint GROUP_BLOCKS = 1u;
const bool FACING = STAGE == STAGE_FACING;

// Shared-memory reduction for subgroups smaller than a block's row.
shared vec4 shared_lo[BLOCK_SIZE];
shared vec4 shared_hi[BLOCK_SIZE];
shared vec3 shared_n_lo[BLOCK_SIZE];
shared vec3 shared_n_hi[BLOCK_SIZE];

void block_bounds() {
    bool grouped = GROUP_BLOCKS > 1u;
    uvec2 block = grouped ? uvec2(gl_WorkGroupID.x * GROUP_BLOCKS + gl_SubgroupID, gl_WorkGroupID.y) : gl_WorkGroupID.xy;
    uint column = grouped ? gl_SubgroupInvocationID : gl_LocalInvocationID.x;
    // The Frame values before the loop: llvmpipe loads a storage buffer's value lane
    // by lane inside control flow.
    uint blocks_x = pc.tiles_x * BLOCKS_PER_SIDE;
    ivec2 last = ivec2(int(pc.width) - 1, int(pc.height) - 1);
    vec3 eye = pc.eye;
    vec3 forward = pc.forward;
    // lo.w, hi.w: the view depth range.
    vec4 lo = vec4(vec3(FLOAT_MAX), uintBitsToFloat(EMPTY_MIN));
    vec4 hi = vec4(vec3(-FLOAT_MAX), 0.0);
    vec3 n_lo = vec3(FLOAT_MAX);
    vec3 n_hi = vec3(-FLOAT_MAX);
    for (uint row = 0u; row < BLOCK_SIZE; ++row) {
        // Loaded at a pixel clamped into the image, and selected out beyond its
        // edge or where nothing covers it, without a branch: llvmpipe runs both
        // sides of one, blending every value they assign.
        ivec2 px = ivec2(block * BLOCK_SIZE + uvec2(column, row));
        if (!FACING) {
            vec4 p = imageLoad(g_position, min(px, last));
            bool covered = p.w != 0.0 && all(lessThanEqual(px, last));
            vec4 q = vec4(p.xyz, max(dot(p.xyz - eye, forward), 1e-6));
            lo = covered ? min(lo, q) : lo;
            hi = covered ? max(hi, q) : hi;
        } else {
            // The direction of the normal the shade pass decodes (surface.glsl), not
            // normalised: a positive multiple of it faces the same lights. Pixels that
            // nothing covers (or clamped into the image) only widen the range: the
            // position is not loaded, so that this stage reads 4 bytes a pixel.
            vec3 n = unpack_normal_direction(imageLoad(g_normal, min(px, last)).r);
            n_lo = min(n_lo, n);
            n_hi = max(n_hi, n);
        }
    }
    if (SUBGROUP_HOLDS_BLOCK) {
        if (!FACING) {
            lo = subgroupMin(lo);
            hi = subgroupMax(hi);
        } else {
            n_lo = subgroupMin(n_lo);
            n_hi = subgroupMax(n_hi);
        }
    } else if (!FACING) {
        // (A branch on a constant: the barrier stays in uniform control flow.)
        shared_lo[column] = lo;
        shared_hi[column] = hi;
        barrier();
        for (uint c = 0u; c < BLOCK_SIZE; ++c) {
            lo = min(lo, shared_lo[c]);
            hi = max(hi, shared_hi[c]);
        }
    } else {
        shared_n_lo[column] = n_lo;
        shared_n_hi[column] = n_hi;
        barrier();
        for (uint c = 0u; c < BLOCK_SIZE; ++c) {
            n_lo = min(n_lo, shared_n_lo[c]);
            n_hi = max(n_hi, shared_n_hi[c]);
        }
    }
    // A grouped workgroup's last blocks may lie beyond the grid's (all their pixels
    // clamped and uncovered): they write nothing.
    uint at = block.y * blocks_x + block.x;
    bool writes = column == 0u && block.x < blocks_x;
    if (writes && !FACING) {
        boxes[at].box = BlockBox(lo, hi);
    }
    if (writes && FACING) {
        // The box STAGE_BLOCKS wrote: its half extent, weighted by the normals' reach.
        BlockBox box = boxes[at].box;
        vec3 reach = max(abs(n_lo), abs(n_hi)) * max(0.5 * (box.hi.xyz - box.lo.xyz), 0.0);
        boxes[at].n_lo = vec4(n_lo, reach.x + reach.y + reach.z);
        boxes[at].n_hi = vec4(n_hi, 0.0);
    }
}

void tile_bounds() {
    uint tile = gl_GlobalInvocationID.x;
    // Loaded before the branch (see block_bounds).
    uint tiles_x = pc.tiles_x;
    uint tiles = tiles_x * pc.tiles_y;
    if (tile >= tiles) {
        return;
    }
    uvec2 t = uvec2(tile % tiles_x, tile / tiles_x);
    uint blocks_x = tiles_x * BLOCKS_PER_SIDE;
    vec4 lo = vec4(FLOAT_MAX);
    vec4 hi = vec4(-FLOAT_MAX);
    for (uint b = 0u; b < BLOCKS_PER_TILE; ++b) {
        uvec2 block = t * BLOCKS_PER_SIDE + uvec2(b % BLOCKS_PER_SIDE, b / BLOCKS_PER_SIDE);
        BlockBox box = boxes[block.y * blocks_x + block.x].box;
        lo = min(lo, box.lo);
        hi = max(hi, box.hi);
    }
    tile_boxes[tile] = BlockBox(vec4(lo.xyz, 0.0), vec4(hi.xyz, 0.0));
    if (lo.w <= hi.w) {
        // Depths are positive in front of the camera, so their bits order like them.
        atomicMin(stats.depth_min, floatBitsToUint(lo.w));
        atomicMax(stats.depth_max, floatBitsToUint(hi.w));
    }
}

void main() {
    if (STAGE != STAGE_TILES) {
        block_bounds();
    } else {
        tile_bounds();
    }
}
