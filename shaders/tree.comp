#version 460
// Builds one level of the light trees (tree.glsl): node i of a kind merges its
// children 2i and 2i + 1, nodes or lights. The host dispatches the levels from the
// deepest up to the root, so the whole build costs O(lights).
#include "types.glsl"
#include "tree.glsl"
#include "cull.glsl"
#include "brdf.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0) uniform utextureBuffer light_texels; // fetch_light
layout(std430, set = 0, binding = 1) buffer Nodes { TreeNode nodes[]; };
layout(std430, set = 0, binding = 2) readonly buffer Tree { TreeInfo tree; };

// The level built: its nodes are [2^level, 2^(level + 1)).
layout(push_constant) uniform Push { uint level; } pc;

TreeNode empty_node() {
    TreeNode t;
    t.lo = vec3(FLOAT_MAX);
    t.intensity_r = 0.0;
    t.hi = vec3(-FLOAT_MAX);
    t.intensity_g = 0.0;
    t.mean_position = vec3(0.0);
    t.intensity_b = 0.0;
    t.att = vec4(0.0);
    t.att_min = vec4(0.0);
    t.att_max = vec4(0.0);
    t.window = vec4(0.0, 0.0, 0.0, uintBitsToFloat(0u));
    t.ranges = vec4(0.0);
    t.left_position = vec3(0.0);
    t.left_r = 0.0;
    t.left_gb_right_rg = vec4(0.0);
    t.right_position = vec3(0.0);
    t.right_b = 0.0;
    t.axis = vec4(0.0, 0.0, 1.0, 0.0);
    t.cutoff = vec4(0.0);
    t.shape = vec4(0.0);
    return t;
}

// Light j of kind k (of its kind's lights) as a node of one light.
TreeNode leaf(uint k, TreeKind t, uint j) {
    if (j >= t.count) {
        return empty_node();
    }
    Light l = fetch_light(light_texels, t.first_light + j);
    TreeNode n;
    n.lo = l.position;
    n.hi = l.position;
    n.mean_position = l.position;
    n.intensity_r = l.intensity.r;
    n.intensity_g = l.intensity.g;
    n.intensity_b = l.intensity.b;
    n.att = vec4(l.a1, l.a2, l.a3, l.r_min);
    n.att_min = n.att;
    n.att_max = n.att;
    n.window = vec4(vec3(l.inv_range), uintBitsToFloat(1u));
    n.ranges = vec4(l.range, l.range, 0.0, 0.0);
    // A light has no children; its own position and intensity stand in.
    n.left_position = l.position;
    n.left_r = l.intensity.r;
    n.left_gb_right_rg = vec4(l.intensity.gb, 0.0, 0.0);
    n.right_position = l.position;
    n.right_b = 0.0;
    n.axis = vec4(l.direction, 0.0);
    n.cutoff = vec4(vec3(l.cos_cutoff), 0.0);
    n.shape = vec4(vec3(k == 1u ? l.spot_exponent : l.cos_inner), 0.0);
    return n;
}

// Member by member: a whole-struct copy between the buffer's layout and a local
// struct is not valid SPIR-V before 1.4.
TreeNode load_node(uint i) {
    TreeNode t;
    t.lo = nodes[i].lo;
    t.intensity_r = nodes[i].intensity_r;
    t.hi = nodes[i].hi;
    t.intensity_g = nodes[i].intensity_g;
    t.mean_position = nodes[i].mean_position;
    t.intensity_b = nodes[i].intensity_b;
    t.att = nodes[i].att;
    t.att_min = nodes[i].att_min;
    t.att_max = nodes[i].att_max;
    t.window = nodes[i].window;
    t.ranges = nodes[i].ranges;
    t.left_position = nodes[i].left_position;
    t.left_r = nodes[i].left_r;
    t.left_gb_right_rg = nodes[i].left_gb_right_rg;
    t.right_position = nodes[i].right_position;
    t.right_b = nodes[i].right_b;
    t.axis = nodes[i].axis;
    t.cutoff = nodes[i].cutoff;
    t.shape = nodes[i].shape;
    return t;
}

