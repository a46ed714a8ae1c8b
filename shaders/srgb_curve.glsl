// sRGB's encode curve (IEC 61966-2-1), linear -> code value in [0, 1], for the
// G-buffer pass, which stores albedo and emission as sRGB bytes in UNORM attachments
// (the shade passes decode them exactly: srgb_table.glsl). The 8-bit image's encode
// is tonemap.glsl's table instead.
#ifndef LIGHTSUM_SRGB_CURVE_GLSL
#define LIGHTSUM_SRGB_CURVE_GLSL

vec3 srgb_encode(vec3 c) {
    vec3 lo = 12.92 * c;
    vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, lessThanEqual(c, vec3(0.0031308)));
}

#endif
