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
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_EXT_control_flow_attributes : require
#include "types.glsl"
#include "lighting.glsl"
#include "cull.glsl"
#include "tree.glsl"
#include "farfield.glsl"
#include "shuffle.glsl"

layout(local_size_x = BLOCK_SIZE, local_size_y_id = 11, local_size_z = 1) in;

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
// BLOCK_CUTS (lightcuts, on devices whose subgroups have at least 8 invocations):
// the block pass, in which Lambert blocks share one cut (below) and every other
// block is appended to the fallback list, its pixels left alone. FALLBACK_BLOCKS:
// the pass after it, one workgroup per listed block, whose Lambert pixels share a
// cut per group of normals (normal_group) where the group can, the other pixels
// each cut on their own. The two are separate pipelines because llvmpipe runs
// every loop's body at least once and both sides of every branch (under a mask):
// the fallback's code compiled into the block pass would cost every block. UNROLL_LANES as in shade.comp: 0, or the subgroup's
// size, at most 8, to pass the block's cut round with constant lanes.
layout(constant_id = 8) const bool BLOCK_CUTS = false;
layout(constant_id = 9) const uint UNROLL_LANES = 0u;
layout(constant_id = 10) const bool FALLBACK_BLOCKS = false;
// The workgroup's rows: BLOCK_SIZE, or 1 for a block pass whose one subgroup (of
// BLOCK_SIZE invocations, a column of the block each) does the whole block (CPU
// devices: the other subgroups of a block would run its cut masked).
layout(constant_id = 11) const uint ROWS = BLOCK_SIZE;
#define HAS(mask, bit) ((((mask) >> (bit)) & 1u) != 0u)
// The light kind of tree k (TREE_KINDS' bit k).
const uint TREE_LIGHT_KINDS[3] = uint[3](LIGHT_POINT, LIGHT_SPOT, LIGHT_SPOT_SMOOTH);

// Bindings 0-4 of set 0: the G-buffer, declared by surface.glsl.
layout(std430, set = 0, binding = 5) buffer Hdr { vec4 hdr[]; }; // pixel y * width + x
layout(set = 0, binding = 6, rgba32f) uniform writeonly image2D bound;
layout(set = 0, binding = 7) uniform utextureBuffer material_texels; // fetch_material
layout(set = 0, binding = 8) uniform utextureBuffer node_texels;     // fetch_node
layout(std430, set = 0, binding = 9) readonly buffer Tree { TreeInfo tree; };
layout(std430, set = 0, binding = 10) writeonly buffer Ldr { uint ldr[]; }; // pc.tonemap; RGBA8
// The blocks the block pass leaves to the fallback pass: a VkDispatchIndirectCommand
// whose x counts them (the host sets it to (0, 1, 1)), then each block's workgroup
// ID, x | y << 16.
layout(std430, set = 0, binding = 11) buffer Fallback {
    uvec4 fallback_groups;
    uint fallback_blocks[];
};

layout(push_constant) uniform Push { FarfieldPush pc; };

#include "surface.glsl"
#include "tonemap.glsl"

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
    // The estimate first, over every tree: the criterion compares with the whole.
    // NEAR_FIELD: the lists' exact sum stands for the whole where it is not zero (the
    // lights within range dominate; a smaller T only refines further), and the
    // estimate runs only for subgroups with a pixel that has none.
    bool estimate = !BOUND_ONLY && (!NEAR_FIELD || subgroupAny(mine && max3(cut.estimate) <= 0.0));
    if (estimate) {
        for (uint k = 0u; k < 3u; ++k) {
            if (HAS(TREE_KINDS, k)) {
                vec3 e = estimate_pass(tree.kinds[k], TREE_LIGHT_KINDS[k], model, mine, m, p, n, x, y, v);
                cut.estimate += mine ? e : vec3(0.0);
            }
        }
    }
    for (uint k = 0u; k < 3u; ++k) {
        if (HAS(TREE_KINDS, k)) {
            cut_pass(tree.kinds[k], TREE_LIGHT_KINDS[k], model, mine, m, p, n, x, y, v, cut);
        }
    }
}

