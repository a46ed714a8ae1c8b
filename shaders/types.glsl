// GPU structs and enums shared by every pass. The host mirrors live in
// src/gpu_types.rs, whose layout_probe test runs layout_probe.comp to prove the two agree.
#ifndef LIGHTSUM_TYPES_GLSL
#define LIGHTSUM_TYPES_GLSL

// texelFetch on a texture buffer without a sampler (SPIR-V 1.6 does not allow a
// sampled image of a buffer, and newer drivers warn about one in older versions).
#extension GL_EXT_samplerless_texture_functions : require

const uint LIGHT_POINT = 0u;
const uint LIGHT_DIRECTIONAL = 1u;
const uint LIGHT_SPOT = 2u;        // the seed's cone: cos^k(theta) inside theta_L, 0 outside
const uint LIGHT_SPOT_SMOOTH = 3u; // KHR_lights_punctual: smooth from the inner to the outer cone

// Seed convention (no 1/pi): Phong, Blinn-Phong. Radiometric (f_r <n,l> I): the rest.
const uint MODEL_PHONG = 0u;
const uint MODEL_BLINN_PHONG = 1u;
const uint MODEL_LAMBERT = 2u;
const uint MODEL_COOK_TORRANCE_GGX = 3u;
const uint MODEL_COOK_TORRANCE_BECKMANN = 4u;
const uint MODEL_WARD = 5u;
const uint MODEL_GLTF = 6u;

const uint TONEMAP_CLAMP = 0u;
const uint TONEMAP_REINHARD = 1u;
const uint TONEMAP_NONE = 2u; // a pass that may tonemap as it stores HDR: not this dispatch

// Written to the material attachment where no geometry covers a pixel.
const uint NO_MATERIAL = 0xffffffffu;
// Object::texture of an untextured object.
const uint NO_TEXTURE = 0xffffffffu;

struct Light {
    // Texels 0-2 hold all a point light's term and culling read, so that a pass over
    // point lights fetches three of the five (the compiler drops the fetches of fields
    // nothing reads); texels 3-4 the direction and cone of spot and directional lights.
    vec3 position;       // point, spot
    float range;         // culling bound: beyond it, I spot att < epsilon (inf: never culled)
    vec3 intensity;      // RGB
    float inv_range;     // att *= clamp(1 - (d inv_range)^4, 0, 1); 0 where unbounded
    // att(d) = 1 / (a1 + a2 d + a3 max(d, r_min)^2): every form of DESIGN.md without a
    // branch. None: (1, 0, 0, 0); 1/max(d, r_min)^2: (0, 0, 1, r_min); polynomial: (a1, a2, a3, 0).
    float a1;
    float a2;
    float a3;
    float r_min;
    vec3 direction;      // directional: direction light travels; spot: cone axis (unit)
    uint kind;
    float spot_exponent; // k of cos^k(theta)
    float cos_cutoff;    // cos(theta_L); smooth spot: cos(outer angle)
    float cos_inner;     // smooth spot: cos(inner angle)
    float _pad2;
};

struct Material {
    vec3 emission;     // I_e
    uint model;
    vec3 ambient;      // rho_a
    float shininess;   // k >= 1 (Phong, Blinn-Phong)
    vec3 diffuse;      // rho_d; glTF: base colour
    float roughness;   // Cook-Torrance: alpha; Ward: alpha_x; glTF: perceptual roughness
    vec3 specular;     // rho_s; Cook-Torrance: F0
    float roughness_y; // Ward: alpha_y
    float metallic;    // glTF
    uint _pad0;
    uint _pad1;
    uint _pad2;
};

