#version 460
// Writes position, normal and material only: the lean G-buffer (see gbuffer_frag.glsl).
#define LEAN
#include "gbuffer_frag.glsl"