// Block cuts. A workgroup's pixels (a BLOCK_SIZE² block) whose surfaces are all
// Lambert, with normals within BLOCK_SPREAD of one axis, share one cut per tree,
// chosen against the whole block: every node's factor is bounded over the block's
// box of surface points and its normals' spread (farfield.glsl's block_factor), so
// a node's bound holds at every pixel of the block. A cut is refined breadth first,
// one level per round, by the workgroup's first subgroup: a node is refined while
// half its bound's width exceeds E·T/(1 + q), q the block's diagonal over the
// node's nearest distance (for a node across the horizon, HORIZON·E·T/(1 + q)).
// T is the block's value as far as it is known: the sum of the kept nodes'
// interval middles (an exact node's lower end) and the frontier's lower bounds, or,
// where larger, an estimate at the block's centre pixel: a coarse cut (E·COARSE,
// against that sum alone) shaded there with the summaries' sigma points
// (child_term). The cut at E resumes from the coarse one (measured on the far-field
// scene at 960x540: 206 nodes and 2.2 s against 526 nodes and 4.8 s with the sum
// alone, which is far below the value while the cut is coarse; the ρ_d/π of each
// pixel cancels in the criterion). Each pixel then shades the cut's nodes, far
// nodes that light the whole block by their field (SMOOTH, block_sum), the others
// listed: a node of two lights exactly, any other as one light (its summaries
// combined, as its parent holds it) scaled by the node's curvature ratio (sigma
// points over that light, once per node at the centre), in loops without branches
// that the subgroup shares, with the certified bound
// max(Σ hi - estimate, estimate - Σ lo) of the cut's summed intervals at the
// pixel. A block that is not all Lambert, whose normals spread further, or whose
// cut would pass BLOCK_CAP nodes goes to the fallback pass (FALLBACK_BLOCKS): there
// its Lambert pixels, grouped by their normals' main axis, share a cut per group
// where the group passes the same tests, and the other pixels are cut per pixel as
// above.
const uint BLOCK_CAP = 2048u;
const float BLOCK_SPREAD = 0.5;
const uint BLOCK_CENTRE = (BLOCK_SIZE / 2u) * BLOCK_SIZE + BLOCK_SIZE / 2u;
// A node whose children are lights: summed exactly at each pixel.
const uint EXACT_BIT = 0x80000000u;
// A node of a block cut shaded by its field (s_entries), and the bits of its index.
const uint FIELD_BIT = 0x40000000u;
const uint NODE_BITS = 0x3fffffffu;
// The rounds of a block cut: one per level (node indices are 32-bit).
const uint BLOCK_ROUNDS = 33u;
// The coarse cut's error target, in multiples of E (the far-field scene at 960x540:
// 4, 16, 64, 256 gave cuts of 296, 222, 200, 196 nodes and errors p99 0.55, 0.58,
// 0.68, 0.67 %, max 0.82, 0.90, 1.10, 1.71 % at 160x90).
const float COARSE = 64.0;
// A kept node that lights every point and normal of the block (its factor's lower
// bound above zero) and lies farther than SMOOTH block diagonals from it is in the
// field: its lights' field is interpolated across the block (block_sum), and it is
// bounded by its interval. A node of two lights (exact where a pixel shades it)
// joins only where its interval also meets the criterion, as other kept nodes'
// do (docs/performance.md: the certificate grows less).
const float SMOOTH = 4.0;

// A block cut's nodes: node | EXACT_BIT | FIELD_BIT (in the field, else listed for
// the pixels). 4 bytes a node, so that the cap of 2,048 fits llvmpipe's 32 KiB of
// shared memory (the factor's interval is computed again where the cut is summed).
shared uint s_entries[BLOCK_CAP];
// A round's frontier, and the next round's (node indices).
shared uint s_front[2][BLOCK_CAP];
// One value per subgroup (gl_NumSubgroups <= 8 <= gl_SubgroupSize: the host turns
// block cuts on only there).
shared vec4 s_box[34]; // block_surface's four values per subgroup, and the centre's
// subgroup_cut's results, for the whole workgroup.
shared uint s_cut_count;
shared uint s_groups; // group_cuts: the groups present
shared uint s_cut_listed;
shared vec3 s_cut_lo;
shared vec3 s_cut_hi;
// The field nodes' field at field_point k, column c for colour channel c: the sum
// of I_c f l / pi over their lights, f the factor without the cosine and l the
// direction to the light.
shared vec3 s_field[12];
shared uint s_cut_done;
shared float s_cut_total;
shared float s_cut_estimate;

// The block from its members' boxes of positions [lo, hi] and normals [n_lo, n_hi],
// and its centre pixel (where `on`, a member). The axis is the normals' box's middle
// direction, the spread the distance from it to the box's farthest corner (at least
// |n - axis| for every normal in the box).
SurfaceBlock surface_block(vec3 lo, vec3 hi, vec3 n_lo, vec3 n_hi, bool on, vec3 centre, vec3 centre_normal) {
    SurfaceBlock b;
    b.lo = lo;
    b.hi = hi;
    vec3 middle = 0.5 * (n_lo + n_hi);
    float len = length(middle);
    b.axis = len > 0.0 ? middle / len : vec3(0.0, 0.0, 1.0);
    vec3 corner = max(abs(n_hi - b.axis), abs(n_lo - b.axis));
    // Rounded up.
    b.spread = length(corner) * (1.0 + 1e-5) + 1e-6;
    b.diagonal = length(hi - lo);
    b.centre = on ? centre : 0.5 * (lo + hi);
    b.centre_normal = on ? centre_normal : b.axis;
    return b;
}

