#version 460
// Linear HDR -> display-referred sRGB in an 8-bit UNORM image (encoded here, since
// storage images cannot be sRGB).
#include "types.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D hdr;
layout(set = 0, binding = 1, rgba8) uniform writeonly image2D ldr;

layout(push_constant) uniform Push { TonemapPush pc; };

vec3 srgb_encode(vec3 c) {
    vec3 lo = 12.92 * c;
    vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, lessThanEqual(c, vec3(0.0031308)));
}

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= int(pc.width) || px.y >= int(pc.height)) {
        return;
    }
    vec3 c = max(imageLoad(hdr, px).rgb * pc.exposure, vec3(0.0));
    if (pc.mode == TONEMAP_REINHARD) {
        c = c / (1.0 + c);
    }
    imageStore(ldr, px, vec4(srgb_encode(clamp(c, 0.0, 1.0)), 1.0));
}
