#version 460
// Builds one level of the light trees (tree.glsl): node i of a kind merges its
// children 2i and 2i + 1, lights on the deepest level, nodes above it. The host
// dispatches the levels from the deepest up to the root, so the whole build costs
// O(lights).
#include "types.glsl"
#include "tree.glsl"
#include "cull.glsl"
#include "brdf.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0) uniform utextureBuffer light_texels; // fetch_light
// The nodes as RGBA32UI texels (tree.glsl's layout): a storage texel buffer binds
// more than a storage buffer may (1.5M lights need ~500 MB of nodes).
layout(set = 0, binding = 1, rgba32ui) uniform uimageBuffer nodes;
layout(std430, set = 0, binding = 2) readonly buffer Tree { TreeInfo tree; };

// The level built: its nodes are [2^level, 2^(level + 1)).
layout(push_constant) uniform Push { uint level; } pc;

// What the build knows of a child: the bounds over its lights, and its summary.
struct Child {
    TreeNode bounds; // every field but left, right and their spreads
    Light summary;
    vec3 spread;     // of its lights about the summary's position
    bool empty;
};

Light dark_light() {
    // position, range, intensity, inv_range, a1..a3, r_min, direction, kind, spot_exponent,
    // cos_cutoff, cos_inner, pad.
    return Light(vec3(0.0), 0.0, vec3(0.0), 0.0, 1.0, 0.0, 0.0, 0.0, vec3(0.0, 0.0, 1.0), 0u, 0.0, 0.0, 0.0, 0.0);
}

// Light j of the kind (of its lights) as a child: its own bounds and itself.
Child light_child(uint k, TreeKind t, uint j) {
    Child c;
    c.empty = j >= t.count;
    Light l = c.empty ? dark_light() : fetch_light(light_texels, t.first_light + j);
    c.summary = l;
    c.spread = vec3(0.0);
    TreeNode n;
    n.lo = l.position;
    n.hi = l.position;
    n.intensity_r = l.intensity.r;
    n.intensity_g = l.intensity.g;
    n.intensity_b = l.intensity.b;
    n.att_min = vec4(l.a1, l.a2, l.a3, l.r_min);
    n.att_max = n.att_min;
    n.inv_range_min = l.inv_range;
    n.inv_range_max = l.inv_range;
    n.exact = 1u;
    n.ranges = vec4(l.range, l.range, 0.0, 0.0);
    n.axis = vec4(l.direction, 0.0);
    float shape = k == 1u ? l.spot_exponent : l.cos_inner;
    n.spot = vec4(l.cos_cutoff, l.cos_cutoff, shape, shape);
    n.left = l;
    n.right = l;
    n.spread_left = vec3(0.0);
    n.spread_right = vec3(0.0);
    c.bounds = n;
    return c;
}

// One light standing for two, a and b, whose lights spread about them by sa and sb
// (tree.glsl's combine); `spread` is the spread of all their lights about its
// position, each part's own plus its squared offset from it (the parallel-axis rule).
Light summarize(Light a, vec3 sa, Light b, vec3 sb, out vec3 spread) {
    float fa;
    Light s = combine(a, b, fa);
    float fb = 1.0 - fa;
    vec3 da = a.position - s.position;
    vec3 db = b.position - s.position;
    spread = fa * (sa + da * da) + fb * (sb + db * db);
    return s;
}

// Node i of the level below as a child: its bounds, and the summary of its two.
Child node_child(uint i) {
    int at = int(i * NODE_TEXELS);
    uvec4 w[NODE_TEXELS];
    for (uint k = 0u; k < NODE_TEXELS; ++k) {
        w[k] = imageLoad(nodes, at + int(k));
    }
    TreeNode n = decode_node(w, true, true);
    Light a = n.left;
    Light b = n.right;
    Child c;
    c.bounds = n;
    // A node's lights: its summed intensity is zero only where all are dark or absent.
    c.empty = n.lo.x > n.hi.x;
    c.summary = summarize(a, n.spread_left, b, n.spread_right, c.spread);
    return c;
}

