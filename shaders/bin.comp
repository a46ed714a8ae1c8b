#version 460
// Bins culled lights into the cells their bounding sphere touches: pass COUNT
// counts per (cell, kind), pass FILL writes light indices at the offsets the scan
// computed. Tiled, a light is listed in the tiles of its screen rectangle whose
// surface points' bounding box its sphere meets; clustered, in the occupied clusters
// of its rectangle and depth interval whose frustum's side planes it is not wholly
// outside of.
//
// CANDIDATES runs one invocation per light: it projects the light's sphere and
// appends the light and its cell range to the candidate list where the range is not
// empty (on screen, within the frame's depth range), counting the candidates and
// the workgroups of 64 they need, which the next pass dispatches (indirect).
// COUNT runs one invocation per (candidate, chunk of its cells): a light's cells are
// split into chunks so no invocation loops more than CELLS_PER_INVOCATION times
// (llvmpipe ends a shader's loops after 65535 iterations). Its chunk-0 invocation
// appends the candidate to the survivor list when the light may be listed
// anywhere: it touched a cell of its first chunk, or it has more than one.
// FILL runs one invocation per (survivor, chunk) and repeats only the cell tests.
// Most lights of a large scene touch no cell, and most of those lie off screen or
// beyond the depth range: on llvmpipe, where an invocation that returns early still
// runs the rest of the code masked, only the projection is paid for them (with a
// million lights at 1920x1080, 19 % were candidates and 4.6 % survivors).
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_ballot : require
#include "types.glsl"
#include "cull.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0) uniform utextureBuffer light_texels; // fetch_light
layout(set = 0, binding = 1) uniform utextureBuffer tile_box_texels; // struct BlockBox, two texels each
// Per cluster: occupied (as texels: llvmpipe gathers them for the lanes at once).
layout(set = 0, binding = 2) uniform utextureBuffer occupied_texels;
layout(std430, set = 0, binding = 3) buffer Counts { uint counts[]; };
layout(set = 0, binding = 4) uniform utextureBuffer offset_texels;
layout(std430, set = 0, binding = 5) writeonly buffer List { uint list[]; };
layout(std430, set = 0, binding = 6) buffer Stats { CullStats stats; };

layout(std430, set = 0, binding = 7) readonly buffer Frame { CullFrame pc; };
// Per survivor: the light, its slices and its tiles (see survivor_entry).
layout(std430, set = 0, binding = 8) writeonly buffer Survivors { uvec4 survivors[]; };
layout(set = 0, binding = 9) uniform utextureBuffer survivor_texels;
// Per candidate: as a survivor (survivor_entry), and candidate_args: the COUNT
// dispatch's VkDispatchIndirectCommand (x counted here; y, z set by the host), then
// the number of candidates.
layout(std430, set = 0, binding = 10) writeonly buffer Candidates { uvec4 candidates[]; };
layout(set = 0, binding = 11) uniform utextureBuffer candidate_texels;
layout(std430, set = 0, binding = 12) buffer CandidateArgs { uint candidate_args[4]; };

// The frame's culling mode, fixed when the pipeline is built: llvmpipe would run the
// code of both modes otherwise.
layout(constant_id = 0) const uint MODE = CULL_CLUSTERED;
// PASS_COUNT, PASS_FILL or PASS_CANDIDATES, likewise a constant so that none runs
// another's code.
layout(constant_id = 1) const uint PASS = 0u;

const uint PASS_COUNT = 0u;
const uint PASS_CANDIDATES = 2u;
const uint CELLS_PER_INVOCATION = 32768u;

// The cells a light may touch: tiles [t0.x, t1.x] × [t0.y, t1.y], slices [s.x, s.y].
struct CellRange {
    uvec2 t0;
    uvec2 t1;
    uvec2 s;
};

// The Frame buffer's values the passes read, and the frame's depth range from Stats:
// loaded once at the top of main, before any branch, since llvmpipe loads a storage
// buffer's value once for the subgroup outside control flow and lane by lane inside
// it (the candidates pass with a million lights: 86-93 ms with the loads where they
// are used, 17 ms with them here).
struct FrameValues {
    vec4 row0; // rows 0, 1 and 3 of the view-projection matrix: clip x, y, w = dot(row, (p, 1))
    vec4 row1;
    vec4 row3;
    vec3 eye;
    vec3 forward;
    vec2 size; // width, height
    uvec2 tiles;
    uint slices;
    uint culled_begin;
    uvec4 culled_end;
    float zmin;
    float zmax;
};
FrameValues f;

// Row k of the view-projection matrix.
vec4 clip_row(int k) {
    mat4 m = pc.view_proj;
    return vec4(m[0][k], m[1][k], m[2][k], m[3][k]);
}

