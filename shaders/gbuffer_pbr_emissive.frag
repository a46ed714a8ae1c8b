#version 460
// Every G-buffer attachment and both optional ones, pbr and emissive (see
// gbuffer_frag.glsl).
#define PBR
#define EMISSIVE
#include "gbuffer_frag.glsl"
