#version 460
// Bins culled lights into the cells their bounding sphere touches: pass COUNT
// counts per (cell, kind), pass FILL writes light indices at the offsets the scan
// computed. One invocation per (light, chunk of its cells): a light's cells are
// split into chunks so no invocation loops more than CELLS_PER_INVOCATION times
// (llvmpipe ends a shader's loops after 65535 iterations). Tiled, a light is listed
// in the tiles of its screen rectangle whose surface points' bounding box its sphere
// meets; clustered, in the occupied clusters of its rectangle and depth interval
// whose frustum's side planes it is not wholly outside of.
#include "types.glsl"
#include "cull.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0) uniform usamplerBuffer light_texels; // fetch_light
layout(set = 0, binding = 1) uniform usamplerBuffer tile_box_texels; // struct BlockBox, two texels each
layout(std430, set = 0, binding = 2) readonly buffer Occupied { uint occupied[]; };
layout(std430, set = 0, binding = 3) buffer Counts { uint counts[]; };
layout(set = 0, binding = 4) uniform usamplerBuffer offset_texels;
layout(std430, set = 0, binding = 5) writeonly buffer List { uint list[]; };
layout(std430, set = 0, binding = 6) readonly buffer Stats { CullStats stats; };

layout(std430, set = 0, binding = 7) readonly buffer Frame { CullFrame pc; };

// The frame's culling mode, fixed when the pipeline is built: llvmpipe would run the
// code of both modes otherwise.
layout(constant_id = 0) const uint MODE = CULL_CLUSTERED;
// PASS_COUNT or PASS_FILL, likewise a constant so that neither runs the other's code.
layout(constant_id = 1) const uint PASS = 0u;

const uint PASS_COUNT = 0u;
const uint CELLS_PER_INVOCATION = 32768u;

