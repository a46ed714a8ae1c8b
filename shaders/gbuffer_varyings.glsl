// The G-buffer pass's interface from the vertex to the fragment shader, included by
// both with VARYING defined as `out` (vertex) or `in` (fragment), so that the two
// stages cannot drift apart. With LEAN defined: position, normal and material only.
layout(location = 0) VARYING vec3 world_position;
layout(location = 1) VARYING vec3 world_normal;
layout(location = 2) flat VARYING uint material;
#ifndef LEAN
layout(location = 3) VARYING vec4 world_tangent;
layout(location = 4) VARYING vec2 uv;
layout(location = 5) VARYING vec4 color;
layout(location = 6) VARYING vec2 uv1;
#endif
