#version 460
// The lighting sum. Every pixel sums the lights before culled_begin (all of them in
// naive mode: sorted by kind, [0, kind_end.x) points, then directional, spot, smooth
// spot) and, when culling, the lights of its cell's list, whose segments hold the
// culled point, spot and smooth-spot lights.
//
// Each (model, kind) pair has a loop of its own in which both are constants, so no
// branch on either is left inside a loop (llvmpipe runs both sides of a branch).
// A dispatch handles positions [chunk_begin, chunk_end) of every loop: the host
// splits long loops over several dispatches, since llvmpipe ends a shader's loops
// after 65535 iterations in all. The first writes I_e + rho_a I_a + its sum, later
// ones add to the image; each adds the number of lights the pixel summed to the HDR
// image's alpha. Where no far field follows, the last also writes the 8-bit image.
//
// Culled modes sum only the listed lights within their culling range of the pixel;
// the far field (farfield.comp) adds or bounds the rest.
//
// Tiled: a workgroup is one block of its tile (BLOCK_SIZE^2 pixels) and sums the
// block's refined list (refine.comp: the tile's lights whose sphere meets the
// bounding box of the block's surface points).
//
// Where a subgroup's invocations all sum the same lights (naive, and tiled), each
// invocation loads a different one of the next gl_SubgroupSize lights and the
// subgroup passes them round with shuffles: llvmpipe loads a buffer value inside a
// loop lane by lane, so that one light loaded for all lanes costs as much as
// gl_SubgroupSize lights loaded one per lane. Such loops need every invocation of
// the subgroup active, so no invocation leaves early, and the choice of reflection
// model is made per subgroup.
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_EXT_samplerless_texture_functions : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_shuffle : require
#include "types.glsl"
#include "lighting.glsl"
#include "cull.glsl"
#include "shuffle.glsl"

// One workgroup per block of BLOCK_SIZE^2 pixels.
layout(local_size_x = BLOCK_SIZE, local_size_y = BLOCK_SIZE, local_size_z = 1) in;

// What the frame needs, fixed when the pipeline is built (one pipeline per
// combination in use): the code of an absent model, kind or culling is removed
// rather than run masked. Bit m of USED_MODELS: model m; bit k of GLOBAL_KINDS: the
// global lights of kind k; bits 0..2 of LIST_KINDS: the list segments of culled
// points, spots and smooth spots; CULLING: CULL_NONE, CULL_TILED or CULL_CLUSTERED
// (the frame's mode). The defaults (everything, clustered) render any frame.
// constant_id 4 is lighting.glsl's EARLY_OUT. LEAN: the G-buffer was drawn lean
// (gbuffer.rs): its tangent and albedo attachments are undefined, and every surface
// has no tangent (no model in use reads the frame) and a white albedo. PBR,
// EMISSIVE: the G-buffer has the optional pbr, emissive attachment (else neither is
// read: the material's own roughness, metallic and emission hold).
layout(constant_id = 0) const uint USED_MODELS = 0x7fu;
layout(constant_id = 1) const uint GLOBAL_KINDS = 0xfu;
layout(constant_id = 2) const uint LIST_KINDS = 0x7u;
layout(constant_id = 3) const uint CULLING = CULL_CLUSTERED;
layout(constant_id = 5) const bool LEAN = false;
layout(constant_id = 6) const bool PBR = false;
layout(constant_id = 7) const bool EMISSIVE = false;
// UNROLL_LANES: 0, or a batch's width, a power of two no larger than the subgroup's
// size: then a shared loop takes that many lights a batch, unrolled into that many
// light terms, so that every shuffle's lane is a constant (llvmpipe builds a shuffle
// by a variable lane as a loop over the lanes, by a constant one as a single
// broadcast). The host asks for it on CPU devices where the loops are long, with
// batches of 4 (frame.rs, `UNROLL_BATCH`): an unrolled batch costs all its terms even
// where it holds one light (`shade_loops`).
layout(constant_id = 8) const uint UNROLL_LANES = 0u;
// DIRECT_ROLLED: where the batches are not unrolled, each invocation loads every
// light itself, its index the same in all of them, instead of one light per lane
// passed round: on CPU devices a shuffle by a variable lane is a loop over the lanes
// for every 32-bit value of the light, where the load is a gather (the host asks
// for it there; the loop holds fewer lights than UNROLL_LANES pays for).
layout(constant_id = 9) const bool DIRECT_ROLLED = false;
#define HAS(mask, bit) ((((mask) >> (bit)) & 1u) != 0u)

