// A pixel's surface as the shade passes read it from the G-buffer. The including
// shader declares the G-buffer images (g_position, g_normal, g_material, g_tangent,
// g_albedo), material_texels, LEAN, and push constants `pc` with width, height,
// material_count, camera_position, view_direction and orthographic.
#ifndef LIGHTSUM_SURFACE_GLSL
#define LIGHTSUM_SURFACE_GLSL
#include "types.glsl"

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

// Pixel px's surface (`inside`: px lies in the image): position, normal, shading
// frame (x, y), view vector and material; false (and a black surface of no model)
// where nothing covers it. Loaded and computed for every invocation (at a pixel
// clamped into the image) and replaced by the black surface once at the end rather
// than returned early: llvmpipe runs every lane through the whole function anyway,
// and each early return costs a blend of every output.
bool load_surface(ivec2 px, bool inside, out vec3 p, out vec3 n, out vec3 x, out vec3 y, out vec3 v, out Material m) {
    ivec2 at = min(px, ivec2(int(pc.width) - 1, int(pc.height) - 1));
    vec4 position = imageLoad(g_position, at);
    uint material_index = imageLoad(g_material, at).r;
    bool covered = inside && position.w != 0.0 && material_index < pc.material_count;
    m = fetch_material(material_texels, min(material_index, max(pc.material_count, 1u) - 1u));
    // Vertex colour and base-colour texture multiply rho_a and rho_d (glTF: the base colour).
    if (!LEAN) {
        vec3 albedo = imageLoad(g_albedo, at).rgb;
        m.diffuse *= albedo;
        m.ambient *= albedo;
    }
    p = position.xyz;
    n = normalize(imageLoad(g_normal, at).xyz);
    v = pc.orthographic != 0u ? -pc.view_direction : normalize(pc.camera_position - p);
    shading_frame(n, LEAN ? vec4(0.0) : imageLoad(g_tangent, at), x, y);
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