void store_node(uint i, TreeNode t) {
    nodes[i].lo = t.lo;
    nodes[i].intensity_r = t.intensity_r;
    nodes[i].hi = t.hi;
    nodes[i].intensity_g = t.intensity_g;
    nodes[i].mean_position = t.mean_position;
    nodes[i].intensity_b = t.intensity_b;
    nodes[i].att = t.att;
    nodes[i].att_min = t.att_min;
    nodes[i].att_max = t.att_max;
    nodes[i].window = t.window;
    nodes[i].ranges = t.ranges;
    nodes[i].left_position = t.left_position;
    nodes[i].left_r = t.left_r;
    nodes[i].left_gb_right_rg = t.left_gb_right_rg;
    nodes[i].right_position = t.right_position;
    nodes[i].right_b = t.right_b;
    nodes[i].axis = t.axis;
    nodes[i].cutoff = t.cutoff;
    nodes[i].shape = t.shape;
}

TreeNode child(uint k, TreeKind t, uint c) {
    return c >= t.leaves ? leaf(k, t, c - t.leaves) : load_node(t.node_base + c);
}

float angle_between(vec3 a, vec3 b) {
    return acos(clamp(dot(a, b), -1.0, 1.0));
}

// Weighted x, smallest y, largest z of two nodes' (x, y, z) statistics.
vec4 merge_stat(vec4 a, vec4 b, float fa, float fb) {
    return vec4(fa * a.x + fb * b.x, min(a.y, b.y), max(a.z, b.z), 0.0);
}

TreeNode merge(TreeNode a, TreeNode b) {
    uint ca = node_count(a);
    uint cb = node_count(b);
    if (ca == 0u) {
        return b;
    }
    if (cb == 0u) {
        return a;
    }
    float wa = node_weight(node_intensity(a));
    float wb = node_weight(node_intensity(b));
    if (!(wa + wb > 0.0)) {
        // Dark lights: weigh by count.
        wa = float(ca);
        wb = float(cb);
    }
    float fa = wa / (wa + wb);
    float fb = 1.0 - fa;
    TreeNode n;
    n.lo = min(a.lo, b.lo);
    n.hi = max(a.hi, b.hi);
    vec3 intensity = node_intensity(a) + node_intensity(b);
    n.intensity_r = intensity.r;
    n.intensity_g = intensity.g;
    n.intensity_b = intensity.b;
    // A convex combination, kept inside the box against rounding.
    n.mean_position = clamp(fa * a.mean_position + fb * b.mean_position, n.lo, n.hi);
    n.att = fa * a.att + fb * b.att;
    n.att_min = min(a.att_min, b.att_min);
    n.att_max = max(a.att_max, b.att_max);
    n.window = vec4(fa * a.window.x + fb * b.window.x, min(a.window.y, b.window.y),
                    max(a.window.z, b.window.z), uintBitsToFloat(ca + cb));
    n.ranges = vec4(min(a.ranges.x, b.ranges.x), max(a.ranges.y, b.ranges.y), 0.0, 0.0);
    vec3 ia = node_intensity(a);
    vec3 ib = node_intensity(b);
    n.left_position = a.mean_position;
    n.left_r = ia.r;
    n.left_gb_right_rg = vec4(ia.gb, ib.rg);
    n.right_position = b.mean_position;
    n.right_b = ib.b;
    vec3 mean = fa * a.axis.xyz + fb * b.axis.xyz;
    float len = length(mean);
    vec3 axis = len > 1e-6 ? mean / len : a.axis.xyz;
    // Every light's axis lies within the spread of its child's axis, which lies within
    // the angle between the two axes; a margin covers the rounding of acos.
    float spread = max(angle_between(axis, a.axis.xyz) + a.axis.w,
                       angle_between(axis, b.axis.xyz) + b.axis.w) + 1e-5;
    n.axis = vec4(axis, min(spread, PI));
    n.cutoff = merge_stat(a.cutoff, b.cutoff, fa, fb);
    n.shape = merge_stat(a.shape, b.shape, fa, fb);
    return n;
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
    store_node(t.node_base + i, merge(child(k, t, 2u * i), child(k, t, 2u * i + 1u)));
}
