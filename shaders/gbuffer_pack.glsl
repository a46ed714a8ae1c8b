// The packed G-buffer's encodings (docs/gbuffer.md), shared by the pass that writes
// it (gbuffer_frag.glsl) and the one function that reads it (surface.glsl):
// position.w = material index + 1 (0: nothing covers the pixel), unit vectors in
// octahedral form (Cigolle et al. 2014), the normal as two 16-bit snorms, the
// tangent as two 15-bit snorms with the bitangent's sign in bit 31.
#ifndef LIGHTSUM_GBUFFER_PACK_GLSL
#define LIGHTSUM_GBUFFER_PACK_GLSL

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

vec2 sign_not_zero(vec2 v) {
    return vec2(v.x >= 0.0 ? 1.0 : -1.0, v.y >= 0.0 ? 1.0 : -1.0);
}

// A unit vector's point on the octahedron, unfolded into [-1, 1]^2.
vec2 oct_encode(vec3 v) {
    vec2 p = v.xy / (abs(v.x) + abs(v.y) + abs(v.z));
    return v.z >= 0.0 ? p : (1.0 - abs(p.yx)) * sign_not_zero(p);
}

// The point of the octahedron |x| + |y| + |z| = 1 that a point of [-1, 1]^2 unfolds
// from: oct_decode's direction before it is normalised.
vec3 oct_direction(vec2 p) {
    vec3 v = vec3(p, 1.0 - abs(p.x) - abs(p.y));
    v.xy = v.z >= 0.0 ? v.xy : (1.0 - abs(v.yx)) * sign_not_zero(v.xy);
    return v;
}

// The unit vector of a point of [-1, 1]^2 (oct_encode's inverse).
vec3 oct_decode(vec2 p) {
    return normalize(oct_direction(p));
}

uint pack_normal(vec3 n) {
    return packSnorm2x16(oct_encode(n));
}

vec3 unpack_normal(uint bits) {
    return oct_decode(unpackSnorm2x16(bits));
}

// unpack_normal's direction unnormalised (a positive multiple of it, |v|_1 = 1): where
// only the sign of <n, t> matters, as for culling lights behind a surface.
vec3 unpack_normal_direction(uint bits) {
    return oct_direction(unpackSnorm2x16(bits));
}

const float SNORM15 = 16383.0;

// x: a unit tangent; w < 0: the bitangent is -(n × x).
uint pack_tangent(vec3 x, float w) {
    ivec2 q = ivec2(round(clamp(oct_encode(x), -1.0, 1.0) * SNORM15));
    uvec2 u = uvec2(q) & 0x7fffu;
    return u.x | (u.y << 15) | (w < 0.0 ? 0x80000000u : 0u);
}

// The tangent (xyz) and its handedness (w = ±1), for shading_frame.
vec4 unpack_tangent(uint bits) {
    ivec2 q = ivec2(int(bits << 17) >> 17, int(bits << 2) >> 17);
    vec2 p = max(vec2(q) / SNORM15, -1.0);
    return vec4(oct_decode(p), (bits & 0x80000000u) != 0u ? -1.0 : 1.0);
}

// position.w: the material index + 1 (exact in a float below 2^24), 0 where nothing
// is drawn (the attachment's clear value).
float pack_material(uint material) {
    return float(material + 1u);
}

// The material index, or 0xffffffff where nothing is drawn.
uint unpack_material(float w) {
    return uint(w) - 1u;
}

#endif
