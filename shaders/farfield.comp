#version 460
// The far field: each pixel sums a cut of the light trees (tree.glsl), estimating
// every node of the cut by one light per child and adding the node's certified
// error bound (farfield.glsl) to the pixel's bound image. Nodes whose children are
// lights add those two lights exactly.
//
// Two passes walk the trees depth-first from the root without a stack (node i's
// children are 2i and 2i + 1). The first estimates the pixel's value T (what the
// shade pass summed exactly, plus a Barnes-Hut cut of the trees); the second is the
// certified cut: a node is refined while its bound exceeds E T (Walter et al.'s
// criterion, against that estimate of the total). A subgroup walks one cut for all
// its invocations, refining a node where any of them asks (llvmpipe loads a node once
// for all lanes and runs one path); after `cap` loop iterations (the host shares
// llvmpipe's loop budget among the walks: FarfieldVariant::cut_cap) it refines no more, and
// the pixels that still asked are counted as capped (a negative node count in the
// bound image).
//
// NEAR_FIELD (tiled, clustered): lights whose range reaches the pixel came from the
// cell lists, so the cut sums only the others: a node wholly out of its lights'
// ranges is far, one wholly within them near (skipped), and one in between is always
// refined. BOUND_ONLY (a culled mode that drops its far lights): the cut adds
// nothing and bounds what is dropped.
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_EXT_samplerless_texture_functions : require
#extension GL_KHR_shader_subgroup_vote : require
#include "types.glsl"
#include "lighting.glsl"
#include "cull.glsl"
#include "tree.glsl"
#include "farfield.glsl"
#include "tonemap.glsl"

layout(local_size_x = BLOCK_SIZE, local_size_y = BLOCK_SIZE, local_size_z = 1) in;

// Bit m of USED_MODELS: model m is in use; bit k of TREE_KINDS: culled kind k (point,
// spot, smooth spot) has lights. constant_id 4 is lighting.glsl's EARLY_OUT; LEAN and PBR
// as in shade.comp (the far field adds no emission: surface.glsl without
// SURFACE_EMISSIVE).
layout(constant_id = 0) const uint USED_MODELS = 0x7fu;
layout(constant_id = 1) const uint TREE_KINDS = 0x7u;
layout(constant_id = 2) const bool NEAR_FIELD = false;
layout(constant_id = 3) const bool BOUND_ONLY = false;
layout(constant_id = 5) const bool LEAN = false;
layout(constant_id = 6) const bool PBR = false;
#define HAS(mask, bit) ((((mask) >> (bit)) & 1u) != 0u)

// Bindings 0-4 of set 0: the G-buffer, declared by surface.glsl.
layout(std430, set = 0, binding = 5) buffer Hdr { vec4 hdr[]; }; // pixel y * width + x
layout(set = 0, binding = 6, rgba32f) uniform writeonly image2D bound;
layout(set = 0, binding = 7) uniform utextureBuffer material_texels; // fetch_material
layout(set = 0, binding = 8) uniform utextureBuffer node_texels;     // fetch_node
layout(std430, set = 0, binding = 9) readonly buffer Tree { TreeInfo tree; };
layout(std430, set = 0, binding = 10) writeonly buffer Ldr { uint ldr[]; }; // pc.tonemap; RGBA8

layout(push_constant) uniform Push { FarfieldPush pc; };

#include "surface.glsl"

// The estimate of a pixel's value that the criterion compares bounds with: a
// Barnes-Hut pass over the same trees, which opens a node while its box's diagonal
// exceeds OPENING times its distance, and stops after ESTIMATE_CAP nodes (the host's
// passes::farfield::ESTIMATE_CAP, which it counts in the walks' loop budget).
const float OPENING = 3.0;
layout(constant_id = 7) const uint ESTIMATE_CAP = 256u;
// The share of E·T that a node across the surface's horizon may take.
const float HORIZON = 0.1;
// A child whose spread (per axis) is below this share of its squared distance is
// shaded at its mean (its four points put there): the unscented transform would
// change it by ~1e-4.
const float SPREAD_NEGLIGIBLE = 1e-4;

const uint FAR = 0u;
const uint NEAR = 1u;
const uint MIXED = 2u;

// What a pixel's cuts add up to.
struct Cut {
    vec3 sum;
    vec3 bound;
    vec3 estimate; // the pixel's value as the estimate pass has it
    uint nodes;
    bool capped;
};

