// The G-buffer fragment shader, included by gbuffer.frag and, with LEAN defined,
// by gbuffer_lean.frag: the lean render pass has no tangent and albedo attachments,
// so that variant has no such outputs, nor the inputs only they need.
#ifndef LIGHTSUM_GBUFFER_FRAG_GLSL
#define LIGHTSUM_GBUFFER_FRAG_GLSL
#include "types.glsl"

#define VARYING in
#include "gbuffer_varyings.glsl"
#undef VARYING

// Base-colour textures, one layer each (sRGB: sampling returns linear values).
layout(set = 0, binding = 1) uniform sampler2DArray textures;
// False in the pipeline that draws untextured objects: llvmpipe would otherwise sample
// (masked) for every fragment.
layout(constant_id = 0) const bool TEXTURED = true;

layout(location = 0) out vec4 out_position; // w = 1 marks covered pixels
layout(location = 1) out vec4 out_normal;
layout(location = 2) out uint out_material;
#ifndef LEAN
layout(location = 3) out vec4 out_tangent;  // xyz unnormalised (0 where none), w handedness
layout(location = 4) out vec4 out_albedo;   // multiplies rho_a and rho_d: vertex colour x texture
#endif

void main() {
    // Surfaces are two-sided: the back of a plane is lit like its front.
    vec3 n = normalize(world_normal);
    if (!gl_FrontFacing) {
        n = -n;
    }
    out_position = vec4(world_position, 1.0);
    out_normal = vec4(n, 0.0);
    out_material = material;
#ifndef LEAN
    out_tangent = world_tangent;
    vec4 albedo = color;
    if (TEXTURED && texture_layer != NO_TEXTURE) {
        albedo *= texture(textures, vec3(uv, float(texture_layer)));
    }
    out_albedo = albedo;
#endif
}

#endif