// The surface of the block's members (Lambert pixels that would share the cut),
// and whether they can share a cut: at least one member, no `other` pixel (one
// that must not be left out), the members' normals within BLOCK_SPREAD of an axis.
// One reduction over the workgroup (one barrier: on llvmpipe a barrier switches
// between the workgroup's subgroups, which is not cheap): the boxes of the
// positions and the normals, and whether some pixel is a member, some other.
bool block_surface(bool member, bool other_pixel, vec3 p, vec3 n, out SurfaceBlock b) {
    const float BIG = 3.0e38;
    // Smallest of (p, n, other) and of (-p, -n, -member).
    vec3 p_lo = subgroupMin(member ? p : vec3(BIG));
    vec3 p_hi = subgroupMin(member ? -p : vec3(BIG));
    vec3 n_lo = subgroupMin(member ? n : vec3(BIG));
    vec3 n_hi = subgroupMin(member ? -n : vec3(BIG));
    float other = subgroupMax(other_pixel ? 1.0 : 0.0);
    float any_member = subgroupMax(member ? 1.0 : 0.0);
    if (subgroupElect()) {
        s_box[gl_SubgroupID] = vec4(p_lo, other);
        s_box[8u + gl_SubgroupID] = vec4(p_hi, any_member);
        s_box[16u + gl_SubgroupID] = vec4(n_lo, 0.0);
        s_box[24u + gl_SubgroupID] = vec4(n_hi, 0.0);
    }
    // The pixel nearest the block's middle, if a member.
    if (gl_LocalInvocationIndex == BLOCK_CENTRE) {
        s_box[32] = vec4(p, member ? 1.0 : 0.0);
        s_box[33] = vec4(n, 0.0);
    }
    memoryBarrierShared();
    barrier();
    uint lane = gl_SubgroupInvocationID;
    bool mine = lane < gl_NumSubgroups;
    uint at = min(lane, 7u);
    vec4 r0 = mine ? s_box[at] : vec4(vec3(BIG), 0.0);
    vec4 r1 = mine ? s_box[8u + at] : vec4(vec3(BIG), 0.0);
    vec4 r2 = mine ? s_box[16u + at] : vec4(BIG);
    vec4 r3 = mine ? s_box[24u + at] : vec4(BIG);
    bool others = subgroupMax(r0.w) > 0.0;
    bool members = subgroupMax(r1.w) > 0.0;
    vec4 centre = s_box[32];
    b = surface_block(subgroupMin(r0.xyz), -subgroupMin(r1.xyz), subgroupMin(r2.xyz), -subgroupMin(r3.xyz), centre.w > 0.0, centre.xyz, s_box[33].xyz);
    return !others && members && b.spread <= BLOCK_SPREAD;
}

// The points where the field nodes' field is evaluated: the block box's centre,
// and a step from it along each axis (half the box's side, where it has one).
vec3 field_step(SurfaceBlock b) {
    return 0.5 * (b.hi - b.lo);
}
vec3 field_point(SurfaceBlock b, uint k) {
    vec3 c = 0.5 * (b.lo + b.hi);
    vec3 h = field_step(b);
    return k == 0u ? c : c + vec3(k == 1u ? h.x : 0.0, k == 2u ? h.y : 0.0, k == 3u ? h.z : 0.0);
}

