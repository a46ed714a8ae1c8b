// The G-buffer fragment shader, included by gbuffer.frag and, with LEAN defined,
// by gbuffer_lean.frag: the lean render pass has no tangent and albedo attachments,
// so that variant has no such outputs, nor the inputs only they need.
#ifndef LIGHTSUM_GBUFFER_FRAG_GLSL
#define LIGHTSUM_GBUFFER_FRAG_GLSL
#include "types.glsl"
#include "gbuffer_pack.glsl"
#include "tonemap.glsl"

#define VARYING in
#include "gbuffer_varyings.glsl"
#undef VARYING

// Base-colour textures, one layer each (sRGB: sampling returns linear values).
layout(set = 0, binding = 1) uniform sampler2DArray textures;
// False in the pipeline that draws untextured objects: llvmpipe would otherwise sample
// (masked) for every fragment.
layout(constant_id = 0) const bool TEXTURED = true;

// The packed layout of docs/gbuffer.md (encodings: gbuffer_pack.glsl).
layout(location = 0) out vec4 out_position; // RGBA32F: w = material index + 1 (0: not covered)
layout(location = 1) out uint out_normal;   // R32UI: octahedral, 2 x 16-bit snorm
#ifndef LEAN
layout(location = 2) out uint out_tangent;  // R32UI: the shading frame's x, octahedral, 2 x 15 bits; bit 31: its sign
layout(location = 3) out vec4 out_albedo;   // RGBA8 UNORM holding sRGB bytes: rgb multiplies rho_a and rho_d, a is the ambient occlusion
#endif

void main() {
    // Surfaces are two-sided: the back of a plane is lit like its front.
    vec3 n = normalize(world_normal);
    if (!gl_FrontFacing) {
        n = -n;
    }
    out_position = vec4(world_position, pack_material(material));
    out_normal = pack_normal(n);
#ifndef LEAN
    // The frame is made here, in full precision (the shade pass makes the decoded x
    // orthogonal to the decoded normal again).
    vec3 x, y;
    shading_frame(n, world_tangent, x, y);
    out_tangent = pack_tangent(x, dot(cross(n, x), y));
    vec3 albedo = color.rgb;
    if (TEXTURED && texture_layer != NO_TEXTURE) {
        albedo *= texture(textures, vec3(uv, float(texture_layer))).rgb;
    }
    // Stored sRGB-encoded in an UNORM attachment (decoded exactly by srgb_table.glsl).
    out_albedo = vec4(srgb_encode(clamp(albedo, 0.0, 1.0)), 1.0); // no occlusion (yet): 1
#endif
}

#endif