// Whether node t is far (all of its lights beyond their range of p), near (all
// within) or mixed: with a margin, so that far and near agree with within_range for
// every light.
uint classify(NodeHead h, Range d) {
    if (!NEAR_FIELD) {
        return FAR;
    }
    if (d.hi * (1.0 + 1e-5) < h.ranges.x) {
        return NEAR;
    }
    return d.lo > h.ranges.y * (1.0 + 1e-5) ? FAR : MIXED;
}

// A child's summary shaded. Shaded at its mean position alone, a cluster of lights is
// underestimated wherever the falloff is convex (Jensen's inequality: on the far-field
// scene by ~1 % on almost every pixel). Where the lights' spread about the mean is not
// small against the distance, the summary is shaded as a sigma-point set of their
// positions instead (the unscented transform, Julier and Uhlmann): four points at the
// mean + σ ⊙ (±1, ±1, ±1) with an even number of minus signs (a regular
// tetrahedron's corners), a quarter of the intensity each, which have the spread's
// mean and per-axis variance and no covariance between the axes; clamped to the
// node's box, so that no point comes nearer to the pixel than a light can. Measured
// on the far-field scene (examples/scenes/far_field.toml) at 960×540 against naive,
// relative error mean / p99 / max: 0.38 %, 0.83 %, 2.81 % with the six points
// mean ± √3 σ per axis that this set replaced, 0.20 %, 0.52 %, 1.98 % with the four,
// and the far field 15 % faster (llvmpipe runs every light term in the code for every
// node, whichever branch is taken); 1.18 %, 1.83 %, 5.77 % at the mean alone (320×180).
// The estimate pass, which only sets the criterion's scale, shades the mean alone.
// (The estimate is not the certificate: the bound covers any estimate.)
vec3 child_term(Light l, vec3 spread, vec3 lo, vec3 hi, uint kind, uint model, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    vec3 d = l.position - p;
    // Four points at the mean where the spread is negligible, rather than a branch
    // to one light term: llvmpipe would run both.
    vec3 r = max3(spread) > SPREAD_NEGLIGIBLE * dot(d, d) ? sqrt(spread) : vec3(0.0);
    Light s = l;
    s.intensity = l.intensity / 4.0;
    vec3 sum = vec3(0.0);
    s.position = clamp(l.position + r, lo, hi);
    sum += light_term(s, kind, model, m, p, n, x, y, v);
    s.position = clamp(l.position + vec3(r.x, -r.y, -r.z), lo, hi);
    sum += light_term(s, kind, model, m, p, n, x, y, v);
    s.position = clamp(l.position + vec3(-r.x, r.y, -r.z), lo, hi);
    sum += light_term(s, kind, model, m, p, n, x, y, v);
    s.position = clamp(l.position + vec3(-r.x, -r.y, r.z), lo, hi);
    sum += light_term(s, kind, model, m, p, n, x, y, v);
    return sum;
}

// a + b, the terms of node t's left and right summaries, where the children are
// lights without those within range of p (NEAR_FIELD: the lists hold them).
vec3 far_children(TreeNode t, vec3 a, vec3 b, vec3 p) {
    if (NEAR_FIELD && t.exact != 0u) {
        a = within_range(t.left, p) ? vec3(0.0) : a;
        b = within_range(t.right, p) ? vec3(0.0) : b;
    }
    return a + b;
}

// The node's estimate: its children's summaries shaded. Where the children are
// lights this is exact.
vec3 estimate(TreeNode t, uint kind, uint model, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    vec3 a = child_term(t.left, t.spread_left, t.lo, t.hi, kind, model, m, p, n, x, y, v);
    vec3 b = child_term(t.right, t.spread_right, t.lo, t.hi, kind, model, m, p, n, x, y, v);
    return far_children(t, a, b, p);
}

// The node's estimate with each child's summary at its mean alone: the estimate
// pass's. A function of its own rather than estimate() with no spread, whose
// sigma-point code llvmpipe would run at every node whichever branch is taken.
vec3 mean_estimate(TreeNode t, uint kind, uint model, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    vec3 a = light_term(t.left, kind, model, m, p, n, x, y, v);
    vec3 b = light_term(t.right, kind, model, m, p, n, x, y, v);
    return far_children(t, a, b, p);
}

