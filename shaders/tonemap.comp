#version 460
// Linear HDR -> display-referred sRGB in an 8-bit UNORM image (tonemap.glsl), for the
// frames whose last HDR pass does not tonemap as it stores.
#include "types.glsl"
#include "tonemap.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D hdr;
layout(set = 0, binding = 1, rgba8) uniform writeonly image2D ldr;

layout(push_constant) uniform Push { TonemapPush pc; };

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= int(pc.width) || px.y >= int(pc.height)) {
        return;
    }
    imageStore(ldr, px, tonemap(imageLoad(hdr, px).rgb, pc));
}
