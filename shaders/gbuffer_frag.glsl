// The G-buffer fragment shader, included by gbuffer.frag and its variants: with
// LEAN defined (gbuffer_lean.frag) the lean render pass has no tangent and albedo
// attachments, so that variant has no such outputs, nor the inputs only they need;
// PBR and EMISSIVE (gbuffer_pbr.frag, gbuffer_emissive.frag,
// gbuffer_pbr_emissive.frag) add the optional attachments of docs/gbuffer.md.
//
// The full variants make the surface of the material's maps: base colour × vertex
// colour, the normal map in the tangent frame, occlusion (albedo.a), roughness and
// metallic (pbr), emission (emissive); and its coverage (alpha): MASK cuts out below
// the cutoff, BLEND is screen-door transparency over a 4×4 ordered dither.
#ifndef LIGHTSUM_GBUFFER_FRAG_GLSL
#define LIGHTSUM_GBUFFER_FRAG_GLSL
#include "types.glsl"
#include "gbuffer_pack.glsl"
#include "srgb_curve.glsl"

#define VARYING in
#include "gbuffer_varyings.glsl"
#undef VARYING

// Every texture the scene's materials sample, each with its own sampler (sRGB
// images for base colour and emission: sampling returns linear values), indexed by
// a material's (per-draw, so dynamically uniform) map references; unused entries
// repeat a white texel.
layout(set = 0, binding = 1) uniform sampler2D textures[MAX_TEXTURES];
layout(std430, set = 0, binding = 2) readonly buffer SurfaceMaterials { SurfaceMaterial surface_materials[]; };
// The draw's object, through which the material is found: the push constant makes
// it uniform where the compiler can see it (a flat varying is not, and llvmpipe then
// indexes the image array lane by lane, which also breaks the samples' derivatives
// at triangle edges).
layout(std430, set = 0, binding = 0) readonly buffer Objects { Object objects[]; };
layout(push_constant) uniform Push { GbufferPush pc; };
// False in the pipelines that draw objects whose material has no map and is opaque:
// llvmpipe would otherwise run (masked) every sample for every fragment.
layout(constant_id = 0) const bool TEXTURED = true;

// The packed layout of docs/gbuffer.md (encodings: gbuffer_pack.glsl).
layout(location = 0) out vec4 out_position; // RGBA32F: w = material index + 1 (0: not covered)
layout(location = 1) out uint out_normal;   // R32UI: octahedral, 2 x 16-bit snorm
#ifndef LEAN
layout(location = 2) out uint out_tangent;  // R32UI: the shading frame's x, octahedral, 2 x 15 bits; bit 31: its sign
layout(location = 3) out vec4 out_albedo;   // RGBA8 UNORM holding sRGB bytes: rgb multiplies rho_a and rho_d, a is the ambient occlusion
#ifdef PBR
layout(location = 4) out vec4 out_pbr;      // RGBA8 UNORM: roughness, metallic, 0, 1 where the material has a metallic-roughness map
#endif
#ifdef EMISSIVE
layout(location = 5) out vec4 out_emissive; // RGBA8 UNORM holding sRGB bytes: the emissive map's sample; a = 1 where the material has one
#endif

// The texture coordinates' screen-space derivatives, taken from the varyings (in
// uniform control flow) rather than from the transformed coordinates: llvmpipe's
// helper invocations read zeros from storage buffers, so a transform loaded from
// one would give the quad's helpers wrong coordinates and the samples next to a
// triangle's edge a huge level of detail.
vec2 uv_dx, uv_dy, uv1_dx, uv1_dy;

vec4 sample_map(MapRef r, vec4 absent) {
    if (r.slot == NO_TEXTURE) {
        return absent;
    }
    bool second = r.tex_coord == 1u;
    vec3 st = vec3(second ? uv1 : uv, 1.0);
    vec2 at = vec2(dot(r.row0, st), dot(r.row1, st));
    mat2 linear = transpose(mat2(r.row0.xy, r.row1.xy));
    vec2 dx = linear * (second ? uv1_dx : uv_dx);
    vec2 dy = linear * (second ? uv1_dy : uv_dy);
    return textureGrad(textures[r.slot], at, dx, dy);
}

