#version 460
// Linear HDR -> display-referred sRGB in 8-bit RGBA texels (tonemap.glsl), for the
// frames whose last HDR pass does not tonemap as it stores.
#include "types.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

// Pixel y * width + x of each; the 8-bit texel as RGBA8 in a uint.
layout(std430, set = 0, binding = 0) readonly buffer Hdr { vec4 hdr[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Ldr { uint ldr[]; };

// The material buffer, for its sRGB encode table at texel table_at (tonemap.glsl).
layout(set = 0, binding = 2) uniform utextureBuffer material_texels;

layout(push_constant) uniform Push {
    TonemapPush pc;
    uint table_at;
};
#include "tonemap.glsl"

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= int(pc.width) || px.y >= int(pc.height)) {
        return;
    }
    uint pixel = uint(px.y) * pc.width + uint(px.x);
    ldr[pixel] = tonemap(hdr[pixel].rgb, pc, table_at);
}
