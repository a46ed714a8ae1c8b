#version 460
// Bins culled lights into the cells their bounding sphere touches: pass COUNT
// counts per (cell, kind), pass FILL writes light indices at the offsets the scan
// computed. One invocation per (light, chunk of its cells): a light's cells are
// split into chunks so no invocation loops more than CELLS_PER_INVOCATION times
// (llvmpipe ends a shader's loops after 65535 iterations).
#include "types.glsl"
#include "cull.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Lights { Light lights[]; };
layout(std430, set = 0, binding = 1) readonly buffer Tiles { uvec2 tile_bounds[]; };
layout(std430, set = 0, binding = 2) readonly buffer Occupied { uint occupied[]; };
layout(std430, set = 0, binding = 3) buffer Counts { uint counts[]; };
layout(std430, set = 0, binding = 4) readonly buffer Offsets { uint offsets[]; };
layout(std430, set = 0, binding = 5) writeonly buffer List { uint list[]; };
layout(std430, set = 0, binding = 6) readonly buffer Stats { CullStats stats; };

layout(std430, set = 0, binding = 7) readonly buffer Frame { CullFrame pc; };
layout(push_constant) uniform Push { uint pass; } push;

const uint PASS_COUNT = 0u;
const uint CELLS_PER_INVOCATION = 32768u;

void main() {
    uint i = pc.culled_begin + gl_GlobalInvocationID.x;
    if (i >= pc.culled_end.z) {
        return;
    }
    uint kind = i < pc.culled_end.x ? 0u : (i < pc.culled_end.y ? 1u : 2u);
    Light light = lights[i];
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
    // Screen rectangle: the projected corners of the sphere's bounding box, or the whole
    // screen when the box reaches behind the camera.
    vec2 lo = vec2(0.0);
    vec2 hi = vec2(float(pc.width), float(pc.height));
    bool behind = false;
    vec2 plo = vec2(1e30);
    vec2 phi = vec2(-1e30);
    for (uint k = 0u; k < 8u; ++k) {
        vec3 corner = c + r * vec3((k & 1u) != 0u ? 1.0 : -1.0, (k & 2u) != 0u ? 1.0 : -1.0, (k & 4u) != 0u ? 1.0 : -1.0);
        vec4 clip = pc.view_proj * vec4(corner, 1.0);
        if (clip.w <= 1e-6) {
            behind = true;
        } else {
            vec2 ndc = clip.xy / clip.w;
            vec2 s = (ndc * 0.5 + 0.5) * vec2(float(pc.width), float(pc.height));
            plo = min(plo, s);
            phi = max(phi, s);
        }
    }
    if (!behind) {
        lo = max(lo, plo);
        hi = min(hi, phi);
    }
    if (lo.x >= hi.x || lo.y >= hi.y) {
        if (!behind) {
            return; // off screen
        }
    }
    uint tx0 = uint(clamp(floor(lo.x / float(TILE_SIZE)), 0.0, float(pc.tiles_x - 1u)));
    uint ty0 = uint(clamp(floor(lo.y / float(TILE_SIZE)), 0.0, float(pc.tiles_y - 1u)));
    uint tx1 = uint(clamp(floor(hi.x / float(TILE_SIZE)), 0.0, float(pc.tiles_x - 1u)));
    uint ty1 = uint(clamp(floor(hi.y / float(TILE_SIZE)), 0.0, float(pc.tiles_y - 1u)));
    uint s0 = 0u;
    uint s1 = 0u;
    if (pc.mode == CULL_CLUSTERED) {
        s0 = depth_slice(max(z0, zmin), zmin, zmax, pc.slices);
        s1 = depth_slice(min(z1, zmax), zmin, zmax, pc.slices);
    }
    uint w = tx1 - tx0 + 1u;
    uint h = ty1 - ty0 + 1u;
    uint cells = w * h * (s1 - s0 + 1u);
    uint first = gl_GlobalInvocationID.y * CELLS_PER_INVOCATION;
    uint last = min(cells, first + CELLS_PER_INVOCATION);
    uint tiles = pc.tiles_x * pc.tiles_y;
    // Rows of view_proj: clip.x = row0·P, clip.y = row1·P, clip.w = row3·P.
    mat4 m = pc.view_proj;
    vec4 row0 = vec4(m[0][0], m[1][0], m[2][0], m[3][0]);
    vec4 row1 = vec4(m[0][1], m[1][1], m[2][1], m[3][1]);
    vec4 row3 = vec4(m[0][3], m[1][3], m[2][3], m[3][3]);
    vec4 sphere = vec4(c, 1.0);
    vec2 to_ndc = 2.0 / vec2(float(pc.width), float(pc.height));
    for (uint j = first; j < last; ++j) {
        uint tx = tx0 + j % w;
        uint ty = ty0 + (j / w) % h;
        uint slice = s0 + j / (w * h);
        uint tile = ty * pc.tiles_x + tx;
        uint cell = slice * tiles + tile;
        // The sphere against the tile frustum's four side planes (x >= x0 w, ...): a
        // half-space test, so conservative also for spheres reaching behind the eye.
        vec2 n0 = vec2(float(tx * TILE_SIZE), float(ty * TILE_SIZE)) * to_ndc - 1.0;
        vec2 n1 = vec2(float(min((tx + 1u) * TILE_SIZE, pc.width)), float(min((ty + 1u) * TILE_SIZE, pc.height))) * to_ndc - 1.0;
        // Written out rather than looped: llvmpipe counts every loop iteration
        // against its limit of 65535 per invocation.
        vec4 left = row0 - n0.x * row3;
        vec4 right = n1.x * row3 - row0;
        vec4 top = row1 - n0.y * row3;
        vec4 bottom = n1.y * row3 - row1;
        if (dot(left, sphere) < -r * length(left.xyz) || dot(right, sphere) < -r * length(right.xyz)
            || dot(top, sphere) < -r * length(top.xyz) || dot(bottom, sphere) < -r * length(bottom.xyz)) {
            continue;
        }
        if (pc.mode == CULL_CLUSTERED) {
            if (occupied[cell] == 0u) {
                continue;
            }
        } else {
            uvec2 b = tile_bounds[tile];
            if (b.x > b.y || z1 < uintBitsToFloat(b.x) || z0 > uintBitsToFloat(b.y)) {
                continue; // empty tile, or the sphere misses its depth bounds
            }
        }
        uint slot = cell * CULLED_KINDS + kind;
        if (push.pass == PASS_COUNT) {
            atomicAdd(counts[slot], 1u);
        } else {
            uint at = atomicAdd(counts[slot], 1u);
            list[offsets[slot] + at] = i;
        }
    }
}