void main() {
    uint i = pc.culled_begin + gl_GlobalInvocationID.x;
    if (i >= pc.culled_end.z) {
        return;
    }
    uint kind = i < pc.culled_end.x ? 0u : (i < pc.culled_end.y ? 1u : 2u);
    Light light = fetch_light(light_texels, i);
    vec3 c = light.position;
    float r = light.range;
    float zmin = uintBitsToFloat(stats.depth_min);
    float zmax = uintBitsToFloat(stats.depth_max);
    if (zmin > zmax) {
        return; // nothing on screen
    }

    // The sphere's view-depth interval; outside the frame's depth range it lights nothing.
    float zc = dot(c - pc.eye, pc.forward);
    float z0 = zc - r;
    float z1 = zc + r;
    if (z1 < zmin || z0 > zmax) {
        return;
    }
    // Screen rectangle. Clip x, y and w are affine in the point, so over the sphere
    // each lies within its value at the centre ± r × the length of its row's xyz;
    // where w stays positive, x/w and y/w over those intervals bound the projection.
    // Where the sphere reaches behind the camera, the whole screen.
    mat4 m = pc.view_proj;
    vec4 row0 = vec4(m[0][0], m[1][0], m[2][0], m[3][0]);
    vec4 row1 = vec4(m[0][1], m[1][1], m[2][1], m[3][1]);
    vec4 row3 = vec4(m[0][3], m[1][3], m[2][3], m[3][3]);
    vec4 sphere = vec4(c, 1.0);
    vec2 lo = vec2(0.0);
    vec2 hi = vec2(float(pc.width), float(pc.height));
    vec2 xy = vec2(dot(row0, sphere), dot(row1, sphere));
    vec2 exy = r * vec2(length(row0.xyz), length(row1.xyz));
    float cw = dot(row3, sphere);
    float ew = r * length(row3.xyz);
    bool behind = cw - ew <= 1e-6;
    if (!behind) {
        vec2 near_inv = vec2(1.0 / (cw - ew));
        vec2 far_inv = vec2(1.0 / (cw + ew));
        vec2 nlo = min((xy - exy) * near_inv, (xy - exy) * far_inv);
        vec2 nhi = max((xy + exy) * near_inv, (xy + exy) * far_inv);
        vec2 size = vec2(float(pc.width), float(pc.height));
        lo = max(lo, (nlo * 0.5 + 0.5) * size);
        hi = min(hi, (nhi * 0.5 + 0.5) * size);
        if (lo.x >= hi.x || lo.y >= hi.y) {
            return; // off screen
        }
    }
    uint tx0 = uint(clamp(floor(lo.x / float(TILE_SIZE)), 0.0, float(pc.tiles_x - 1u)));
    uint ty0 = uint(clamp(floor(lo.y / float(TILE_SIZE)), 0.0, float(pc.tiles_y - 1u)));
    uint tx1 = uint(clamp(floor(hi.x / float(TILE_SIZE)), 0.0, float(pc.tiles_x - 1u)));
    uint ty1 = uint(clamp(floor(hi.y / float(TILE_SIZE)), 0.0, float(pc.tiles_y - 1u)));
    uint s0 = 0u;
    uint s1 = 0u;
    if (MODE == CULL_CLUSTERED) {
        s0 = depth_slice(max(z0, zmin), zmin, zmax, pc.slices);
        s1 = depth_slice(min(z1, zmax), zmin, zmax, pc.slices);
    }
    uint w = tx1 - tx0 + 1u;
    uint h = ty1 - ty0 + 1u;
    uint cells = w * h * (s1 - s0 + 1u);
    uint first = gl_GlobalInvocationID.y * CELLS_PER_INVOCATION;
    uint last = min(cells, first + CELLS_PER_INVOCATION);
    uint tiles = pc.tiles_x * pc.tiles_y;
    vec2 to_ndc = 2.0 / vec2(float(pc.width), float(pc.height));
    // Cell j of the light's rectangle × slices, stepped rather than divided for
    // (integer division is not vectorised on the CPU).
    uint tx = tx0 + first % w;
    uint ty = ty0 + (first / w) % h;
    uint slice = s0 + first / (w * h);
    for (uint j = first; j < last; ++j) {
        uint tile = ty * pc.tiles_x + tx;
        uint cell = slice * tiles + tile;
        bool touches = true;
        if (MODE == CULL_TILED) {
            // Also false for a tile without geometry.
            vec3 box_lo = uintBitsToFloat(texelFetch(tile_box_texels, int(2u * tile)).xyz);
            vec3 box_hi = uintBitsToFloat(texelFetch(tile_box_texels, int(2u * tile + 1u)).xyz);
            touches = sphere_meets_box(c, r, box_lo, box_hi);
        } else {
            touches = occupied[cell] != 0u;
            // The sphere against the tile frustum's four side planes (x >= x0 w, ...):
            // a half-space test, so conservative also for spheres reaching behind the eye.
            vec2 n0 = vec2(float(tx * TILE_SIZE), float(ty * TILE_SIZE)) * to_ndc - 1.0;
            vec2 n1 = vec2(float(min((tx + 1u) * TILE_SIZE, pc.width)), float(min((ty + 1u) * TILE_SIZE, pc.height))) * to_ndc - 1.0;
            // Written out rather than looped: llvmpipe counts every loop iteration
            // against its limit of 65535 per invocation.
            vec4 left = row0 - n0.x * row3;
            vec4 right = n1.x * row3 - row0;
            vec4 top = row1 - n0.y * row3;
            vec4 bottom = n1.y * row3 - row1;
            touches = touches && dot(left, sphere) >= -r * length(left.xyz) && dot(right, sphere) >= -r * length(right.xyz)
                && dot(top, sphere) >= -r * length(top.xyz) && dot(bottom, sphere) >= -r * length(bottom.xyz);
        }
        if (touches) {
            uint slot = cell * CULLED_KINDS + kind;
            if (PASS == PASS_COUNT) {
                atomicAdd(counts[slot], 1u);
            } else {
                uint at = atomicAdd(counts[slot], 1u);
                list[texelFetch(offset_texels, int(slot)).x + at] = i;
            }
        }
        tx += 1u;
        if (tx > tx1) {
            tx = tx0;
            ty += 1u;
            if (ty > ty1) {
                ty = ty0;
                slice += 1u;
            }
        }
    }
}