// The block's cut of tree tk, by the workgroup's first subgroup alone (no workgroup
// barriers between its rounds; on llvmpipe a workgroup's subgroups run one after
// the other anyway), into s_entries[0, s_cut_count); `total`: T so far.
void subgroup_cut(TreeKind tk, uint kind, SurfaceBlock b, float total, float error, float floor, bool resume) {
    uint lane = gl_SubgroupInvocationID;
    uint size = gl_SubgroupSize;
    // The first frontier: the root, or the coarse cut's nodes.
    uint front = resume ? s_cut_count : 1u;
    for (uint j = lane; j < front; j += size) {
        s_front[0][j] = resume ? s_entries[j] & NODE_BITS : 1u;
    }
    subgroupBarrier();
    uint kept = 0u;
    uint current = 0u;
    // The frontier's share of T: its parents' lower bounds (at most its own), or its
    // own bounded so far where larger.
    float front_lo = 0.0;
    bool done = false;
    for (uint round = 0u; round < BLOCK_ROUNDS; ++round) {
        // The lower bounds of the frontier's nodes bounded so far this round.
        float round_lo = 0.0;
        // Each frontier node is bounded and kept or refined in one pass: kept nodes
        // join the cut, refined ones leave their children for the next round. A
        // kept node adds its interval's middle to T (its width is within the
        // criterion), an exact one its lower end.
        uint refined = 0u;
        float share = 0.0;
        float next_lo = 0.0;
        for (uint c = 0u; c < front; c += size) {
            uint j = c + lane;
            bool valid = j < front;
            uint node = s_front[current][min(j, front - 1u)];
            TreeNode t = fetch_bounds(node_texels, tk.node_base + node, false, kind != LIGHT_POINT);
            float nearest;
            Range f = block_factor(t, kind, b, nearest);
            vec3 intensity = node_intensity(t);
            float scale = min3(intensity);
            float width = 0.5 * max3(intensity) * (f.hi - f.lo);
            bool horizon = f.lo <= 0.0 && f.hi > 0.0;
            bool exact = t.exact != 0u;
            round_lo += subgroupAdd(valid ? scale * f.lo : 0.0);
            float target = error * max(total + max(front_lo, round_lo), floor);
            // A node near the block against the block's size is refined further:
            // its falloff's curvature changes across the block, which one ratio
            // per node (taken at the centre) does not follow.
            float near = b.diagonal / max(nearest, 1e-6);
            float limit = (horizon ? HORIZON * target : target) / (1.0 + near);
            bool refine = valid && !exact && width > limit;
            bool keep = valid && !refine;
            // Counted by ballots (llvmpipe: a bit count, where an exclusive add of
            // ones is a scan over the lanes; docs/performance.md).
            uvec4 keeps = subgroupBallot(keep);
            uvec4 refines = subgroupBallot(refine);
            uint keep_at = kept + subgroupBallotExclusiveBitCount(keeps);
            uint child_at = 2u * (refined + subgroupBallotExclusiveBitCount(refines));
            // (kept + front <= BLOCK_CAP holds at every round's start, so keep_at
            // stays in the cut; the children may not, and are checked.)
            bool in_field = f.lo > 0.0 && nearest > SMOOTH * b.diagonal && (!exact || width <= limit);
            if (keep) {
                s_entries[keep_at] = node | (exact ? EXACT_BIT : 0u) | (in_field ? FIELD_BIT : 0u);
                share += scale * (exact ? f.lo : 0.5 * (f.lo + f.hi));
            }
            if (refine && child_at + 1u < BLOCK_CAP) {
                s_front[1u - current][child_at] = 2u * node;
                s_front[1u - current][child_at + 1u] = 2u * node + 1u;
                next_lo += scale * f.lo;
            }
            kept += subgroupBallotBitCount(keeps);
            refined += subgroupBallotBitCount(refines);
        }
        subgroupBarrier();
        total += subgroupAdd(share);
        front_lo = subgroupAdd(next_lo);
        front = 2u * refined;
        current = 1u - current;
        if (front == 0u) {
            done = true;
            break;
        }
        if (kept + front > BLOCK_CAP) {
            break;
        }
    }
    Material unit = Material(vec3(0.0), MODEL_LAMBERT, vec3(0.0), 1.0, vec3(1.0), 0.5, vec3(0.0), 0.5, 0.0, 0u, 0u, 0u);
    vec3 c = b.centre;
    vec3 cn = b.centre_normal;
    float estimate = 0.0;
    // resume (a constant at each call): the cut the pixels shade. Its nodes' factor
    // intervals summed (but the listed exact ones), the field nodes' field at the
    // four field points, and the other nodes listed for the pixels in s_front
    // (node | EXACT_BIT, and the curvature ratio): the exact ones (and a listed root)
    // from the front, the others, which the pixels shade as one light (the two
    // summaries combined), from the back.
    vec3 sum_lo = vec3(0.0);
    vec3 sum_hi = vec3(0.0);
    mat3 field[4];
    [[unroll]] for (uint k = 0u; k < 4u; ++k) {
        field[k] = mat3(0.0);
    }
    uint listed_exact = 0u;
    uint listed_one = 0u;
    for (uint at = 0u; done && at < kept; at += size) {
        uint j = at + lane;
        bool valid = j < kept;
        uint e = s_entries[min(j, kept - 1u)];
        TreeNode t = fetch_node(node_texels, tk.node_base + (e & NODE_BITS), false, kind != LIGHT_POINT);
        vec3 sigma = child_term(t.left, t.spread_left, t.lo, t.hi, kind, MODEL_LAMBERT, unit, c, cn, cn, cn, cn) + child_term(t.right, t.spread_right, t.lo, t.hi, kind, MODEL_LAMBERT, unit, c, cn, cn, cn, cn);
        estimate += valid ? min3(sigma) : 0.0;
        if (resume) {
            bool exact = (e & EXACT_BIT) != 0u;
            // The curvature ratios at the centre: sigma points over the summaries at
            // their means (the field's terms), and over the one combined light (a
            // listed node's).
            vec3 mean = light_term(t.left, kind, MODEL_LAMBERT, unit, c, cn, cn, cn, cn) + light_term(t.right, kind, MODEL_LAMBERT, unit, c, cn, cn, cn, cn);
            float ratio = exact || max3(mean) <= 0.0 ? 1.0 : clamp(max3(sigma) / max3(mean), 0.5, 2.0);
            float fa;
            vec3 one = light_term(combine(t.left, t.right, fa), kind, MODEL_LAMBERT, unit, c, cn, cn, cn, cn);
            float ratio_one = exact || max3(one) <= 0.0 ? 1.0 : clamp(max3(sigma) / max3(one), 0.5, 2.0);
            bool in_field = valid && (e & FIELD_BIT) != 0u;
            vec3 intensity = valid && (!exact || in_field) ? node_intensity(t) : vec3(0.0);
            // The factor's interval again (as the refinement computed it).
            float nearest;
            Range f = block_factor(t, kind, b, nearest);
            sum_lo += intensity * f.lo;
            sum_hi += intensity * f.hi;
            // (The root has no parent to hold its combined light: listed with the
            // exact ones.)
            bool list_one = valid && !in_field && !exact && (e & NODE_BITS) > 1u;
            bool list_exact = valid && !in_field && !list_one;
            uvec4 exacts = subgroupBallot(list_exact);
            uvec4 ones = subgroupBallot(list_one);
            uint list_at = list_exact ? listed_exact + subgroupBallotExclusiveBitCount(exacts) : BLOCK_CAP - 1u - (listed_one + subgroupBallotExclusiveBitCount(ones));
            if (list_exact || list_one) {
                s_front[0][list_at] = e;
                s_front[1][list_at] = floatBitsToUint(list_one ? ratio_one : ratio);
            }
            listed_exact += subgroupBallotBitCount(exacts);
            listed_one += subgroupBallotBitCount(ones);
            // Each light's term with the normal towards it is its factor without
            // the cosine; times that direction, its field.
            float w = in_field ? ratio : 0.0;
            [[unroll]] for (uint k = 0u; k < 4u; ++k) {
                vec3 q = field_point(b, k);
                vec3 dl = normalize(t.left.position - q);
                vec3 dr = normalize(t.right.position - q);
                vec3 tl = light_term(t.left, kind, MODEL_LAMBERT, unit, q, dl, dl, dl, dl);
                vec3 tr = light_term(t.right, kind, MODEL_LAMBERT, unit, q, dr, dr, dr, dr);
                field[k] += outerProduct(dl, w * tl) + outerProduct(dr, w * tr);
            }
        }
    }
    // The estimate in the factors' units (without the 1/pi of unit's rho_d / pi).
    estimate = PI * subgroupAdd(estimate);
    if (resume && done) {
        sum_lo = subgroupAdd(sum_lo);
        sum_hi = subgroupAdd(sum_hi);
        [[unroll]] for (uint k = 0u; k < 4u; ++k) {
            vec3 c0 = subgroupAdd(field[k][0]);
            vec3 c1 = subgroupAdd(field[k][1]);
            vec3 c2 = subgroupAdd(field[k][2]);
            if (subgroupElect()) {
                s_field[3u * k] = c0;
                s_field[3u * k + 1u] = c1;
                s_field[3u * k + 2u] = c2;
            }
        }
    }
    if (subgroupElect()) {
        s_cut_count = kept;
        s_cut_listed = listed_exact | (listed_one << 16);
        s_cut_done = done ? 1u : 0u;
        s_cut_total = total;
        s_cut_estimate = estimate;
        s_cut_lo = sum_lo;
        s_cut_hi = sum_hi;
    }
}

