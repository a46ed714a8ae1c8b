// GPU structs and enums shared by every pass. The host mirrors live in
// src/gpu_types.rs; tests/struct_layout.rs runs layout_probe.comp to prove the two agree.
#ifndef LIGHTSUM_TYPES_GLSL
#define LIGHTSUM_TYPES_GLSL

const uint LIGHT_POINT = 0u;
const uint LIGHT_DIRECTIONAL = 1u;
const uint LIGHT_SPOT = 2u;

const uint ATTENUATION_NONE = 0u;
const uint ATTENUATION_INVERSE_SQUARE = 1u; // 1 / max(r, r_min)^2, r_min in a1
const uint ATTENUATION_POLYNOMIAL = 2u;     // 1 / (a1 + a2 r + a3 r^2)

const uint MODEL_PHONG = 0u;
const uint MODEL_BLINN_PHONG = 1u;

const uint TONEMAP_CLAMP = 0u;
const uint TONEMAP_REINHARD = 1u;

// Written to the material attachment where no geometry covers a pixel.
const uint NO_MATERIAL = 0xffffffffu;

struct Light {
    vec3 position;       // point, spot
    uint kind;
    vec3 direction;      // directional: direction light travels; spot: cone axis (unit)
    uint attenuation;
    vec3 intensity;      // RGB
    float spot_exponent; // k of cos^k(theta)
    float cos_cutoff;    // cos(theta_L)
    float a1;
    float a2;
    float a3;
};

struct Material {
    vec3 emission;  // I_e
    uint model;
    vec3 ambient;   // rho_a
    float shininess; // k >= 1
    vec3 diffuse;   // rho_d
    float _pad0;
    vec3 specular;  // rho_s
    float _pad1;
};

struct Object {
    mat4 model;
    mat4 normal_matrix; // inverse-transpose of model's upper 3x3, in a mat4 for std430
    uint material;
    uint _pad0;
    uint _pad1;
    uint _pad2;
};

struct GbufferPush {
    mat4 view_proj;
    uint object;
    uint _pad0;
    uint _pad1;
    uint _pad2;
};

struct ShadePush {
    vec3 camera_position;
    uint light_count;    // one past the last light of this dispatch
    vec3 ambient;        // I_a
    uint material_count;
    vec3 background;
    uint width;
    uint height;
    uint first_light;    // first light of this dispatch; 0 also writes I_e + rho_a I_a
    uint _pad0;
    uint _pad1;
};

struct TonemapPush {
    float exposure;
    uint mode;
    uint width;
    uint height;
};

#endif
