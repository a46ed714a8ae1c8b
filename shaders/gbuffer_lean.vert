#version 460
// Position, normal and material only: the lean G-buffer (see gbuffer_vert.glsl).
#define LEAN
#include "gbuffer_vert.glsl"