// The block's cut of tree tk into s_entries[0, count) (every invocation of the
// workgroup calls it): refined against E = error and T at least `floor`; `total`,
// T's lower part, updated; `estimate`: the cut's estimate at the block's centre.
// False where the cut would pass BLOCK_CAP nodes.
bool block_cut(TreeKind tk, uint kind, SurfaceBlock b, float error, float floor, bool resume, inout float total, out float estimate, out uint count, out uint listed) {
    barrier(); // the previous tree's entries are read
    if (gl_SubgroupID == 0u) {
        subgroup_cut(tk, kind, b, total, error, floor, resume);
    }
    memoryBarrierShared();
    barrier();
    count = s_cut_count;
    listed = s_cut_listed;
    total = s_cut_total;
    estimate = s_cut_estimate;
    return s_cut_done != 0u;
}

// The block's cut of one tree at this pixel: the listed nodes (s_front; `listed`:
// the exact ones' count | the others' << 16) shaded, the field nodes' field
// interpolated linearly across the block's box from the four field points (the
// field is linear in the normal where no light is below the horizon), and the
// certified bound of their sum from the cut's summed intervals: the nodes but the
// listed exact ones add up to somewhere in ρ_d/π [Σ I lo, Σ I hi] at every pixel of
// the block, whatever the estimate. Every invocation of the subgroup runs it (the
// batches are passed round).
void block_sum(TreeKind tk, uint kind, SurfaceBlock b, uint count, uint listed, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v, inout Cut cut) {
    vec3 rho = m.diffuse / PI;
    vec3 exact_sum = vec3(0.0);
    vec3 estimate = vec3(0.0); // the other nodes'
    // The field first (llvmpipe: fewer values live in the loop below).
    vec3 step = field_step(b);
    vec3 u = (p - field_point(b, 0u)) / max(step, vec3(1e-30));
    // The 12 columns read once per subgroup (column i by lane i % 8, eight lanes at
    // least) and passed round: llvmpipe reads shared memory lane by lane.
    uint lane = gl_SubgroupInvocationID;
    vec3 column0 = s_field[min(lane, 11u)];
    vec3 column1 = s_field[min(lane + 8u, 11u)];
    mat3 field = mat3(0.0);
    [[unroll]] for (uint k = 0u; k < 4u; ++k) {
        // The centre's field, and the differences towards the three others.
        float w = k == 0u ? 1.0 - u.x - u.y - u.z : u[k - 1u];
        [[unroll]] for (uint c = 0u; c < 3u; ++c) {
            uint i = 3u * k + c;
            field[c] += w * subgroupShuffle(i < 8u ? column0 : column1, i % 8u);
        }
    }
    estimate += m.diffuse * (n * field);
    // The listed exact nodes (and a listed root): both summaries.
    uint exact_count = listed & 0xffffu;
    for (uint j = 0u; j < exact_count; j += gl_SubgroupSize) {
        uint own = min(j + gl_SubgroupInvocationID, exact_count - 1u);
        uint node = s_front[0][own];
        float ratio = uintBitsToFloat(s_front[1][own]);
        TreeNode t;
        fetch_summaries(node_texels, tk.node_base + (node & NODE_BITS), t);
        uint batch = min(gl_SubgroupSize, exact_count - j);
        uint terms = UNROLL_LANES > 0u ? UNROLL_LANES : batch;
        [[unroll]] for (uint k = 0u; k < terms; ++k) {
            Light a = shuffle_light(t.left, k);
            Light c = shuffle_light(t.right, k);
            uint e = subgroupShuffle(node, k);
            float r = subgroupShuffle(ratio, k);
            vec3 est = r * (light_term(a, kind, MODEL_LAMBERT, m, p, n, x, y, v) + light_term(c, kind, MODEL_LAMBERT, m, p, n, x, y, v));
            bool valid = k < batch;
            bool exact = (e & EXACT_BIT) != 0u;
            exact_sum += valid && exact ? est : vec3(0.0);
            estimate += valid && !exact ? est : vec3(0.0);
        }
    }
    // The others: one light for the node, its summaries combined (as its parent
    // holds it: tree.comp's summarize), times the node's curvature ratio: half the
    // terms and texels of both summaries (the bound covers any estimate).
    uint one_count = listed >> 16;
    for (uint j = 0u; j < one_count; j += gl_SubgroupSize) {
        uint own = BLOCK_CAP - 1u - min(j + gl_SubgroupInvocationID, one_count - 1u);
        uint node = s_front[0][own];
        float ratio = uintBitsToFloat(s_front[1][own]);
        Light one = fetch_summary(node_texels, tk.node_base, node & NODE_BITS);
        uint batch = min(gl_SubgroupSize, one_count - j);
        uint terms = UNROLL_LANES > 0u ? UNROLL_LANES : batch;
        [[unroll]] for (uint k = 0u; k < terms; ++k) {
            Light a = shuffle_light(one, k);
            float r = subgroupShuffle(ratio, k);
            vec3 est = r * light_term(a, kind, MODEL_LAMBERT, m, p, n, x, y, v);
            estimate += k < batch ? est : vec3(0.0);
        }
    }
    vec3 lo = rho * s_cut_lo;
    vec3 hi = rho * s_cut_hi;
    cut.sum += exact_sum + estimate;
    cut.bound += max(max(hi - estimate, estimate - lo), vec3(0.0));
    cut.nodes += count;
}

