#version 460
// Every G-buffer attachment and the optional emissive one (see gbuffer_frag.glsl).
#define EMISSIVE
#include "gbuffer_frag.glsl"