Child child(uint k, TreeKind t, uint c) {
    return c >= t.leaves ? light_child(k, t, c - t.leaves) : node_child(t.node_base + c);
}

float angle_between(vec3 a, vec3 b) {
    return acos(clamp(dot(a, b), -1.0, 1.0));
}

TreeNode empty_node() {
    TreeNode t;
    t.lo = vec3(FLOAT_MAX);
    t.intensity_r = 0.0;
    t.hi = vec3(-FLOAT_MAX);
    t.intensity_g = 0.0;
    t.att_min = vec4(0.0);
    t.att_max = vec4(0.0);
    t.inv_range_min = 0.0;
    t.inv_range_max = 0.0;
    t.intensity_b = 0.0;
    t.exact = 1u;
    t.ranges = vec4(0.0);
    t.axis = vec4(0.0, 0.0, 1.0, 0.0);
    t.spot = vec4(0.0);
    t.left = dark_light();
    t.right = dark_light();
    t.spread_left = vec3(0.0);
    t.spread_right = vec3(0.0);
    return t;
}

// The bounds over both children's lights.
TreeNode merge(Child a, Child b, bool exact) {
    if (a.empty && b.empty) {
        return empty_node();
    }
    TreeNode x = a.empty ? b.bounds : a.bounds;
    TreeNode y = b.empty ? a.bounds : b.bounds;
    TreeNode n;
    n.lo = min(x.lo, y.lo);
    n.hi = max(x.hi, y.hi);
    vec3 intensity = (a.empty ? vec3(0.0) : node_intensity(a.bounds)) + (b.empty ? vec3(0.0) : node_intensity(b.bounds));
    n.intensity_r = intensity.r;
    n.intensity_g = intensity.g;
    n.intensity_b = intensity.b;
    n.att_min = min(x.att_min, y.att_min);
    n.att_max = max(x.att_max, y.att_max);
    n.inv_range_min = min(x.inv_range_min, y.inv_range_min);
    n.inv_range_max = max(x.inv_range_max, y.inv_range_max);
    n.exact = exact ? 1u : 0u;
    n.ranges = vec4(min(x.ranges.x, y.ranges.x), max(x.ranges.y, y.ranges.y), 0.0, 0.0);
    // A cone holding both children's cones: about their mean axis (where they are not
    // opposite), wide enough for each; a margin covers the rounding of acos.
    vec3 mean = x.axis.xyz + y.axis.xyz;
    vec3 axis = length(mean) > 1e-6 ? normalize(mean) : x.axis.xyz;
    float spread = max(angle_between(axis, x.axis.xyz) + x.axis.w, angle_between(axis, y.axis.xyz) + y.axis.w) + 1e-5;
    n.axis = vec4(axis, min(spread, PI));
    n.spot = vec4(min(x.spot.x, y.spot.x), max(x.spot.y, y.spot.y), min(x.spot.z, y.spot.z), max(x.spot.w, y.spot.w));
    n.left = a.summary;
    n.right = b.summary;
    n.spread_left = a.empty ? vec3(0.0) : a.spread;
    n.spread_right = b.empty ? vec3(0.0) : b.spread;
    return n;
}

void store_node(uint i, TreeNode t) {
    uvec4 w[NODE_TEXELS] = encode_node(t);
    int at = int(i * NODE_TEXELS);
    for (uint k = 0u; k < NODE_TEXELS; ++k) {
        imageStore(nodes, at + int(k), w[k]);
    }
}

void main() {
    uint k = gl_WorkGroupID.y;
    TreeKind t = tree.kinds[k];
    uint first = 1u << pc.level;
    uint i = first + gl_GlobalInvocationID.x;
    // The level exists where 2^(level + 1) <= leaves.
    if (i >= min(2u * first, t.leaves)) {
        return;
    }
    // Children that are lights are summarised by themselves: the estimate is exact.
    bool exact = 2u * i >= t.leaves;
    store_node(t.node_base + i, merge(child(k, t, 2u * i), child(k, t, 2u * i + 1u), exact));
}
