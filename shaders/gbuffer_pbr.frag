#version 460
// Every G-buffer attachment and the optional pbr one (see gbuffer_frag.glsl).
#define PBR
#include "gbuffer_frag.glsl"
