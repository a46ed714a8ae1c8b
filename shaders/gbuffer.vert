#version 460
// Passes on every attribute (see gbuffer_vert.glsl).
#include "gbuffer_vert.glsl"