// Bindings 0-4 and 16 of set 0: the G-buffer, declared by surface.glsl.
layout(std430, set = 0, binding = 5) buffer Hdr { vec4 hdr[]; }; // pixel y * width + x
layout(set = 0, binding = 6) uniform utextureBuffer material_texels; // fetch_material
layout(set = 0, binding = 7) uniform utextureBuffer light_texels;    // fetch_light
layout(set = 0, binding = 8) uniform utextureBuffer list_texels;
// The cells' list offsets and counts, per (cell, kind), as index texels: llvmpipe
// gathers a texel buffer's values for the lanes at once, and loads a storage buffer's
// lane by lane inside control flow.
layout(set = 0, binding = 9) uniform utextureBuffer offset_texels;
layout(set = 0, binding = 10) uniform utextureBuffer count_texels;
layout(std430, set = 0, binding = 11) readonly buffer Stats { CullStats stats; };
layout(std430, set = 0, binding = 12) readonly buffer Frame { CullFrame frame; };
layout(set = 0, binding = 13) uniform utextureBuffer refined_texels;
// Tiled: per (chunk, kind, block), the refined lists' lengths (refine.comp), as index
// texels: llvmpipe loads a storage-buffer value whose index is not made of constants
// and push constants lane by lane, passing each lane's value through memory, which
// cost about a tenth of the one-light shade pass; a texel fetch is one gather.
layout(set = 0, binding = 14) uniform utextureBuffer refined_count_texels;
layout(std430, set = 0, binding = 15) writeonly buffer Ldr { uint ldr[]; }; // pc.tonemap; RGBA8

layout(push_constant) uniform Push { ShadePush pc; };

#define SURFACE_EMISSIVE
#include "surface.glsl"
#include "tonemap.glsl"

uint offset_at(uint slot) {
    return texelFetch(offset_texels, int(slot)).x;
}

uint count_at(uint slot) {
    return texelFetch(count_texels, int(slot)).x;
}

// The Frame and Stats values the pass reads, loaded at the top of main before any
// branch (llvmpipe loads a storage buffer's value once for the subgroup there, lane
// by lane inside control flow).
struct FrameValues {
    uvec2 tiles;
    vec3 eye;
    vec3 forward;
    uint slices;
    float depth_min;
    float depth_max;
};
FrameValues f;

void load_frame() {
    f.tiles = uvec2(frame.tiles_x, frame.tiles_y);
    f.eye = frame.eye;
    f.forward = frame.forward;
    f.slices = frame.slices;
    f.depth_min = uintBitsToFloat(stats.depth_min);
    f.depth_max = uintBitsToFloat(stats.depth_max);
}

// Where a loop finds its light indices: the light buffer itself, or a list.
const uint FROM_LIGHTS = 0u;
const uint FROM_LIST = 1u;
const uint FROM_REFINED = 2u;

uint light_at(uint from, uint j) {
    if (from == FROM_LIGHTS) {
        return j;
    }
    return from == FROM_LIST ? texelFetch(list_texels, int(j)).x : texelFetch(refined_texels, int(j)).x;
}

// The lights at positions [begin, end) of `from`, one kind. begin and end are the
// same in every invocation of the subgroup, and every invocation must be active.
vec3 sum_shared(uint from, uint kind, uint model, uint begin, uint end, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    vec3 s = vec3(0.0);
    if (UNROLL_LANES == 0u && DIRECT_ROLLED) {
        // The same terms in the same order as the batches'.
        for (uint j = begin; j < end; ++j) {
            Light l = fetch_light(light_texels, light_at(from, j));
            vec3 t = light_term(l, kind, model, m, p, n, x, y, v);
            s += from == FROM_LIGHTS || within_range(l, p) ? t : vec3(0.0);
        }
        return s;
    }
    // A batch: the next `width` lights, light k loaded by the invocations whose lane
    // is k modulo width (subgroup sizes are powers of two).
    uint width = UNROLL_LANES > 0u ? UNROLL_LANES : gl_SubgroupSize;
    for (uint j = begin; j < end; j += width) {
        Light own = fetch_light(light_texels, light_at(from, min(j + (gl_SubgroupInvocationID & (width - 1u)), end - 1u)));
        uint batch = min(width, end - j);
        // Unrolled, every batch takes UNROLL_LANES terms, zeros past its end: the same
        // terms in the same order.
        uint terms = UNROLL_LANES > 0u ? UNROLL_LANES : batch;
        [[unroll]] for (uint k = 0u; k < terms; ++k) {
            Light l = shuffle_light(own, k);
            vec3 t = light_term(l, kind, model, m, p, n, x, y, v);
            // A listed light beyond its range at p is the far field's (farfield.comp).
            s += k < batch && (from == FROM_LIGHTS || within_range(l, p)) ? t : vec3(0.0);
        }
    }
    return s;
}

