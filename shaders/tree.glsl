// The light trees of the far field (tree.comp builds them, farfield.comp cuts them):
// per culled kind (point, spot, smooth spot), a complete binary tree over that kind's
// lights in the light buffer, which are in Morton order of their position. Node i
// (1 <= i < leaves, leaves = the light count rounded up to a power of two, at least
// 2) has children 2i and 2i + 1; an index i >= leaves is light first + i - leaves
// (none where that is past the kind's count).
//
// Each node holds what its estimate and its error bound need:
//   - for the bounds, over all of its lights: their bounding box, summed RGB
//     intensity, the smallest and largest of every attenuation and spot parameter,
//     their culling ranges, and a cone holding every spot axis;
//   - for the estimate, one light per child standing for it (the child's summary):
//     at the child's intensity-weighted mean position, with its summed intensity and
//     its intensity-weighted parameters, and the spread of its lights about that
//     position (per axis, their intensity-weighted mean squared offset), which the
//     estimate uses for the curvature of the falloff. A node whose children are lights
//     holds the lights themselves (spread zero), so its estimate is exact.
#ifndef LIGHTSUM_TREE_GLSL
#define LIGHTSUM_TREE_GLSL
#include "types.glsl"

struct TreeNode {
    vec3 lo;              // bounding box of the lights' positions
    float intensity_r;    // summed intensity
    vec3 hi;
    float intensity_g;
    vec4 att_min;         // the smallest a1, a2, a3, r_min: the brightest attenuation
    vec4 att_max;         // the largest: the dimmest
    float inv_range_min;  // windowed: the smallest and largest 1/range (0: none)
    float inv_range_max;
    float intensity_b;
    uint exact;           // 1 where the children are lights: the estimate is exact
    vec4 ranges;          // culling range: smallest, largest; zw unused
    vec4 axis;            // spots: an axis, and (w) the largest angle of any light's axis to it
    vec4 spot;            // spots: cos_cutoff smallest, largest; exponent or cos_inner smallest, largest
    Light left;           // the children's summaries
    Light right;
    vec3 spread_left;     // per axis: E[(x - summary)^2] over the child's lights, by intensity
    vec3 spread_right;
};

// Read as RGBA32UI texels (llvmpipe loads a texel for all lanes at once).
const uint NODE_TEXELS = 20u;
// Texels of a node before its two summaries.
const uint NODE_HEAD_TEXELS = 8u;

// Per culled kind: where its lights and nodes are.
struct TreeKind {
    uint first_light; // its first light in the light buffer
    uint count;       // its lights
    uint leaves;      // count rounded up to a power of two, at least 2 (0 when count is 0)
    uint node_base;   // node i of this kind is nodes[node_base + i]
};

struct TreeInfo {
    TreeKind kinds[3];
};

float weight(vec3 intensity) {
    return intensity.r + intensity.g + intensity.b;
}

// One light standing for two, a and b: at their intensity-weighted mean position
// (halfway where both are dark), with their summed intensity and weighted
// parameters; fa: a's share of the weight. tree.comp summarizes a node's children
// with it, and farfield.comp's block cuts a node's two summaries.
Light combine(Light a, Light b, out float fa) {
    float wa = weight(a.intensity);
    float wb = weight(b.intensity);
    fa = wa + wb > 0.0 ? wa / (wa + wb) : 0.5;
    float fb = 1.0 - fa;
    Light s;
    s.position = fa * a.position + fb * b.position;
    s.kind = a.kind;
    vec3 axis = fa * a.direction + fb * b.direction;
    s.direction = length(axis) > 1e-6 ? normalize(axis) : a.direction;
    s.r_min = fa * a.r_min + fb * b.r_min;
    s.intensity = a.intensity + b.intensity;
    s.spot_exponent = fa * a.spot_exponent + fb * b.spot_exponent;
    s.cos_cutoff = fa * a.cos_cutoff + fb * b.cos_cutoff;
    s.a1 = fa * a.a1 + fb * b.a1;
    s.a2 = fa * a.a2 + fb * b.a2;
    s.a3 = fa * a.a3 + fb * b.a3;
    s.cos_inner = fa * a.cos_inner + fb * b.cos_inner;
    s.inv_range = fa * a.inv_range + fb * b.inv_range;
    s.range = max(a.range, b.range);
    s._pad2 = 0.0;
    return s;
}

vec3 node_intensity(TreeNode t) {
    return vec3(t.intensity_r, t.intensity_g, t.intensity_b);
}

// A node from its texels: the head always, the culling ranges when `ranges` and the
// spot fields when `spot` (zero otherwise).
TreeNode decode_node(uvec4 w[NODE_TEXELS], bool ranges, bool spot) {
    TreeNode t;
    vec4 t0 = uintBitsToFloat(w[0]);
    vec4 t1 = uintBitsToFloat(w[1]);
    vec4 t4 = uintBitsToFloat(w[4]);
    t.lo = t0.xyz;
    t.intensity_r = t0.w;
    t.hi = t1.xyz;
    t.intensity_g = t1.w;
    t.att_min = uintBitsToFloat(w[2]);
    t.att_max = uintBitsToFloat(w[3]);
    t.inv_range_min = t4.x;
    t.inv_range_max = t4.y;
    t.intensity_b = t4.z;
    t.exact = w[4].w;
    t.ranges = ranges ? uintBitsToFloat(w[5]) : vec4(0.0);
    t.axis = spot ? uintBitsToFloat(w[6]) : vec4(0.0, 0.0, 1.0, 0.0);
    t.spot = spot ? uintBitsToFloat(w[7]) : vec4(0.0);
    t.left = decode_light(w[8], w[9], w[10], w[11], w[12]);
    t.right = decode_light(w[13], w[14], w[15], w[16], w[17]);
    t.spread_left = uintBitsToFloat(w[18].xyz);
    t.spread_right = uintBitsToFloat(w[19].xyz);
    return t;
}

