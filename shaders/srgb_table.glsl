// The albedo attachment's sRGB decode, exactly as the host decodes the read-back
// G-buffer (renderer::gbuffer_codec::srgb_to_linear, in f64, rounded to f32): the
// attachment is RGBA8 UNORM holding sRGB-encoded bytes, so that the shade pass and the
// CPU reference shade the same albedo (llvmpipe's own sRGB decode of a sampled image
// differs from the exact curve by up to ~0.2 %).
//
// The table of 256 entries follows the materials in the material texel buffer
// (renderer::resident::material_bytes): SRGB_TABLE_TEXELS texels of four f32 bits
// each, after pc.material_count materials of MATERIAL_TEXELS texels. The including
// shader declares material_texels and pc (as surface.glsl asks). A constant array in
// the shader, indexed per pixel, cost llvmpipe about 4 s of LLVM per variant that
// reads the albedo (its coroutine frame builder, measured with an empty Mesa shader
// cache); a texel fetch, for all lanes at once, costs nothing to compile.
#ifndef LIGHTSUM_SRGB_TABLE_GLSL
#define LIGHTSUM_SRGB_TABLE_GLSL
#include "types.glsl"

// Entry b (a code value, 0-255) of the table.
float srgb_entry(uint b) {
    uvec4 t = texelFetch(material_texels, int(pc.material_count * MATERIAL_TEXELS + (b >> 2u)));
    uint q = b & 3u;
    return uintBitsToFloat(q == 0u ? t.x : (q == 1u ? t.y : (q == 2u ? t.z : t.w)));
}

// The first texel of the sRGB encode table, which follows this one
// (renderer::srgb_encode; tonemap.glsl's srgb_byte).
uint srgb_encode_at() {
    return pc.material_count * MATERIAL_TEXELS + SRGB_TABLE_TEXELS;
}

vec3 srgb_decode_exact(vec3 unorm) {
    uvec3 b = uvec3(round(clamp(unorm, 0.0, 1.0) * 255.0));
    return vec3(srgb_entry(b.r), srgb_entry(b.g), srgb_entry(b.b));
}

#endif