// The block's cut of tree k in s_entries (every invocation of the workgroup calls
// it): a coarse cut for the estimate at the centre, then the cut at E resumed from
// it. `total`: T's lower part; `found`: the earlier trees' estimates at the centre.
// False where a cut would pass BLOCK_CAP nodes.
bool tree_cut(uint k, SurfaceBlock b, inout float total, inout float found, out uint count, out uint listed) {
    float coarse_total = total;
    float estimate;
    if (!block_cut(tree.kinds[k], TREE_LIGHT_KINDS[k], b, COARSE * pc.error, 0.0, false, coarse_total, estimate, count, listed)) {
        return false;
    }
    float floor = found + estimate;
    if (!block_cut(tree.kinds[k], TREE_LIGHT_KINDS[k], b, pc.error, floor, true, total, estimate, count, listed)) {
        return false;
    }
    found += estimate;
    return true;
}

// Every tree's block cut over the block's members (block_surface), added to their
// `cut`; false (and `cut` unchanged) where they cannot share one.
bool block_cuts(bool member, bool other, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v, inout Cut cut) {
    SurfaceBlock b;
    if (!block_surface(member, other, p, n, b)) {
        return false;
    }
    Cut c = cut;
    float total = 0.0;
    float found = 0.0;
    for (uint k = 0u; k < 3u; ++k) {
        if (HAS(TREE_KINDS, k)) {
            uint count;
            uint listed;
            if (!tree_cut(k, b, total, found, count, listed)) {
                return false;
            }
            block_sum(tree.kinds[k], TREE_LIGHT_KINDS[k], b, count, listed, m, p, n, x, y, v, c);
        }
    }
    if (member) {
        cut = c;
    }
    return true;
}

// The trees' cuts a fallback block's groups may take in all (the host's
// GROUP_TREE_CUTS, which its loop budget reserves).
const uint GROUP_TREE_CUTS = 6u;

// Block cuts of each group of the workgroup's candidates (keys below 6), over the
// groups present only (llvmpipe runs a function's body under a mask where it
// returns early, so an absent group would cost its whole cut); true where the
// pixel's group shared one.
bool group_cuts(bool candidate, uint key, Material m, vec3 p, vec3 n, vec3 x, vec3 y, vec3 v, inout Cut cut) {
    if (gl_LocalInvocationIndex == 0u) {
        s_groups = 0u;
    }
    memoryBarrierShared();
    barrier();
    uint mine = subgroupOr(candidate ? 1u << key : 0u);
    if (subgroupElect()) {
        atomicOr(s_groups, mine);
    }
    memoryBarrierShared();
    barrier();
    uint present = s_groups;
    bool shared_cut = false;
    // At most GROUP_TREE_CUTS trees' cuts in all (the host's loop budget).
    for (uint g = 0u; present != 0u && g < GROUP_TREE_CUTS / uint(bitCount(TREE_KINDS)); ++g) {
        uint k = findLSB(present);
        present &= present - 1u;
        bool member = candidate && key == k;
        if (block_cuts(member, false, m, p, n, x, y, v, cut)) {
            shared_cut = shared_cut || member;
        }
    }
    return shared_cut;
}

// The group of a fallback block's Lambert pixel: its normal's largest component
// (x, y, z) and that component's sign.
uint normal_group(vec3 n) {
    vec3 a = abs(n);
    uint axis = a.x >= a.y && a.x >= a.z ? 0u : (a.y >= a.z ? 1u : 2u);
    return 2u * axis + (n[axis] < 0.0 ? 1u : 0u);
}

// Pixel `at` of block `block`, and whether it is inside the image.
ivec2 block_pixel(uvec2 block, uvec2 at, out bool inside) {
    ivec2 px = ivec2(block * BLOCK_SIZE + at);
    inside = px.x < int(pc.width) && px.y < int(pc.height);
    return px;
}

// What the shade pass wrote at px (clamped into the image).
vec4 previous_at(ivec2 px) {
    ivec2 at = min(px, ivec2(int(pc.width) - 1, int(pc.height) - 1));
    return hdr[uint(at.y) * pc.width + uint(at.x)];
}

// The pixel's sum, bound and (in the frame's last pass) 8-bit value.
void store(ivec2 px, bool inside, bool shaded, vec4 previous, Cut cut) {
    if (inside) {
        uint pixel = uint(px.y) * pc.width + uint(px.x);
        if (shaded) {
            hdr[pixel] = vec4(previous.rgb + cut.sum, previous.a + float(cut.nodes));
        }
        float nodes = float(cut.nodes);
        imageStore(bound, px, vec4(cut.bound, cut.capped ? -nodes : nodes));
        if (pc.tonemap.mode != TONEMAP_NONE) {
            ldr[pixel] = tonemap(previous.rgb + (shaded ? cut.sum : vec3(0.0)), pc.tonemap, srgb_encode_at());
        }
    }
}

