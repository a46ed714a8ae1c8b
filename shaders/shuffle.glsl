// Passing a light round a subgroup (shade.comp's shared loops, farfield.comp's
// block cuts). The including shader enables GL_KHR_shader_subgroup_shuffle.
#ifndef LIGHTSUM_SHUFFLE_GLSL
#define LIGHTSUM_SHUFFLE_GLSL
#include "types.glsl"

// Invocation `lane`'s light, in every invocation of the subgroup.
Light shuffle_light(Light l, uint lane) {
    Light r;
    r.position = subgroupShuffle(l.position, lane);
    r.kind = subgroupShuffle(l.kind, lane);
    r.direction = subgroupShuffle(l.direction, lane);
    r.r_min = subgroupShuffle(l.r_min, lane);
    r.intensity = subgroupShuffle(l.intensity, lane);
    r.spot_exponent = subgroupShuffle(l.spot_exponent, lane);
    r.cos_cutoff = subgroupShuffle(l.cos_cutoff, lane);
    r.a1 = subgroupShuffle(l.a1, lane);
    r.a2 = subgroupShuffle(l.a2, lane);
    r.a3 = subgroupShuffle(l.a3, lane);
    r.cos_inner = subgroupShuffle(l.cos_inner, lane);
    r.inv_range = subgroupShuffle(l.inv_range, lane);
    r.range = subgroupShuffle(l.range, lane);
    r._pad2 = 0.0;
    return r;
}

#endif
