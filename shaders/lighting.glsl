// One light's term of the lighting sum, exactly as DESIGN.md states it:
//   seed models:  (rho_d max(0,<n,l>) + rho_s spec) I spot att
//   BRDF models:  f_r(l, v) max(0,<n,l>) I spot att
#ifndef LIGHTSUM_LIGHTING_GLSL
#define LIGHTSUM_LIGHTING_GLSL
#include "types.glsl"
#include "brdf.glsl"

float attenuation(Light light, float d) {
    float r = max(d, light.r_min);
    float x = d * light.inv_range;
    float x2 = x * x;
    float window = clamp(1.0 - x2 * x2, 0.0, 1.0);
    return window / (light.a1 + light.a2 * d + light.a3 * r * r);
}

// Whether light_term returns as soon as its term is known to be zero (a light at the
// surface point has no direction; a light facing away, or outside a hard cone, adds
// nothing): on a GPU a subgroup whose invocations all return skips the rest. On a CPU
// device (false) every lane runs the whole function anyway and each early return
// costs a blend of every live value, so such lanes are selected out once at the end
// (naive shading on llvmpipe: 11 % faster).
layout(constant_id = 4) const bool EARLY_OUT = true;

// Whether a light lies within its culling range of p. The culled modes sum exactly
// the listed lights that pass it and take the rest from the far field
// (farfield.comp), so both make this test operation for operation (precise: no
// fused or reordered arithmetic), and every light lands on exactly one side.
bool within_range(Light l, vec3 p) {
    precise vec3 t = l.position - p;
    precise float d2 = t.x * t.x + t.y * t.y + t.z * t.z;
    precise float r2 = l.range * l.range;
    return d2 <= r2;
}

// pow() is undefined for x <= 0 in GLSL; every caller has y >= 0.
float safe_pow(float x, float y) {
    return x > 0.0 ? pow(x, y) : (y == 0.0 ? 1.0 : 0.0);
}

// The term at point p with shading frame (n, x, y) and unit view vector v, for a
// light of the given kind and a material of the given model. Callers pass both as
// constants: after inlining, the optimiser folds every branch on them away, which
// matters on llvmpipe, where both sides of a branch run (masked) whatever the data.
vec3 light_term(Light light, uint kind, uint model, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    bool lit = true;
    vec3 l;
    float d = 0.0;
    if (kind == LIGHT_DIRECTIONAL) {
        l = -light.direction;
    } else {
        vec3 to_light = light.position - p;
        float d2 = dot(to_light, to_light);
        lit = d2 > 0.0;
        if (EARLY_OUT && !lit) {
            return vec3(0.0);
        }
        float inv_d = inversesqrt(d2);
        l = to_light * inv_d;
        d = d2 * inv_d;
    }

    float n_dot_l = dot(n, l);
    lit = lit && n_dot_l > 0.0;
    if (EARLY_OUT && !lit) {
        return vec3(0.0);
    }

    float factor = 1.0; // spot * att
    if (kind != LIGHT_DIRECTIONAL) {
        factor = attenuation(light, d);
        // theta: between the cone axis and the direction from the light to p.
        float cos_theta = dot(light.direction, -l);
        if (kind == LIGHT_SPOT) {
            lit = lit && cos_theta >= light.cos_cutoff;
            if (EARLY_OUT && !lit) {
                return vec3(0.0);
            }
            factor *= safe_pow(cos_theta, light.spot_exponent);
        } else if (kind == LIGHT_SPOT_SMOOTH) {
            float scale = 1.0 / max(light.cos_inner - light.cos_cutoff, 0.001);
            float t = clamp((cos_theta - light.cos_cutoff) * scale, 0.0, 1.0);
            factor *= t * t;
        }
    }

    vec3 term;
    if (model > MODEL_BLINN_PHONG) {
        term = brdf(model, m, n, x, y, l, v, n_dot_l) * (n_dot_l * factor) * light.intensity;
    } else {
        float spec;
        if (model == MODEL_BLINN_PHONG) {
            vec3 h = l + v;
            float h2 = dot(h, h);
            spec = h2 > 0.0 ? safe_pow(max(dot(n, h) * inversesqrt(h2), 0.0), 4.0 * m.shininess) : 0.0;
        } else {
            // n (2 <n,l>): the same rounding as 2 n <n,l> (doubling is exact), one
            // product fewer per light.
            vec3 r = n * (2.0 * n_dot_l) - l;
            spec = safe_pow(max(dot(r, v), 0.0), m.shininess);
        }
        term = (m.diffuse * n_dot_l + m.specular * spec) * light.intensity * factor;
    }
    return lit ? term : vec3(0.0);
}

#endif
