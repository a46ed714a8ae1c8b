#version 460
// Per tile and per block (BLOCK_SIZE^2 pixels, the shade pass's workgroup): the
// world-space bounding box of the covered pixels' surface points; per frame: the
// view-depth range of those points.
//
// One invocation per tile visits its pixels block by block and keeps the bounds in
// registers: no shared memory, atomics or barriers, which llvmpipe runs lane by lane.
#include "types.glsl"
#include "cull.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D g_position;
layout(std430, set = 0, binding = 1) writeonly buffer Tiles { BlockBox tile_boxes[]; };
layout(std430, set = 0, binding = 2) buffer Stats { CullStats stats; };
layout(std430, set = 0, binding = 3) readonly buffer Frame { CullFrame pc; };
layout(std430, set = 0, binding = 4) writeonly buffer Boxes { BlockBox boxes[]; };

void main() {
    uint tile = gl_GlobalInvocationID.x;
    if (tile >= pc.tiles_x * pc.tiles_y) {
        return;
    }
    uvec2 t = uvec2(tile % pc.tiles_x, tile / pc.tiles_x);
    uint blocks_x = pc.tiles_x * BLOCKS_PER_SIDE;
    ivec2 last = ivec2(int(pc.width) - 1, int(pc.height) - 1);
    float zlo = uintBitsToFloat(EMPTY_MIN);
    float zhi = 0.0;
    vec3 tile_lo = vec3(FLOAT_MAX);
    vec3 tile_hi = vec3(-FLOAT_MAX);
    for (uint b = 0u; b < BLOCKS_PER_TILE; ++b) {
        uvec2 block = t * BLOCKS_PER_SIDE + uvec2(b % BLOCKS_PER_SIDE, b / BLOCKS_PER_SIDE);
        vec3 lo = vec3(FLOAT_MAX);
        vec3 hi = vec3(-FLOAT_MAX);
        for (uint k = 0u; k < BLOCK_SIZE * BLOCK_SIZE; ++k) {
            // Loaded at a pixel clamped into the image, and selected out beyond its
            // edge or where nothing covers it, without a branch: llvmpipe runs both
            // sides of one, blending every value they assign.
            ivec2 px = ivec2(block * BLOCK_SIZE + uvec2(k % BLOCK_SIZE, k / BLOCK_SIZE));
            vec4 p = imageLoad(g_position, min(px, last));
            bool covered = p.w != 0.0 && all(lessThanEqual(px, last));
            float z = max(dot(p.xyz - pc.eye, pc.forward), 1e-6);
            zlo = covered ? min(zlo, z) : zlo;
            zhi = covered ? max(zhi, z) : zhi;
            lo = covered ? min(lo, p.xyz) : lo;
            hi = covered ? max(hi, p.xyz) : hi;
        }
        boxes[block.y * blocks_x + block.x] = BlockBox(vec4(lo, 0.0), vec4(hi, 0.0));
        tile_lo = min(tile_lo, lo);
        tile_hi = max(tile_hi, hi);
    }
    tile_boxes[tile] = BlockBox(vec4(tile_lo, 0.0), vec4(tile_hi, 0.0));
    if (zlo <= zhi) {
        // Depths are positive in front of the camera, so their bits order like them.
        atomicMin(stats.depth_min, floatBitsToUint(zlo));
        atomicMax(stats.depth_max, floatBitsToUint(zhi));
    }
}
