// The G-buffer vertex shader, included by gbuffer.vert and, with LEAN defined, by
// gbuffer_lean.vert, which feeds gbuffer_lean.frag: position, normal and material
// only (so neither reads nor passes on the tangent, texture coordinates and colour).
#ifndef LIGHTSUM_GBUFFER_VERT_GLSL
#define LIGHTSUM_GBUFFER_VERT_GLSL
#include "types.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
#ifndef LEAN
layout(location = 2) in vec4 in_tangent;
layout(location = 3) in vec2 in_uv;
layout(location = 4) in vec4 in_color;
layout(location = 5) in vec2 in_uv1;
#endif

layout(std430, set = 0, binding = 0) readonly buffer Objects { Object objects[]; };
layout(push_constant) uniform Push { GbufferPush pc; };

#define VARYING out
#include "gbuffer_varyings.glsl"
#undef VARYING

void main() {
    Object o = objects[pc.object];
    vec4 wp = o.model * vec4(in_position, 1.0);
    world_position = wp.xyz;
    world_normal = mat3(o.normal_matrix) * in_normal;
    material = o.material;
#ifndef LEAN
    uv = in_uv;
    uv1 = in_uv1;
    color = in_color;
    // Tangents lie in the surface: they transform with the model matrix itself.
    world_tangent = vec4(mat3(o.model) * in_tangent.xyz, in_tangent.w);
#endif
    gl_Position = pc.view_proj * wp;
}

#endif