// The next subtree after i in depth-first order: up past every right child, then to
// the right sibling; 1 (the root) when the walk is over.
uint next_subtree(uint i) {
    return (i >> findLSB(~i)) + 1u;
}

// Pass 1: the Barnes-Hut estimate of tree k's far field at the pixel.
vec3 estimate_pass(TreeKind tk, uint kind, uint model, bool mine, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v) {
    vec3 sum = vec3(0.0);
    uint i = 1u;
    uint visits = 0u;
    do {
        ++visits;
        NodeHead h = fetch_head(node_texels, tk.node_base + i, NEAR_FIELD);
        Range d = box_distance(p, h.lo, h.hi);
        uint cls = classify(h, d);
        bool open = !h.exact && (cls == MIXED || length(h.hi - h.lo) > OPENING * d.lo);
        if (subgroupAny(mine && open) && visits < ESTIMATE_CAP) {
            i *= 2u;
            continue;
        }
        TreeNode t = fetch_node(node_texels, tk.node_base + i, NEAR_FIELD, kind != LIGHT_POINT);
        vec3 e = mean_estimate(t, kind, model, m, p, n, x, y, v);
        sum += cls == FAR || h.exact ? e : (cls == MIXED ? 0.5 * e : vec3(0.0));
        i = next_subtree(i);
    } while (i != 1u);
    return sum;
}

// Pass 2: adds tree k's certified cut to `cut` for the invocations with `mine` (the
// subgroup's invocations all call it together). `visits` counts the iterations of
// both loops, which is what llvmpipe's loop budget counts.
void cut_pass(TreeKind tk, uint kind, uint model, bool mine, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v, inout Cut cut) {
    float target = pc.error * max3(cut.estimate);
    uint i = 1u;
    uint visits = 0u;
    do {
        ++visits;
        NodeHead h;
        Range d;
        uint cls;
        TreeNode t;
        NodeEval e;
        float limit;
        // The descent: while some invocation surely refines the node, the subgroup
        // descends on the node's bound alone, in a loop of its own. Surely: a mixed
        // node (refined whatever its bound: most of a near-field pixel's visits are
        // on the paths down to its listed lights), or one where half of hi - lo, less
        // than the bound whatever the estimate, exceeds the target. llvmpipe runs
        // every instruction of a loop's body at every iteration, whichever branches
        // are taken, so the estimate's light terms, outside this loop, run only for
        // the nodes whose bound depends on them (the far field of
        // examples/scenes/far_field.toml at 320x180 2.71-2.94 s instead of
        // 3.51-3.68 s in alternating runs, with the same cuts and pixels).
        for (;;) {
            ++visits;
            t = fetch_bounds(node_texels, tk.node_base + i, NEAR_FIELD, kind != LIGHT_POINT);
            h = head_of(t);
            d = box_distance(p, h.lo, h.hi);
            cls = classify(h, d);
            e = bound_node(t, kind, model, m, p, n, v, d);
            if (cls == NEAR) {
                e = NodeEval(vec3(0.0), vec3(0.0), vec3(0.0));
            }
            // A node across the surface's horizon (some lights lit, others not) is
            // estimated with a bias that its neighbours share, not one that cancels:
            // such nodes are refined HORIZON times further (measured on
            // examples/scenes/far_field.toml: at 0.25 the sphere's top reached 5.9 %,
            // at 0.1 3.4 %, with 4 % more nodes).
            bool horizon = max3(e.lo) <= 0.0 && max3(e.hi) > 0.0;
            limit = horizon ? HORIZON * target : target;
            bool surely = cls == MIXED || (!BOUND_ONLY && 0.5 * max3(e.hi - e.lo) > limit);
            if (h.exact || visits >= pc.cap || !subgroupAny(mine && surely)) {
                break;
            }
            i *= 2u;
        }
        bool exact = h.exact;
        // The summaries only for the node the descent stopped at.
        fetch_summaries(node_texels, tk.node_base + i, t);
        e.est = cls == NEAR ? vec3(0.0) : estimate(t, kind, model, m, p, n, x, y, v);
        // A node of two lights, summed exactly, has no error (and no far part to guess).
        vec3 b = exact ? vec3(0.0) : max(max(e.hi - e.est, e.est - e.lo), vec3(0.0));
        cls = exact ? FAR : cls;
        bool coarse_enough = max3(b) <= limit;
        bool wants = mine && !exact && (cls == MIXED || (!BOUND_ONLY && !coarse_enough));
        if (subgroupAny(wants) && visits < pc.cap) {
            i *= 2u;
            continue;
        }
        if (BOUND_ONLY) {
            // Nothing is added: the bound is all that this node may add.
            b = cls == NEAR ? vec3(0.0) : (exact ? e.est : e.hi);
            e.est = vec3(0.0);
        } else if (cls == MIXED) {
            // Accepted at the cap: its far lights add up to somewhere in [0, hi].
            e.est = 0.5 * e.hi;
            b = 0.5 * e.hi;
        }
        if (mine) {
            cut.capped = cut.capped || wants;
            cut.sum += e.est;
            cut.bound += b;
            cut.nodes += 1u;
        }
        i = next_subtree(i);
    } while (i != 1u);
}