// A node as its texels (decode_node's inverse; tree.comp writes them).
uvec4[NODE_TEXELS] encode_node(TreeNode t) {
    uvec4 w[NODE_TEXELS];
    w[0] = uvec4(floatBitsToUint(t.lo), floatBitsToUint(t.intensity_r));
    w[1] = uvec4(floatBitsToUint(t.hi), floatBitsToUint(t.intensity_g));
    w[2] = floatBitsToUint(t.att_min);
    w[3] = floatBitsToUint(t.att_max);
    w[4] = uvec4(floatBitsToUint(vec3(t.inv_range_min, t.inv_range_max, t.intensity_b)), t.exact);
    w[5] = floatBitsToUint(t.ranges);
    w[6] = floatBitsToUint(t.axis);
    w[7] = floatBitsToUint(t.spot);
    uvec4 l[LIGHT_TEXELS] = encode_light(t.left);
    uvec4 r[LIGHT_TEXELS] = encode_light(t.right);
    for (uint k = 0u; k < LIGHT_TEXELS; ++k) {
        w[NODE_HEAD_TEXELS + k] = l[k];
        w[NODE_HEAD_TEXELS + LIGHT_TEXELS + k] = r[k];
    }
    w[18] = uvec4(floatBitsToUint(t.spread_left), 0u);
    w[19] = uvec4(floatBitsToUint(t.spread_right), 0u);
    return w;
}

// Node i (every field; the texels a kind does not need are loaded but not read).
TreeNode fetch_node(utextureBuffer texels, uint i, bool ranges, bool spot) {
    int at = int(i * NODE_TEXELS);
    uvec4 w[NODE_TEXELS];
    for (uint k = 0u; k < NODE_TEXELS; ++k) {
        w[k] = texelFetch(texels, at + int(k));
    }
    return decode_node(w, ranges, spot);
}

// Node i's fields that its bound needs, the texels before its summaries (the
// summaries are left zero): what the far field's descent loads at every step.
TreeNode fetch_bounds(utextureBuffer texels, uint i, bool ranges, bool spot) {
    int at = int(i * NODE_TEXELS);
    uvec4 w[NODE_TEXELS];
    for (uint k = 0u; k < NODE_TEXELS; ++k) {
        w[k] = k < NODE_HEAD_TEXELS ? texelFetch(texels, at + int(k)) : uvec4(0u);
    }
    return decode_node(w, ranges, spot);
}

// Node i's two summaries into t (the rest of fetch_node after fetch_bounds).
void fetch_summaries(utextureBuffer texels, uint i, inout TreeNode t) {
    int at = int(i * NODE_TEXELS);
    uvec4 w[NODE_TEXELS];
    for (uint k = NODE_HEAD_TEXELS; k < NODE_TEXELS; ++k) {
        w[k] = texelFetch(texels, at + int(k));
    }
    t.left = decode_light(w[8], w[9], w[10], w[11], w[12]);
    t.right = decode_light(w[13], w[14], w[15], w[16], w[17]);
    t.spread_left = uintBitsToFloat(w[18].xyz);
    t.spread_right = uintBitsToFloat(w[19].xyz);
}

// Node i's (i > 1) own summary, one light standing for all of its lights, as its
// parent holds it (its left summary for an even i, its right for an odd one): the
// kind's nodes start at node_base.
Light fetch_summary(utextureBuffer texels, uint node_base, uint i) {
    int at = int((node_base + (i >> 1u)) * NODE_TEXELS + NODE_HEAD_TEXELS + (i & 1u) * LIGHT_TEXELS);
    return decode_light(texelFetch(texels, at), texelFetch(texels, at + 1), texelFetch(texels, at + 2), texelFetch(texels, at + 3), texelFetch(texels, at + 4));
}

// What a walk needs to decide whether to descend into node i before loading the rest:
// the box, whether the children are lights, and the culling ranges (smallest,
// largest; zero unless `ranges`).
struct NodeHead {
    vec3 lo;
    vec3 hi;
    bool exact;
    vec2 ranges;
};

// The head of a node already loaded (fetch_bounds or fetch_node).
NodeHead head_of(TreeNode t) {
    return NodeHead(t.lo, t.hi, t.exact != 0u, t.ranges.xy);
}

NodeHead fetch_head(utextureBuffer texels, uint i, bool ranges) {
    int at = int(i * NODE_TEXELS);
    NodeHead h;
    h.lo = uintBitsToFloat(texelFetch(texels, at).xyz);
    h.hi = uintBitsToFloat(texelFetch(texels, at + 1).xyz);
    h.exact = texelFetch(texels, at + 4).w != 0u;
    h.ranges = ranges ? uintBitsToFloat(texelFetch(texels, at + 5).xy) : vec2(0.0);
    return h;
}

#endif
