// The light tree of the far field (tree.comp builds it, farfield.comp cuts it): per
// culled kind (point, spot, smooth spot), a complete binary tree over that kind's
// lights in the light buffer, which are in Morton order of their position. Node i
// (1 <= i < leaves, leaves = the light count rounded up to a power of two) has
// children 2i and 2i + 1; an index i >= leaves is light first + i - leaves (none
// where that is past the kind's count). Each node holds what a cluster's estimate
// and its error bound need over all of its lights: their bounding box, summed RGB
// intensity, intensity-weighted mean_position and parameters (the estimate shades one
// light with those), and the smallest and largest of every parameter (the bounds).
#ifndef LIGHTSUM_TREE_GLSL
#define LIGHTSUM_TREE_GLSL
#include "types.glsl"

struct TreeNode {
    vec3 lo;          // bounding box of the lights' positions
    float intensity_r;
    vec3 hi;
    float intensity_g;
    vec3 mean_position;    // intensity-weighted mean position
    float intensity_b;
    vec4 att;         // intensity-weighted a1, a2, a3, r_min (see Light)
    vec4 att_min;     // the smallest of each: the brightest attenuation
    vec4 att_max;     // the largest of each: the dimmest
    vec4 window;      // inv_range: weighted, smallest, largest; w: the light count (bits)
    vec4 ranges;      // culling range: smallest, largest; zw unused
    // The children's weighted positions and intensities (the estimate shades both).
    vec3 left_position;
    float left_r;
    vec4 left_gb_right_rg; // left intensity g, b; right intensity r, g
    vec3 right_position;
    float right_b;
    vec4 axis;        // spots: weighted axis (unit); w: the largest angle of any axis to it
    vec4 cutoff;      // spots: cos_cutoff weighted, smallest, largest; w unused
    vec4 shape;       // spot_exponent (spot) or cos_inner (smooth spot): weighted, smallest, largest
};

// Read as RGBA32UI texels (llvmpipe loads a texel for all lanes at once).
const uint NODE_TEXELS = 14u;

// Per culled kind: where its lights and nodes are.
struct TreeKind {
    uint first_light; // its first light in the light buffer
    uint count;       // its lights
    uint leaves;      // count rounded up to a power of two (0 when count is 0)
    uint node_base;   // node i of this kind is nodes[node_base + i]
};

struct TreeInfo {
    TreeKind kinds[3];
};

float node_weight(vec3 intensity) {
    return intensity.r + intensity.g + intensity.b;
}

uint node_count(TreeNode t) {
    return floatBitsToUint(t.window.w);
}

vec3 node_intensity(TreeNode t) {
    return vec3(t.intensity_r, t.intensity_g, t.intensity_b);
}

// A node from its texels.
TreeNode decode_node(uvec4 w[NODE_TEXELS], bool ranges, bool children, bool spot) {
    TreeNode t;
    vec4 t0 = uintBitsToFloat(w[0]);
    vec4 t1 = uintBitsToFloat(w[1]);
    vec4 t2 = uintBitsToFloat(w[2]);
    t.lo = t0.xyz;
    t.intensity_r = t0.w;
    t.hi = t1.xyz;
    t.intensity_g = t1.w;
    t.mean_position = t2.xyz;
    t.intensity_b = t2.w;
    t.att = uintBitsToFloat(w[3]);
    t.att_min = uintBitsToFloat(w[4]);
    t.att_max = uintBitsToFloat(w[5]);
    t.window = uintBitsToFloat(w[6]);
    t.ranges = ranges ? uintBitsToFloat(w[7]) : vec4(0.0);
    vec4 l = children ? uintBitsToFloat(w[8]) : vec4(0.0);
    vec4 r = children ? uintBitsToFloat(w[10]) : vec4(0.0);
    t.left_position = l.xyz;
    t.left_r = l.w;
    t.left_gb_right_rg = children ? uintBitsToFloat(w[9]) : vec4(0.0);
    t.right_position = r.xyz;
    t.right_b = r.w;
    t.axis = spot ? uintBitsToFloat(w[11]) : vec4(0.0, 0.0, 1.0, 0.0);
    t.cutoff = spot ? uintBitsToFloat(w[12]) : vec4(0.0);
    t.shape = spot ? uintBitsToFloat(w[13]) : vec4(0.0);
    return t;
}

// Node i, with the culling ranges when `ranges`, the children when `children` and
// the spot fields when `spot` (callers pass constants; the texels not needed are not
// loaded).
TreeNode fetch_node(utextureBuffer texels, uint i, bool ranges, bool children, bool spot) {
    int at = int(i * NODE_TEXELS);
    uvec4 w[NODE_TEXELS];
    for (int k = 0; k < int(NODE_TEXELS); ++k) {
        bool needed = k < 7 || (k == 7 && ranges) || (k >= 8 && k <= 10 && children) || (k >= 11 && spot);
        w[k] = needed ? texelFetch(texels, at + k) : uvec4(0u);
    }
    return decode_node(w, ranges, children, spot);
}

#ifdef LIGHTSUM_SUBGROUP_SHUFFLE
// Node i, loaded by the whole subgroup together (every invocation must be active and
// ask for the same i): invocation k loads texels k and k + 8, and the subgroup passes
// them round. llvmpipe gathers a texel for all eight lanes of a batch whatever the
// index, so a node costs two gathers instead of fourteen.
TreeNode fetch_node_shared(utextureBuffer texels, uint i, bool ranges, bool children, bool spot) {
    if (gl_SubgroupSize < 8u) {
        return fetch_node(texels, i, ranges, children, spot);
    }
    int at = int(i * NODE_TEXELS);
    uint lane = gl_SubgroupInvocationID;
    uvec4 a = texelFetch(texels, at + int(min(lane, NODE_TEXELS - 1u)));
    uvec4 b = texelFetch(texels, at + int(min(lane + 8u, NODE_TEXELS - 1u)));
    uvec4 w[NODE_TEXELS];
    for (uint k = 0u; k < 8u; ++k) {
        w[k] = subgroupShuffle(a, k);
    }
    for (uint k = 8u; k < NODE_TEXELS; ++k) {
        w[k] = subgroupShuffle(b, k - 8u);
    }
    return decode_node(w, ranges, children, spot);
}
#endif

vec3 left_intensity(TreeNode t) {
    return vec3(t.left_r, t.left_gb_right_rg.xy);
}

vec3 right_intensity(TreeNode t) {
    return vec3(t.left_gb_right_rg.zw, t.right_b);
}

#endif
