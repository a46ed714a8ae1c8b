#version 460
// Brute force: every pixel sums lights [first_light, light_count) of the storage
// buffer. The host splits long light lists into several dispatches (llvmpipe ends a
// shader's loops after 65535 iterations in all); the first writes
// I_e + rho_a I_a + its sum, later ones add to the image.
//
// Lights come sorted by kind, and each (model, kind) pair has a loop of its own in
// which both are constants: no branch on either is left inside a loop.
#include "types.glsl"
#include "lighting.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D g_position;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D g_normal;
layout(set = 0, binding = 2, r32ui) uniform readonly uimage2D g_material;
layout(set = 0, binding = 3, rgba32f) uniform readonly image2D g_tangent;
layout(set = 0, binding = 4, rgba32f) uniform readonly image2D g_albedo;
layout(set = 0, binding = 5, rgba32f) uniform image2D hdr;
layout(std430, set = 0, binding = 6) readonly buffer Materials { Material materials[]; };
layout(std430, set = 0, binding = 7) readonly buffer Lights { Light lights[]; };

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

vec3 sum_range(uint kind, uint model, uint begin, uint end, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    vec3 s = vec3(0.0);
    for (uint i = begin; i < end; ++i) {
        s += light_term(lights[i], kind, model, m, p, n, x, y, v);
    }
    return s;
}

vec3 sum_lights(uint model, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    uint first = pc.first_light;
    uint last = pc.light_count;
    uvec4 e = pc.kind_end;
    return sum_range(LIGHT_POINT, model, first, min(last, e.x), m, p, n, x, y, v)
        + sum_range(LIGHT_DIRECTIONAL, model, max(first, e.x), min(last, e.y), m, p, n, x, y, v)
        + sum_range(LIGHT_SPOT, model, max(first, e.y), min(last, e.z), m, p, n, x, y, v)
        + sum_range(LIGHT_SPOT_SMOOTH, model, max(first, e.z), min(last, e.w), m, p, n, x, y, v);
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
    // Vertex colour and base-colour texture multiply rho_a and rho_d (glTF: the base colour).
    vec3 albedo = imageLoad(g_albedo, px).rgb;
    m.diffuse *= albedo;
    m.ambient *= albedo;
    vec3 p = position.xyz;
    vec3 n = normalize(imageLoad(g_normal, px).xyz);
    vec3 v = pc.orthographic != 0u ? -pc.view_direction : normalize(pc.camera_position - p);
    vec3 x, y;
    shading_frame(n, imageLoad(g_tangent, px), x, y);

    vec3 sum = pc.first_light == 0u ? m.emission + m.ambient * pc.ambient : imageLoad(hdr, px).rgb;
    switch (m.model) {
    case MODEL_PHONG: sum += sum_lights(MODEL_PHONG, m, p, n, x, y, v); break;
    case MODEL_BLINN_PHONG: sum += sum_lights(MODEL_BLINN_PHONG, m, p, n, x, y, v); break;
    case MODEL_LAMBERT: sum += sum_lights(MODEL_LAMBERT, m, p, n, x, y, v); break;
    case MODEL_COOK_TORRANCE_GGX: sum += sum_lights(MODEL_COOK_TORRANCE_GGX, m, p, n, x, y, v); break;
    case MODEL_COOK_TORRANCE_BECKMANN: sum += sum_lights(MODEL_COOK_TORRANCE_BECKMANN, m, p, n, x, y, v); break;
    case MODEL_WARD: sum += sum_lights(MODEL_WARD, m, p, n, x, y, v); break;
    case MODEL_GLTF: sum += sum_lights(MODEL_GLTF, m, p, n, x, y, v); break;
    }
    imageStore(hdr, px, vec4(sum, 1.0));
}