// Appends the workgroup's block to the fallback list (one invocation calls it).
void list_for_fallback(uvec2 block) {
    uint at = atomicAdd(fallback_groups.x, 1u);
    fallback_blocks[at] = block.x | (block.y << 16);
}

// A column's share of a block's surface (the subgroup block pass: invocation i
// takes column i): the box of its members' positions and normals, and the centre
// pixel (BLOCK_CENTRE's: column and row BLOCK_SIZE / 2), whether a member or not.
struct ColumnBox {
    vec3 p_lo;
    vec3 p_hi;
    vec3 n_lo;
    vec3 n_hi;
    vec4 centre; // position, and 1 where a member
    vec3 centre_normal;
};

ColumnBox empty_column() {
    const float BIG = 3.0e38;
    return ColumnBox(vec3(BIG), vec3(-BIG), vec3(BIG), vec3(-BIG), vec4(0.0), vec3(0.0));
}

// Adds row r's pixel (p, n; `member` where it shares the cut) to the column's box.
void add_row(inout ColumnBox c, uint r, bool member, vec3 p, vec3 n) {
    c.p_lo = member ? min(c.p_lo, p) : c.p_lo;
    c.p_hi = member ? max(c.p_hi, p) : c.p_hi;
    c.n_lo = member ? min(c.n_lo, n) : c.n_lo;
    c.n_hi = member ? max(c.n_hi, n) : c.n_hi;
    bool middle = r == BLOCK_SIZE / 2u;
    c.centre = middle ? vec4(p, member ? 1.0 : 0.0) : c.centre;
    c.centre_normal = middle ? n : c.centre_normal;
}

// The block from its columns' boxes, reduced across the subgroup (block_surface's
// reduction); false where no column has a member (`some`) or the normals spread
// past BLOCK_SPREAD.
bool column_block(ColumnBox c, bool some, out SurfaceBlock b) {
    vec4 centre = subgroupShuffle(c.centre, BLOCK_SIZE / 2u);
    b = surface_block(subgroupMin(c.p_lo), subgroupMax(c.p_hi), subgroupMin(c.n_lo), subgroupMax(c.n_hi), centre.w > 0.0, centre.xyz, subgroupShuffle(c.centre_normal, BLOCK_SIZE / 2u));
    return subgroupAny(some) && b.spread <= BLOCK_SPREAD;
}

// The surface of the column's member rows (bit r of `members`: this invocation's
// pixel in row r): the subgroup block pass's block_surface for a group.
bool column_surface(uint members, out SurfaceBlock b) {
    ColumnBox c = empty_column();
    for (uint r = 0u; r < BLOCK_SIZE; ++r) {
        bool inside;
        ivec2 px = block_pixel(gl_WorkGroupID.xy, uvec2(gl_SubgroupInvocationID, r), inside);
        vec3 p, n, x, y, v;
        Material m;
        load_surface(px, inside, p, n, x, y, v, m);
        add_row(c, r, ((members >> r) & 1u) != 0u, p, n);
    }
    return column_block(c, members != 0u, b);
}

// Every tree's cut over the block `b`, its sums at the member rows (as
// `members` in column_surface) set in `rows`, the others' left as they are: the
// subgroup block pass's block_cuts. False (and `rows` unchanged) where a cut would
// pass BLOCK_CAP nodes.
bool column_cuts(SurfaceBlock b, uint members, inout Cut rows[BLOCK_SIZE]) {
    uint lane = gl_SubgroupInvocationID;
    Cut sums[BLOCK_SIZE];
    [[unroll]] for (uint r = 0u; r < BLOCK_SIZE; ++r) {
        sums[r] = Cut(vec3(0.0), vec3(0.0), vec3(0.0), 0u, false);
    }
    float total = 0.0;
    float found = 0.0;
    for (uint k = 0u; k < 3u; ++k) {
        if (HAS(TREE_KINDS, k)) {
            uint count;
            uint listed;
            if (!tree_cut(k, b, total, found, count, listed)) {
                return false;
            }
            [[unroll]] for (uint r = 0u; r < BLOCK_SIZE; ++r) {
                bool inside;
                ivec2 px = block_pixel(gl_WorkGroupID.xy, uvec2(lane, r), inside);
                vec3 p, n, x, y, v;
                Material m;
                load_surface(px, inside, p, n, x, y, v, m);
                block_sum(tree.kinds[k], TREE_LIGHT_KINDS[k], b, count, listed, m, p, n, x, y, v, sums[r]);
            }
        }
    }
    [[unroll]] for (uint r = 0u; r < BLOCK_SIZE; ++r) {
        rows[r] = ((members >> r) & 1u) != 0u ? sums[r] : rows[r];
    }
    return true;
}