// Both passes over the trees of every kind, for the pixels of `model`.
void cut_model(uint model, bool shaded, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v, inout Cut cut) {
    if (!HAS(USED_MODELS, model) || !subgroupAny(shaded && m.model == model)) {
        return;
    }
    bool mine = shaded && m.model == model;
    uint kinds[3] = uint[3](LIGHT_POINT, LIGHT_SPOT, LIGHT_SPOT_SMOOTH);
    // The estimate first, over every tree: the criterion compares with the whole.
    // NEAR_FIELD: the lists' exact sum stands for the whole where it is not zero (the
    // lights within range dominate; a smaller T only refines further), and the
    // estimate runs only for subgroups with a pixel that has none.
    bool estimate = !BOUND_ONLY && (!NEAR_FIELD || subgroupAny(mine && max3(cut.estimate) <= 0.0));
    if (estimate) {
        for (uint k = 0u; k < 3u; ++k) {
            if (HAS(TREE_KINDS, k)) {
                vec3 e = estimate_pass(tree.kinds[k], kinds[k], model, mine, m, p, n, x, y, v);
                cut.estimate += mine ? e : vec3(0.0);
            }
        }
    }
    for (uint k = 0u; k < 3u; ++k) {
        if (HAS(TREE_KINDS, k)) {
            cut_pass(tree.kinds[k], kinds[k], model, mine, m, p, n, x, y, v, cut);
        }
    }
}

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    bool inside = px.x < int(pc.width) && px.y < int(pc.height);
    vec3 p, n, x, y, v;
    Material m;
    bool shaded = load_surface(px, inside, p, n, x, y, v, m);
    ivec2 at = min(px, ivec2(int(pc.width) - 1, int(pc.height) - 1));
    vec4 previous = hdr[uint(at.y) * pc.width + uint(at.x)];
    // What the shade pass summed is exact: it starts the pixel's estimate.
    Cut cut = Cut(vec3(0.0), vec3(0.0), max(previous.rgb, vec3(0.0)), 0u, false);
    // Written out, so that the model is a constant in each.
    cut_model(MODEL_PHONG, shaded, m, p, n, x, y, v, cut);
    cut_model(MODEL_BLINN_PHONG, shaded, m, p, n, x, y, v, cut);
    cut_model(MODEL_LAMBERT, shaded, m, p, n, x, y, v, cut);
    cut_model(MODEL_COOK_TORRANCE_GGX, shaded, m, p, n, x, y, v, cut);
    cut_model(MODEL_COOK_TORRANCE_BECKMANN, shaded, m, p, n, x, y, v, cut);
    cut_model(MODEL_WARD, shaded, m, p, n, x, y, v, cut);
    cut_model(MODEL_GLTF, shaded, m, p, n, x, y, v, cut);
    if (inside) {
        uint pixel = uint(px.y) * pc.width + uint(px.x);
        if (shaded) {
            hdr[pixel] = vec4(previous.rgb + cut.sum, previous.a + float(cut.nodes));
        }
        float nodes = float(cut.nodes);
        imageStore(bound, px, vec4(cut.bound, cut.capped ? -nodes : nodes));
        if (pc.tonemap.mode != TONEMAP_NONE) {
            ldr[pixel] = packUnorm4x8(tonemap(previous.rgb + (shaded ? cut.sum : vec3(0.0)), pc.tonemap));
        }
    }
}
