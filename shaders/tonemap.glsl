// Linear HDR -> display-referred sRGB (encoded here: the 8-bit output is a storage
// buffer of RGBA8 texels), for tonemap.comp and for the last pass of a frame that
// writes the HDR output (shade.comp, farfield.comp), which tonemaps as it stores when
// asked: one pass and one read of the HDR output fewer.
//
// The encode is a table in the material buffer (renderer::srgb_encode), which the
// including shader declares as material_texels: each channel's byte is the exact
// curve's (in f64, rounded) for its f32 value, whatever the device's pow.
#ifndef LIGHTSUM_TONEMAP_GLSL
#define LIGHTSUM_TONEMAP_GLSL
#include "types.glsl"

// The byte of linear c in [0, 1]: c's bucket holds the byte of its first value and
// the smallest value with the next byte; the table starts at texel table_at, two
// entries a texel. 0 where c is not above 0 (-0.0, whose bits would name the last
// bucket, and NaN).
uint srgb_byte(float c, uint table_at) {
    uint i = clamp(floatBitsToUint(c) >> 16u, SRGB_ENCODE_FIRST, SRGB_ENCODE_FIRST + SRGB_ENCODE_ENTRIES - 1u) - SRGB_ENCODE_FIRST;
    uvec4 t = texelFetch(material_texels, int(table_at + (i >> 1u)));
    uvec2 e = (i & 1u) == 0u ? t.xy : t.zw;
    return c > 0.0 ? e.x + (c >= uintBitsToFloat(e.y) ? 1u : 0u) : 0u;
}

// The 8-bit image's texel (RGBA8, alpha 255) of linear `c` (t.mode: TONEMAP_CLAMP or
// TONEMAP_REINHARD).
uint tonemap(vec3 c, TonemapPush t, uint table_at) {
    c = max(c * t.exposure, vec3(0.0));
    if (t.mode == TONEMAP_REINHARD) {
        c = c / (1.0 + c);
    }
    c = clamp(c, 0.0, 1.0);
    return srgb_byte(c.r, table_at) | (srgb_byte(c.g, table_at) << 8u) | (srgb_byte(c.b, table_at) << 16u) | (255u << 24u);
}

#endif