// The block pass with one subgroup per block (ROWS = 1): invocation i takes the
// block's column i, a pixel per row, the same cut as block_cuts' and the same sums
// at each pixel, with no workgroup reduction and no subgroup left idle. A block
// whose Lambert pixels cannot share one cut, but no other model's, tries the
// fallback pass's group cuts here (the same cuts in the same order: group_cuts);
// where every group present shares one, the block is done, else it is listed for
// the fallback pass, which computes the same groups' cuts again and cuts the
// pixels of no group alone.
void subgroup_block_pass() {
    uint lane = gl_SubgroupInvocationID;
    ColumnBox column = empty_column();
    bool other = false;
    uint lambert_rows = 0u;
    uint shaded_rows = 0u;
    // Per row, 3 bits: the pixel's normal group (normal_group; read where it is
    // Lambert).
    uint keys = 0u;
    for (uint r = 0u; r < BLOCK_SIZE; ++r) {
        bool inside;
        ivec2 px = block_pixel(gl_WorkGroupID.xy, uvec2(lane, r), inside);
        vec3 p, n, x, y, v;
        Material m;
        bool shaded = load_surface(px, inside, p, n, x, y, v, m);
        bool lambert = shaded && m.model == MODEL_LAMBERT;
        add_row(column, r, lambert, p, n);
        other = other || (shaded && !lambert);
        lambert_rows |= lambert ? 1u << r : 0u;
        shaded_rows |= shaded ? 1u << r : 0u;
        keys |= normal_group(n) << (3u * r);
    }
    SurfaceBlock b;
    bool shares = column_block(column, lambert_rows != 0u, b);
    bool others = subgroupAny(other);
    bool ok = !others && shares;
    Cut rows[BLOCK_SIZE];
    [[unroll]] for (uint r = 0u; r < BLOCK_SIZE; ++r) {
        rows[r] = Cut(vec3(0.0), vec3(0.0), vec3(0.0), 0u, false);
    }
    ok = ok && column_cuts(b, lambert_rows, rows);
    if (!ok && !others) {
        // The groups present, as group_cuts takes them.
        uint mine = 0u;
        for (uint r = 0u; r < BLOCK_SIZE; ++r) {
            mine |= ((lambert_rows >> r) & 1u) != 0u ? 1u << ((keys >> (3u * r)) & 7u) : 0u;
        }
        uint present = subgroupOr(mine);
        ok = true;
        for (uint g = 0u; ok && present != 0u && g < GROUP_TREE_CUTS / uint(bitCount(TREE_KINDS)); ++g) {
            uint key = findLSB(present);
            present &= present - 1u;
            uint members = 0u;
            for (uint r = 0u; r < BLOCK_SIZE; ++r) {
                members |= ((lambert_rows >> r) & 1u) != 0u && ((keys >> (3u * r)) & 7u) == key ? 1u << r : 0u;
            }
            SurfaceBlock gb;
            ok = column_surface(members, gb) && column_cuts(gb, members, rows);
        }
        ok = ok && present == 0u;
    }
    if (!ok) {
        if (lane == 0u) {
            list_for_fallback(gl_WorkGroupID.xy);
        }
        return;
    }
    [[unroll]] for (uint r = 0u; r < BLOCK_SIZE; ++r) {
        bool inside;
        ivec2 px = block_pixel(gl_WorkGroupID.xy, uvec2(lane, r), inside);
        store(px, inside, (shaded_rows & (1u << r)) != 0u, previous_at(px), rows[r]);
    }
}

void main() {
    if (BLOCK_CUTS && ROWS == 1u) {
        subgroup_block_pass();
        return;
    }
    uvec2 group = gl_WorkGroupID.xy;
    if (FALLBACK_BLOCKS) {
        uint id = fallback_blocks[gl_WorkGroupID.x];
        group = uvec2(id & 0xffffu, id >> 16);
    }
    bool inside;
    ivec2 px = block_pixel(group, gl_LocalInvocationID.xy, inside);
    vec3 p, n, x, y, v;
    Material m;
    bool shaded = load_surface(px, inside, p, n, x, y, v, m);
    vec4 previous = previous_at(px);
    // What the shade pass summed is exact: it starts the pixel's estimate.
    Cut cut = Cut(vec3(0.0), vec3(0.0), max(previous.rgb, vec3(0.0)), 0u, false);
    bool lambert = shaded && m.model == MODEL_LAMBERT;
    if (BLOCK_CUTS && !block_cuts(lambert, shaded && !lambert, m, p, n, x, y, v, cut)) {
        // (Uniform over the workgroup.) Left to the fallback pass.
        if (gl_LocalInvocationIndex == 0u) {
            list_for_fallback(gl_WorkGroupID.xy);
        }
        return;
    }
    // The fallback pass: each group of the block's Lambert pixels shares a cut where
    // it can (the host's NORMAL_GROUPS); the pixels of no such group are cut alone.
    bool grouped = false;
    if (FALLBACK_BLOCKS) {
        grouped = group_cuts(lambert, normal_group(n), m, p, n, x, y, v, cut);
    }
    if (!BLOCK_CUTS) {
        bool alone = shaded && !grouped;
        // Written out, so that the model is a constant in each.
        cut_model(MODEL_PHONG, alone, m, p, n, x, y, v, cut);
        cut_model(MODEL_BLINN_PHONG, alone, m, p, n, x, y, v, cut);
        cut_model(MODEL_LAMBERT, alone, m, p, n, x, y, v, cut);
        cut_model(MODEL_COOK_TORRANCE_GGX, alone, m, p, n, x, y, v, cut);
        cut_model(MODEL_COOK_TORRANCE_BECKMANN, alone, m, p, n, x, y, v, cut);
        cut_model(MODEL_WARD, alone, m, p, n, x, y, v, cut);
        cut_model(MODEL_GLTF, alone, m, p, n, x, y, v, cut);
    }
    store(px, inside, shaded, previous, cut);
}