// Lights [begin + chunk_begin, begin + chunk_end) ∩ [begin, end) of one kind.
vec3 sum_range(uint kind, uint model, uint begin, uint end, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    return sum_shared(FROM_LIGHTS, kind, model, begin + pc.chunk_begin, min(end, begin + pc.chunk_end), m, p, n, x, y, v);
}

// Tiled: the length of this dispatch's chunk of segment k of the workgroup's block.
uint refined_count(uint k) {
    uint blocks = f.tiles.x * f.tiles.y * BLOCKS_PER_TILE;
    uint block = gl_WorkGroupID.y * f.tiles.x * BLOCKS_PER_SIDE + gl_WorkGroupID.x;
    return texelFetch(refined_count_texels, int(refined_count_index(pc.chunk, k, blocks, block))).x;
}

// One segment of a cell's light list: tiled, the workgroup's refined list; clustered,
// positions [chunk_begin, chunk_end) of the cell's.
vec3 sum_list(uint kind, uint model, uint k, uint cell, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    vec3 s = vec3(0.0);
    uint slot = cell * CULLED_KINDS + k;
    if (CULLING == CULL_TILED) {
        uvec2 b = gl_WorkGroupID.xy % BLOCKS_PER_SIDE;
        uint at = refined_begin(offset_at(slot), count_at(slot), b.y * BLOCKS_PER_SIDE + b.x, pc.chunk_begin);
        s = sum_shared(FROM_REFINED, kind, model, at, at + refined_count(k), m, p, n, x, y, v);
    } else {
        uint base = offset_at(slot);
        uint last = min(count_at(slot), pc.chunk_end);
        for (uint j = pc.chunk_begin; j < last; ++j) {
            Light l = fetch_light(light_texels, light_at(FROM_LIST, base + j));
            vec3 t = light_term(l, kind, model, m, p, n, x, y, v);
            s += within_range(l, p) ? t : vec3(0.0);
        }
    }
    return s;
}

// The lights of the pixel's cell in this dispatch.
float listed(uint cell) {
    if (CULLING == CULL_TILED) {
        // Only the kinds with lights have refined counts (refine.comp).
        uint n = 0u;
        for (uint k = 0u; k < CULLED_KINDS; ++k) {
            n += HAS(LIST_KINDS, k) ? refined_count(k) : 0u;
        }
        return float(n);
    }
    // Clustered: counted once, by the first dispatch.
    if (pc.chunk_begin != 0u) {
        return 0.0;
    }
    uint slot = cell * CULLED_KINDS;
    return float(count_at(slot) + count_at(slot + 1u) + count_at(slot + 2u));
}

