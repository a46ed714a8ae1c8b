#version 460
// Writes every G-buffer attachment (see gbuffer_frag.glsl).
#include "gbuffer_frag.glsl"