void load_frame() {
    f.row0 = clip_row(0);
    f.row1 = clip_row(1);
    f.row3 = clip_row(3);
    f.eye = pc.eye;
    f.forward = pc.forward;
    f.size = vec2(float(pc.width), float(pc.height));
    f.tiles = uvec2(pc.tiles_x, pc.tiles_y);
    f.slices = pc.slices;
    f.culled_begin = pc.culled_begin;
    f.culled_end = pc.culled_end;
    f.zmin = uintBitsToFloat(stats.depth_min);
    f.zmax = uintBitsToFloat(stats.depth_max);
}

uint kind_of(uint i) {
    return i < f.culled_end.x ? 0u : (i < f.culled_end.y ? 1u : 2u);
}

uint cell_count(CellRange cr) {
    return (cr.t1.x - cr.t0.x + 1u) * (cr.t1.y - cr.t0.y + 1u) * (cr.s.y - cr.s.x + 1u);
}

// A survivor: x the light, y its slices (s.x | s.y << 16), z and w its tiles
// (t0.x | t1.x << 16, t0.y | t1.y << 16): tile and slice indices stay below 2^16.
uvec4 survivor_entry(uint i, CellRange cr) {
    return uvec4(i, cr.s.x | (cr.s.y << 16u), cr.t0.x | (cr.t1.x << 16u), cr.t0.y | (cr.t1.y << 16u));
}

CellRange survivor_range(uvec4 e) {
    CellRange cr;
    cr.s = uvec2(e.y & 0xffffu, e.y >> 16u);
    cr.t0 = uvec2(e.z & 0xffffu, e.w & 0xffffu);
    cr.t1 = uvec2(e.z >> 16u, e.w >> 16u);
    return cr;
}

// The cells the sphere of light i may touch; false where it lights nothing on screen.
bool cell_range(vec3 c, float r, out CellRange cr) {
    cr.t0 = uvec2(0u);
    cr.t1 = uvec2(0u);
    cr.s = uvec2(0u);
    float zmin = f.zmin;
    float zmax = f.zmax;
    if (zmin > zmax) {
        return false; // nothing on screen
    }

    // The sphere's view-depth interval; outside the frame's depth range it lights nothing.
    float zc = dot(c - f.eye, f.forward);
    float z0 = zc - r;
    float z1 = zc + r;
    if (z1 < zmin || z0 > zmax) {
        return false;
    }
    // Screen rectangle. Clip x, y and w are affine in the point, so over the sphere
    // each lies within its value at the centre ± r × the length of its row's xyz;
    // where w stays positive, x/w and y/w over those intervals bound the projection.
    // Where the sphere reaches behind the camera, the whole screen.
    vec4 sphere = vec4(c, 1.0);
    vec2 lo = vec2(0.0);
    vec2 hi = f.size;
    vec2 xy = vec2(dot(f.row0, sphere), dot(f.row1, sphere));
    vec2 exy = r * vec2(length(f.row0.xyz), length(f.row1.xyz));
    float cw = dot(f.row3, sphere);
    float ew = r * length(f.row3.xyz);
    bool behind = cw - ew <= 1e-6;
    if (!behind) {
        vec2 near_inv = vec2(1.0 / (cw - ew));
        vec2 far_inv = vec2(1.0 / (cw + ew));
        vec2 nlo = min((xy - exy) * near_inv, (xy - exy) * far_inv);
        vec2 nhi = max((xy + exy) * near_inv, (xy + exy) * far_inv);
        lo = max(lo, (nlo * 0.5 + 0.5) * f.size);
        hi = min(hi, (nhi * 0.5 + 0.5) * f.size);
        if (lo.x >= hi.x || lo.y >= hi.y) {
            return false; // off screen
        }
    }
    vec2 last = vec2(f.tiles - 1u);
    cr.t0 = uvec2(clamp(floor(lo / float(TILE_SIZE)), vec2(0.0), last));
    cr.t1 = uvec2(clamp(floor(hi / float(TILE_SIZE)), vec2(0.0), last));
    if (MODE == CULL_CLUSTERED) {
        cr.s = uvec2(depth_slice(max(z0, zmin), zmin, zmax, f.slices), depth_slice(min(z1, zmax), zmin, zmax, f.slices));
    }
    return true;
}

