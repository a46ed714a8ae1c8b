// Passing a light round a subgroup (shade.comp's shared loops, farfield.comp's
// block cuts). The including shader enables GL_KHR_shader_subgroup_shuffle.
#ifndef LIGHTSUM_SHUFFLE_GLSL
#define LIGHTSUM_SHUFFLE_GLSL
#include "types.glsl"

// Invocation `lane`'s light, in every invocation of the subgroup: its texels
// (types.glsl's encode_light) passed round and decoded.
Light shuffle_light(Light l, uint lane) {
    uvec4 w[LIGHT_TEXELS] = encode_light(l);
    return decode_light(subgroupShuffle(w[0], lane), subgroupShuffle(w[1], lane), subgroupShuffle(w[2], lane),
                        subgroupShuffle(w[3], lane), subgroupShuffle(w[4], lane));
}

#endif
