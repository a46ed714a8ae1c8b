#version 460
// Brute force: every pixel sums lights [first_light, light_count) of the storage
// buffer. The host splits long light lists into several dispatches (llvmpipe ends a
// shader's loops after 65535 iterations in all); the first writes
// I_e + rho_a I_a + its sum, later ones add to the image.
#include "types.glsl"
#include "lighting.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D g_position;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D g_normal;
layout(set = 0, binding = 2, r32ui) uniform readonly uimage2D g_material;
layout(set = 0, binding = 3, rgba32f) uniform readonly image2D g_tangent;
layout(set = 0, binding = 4, rgba32f) uniform image2D hdr;
layout(std430, set = 0, binding = 5) readonly buffer Materials { Material materials[]; };
layout(std430, set = 0, binding = 6) readonly buffer Lights { Light lights[]; };

layout(push_constant) uniform Push { ShadePush pc; };

// The tangent frame: x = the tangent made orthogonal to n, y = w (n × x). Without a
// tangent, the basis of Duff et al. 2017, "Building an Orthonormal Basis, Revisited".
void shading_frame(vec3 n, vec4 tangent, out vec3 x, out vec3 y) {
    vec3 t = tangent.xyz - n * dot(n, tangent.xyz);
    float len2 = dot(t, t);
    if (len2 > 1e-12) {
        x = t * inversesqrt(len2);
        y = cross(n, x) * (tangent.w < 0.0 ? -1.0 : 1.0);
    } else {
        float s = n.z >= 0.0 ? 1.0 : -1.0;
        float a = -1.0 / (s + n.z);
        float b = n.x * n.y * a;
        x = vec3(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
        y = cross(n, x);
    }
}

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= int(pc.width) || px.y >= int(pc.height)) {
        return;
    }
    vec4 position = imageLoad(g_position, px);
    uint material_index = imageLoad(g_material, px).r;
    if (position.w == 0.0 || material_index >= pc.material_count) {
        if (pc.first_light == 0u) {
            imageStore(hdr, px, vec4(pc.background, 1.0));
        }
        return;
    }
    Material m = materials[material_index];
    vec3 p = position.xyz;
    vec3 n = normalize(imageLoad(g_normal, px).xyz);
    vec3 v = normalize(pc.camera_position - p);
    vec3 x, y;
    shading_frame(n, imageLoad(g_tangent, px), x, y);

    vec3 sum = pc.first_light == 0u ? m.emission + m.ambient * pc.ambient : imageLoad(hdr, px).rgb;
    for (uint i = pc.first_light; i < pc.light_count; ++i) {
        sum += light_term(lights[i], m, p, n, x, y, v);
    }
    imageStore(hdr, px, vec4(sum, 1.0));
}
