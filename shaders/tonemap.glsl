// Linear HDR -> display-referred sRGB (encoded here: the 8-bit output is a storage
// buffer of RGBA8 texels), for tonemap.comp and for the last pass of a frame that
// writes the HDR output (shade.comp, farfield.comp), which tonemaps as it stores when
// asked: one pass and one read of the HDR output fewer.
#ifndef LIGHTSUM_TONEMAP_GLSL
#define LIGHTSUM_TONEMAP_GLSL
#include "types.glsl"

vec3 srgb_encode(vec3 c) {
    vec3 lo = 12.92 * c;
    vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, lessThanEqual(c, vec3(0.0031308)));
}

// The 8-bit image's texel of linear `c` (t.mode: TONEMAP_CLAMP or TONEMAP_REINHARD).
vec4 tonemap(vec3 c, TonemapPush t) {
    c = max(c * t.exposure, vec3(0.0));
    if (t.mode == TONEMAP_REINHARD) {
        c = c / (1.0 + c);
    }
    return vec4(srgb_encode(clamp(c, 0.0, 1.0)), 1.0);
}

#endif