vec3 sum_lights(uint model, uint cell, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    uvec4 e = pc.kind_end;
    vec3 s = vec3(0.0);
    if (HAS(GLOBAL_KINDS, LIGHT_POINT)) {
        s += sum_range(LIGHT_POINT, model, 0u, e.x, m, p, n, x, y, v);
    }
    if (HAS(GLOBAL_KINDS, LIGHT_DIRECTIONAL)) {
        s += sum_range(LIGHT_DIRECTIONAL, model, e.x, e.y, m, p, n, x, y, v);
    }
    if (HAS(GLOBAL_KINDS, LIGHT_SPOT)) {
        s += sum_range(LIGHT_SPOT, model, e.y, e.z, m, p, n, x, y, v);
    }
    if (HAS(GLOBAL_KINDS, LIGHT_SPOT_SMOOTH)) {
        s += sum_range(LIGHT_SPOT_SMOOTH, model, e.z, e.w, m, p, n, x, y, v);
    }
    if (CULLING != CULL_NONE) {
        if (HAS(LIST_KINDS, 0u)) {
            s += sum_list(LIGHT_POINT, model, 0u, cell, m, p, n, x, y, v);
        }
        if (HAS(LIST_KINDS, 1u)) {
            s += sum_list(LIGHT_SPOT, model, 1u, cell, m, p, n, x, y, v);
        }
        if (HAS(LIST_KINDS, 2u)) {
            s += sum_list(LIGHT_SPOT_SMOOTH, model, 2u, cell, m, p, n, x, y, v);
        }
    }
    return s;
}

// Adds the lights' sum in `model` where the pixel's material has it; entered by
// whole subgroups (sum_shared needs every invocation).
void add_model(uint model, bool shaded, uint cell, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v, inout vec3 sum) {
    if (HAS(USED_MODELS, model) && subgroupAny(shaded && m.model == model)) {
        vec3 s = sum_lights(model, cell, m, p, n, x, y, v);
        if (shaded && m.model == model) {
            sum += s;
        }
    }
}

void main() {
    // A workgroup is one block, inside one tile (TILE_SIZE is a multiple of its size).
    load_frame();
    uvec2 tile_xy = gl_WorkGroupID.xy * gl_WorkGroupSize.xy / TILE_SIZE;
    uint tile = tile_xy.y * f.tiles.x + tile_xy.x;
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    vec3 p, n, x, y, v;
    Material m;
    bool inside = px.x < int(pc.width) && px.y < int(pc.height);
    uint pixel = uint(px.y) * pc.width + uint(px.x);
    bool shaded = load_surface(px, inside, p, n, x, y, v, m);

    uint cell = tile;
    if (CULLING == CULL_CLUSTERED && shaded) {
        float z = max(dot(p - f.eye, f.forward), 1e-6);
        uint slice = depth_slice(z, f.depth_min, f.depth_max, f.slices);
        cell = slice * f.tiles.x * f.tiles.y + tile;
    }
    // Lights summed: the global ones (counted by the first dispatch) and the listed.
    float evaluated = CULLING != CULL_NONE ? listed(cell) : 0.0;
    vec4 previous = pc.chunk_begin == 0u ? vec4(m.emission + m.ambient * pc.ambient, float(pc.kind_end.w)) : vec4(0.0);
    if (shaded && pc.chunk_begin != 0u) {
        previous = hdr[pixel];
    }
    vec3 sum = previous.rgb;
    // Written out, so that the model is a constant in each.
    add_model(MODEL_PHONG, shaded, cell, m, p, n, x, y, v, sum);
    add_model(MODEL_BLINN_PHONG, shaded, cell, m, p, n, x, y, v, sum);
    add_model(MODEL_LAMBERT, shaded, cell, m, p, n, x, y, v, sum);
    add_model(MODEL_COOK_TORRANCE_GGX, shaded, cell, m, p, n, x, y, v, sum);
    add_model(MODEL_COOK_TORRANCE_BECKMANN, shaded, cell, m, p, n, x, y, v, sum);
    add_model(MODEL_WARD, shaded, cell, m, p, n, x, y, v, sum);
    add_model(MODEL_GLTF, shaded, cell, m, p, n, x, y, v, sum);
    // One store for both cases. The outputs are storage buffers rather than images:
    // llvmpipe writes an RGBA32F texel as four lane-by-lane loops, one per channel,
    // at every imageStore in the code, and a buffer's vec4 in one. None where nothing
    // reads the HDR image after this dispatch (pc.store_hdr).
    if (pc.store_hdr != 0u && inside && (shaded || pc.chunk_begin == 0u)) {
        hdr[pixel] = shaded ? vec4(sum, previous.a + evaluated) : vec4(pc.background, 0.0);
    }
    // The frame's last dispatch tonemaps as it stores (tonemap.glsl).
    if (inside && pc.tonemap.mode != TONEMAP_NONE) {
        ldr[pixel] = tonemap(shaded ? sum : pc.background, pc.tonemap, srgb_encode_at());
    }
}
