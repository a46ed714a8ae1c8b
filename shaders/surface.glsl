// A pixel's surface as the shade passes read it from the packed G-buffer
// (docs/gbuffer.md), whose images this file declares (set 0, bindings 0-4; the Rust
// side binds them as `passes::GbufferReads`; with SURFACE_EMISSIVE defined, the
// emissive attachment too, binding 16) and is the only one to read. The including
// shader enables GL_EXT_samplerless_texture_functions and declares material_texels,
// the specialization constants LEAN, PBR (and with SURFACE_EMISSIVE, EMISSIVE): the
// frame's G-buffer has the pbr (emissive) attachment; where not, a placeholder is
// bound and never read; and push constants `pc` with width, height,
// material_count, camera_position, view_direction and orthographic.
#ifndef LIGHTSUM_SURFACE_GLSL
#define LIGHTSUM_SURFACE_GLSL
#include "types.glsl"
#include "gbuffer_pack.glsl"
#include "srgb_table.glsl"

// Position, normal and tangent are storage images: on llvmpipe their loads beat
// texelFetch from sampled images (alternating runs, README "Measured"); the albedo
// is sampled, since an sRGB image cannot be a storage image and texelFetch decodes
// it. The optional attachments (issue 19) are UNORM bytes, loaded as storage images:
// roughness and metallic (r, g; a = 1 where the material has a metallic-roughness
// map), the emissive map's sample as sRGB bytes (rgb; a = 1 where it has one).
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D g_position;
layout(set = 0, binding = 1, r32ui) uniform readonly uimage2D g_normal;
layout(set = 0, binding = 2, rgba8) uniform readonly image2D g_pbr;
layout(set = 0, binding = 3, r32ui) uniform readonly uimage2D g_tangent;
layout(set = 0, binding = 4) uniform texture2D g_albedo;
#ifdef SURFACE_EMISSIVE
// Only the shade pass adds the emission (the far field's shader has no such binding).
layout(set = 0, binding = 16, rgba8) uniform readonly image2D g_emissive;
#endif

// m with the optional attachments' values at `at`, where the frame has them and
// the pixel's material wrote them.
void load_pbr(ivec2 at, inout Material m) {
    if (PBR) {
        vec4 pbr = imageLoad(g_pbr, at);
        if (pbr.a > 0.5) {
            m.roughness = pbr.r;
            m.roughness_y = pbr.r;
            m.metallic = pbr.g;
        }
    }
#ifdef SURFACE_EMISSIVE
    if (EMISSIVE) {
        vec4 emissive = imageLoad(g_emissive, at);
        if (emissive.a > 0.5) {
            m.emission *= srgb_decode_exact(emissive.rgb);
        }
    }
#endif
}

// Pixel px's surface (`inside`: px lies in the image): position, normal, shading
// frame (x, y), view vector and material; false (and a black surface of no model)
// where nothing covers it. Loaded and computed for every invocation (at a pixel
// clamped into the image) and replaced by the black surface once at the end rather
// than returned early: llvmpipe runs every lane through the whole function anyway,
// and each early return costs a blend of every output.
bool load_surface(ivec2 px, bool inside, out vec3 p, out vec3 n, out vec3 x, out vec3 y, out vec3 v, out Material m) {
    ivec2 at = min(px, ivec2(int(pc.width) - 1, int(pc.height) - 1));
    vec4 position = imageLoad(g_position, at);
    uint material_index = unpack_material(position.w);
    bool covered = inside && material_index < pc.material_count;
    m = fetch_material(material_texels, min(material_index, max(pc.material_count, 1u) - 1u));
    // Vertex colour and base-colour texture multiply rho_a and rho_d (glTF: the base
    // colour); the ambient occlusion (albedo.a) rho_a only.
    if (!LEAN) {
        vec4 albedo = texelFetch(g_albedo, at, 0);
        albedo.rgb = srgb_decode_exact(albedo.rgb);
        m.diffuse *= albedo.rgb;
        m.ambient *= albedo.rgb * albedo.a;
        load_pbr(at, m);
    }
    p = position.xyz;
    n = unpack_normal(imageLoad(g_normal, at).r);
    v = pc.orthographic != 0u ? -pc.view_direction : normalize(pc.camera_position - p);
    shading_frame(n, LEAN ? vec4(0.0) : unpack_tangent(imageLoad(g_tangent, at).r), x, y);
    if (!covered) {
        p = vec3(0.0);
        n = vec3(0.0, 0.0, 1.0);
        x = vec3(1.0, 0.0, 0.0);
        y = vec3(0.0, 1.0, 0.0);
        v = vec3(0.0, 0.0, 1.0);
        m = Material(vec3(0.0), NO_MATERIAL, vec3(0.0), 1.0, vec3(0.0), 0.5, vec3(0.0), 0.5, 0.0, 0u, 0u, 0u);
    }
    return covered;
}

#endif