// The 4x4 Bayer matrix's thresholds, (i + 0.5) / 16.
float dither_threshold(ivec2 px) {
    const float bayer[16] = float[16](0.0, 8.0, 2.0, 10.0, 12.0, 4.0, 14.0, 6.0,
                                      3.0, 11.0, 1.0, 9.0, 15.0, 7.0, 13.0, 5.0);
    return (bayer[(px.y & 3) * 4 + (px.x & 3)] + 0.5) / 16.0;
}

// n mapped by the tangent-space normal `texel` (x and y scaled by glTF's
// normalTexture.scale) in the frame (x, y, n); n itself where that is degenerate.
vec3 map_normal(vec3 n, vec3 x, vec3 y, vec3 texel, float scale) {
    vec3 tn = (texel * 2.0 - 1.0) * vec3(scale, scale, 1.0);
    vec3 mapped = x * tn.x + y * tn.y + n * tn.z;
    return dot(mapped, mapped) > 1e-12 ? normalize(mapped) : n;
}
#endif

void main() {
    // Back faces (drawn for double-sided materials only) are lit with the flipped
    // normal, and their tangent frame flips with it.
    float side = gl_FrontFacing ? 1.0 : -1.0;
    vec3 n = normalize(world_normal) * side;
    out_position = vec4(world_position, pack_material(material));
#ifndef LEAN
    uv_dx = dFdx(uv);
    uv_dy = dFdy(uv);
    uv1_dx = dFdx(uv1);
    uv1_dy = dFdy(uv1);
    vec4 tangent = vec4(world_tangent.xyz * side, world_tangent.w);
    vec4 albedo = color;
    float occlusion = 1.0;
    vec4 pbr = vec4(0.0);
    vec4 emissive = vec4(0.0);
    if (TEXTURED) {
        SurfaceMaterial sm = surface_materials[objects[pc.object].material];
        // Every sample first: derivatives are undefined after a discard.
        vec4 base = sample_map(sm.maps[MAP_BASE_COLOR], vec4(1.0));
        vec4 mr = sample_map(sm.maps[MAP_METALLIC_ROUGHNESS], vec4(1.0));
        vec4 nm = sample_map(sm.maps[MAP_NORMAL], vec4(0.5, 0.5, 1.0, 1.0));
        vec4 ao = sample_map(sm.maps[MAP_OCCLUSION], vec4(1.0));
        vec4 em = sample_map(sm.maps[MAP_EMISSIVE], vec4(1.0));
        albedo *= base;
        float alpha = albedo.a * sm.opacity;
        if (sm.alpha_mode == ALPHA_MASK && alpha < sm.alpha_cutoff) {
            discard;
        }
        if (sm.alpha_mode == ALPHA_BLEND && alpha <= dither_threshold(ivec2(gl_FragCoord.xy))) {
            discard;
        }
        // Mapped only where the mesh has a tangent (glTF's always do: the file's, or
        // MikkTSpace's).
        vec3 t = tangent.xyz - n * dot(n, tangent.xyz);
        if (sm.maps[MAP_NORMAL].slot != NO_TEXTURE && dot(t, t) > 1e-12) {
            vec3 x, y;
            shading_frame(n, tangent, x, y);
            n = map_normal(n, x, y, nm.xyz, sm.normal_scale);
        }
        occlusion = 1.0 + sm.occlusion_strength * (ao.r - 1.0);
        if (sm.maps[MAP_METALLIC_ROUGHNESS].slot != NO_TEXTURE) {
            pbr = vec4(sm.roughness * mr.g, sm.metallic * mr.b, 0.0, 1.0);
        }
        if (sm.maps[MAP_EMISSIVE].slot != NO_TEXTURE) {
            emissive = vec4(srgb_encode(clamp(em.rgb, 0.0, 1.0)), 1.0);
        }
    }
    // The frame is made here, in full precision, against the (mapped) normal (the
    // shade pass makes the decoded x orthogonal to the decoded normal again).
    vec3 x, y;
    shading_frame(n, tangent, x, y);
    out_tangent = pack_tangent(x, dot(cross(n, x), y));
    // Stored sRGB-encoded in an UNORM attachment (decoded exactly by srgb_table.glsl).
    out_albedo = vec4(srgb_encode(clamp(albedo.rgb, 0.0, 1.0)), clamp(occlusion, 0.0, 1.0));
#ifdef PBR
    out_pbr = pbr;
#endif
#ifdef EMISSIVE
    out_emissive = emissive;
#endif
#endif
    out_normal = pack_normal(n);
}

#endif