// Lights and materials are also read as texel buffers of RGBA32UI over the same
// bytes (llvmpipe loads a texel for all lanes at once, a storage buffer value lane by
// lane): LIGHT_TEXELS and MATERIAL_TEXELS texels each, the std430 layout above.
const uint LIGHT_TEXELS = 5u;
const uint MATERIAL_TEXELS = 5u;
// The sRGB tables after the materials in the material buffer
// (renderer::resident::material_bytes): the decode table's texels (srgb_table.glsl),
// then the encode table's buckets (renderer::srgb_encode; tonemap.glsl), the first
// named by its float bits >> 16.
const uint SRGB_TABLE_TEXELS = 64u;
const uint SRGB_ENCODE_FIRST = (127u - 13u) << 7u;
const uint SRGB_ENCODE_ENTRIES = 13u * 128u;

// A light from its five texels: 0-2 and 4 hold floats, 3 the direction and the kind.
Light decode_light(uvec4 t0, uvec4 t1, uvec4 t2, uvec4 t3, uvec4 t4) {
    vec4 f0 = uintBitsToFloat(t0);
    vec4 f1 = uintBitsToFloat(t1);
    vec4 f2 = uintBitsToFloat(t2);
    vec4 f4 = uintBitsToFloat(t4);
    Light l;
    l.position = f0.xyz;
    l.range = f0.w;
    l.intensity = f1.xyz;
    l.inv_range = f1.w;
    l.a1 = f2.x;
    l.a2 = f2.y;
    l.a3 = f2.z;
    l.r_min = f2.w;
    l.direction = uintBitsToFloat(t3.xyz);
    l.kind = t3.w;
    l.spot_exponent = f4.x;
    l.cos_cutoff = f4.y;
    l.cos_inner = f4.z;
    l._pad2 = f4.w;
    return l;
}

// A light as its texels (decode_light's inverse).
uvec4[LIGHT_TEXELS] encode_light(Light l) {
    uvec4 w[LIGHT_TEXELS];
    w[0] = floatBitsToUint(vec4(l.position, l.range));
    w[1] = floatBitsToUint(vec4(l.intensity, l.inv_range));
    w[2] = floatBitsToUint(vec4(l.a1, l.a2, l.a3, l.r_min));
    w[3] = uvec4(floatBitsToUint(l.direction), l.kind);
    w[4] = floatBitsToUint(vec4(l.spot_exponent, l.cos_cutoff, l.cos_inner, l._pad2));
    return w;
}

Light fetch_light(utextureBuffer texels, uint i) {
    int at = int(i * LIGHT_TEXELS);
    return decode_light(texelFetch(texels, at), texelFetch(texels, at + 1), texelFetch(texels, at + 2),
                        texelFetch(texels, at + 3), texelFetch(texels, at + 4));
}

Material fetch_material(utextureBuffer texels, uint i) {
    int at = int(i * MATERIAL_TEXELS);
    uvec4 t0 = texelFetch(texels, at);
    vec4 t1 = uintBitsToFloat(texelFetch(texels, at + 1));
    vec4 t2 = uintBitsToFloat(texelFetch(texels, at + 2));
    vec4 t3 = uintBitsToFloat(texelFetch(texels, at + 3));
    uvec4 t4 = texelFetch(texels, at + 4);
    Material m;
    m.emission = uintBitsToFloat(t0.xyz);
    m.model = t0.w;
    m.ambient = t1.xyz;
    m.shininess = t1.w;
    m.diffuse = t2.xyz;
    m.roughness = t2.w;
    m.specular = t3.xyz;
    m.roughness_y = t3.w;
    m.metallic = uintBitsToFloat(t4.x);
    m._pad0 = t4.y;
    m._pad1 = t4.z;
    m._pad2 = t4.w;
    return m;
}

struct Object {
    mat4 model;
    mat4 normal_matrix; // inverse-transpose of model's upper 3x3, in a mat4 for std430
    uint material;
    uint texture;       // the base-colour texture's index, or NO_TEXTURE (unread: maps are in SurfaceMaterial)
    uint _pad0;
    uint _pad1;
};

