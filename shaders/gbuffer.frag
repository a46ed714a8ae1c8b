#version 460
#include "types.glsl"

layout(location = 0) in vec3 world_position;
layout(location = 1) in vec3 world_normal;
layout(location = 2) flat in uint material;
layout(location = 3) in vec4 world_tangent;

layout(location = 0) out vec4 out_position; // w = 1 marks covered pixels
layout(location = 1) out vec4 out_normal;
layout(location = 2) out uint out_material;
layout(location = 3) out vec4 out_tangent;  // xyz unnormalised (0 where none), w handedness

void main() {
    // Surfaces are two-sided: the back of a plane is lit like its front.
    vec3 n = normalize(world_normal);
    if (!gl_FrontFacing) {
        n = -n;
    }
    out_position = vec4(world_position, 1.0);
    out_normal = vec4(n, 0.0);
    out_material = material;
    out_tangent = world_tangent;
}
