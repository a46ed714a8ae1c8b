// Light culling: screen tiles of TILE_SIZE^2 pixels, optionally split into
// exponential view-depth slices (clusters). Shared by the culling passes and the
// shade pass so both put a pixel in the same cell.
#ifndef LIGHTSUM_CULL_GLSL
#define LIGHTSUM_CULL_GLSL
#include "types.glsl"

const uint TILE_SIZE = 16u;
const uint CULL_NONE = 0u;
const uint CULL_TILED = 1u;
const uint CULL_CLUSTERED = 2u;
// Culled light kinds, in the order of their segments in a cell's list.
const uint CULLED_KINDS = 3u; // point, spot, smooth spot
// An empty tile's depth bounds.
const uint EMPTY_MIN = 0x7f800000u; // +inf
const uint EMPTY_MAX = 0u;

// Written by the culling passes; read back by the host.
struct CullStats {
    uint depth_min;   // floatBitsToUint of the smallest view depth of any pixel
    uint depth_max;
    uint total;       // list entries over all cells
    uint max_count;   // longest (cell, kind) segment
};

// Slice of view depth z in [depth_min, depth_max], exponential in z.
uint depth_slice(float z, float zmin, float zmax, uint slices) {
    if (slices <= 1u || zmax <= zmin) {
        return 0u;
    }
    float t = log(max(z, zmin) / zmin) / log(zmax / zmin);
    return min(uint(t * float(slices)), slices - 1u);
}

#endif
