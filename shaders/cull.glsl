// Light culling: screen tiles of TILE_SIZE^2 pixels, optionally split into
// exponential view-depth slices (clusters). Shared by the culling passes and the
// shade pass so both put a pixel in the same cell.
#ifndef LIGHTSUM_CULL_GLSL
#define LIGHTSUM_CULL_GLSL
#include "types.glsl"

const uint TILE_SIZE = 16u;
// Tiled shading refines each tile's list per block of BLOCK_SIZE^2 pixels (the shade
// pass's workgroup) against the bounding box of the block's surface points.
const uint BLOCK_SIZE = 8u;
const uint BLOCKS_PER_SIDE = TILE_SIZE / BLOCK_SIZE;
const uint BLOCKS_PER_TILE = BLOCKS_PER_SIDE * BLOCKS_PER_SIDE;
const uint CULL_NONE = 0u;
const uint CULL_TILED = 1u;
const uint CULL_CLUSTERED = 2u;
// Culled light kinds, in the order of their segments in a cell's list.
const uint CULLED_KINDS = 3u; // point, spot, smooth spot
// The bits of +inf: the smallest depth of an empty tile, and CullStats::depth_min
// before any pixel lowers it.
const uint EMPTY_MIN = 0x7f800000u;

// Written by the culling passes; read back by the host.
struct CullStats {
    uint depth_min;   // floatBitsToUint of the smallest view depth of any pixel
    uint depth_max;
    uint total;       // list entries over all cells
    uint max_count;   // longest (cell, kind) segment
    uint survivors;   // entries of the bin pass's survivor list (see bin.comp)
};

// A block's world-space bounding box (w unused); FLOAT_MAX..-FLOAT_MAX where nothing covers it.
struct BlockBox {
    vec4 lo;
    vec4 hi;
};

// A block's surface points and normals, for tiled refinement (tile_bounds.comp
// writes it, refine.comp reads it): the box of its points (box.lo.w, box.hi.w: their
// view depth range), the component-wise range of its G-buffer normals' directions
// (n_lo.xyz, n_hi.xyz: unpack_normal_direction, positive multiples of the normals),
// and in n_lo.w the reach of those directions over the box about its centre o:
// sum_i max(|n_lo_i|, |n_hi_i|) (hi_i - lo_i) / 2, at least <n, o - p> for every
// point p of the box and direction n of the range (n_hi.w is unused). Empty:
// FLOAT_MAX..-FLOAT_MAX.
struct BlockSurface {
    BlockBox box;
    vec4 n_lo;
    vec4 n_hi;
};

// Whether a light at c within `range` of the block may face one of its points:
// false only where <n, c - p> < -margin at every point p of normal direction n, so
// that light_term's <n,l> is at most 0 there for every light kind and its term is
// zero (the shade pass's sum without the light is the same sum). The bound, from the
// box and the normals' range alone (o the box's centre): <n, c - p> = <n, c - o> +
// <n, o - p> <= sum_i max(n_lo_i d_i, n_hi_i d_i) + n_lo.w with d = c - o, exact
// where the block is flat and square to an axis (a floor, a wall). The margin, 1e-4
// of the range plus 2e-5 of the largest |c_i| + |p_i| summed over the axes (p over
// the block's box), is many times the float rounding of both sides (light_term's
// <n,l> at a distance of at most the range, this bound's own sums, and the centre's
// rounding); and where |n| < 1 the true value lies further below it.
bool may_face(vec3 c, float range, BlockSurface s) {
    vec3 d = c - 0.5 * (s.box.lo.xyz + s.box.hi.xyz);
    vec3 most = max(s.n_lo.xyz * d, s.n_hi.xyz * d);
    float bound = most.x + most.y + most.z + s.n_lo.w;
    vec3 far = max(abs(c), max(abs(s.box.lo.xyz), abs(s.box.hi.xyz)));
    float margin = 1e-4 * range + 2e-5 * (far.x + far.y + far.z);
    return bound >= -margin;
}

// The largest finite float: the bounds of an empty box.
const float FLOAT_MAX = 3.40282347e+38;

// Where the refined lists live (refine.comp writes them, shade.comp reads them):
// chunk c of block `within` (of BLOCKS_PER_TILE in its tile) of a (tile, kind) slot
// with offsets[slot] = offset and counts[slot] = count starts at
// offset * BLOCKS_PER_TILE + within * count + c * chunk_size, and its length is
// refined_counts[refined_count_index(c, kind, blocks, block)].
uint refined_begin(uint offset, uint count, uint within, uint chunk_begin) {
    return offset * BLOCKS_PER_TILE + within * count + chunk_begin;
}

uint refined_count_index(uint chunk, uint kind, uint blocks, uint block) {
    return (chunk * CULLED_KINDS + kind) * blocks + block;
}

// Whether a sphere meets a box (false for an empty box).
bool sphere_meets_box(vec3 c, float r, vec3 lo, vec3 hi) {
    vec3 d = max(max(lo - c, c - hi), vec3(0.0));
    return dot(d, d) <= r * r;
}

// Slice of view depth z in [depth_min, depth_max], exponential in z.
uint depth_slice(float z, float zmin, float zmax, uint slices) {
    if (slices <= 1u || zmax <= zmin) {
        return 0u;
    }
    float t = log(max(z, zmin) / zmin) / log(zmax / zmin);
    return min(uint(t * float(slices)), slices - 1u);
}

#endif