// Tests (and counts or lists light i in) the cells of `chunk` of its range; returns
// how many it touched.
uint visit_cells(uint i, vec3 c, float r, CellRange cr, uint chunk) {
    uint kind = kind_of(i);
    uint w = cr.t1.x - cr.t0.x + 1u;
    uint h = cr.t1.y - cr.t0.y + 1u;
    uint first = chunk * CELLS_PER_INVOCATION;
    uint last = min(cell_count(cr), first + CELLS_PER_INVOCATION);
    uint tiles = f.tiles.x * f.tiles.y;
    vec2 to_ndc = 2.0 / f.size;
    vec4 sphere = vec4(c, 1.0);
    // Cell j of the light's rectangle × slices, stepped rather than divided for
    // (integer division is not vectorised on the CPU).
    uint tx = cr.t0.x + first % w;
    uint ty = cr.t0.y + (first / w) % h;
    uint slice = cr.s.x + first / (w * h);
    uint touched = 0u;
    for (uint j = first; j < last; ++j) {
        uint tile = ty * f.tiles.x + tx;
        uint cell = slice * tiles + tile;
        bool touches = true;
        if (MODE == CULL_TILED) {
            // Also false for a tile without geometry.
            vec3 box_lo = uintBitsToFloat(texelFetch(tile_box_texels, int(2u * tile)).xyz);
            vec3 box_hi = uintBitsToFloat(texelFetch(tile_box_texels, int(2u * tile + 1u)).xyz);
            touches = sphere_meets_box(c, r, box_lo, box_hi);
        } else {
            touches = texelFetch(occupied_texels, int(cell)).x != 0u;
            // The sphere against the tile frustum's four side planes (x >= x0 w, ...):
            // a half-space test, so conservative also for spheres reaching behind the eye.
            vec2 n0 = vec2(float(tx * TILE_SIZE), float(ty * TILE_SIZE)) * to_ndc - 1.0;
            vec2 n1 = vec2(min(float((tx + 1u) * TILE_SIZE), f.size.x), min(float((ty + 1u) * TILE_SIZE), f.size.y)) * to_ndc - 1.0;
            // Written out rather than looped: llvmpipe counts every loop iteration
            // against its limit of 65535 per invocation.
            vec4 left = f.row0 - n0.x * f.row3;
            vec4 right = n1.x * f.row3 - f.row0;
            vec4 top = f.row1 - n0.y * f.row3;
            vec4 bottom = n1.y * f.row3 - f.row1;
            touches = touches && dot(left, sphere) >= -r * length(left.xyz) && dot(right, sphere) >= -r * length(right.xyz)
                && dot(top, sphere) >= -r * length(top.xyz) && dot(bottom, sphere) >= -r * length(bottom.xyz);
        }
        if (touches) {
            touched += 1u;
            uint slot = cell * CULLED_KINDS + kind;
            if (PASS == PASS_COUNT) {
                atomicAdd(counts[slot], 1u);
            } else {
                uint at = atomicAdd(counts[slot], 1u);
                list[texelFetch(offset_texels, int(slot)).x + at] = i;
            }
        }
        tx += 1u;
        if (tx > cr.t1.x) {
            tx = cr.t0.x;
            ty += 1u;
            if (ty > cr.t1.y) {
                ty = cr.t0.y;
                slice += 1u;
            }
        }
    }
    return touched;
}

void main() {
    load_frame();
    uint chunk = gl_GlobalInvocationID.y;
    if (PASS == PASS_CANDIDATES) {
        // Every invocation goes on to the subgroup's one append: no early return.
        uint i = f.culled_begin + gl_GlobalInvocationID.x;
        bool light_of_mine = i < f.culled_end.z;
        // The position and the range only (light texel 0: decode_light).
        int at_light = int(min(i, f.culled_end.z - 1u) * LIGHT_TEXELS);
        vec4 sphere = uintBitsToFloat(texelFetch(light_texels, at_light));
        vec3 c = sphere.xyz;
        float r = sphere.w;
        CellRange cr;
        bool candidate = cell_range(c, r, cr) && light_of_mine;
        // The subgroup appends its candidates with one atomic, and counts the
        // workgroups of 64 that the ones it appends start.
        uvec4 ballot = subgroupBallot(candidate);
        uint n = subgroupBallotBitCount(ballot);
        uint base = 0u;
        if (subgroupElect() && n > 0u) {
            base = atomicAdd(candidate_args[3], n);
            atomicAdd(candidate_args[0], (base + n + 63u) / 64u - (base + 63u) / 64u);
        }
        base = subgroupBroadcastFirst(base);
        if (candidate) {
            candidates[base + subgroupBallotExclusiveBitCount(ballot)] = survivor_entry(i, cr);
        }
    } else if (PASS == PASS_COUNT) {
        uint k = gl_GlobalInvocationID.x;
        if (k >= candidate_args[3]) {
            return;
        }
        uvec4 e = texelFetch(candidate_texels, int(k));
        Light light = fetch_light(light_texels, e.x);
        CellRange cr = survivor_range(e);
        uint touched = visit_cells(e.x, light.position, light.range, cr, chunk);
        if (chunk == 0u && (touched != 0u || cell_count(cr) > CELLS_PER_INVOCATION)) {
            survivors[atomicAdd(stats.survivors, 1u)] = e;
        }
    } else {
        uint k = gl_GlobalInvocationID.x;
        if (k >= stats.survivors) {
            return;
        }
        uvec4 e = texelFetch(survivor_texels, int(k));
        Light light = fetch_light(light_texels, e.x);
        visit_cells(e.x, light.position, light.range, survivor_range(e), chunk);
    }
}
