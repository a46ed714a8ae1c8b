#version 460
// Test-only: writes back, field by field in declaration order, what it reads of each
// GPU struct, so tests/struct_layout.rs can prove host and shader offsets agree.
#include "types.glsl"
#include "cull.glsl"

layout(local_size_x = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Lights { Light lights[]; };
layout(std430, set = 0, binding = 1) readonly buffer Materials { Material materials[]; };
layout(std430, set = 0, binding = 2) readonly buffer Objects { Object objects[]; };
layout(std430, set = 0, binding = 3) readonly buffer Pushes { GbufferPush gbuffer_push; TonemapPush tonemap_push; CullFrame cull; };
layout(std430, set = 0, binding = 4) writeonly buffer Out { uint words[]; };
layout(std430, set = 0, binding = 5) readonly buffer SurfaceMaterials { SurfaceMaterial surface_materials[]; };
layout(push_constant) uniform Push { ShadePush pc; };

uint cursor = 0u;
void put(uint x) { words[cursor++] = x; }
void put(float x) { put(floatBitsToUint(x)); }
void put(vec3 x) { put(x.x); put(x.y); put(x.z); }
void put(mat4 m) { for (int c = 0; c < 4; ++c) for (int r = 0; r < 4; ++r) put(m[c][r]); }
void put(MapRef r) { put(r.row0); put(r.slot); put(r.row1); put(r.tex_coord); }

void main() {
    for (int i = 0; i < 2; ++i) {
        Light l = lights[i];
        put(l.position); put(l.kind); put(l.direction); put(l.r_min);
        put(l.intensity); put(l.spot_exponent); put(l.cos_cutoff); put(l.a1); put(l.a2); put(l.a3);
        put(l.cos_inner); put(l.inv_range);
    }
    for (int i = 0; i < 2; ++i) {
        Material m = materials[i];
        put(m.emission); put(m.model); put(m.ambient); put(m.shininess);
        put(m.diffuse); put(m.roughness); put(m.specular); put(m.roughness_y); put(m.metallic);
    }
    for (int i = 0; i < 2; ++i) {
        put(objects[i].model); put(objects[i].normal_matrix); put(objects[i].material); put(objects[i].texture);
    }
    put(gbuffer_push.view_proj); put(gbuffer_push.object);
    put(tonemap_push.exposure); put(tonemap_push.mode); put(tonemap_push.width); put(tonemap_push.height);
    put(pc.camera_position); put(pc.chunk_end); put(pc.ambient); put(pc.material_count);
    put(pc.background); put(pc.width); put(pc.height); put(pc.chunk_begin); put(pc.chunk); put(pc.store_hdr);
    put(pc.kind_end.x); put(pc.kind_end.y); put(pc.kind_end.z); put(pc.kind_end.w);
    put(pc.view_direction); put(pc.orthographic);
    put(pc.tonemap.exposure); put(pc.tonemap.mode); put(pc.tonemap.width); put(pc.tonemap.height);
    put(cull.view_proj); put(cull.eye); put(cull.width); put(cull.forward); put(cull.height);
    put(cull.tiles_x); put(cull.tiles_y); put(cull.slices); put(cull.mode); put(cull.culled_begin); put(cull.slots);
    put(cull.culled_end.x); put(cull.culled_end.y); put(cull.culled_end.z); put(cull.culled_end.w);
    // The shader's view of the enums, so a renumbering on one side is caught.
    put(LIGHT_POINT); put(LIGHT_DIRECTIONAL); put(LIGHT_SPOT); put(LIGHT_SPOT_SMOOTH);
    put(MODEL_PHONG); put(MODEL_BLINN_PHONG); put(MODEL_LAMBERT); put(MODEL_COOK_TORRANCE_GGX);
    put(MODEL_COOK_TORRANCE_BECKMANN); put(MODEL_WARD); put(MODEL_GLTF); put(TONEMAP_CLAMP); put(TONEMAP_REINHARD); put(TONEMAP_NONE);
    put(NO_MATERIAL); put(NO_TEXTURE);
    put(CULL_NONE); put(CULL_TILED); put(CULL_CLUSTERED); put(TILE_SIZE); put(BLOCK_SIZE);
    put(SRGB_TABLE_TEXELS); put(SRGB_ENCODE_FIRST); put(SRGB_ENCODE_ENTRIES);
    for (int i = 0; i < 2; ++i) {
        SurfaceMaterial s = surface_materials[i];
        for (int k = 0; k < 5; ++k) put(s.maps[k]);
        put(s.roughness); put(s.metallic); put(s.normal_scale); put(s.occlusion_strength);
        put(s.opacity); put(s.alpha_cutoff); put(s.alpha_mode);
    }
    put(MAX_TEXTURES); put(MAP_BASE_COLOR); put(MAP_METALLIC_ROUGHNESS); put(MAP_NORMAL);
    put(MAP_OCCLUSION); put(MAP_EMISSIVE); put(ALPHA_OPAQUE); put(ALPHA_MASK); put(ALPHA_BLEND);
}