// The G-buffer pass's array of sampled images with their samplers.
const uint MAX_TEXTURES = 32u;
// A material's maps, indices into SurfaceMaterial::maps.
const uint MAP_BASE_COLOR = 0u;
const uint MAP_METALLIC_ROUGHNESS = 1u;
const uint MAP_NORMAL = 2u;
const uint MAP_OCCLUSION = 3u;
const uint MAP_EMISSIVE = 4u;
const uint ALPHA_OPAQUE = 0u;
const uint ALPHA_MASK = 1u;
const uint ALPHA_BLEND = 2u;

// One of a material's textures: uv' = (dot(row0, (uv, 1)), dot(row1, (uv, 1))).
struct MapRef {
    vec3 row0;
    uint slot;      // index into the texture array, or NO_TEXTURE
    vec3 row1;
    uint tex_coord; // 0: TEXCOORD_0, 1: TEXCOORD_1
};

// What the G-buffer fragment shader reads of a material.
struct SurfaceMaterial {
    MapRef maps[5];           // indexed by MAP_*
    float roughness;          // glTF factors (the texture multiplies them)
    float metallic;
    float normal_scale;
    float occlusion_strength;
    float opacity;            // base colour alpha
    float alpha_cutoff;
    uint alpha_mode;          // ALPHA_*
    uint _pad0;
};

struct GbufferPush {
    mat4 view_proj;
    uint object;
    uint _pad0;
    uint _pad1;
    uint _pad2;
};

// Push constants of the tonemap pass, and the tonemapping of the passes that fold it in.
struct TonemapPush {
    float exposure;
    uint mode;
    uint width;
    uint height;
};

// The shade pass reads lights sorted by kind: [0, kind_end.x) point,
// [kind_end.x, kind_end.y) directional, then spot, then smooth spot.
struct ShadePush {
    vec3 camera_position;
    uint chunk_end;      // this dispatch handles positions [chunk_begin, chunk_end) of every loop
    vec3 ambient;        // I_a
    uint material_count;
    vec3 background;
    uint width;
    uint height;
    uint chunk_begin;    // 0 also writes I_e + rho_a I_a (later dispatches add to it)
    uint chunk;          // this dispatch's index: chunk_begin = chunk * (chunk_end - chunk_begin)
    uint store_hdr;      // 0: nothing reads the HDR image after this dispatch (it writes only the 8-bit one)
    uvec4 kind_end;      // one past the last light of each kind
    vec3 view_direction; // unit, camera to target
    uint orthographic;   // 1: v = -view_direction everywhere; 0: v = normalize(camera - p)
    TonemapPush tonemap; // mode TONEMAP_NONE but in the frame's last HDR dispatch
};

// Push constants of the far-field pass (farfield.comp).
struct FarfieldPush {
    vec3 camera_position;
    uint width;
    vec3 view_direction; // unit, camera to target
    uint height;
    uint material_count;
    uint orthographic;
    float error;         // E: a node is refined while its bound exceeds E times the pixel's lower bound
    uint cap;            // nodes a subgroup visits in one tree before it stops refining
    TonemapPush tonemap; // mode TONEMAP_NONE unless this pass is the frame's last
};

// Per-frame parameters of the culling passes and of the shade pass's list lookup.
struct CullFrame {
    mat4 view_proj;
    vec3 eye;
    uint width;
    vec3 forward;        // unit view direction: view depth = dot(p - eye, forward)
    uint height;
    uint tiles_x;
    uint tiles_y;
    uint slices;         // depth slices (1 for tiled)
    uint mode;           // CULL_NONE, CULL_TILED, CULL_CLUSTERED
    uint culled_begin;   // first culled light (lights before it are summed everywhere)
    uint slots;          // cells * 3: one (offset, count) per cell and culled kind
    uint _pad0;
    uint _pad1;
    uvec4 culled_end;    // one past the last culled point, spot, smooth spot light
};


#endif
