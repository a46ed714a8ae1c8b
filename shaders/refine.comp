#version 460
// Tiled culling's last step: each block's share of its tile's list (a block is
// BLOCK_SIZE^2 pixels, one workgroup of the shade pass): the lights whose sphere
// meets the bounding box of the block's surface points (from tile_bounds.comp) and,
// in the FACING variant, that may face one of them (may_face in cull.glsl: a light
// behind every point's tangent plane adds a term of zero at each), in list order.
// One invocation per (kind with culled lights, block, chunk of push.chunk list
// positions), so that the shade pass's dispatch k reads what chunk k kept, and no
// invocation loops more than push.chunk times (llvmpipe ends a shader's loops after
// 65535 iterations). Where each chunk goes: refined_begin in cull.glsl. The refined
// counts of a kind without culled lights are not written (the shade pass reads only
// those of its LIST_KINDS).
#include "types.glsl"
#include "cull.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0) uniform utextureBuffer light_texels; // fetch_light
layout(std430, set = 0, binding = 1) readonly buffer Boxes { BlockSurface boxes[]; };
layout(std430, set = 0, binding = 2) readonly buffer Counts { uint counts[]; };
layout(std430, set = 0, binding = 3) readonly buffer Offsets { uint offsets[]; };
layout(set = 0, binding = 4) uniform utextureBuffer list_texels;
layout(std430, set = 0, binding = 5) writeonly buffer Refined { uint refined[]; };
// Per (chunk, kind, block): the length of the refined chunk.
layout(std430, set = 0, binding = 6) writeonly buffer RefinedCounts { uint refined_counts[]; };
layout(std430, set = 0, binding = 7) readonly buffer Frame { CullFrame pc; };
// kinds: bit k set where culled kind k has lights.
layout(push_constant) uniform Push { uint chunk; uint kinds; } push;
// FACING: lights are also tested with may_face, against the normal bounds of
// tile_bounds.comp's STAGE_FACING, which the host dispatches first (where the
// lists are long enough for it to pay: frame.rs, `facing`).
layout(constant_id = 0) const bool FACING = true;

void main() {
    // The Frame values before any branch: llvmpipe loads a storage buffer's value lane
    // by lane inside control flow.
    uint tiles_x = pc.tiles_x;
    uint blocks_x = tiles_x * BLOCKS_PER_SIDE;
    uint blocks = blocks_x * pc.tiles_y * BLOCKS_PER_SIDE;
    // Neighbouring invocations take the blocks of one kind, tile by tile.
    uint x = gl_GlobalInvocationID.x;
    if (x >= blocks * bitCount(push.kinds)) {
        return;
    }
    // The (x / blocks)-th kind with lights.
    uint nth = x / blocks;
    uint kind = findLSB(push.kinds);
    for (uint k = 0u; k < nth; ++k) {
        kind = findLSB(push.kinds & ~((2u << kind) - 1u));
    }
    // A tile's blocks are neighbouring invocations, which walk the same list.
    uint n = x % blocks;
    uint tile = n / BLOCKS_PER_TILE;
    uint within = n % BLOCKS_PER_TILE;
    uint chunk = gl_GlobalInvocationID.y;
    uvec2 b = uvec2(tile % tiles_x, tile / tiles_x) * BLOCKS_PER_SIDE
        + uvec2(within % BLOCKS_PER_SIDE, within / BLOCKS_PER_SIDE);
    uint block = b.y * blocks_x + b.x;
    uint slot = tile * CULLED_KINDS + kind;
    uint count = counts[slot];
    uint base = offsets[slot];
    uint first = chunk * push.chunk;
    uint last = min(count, first + push.chunk);
    uint at = refined_begin(base, count, within, first);
    BlockSurface surface = boxes[block];
    vec3 lo = surface.box.lo.xyz;
    vec3 hi = surface.box.hi.xyz;
    uint kept = 0u;
    for (uint j = first; j < last; ++j) {
        uint i = texelFetch(list_texels, int(base + j)).x;
        Light light = fetch_light(light_texels, i);
        if (sphere_meets_box(light.position, light.range, lo, hi) && (!FACING || may_face(light.position, light.range, surface))) {
            refined[at + kept] = i;
            kept += 1u;
        }
    }
    refined_counts[refined_count_index(chunk, kind, blocks, block)] = kept;
}
