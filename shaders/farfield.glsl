// A cluster of lights (a tree node, tree.glsl) seen from one surface point: its
// estimate, and bounds on its true contribution. Walter et al.'s lightcuts bound each
// factor of a light's term over the cluster's box and parameters; here every factor
// gets an interval [lo, hi] that holds for every light of the node at every position
// in its box, and the node's true contribution (the sum over its lights) lies in
// I_sum [lo, hi] per channel, since each factor is non-negative. The estimate shades
// one light per child, standing for the child (tree.glsl): its lights' summed
// intensity at their weighted mean position, with their weighted parameters, all
// within the node's box and ranges; so the estimate lies in the same interval, and
// its error is at most max(hi - est, est - lo): that is the node's certified bound.
//
// Factors, for a light at x in the box, l = (x - p)/|x - p|, d = |x - p|:
//   - distance: d in [dmin, dmax], the distances from p to the box;
//   - attenuation: decreasing in d and in every parameter a1, a2, a3, r_min and
//     inv_range, so in [att(dmax; largest), att(dmin; smallest)];
//   - directions: <a, l> for an axis a lies in [num_lo/d, num_hi/d] where <a, x - p>
//     is linear over the box (its extremes are at corners), which bounds <n,l>,
//     <l,v> and, for Phong, <l,r> with r the mirror of v; the geometry <n,l> att is
//     bounded by the products of the ends;
//   - reflection models: each is monotone in <n,l>, <n,h> and <v,h> on the pieces
//     below (or unimodal, Beckmann's D and Ward's lobe, whose extremes are at the
//     ends or the mode), <n,h> = (<n,l> + <n,v>)/sqrt(2 + 2<l,v>) and
//     <v,h> = sqrt((1 + <l,v>)/2) bounded from those intervals;
//   - spots: the angle between a light's axis and the direction to p lies within the
//     node's axis spread of the angle to its weighted axis.
// Rounding: the directions are widened by 1e-6 and every bound by a relative 1e-4,
// far more than the few dozen float operations behind each can lose.
#ifndef LIGHTSUM_FARFIELD_GLSL
#define LIGHTSUM_FARFIELD_GLSL
#include "types.glsl"
#include "brdf.glsl"
#include "lighting.glsl"
#include "tree.glsl"

// An interval.
struct Range {
    float lo;
    float hi;
};

float max3(vec3 v) {
    return max(v.x, max(v.y, v.z));
}

float min3(vec3 v) {
    return min(v.x, min(v.y, v.z));
}

// The offsets x - p from the surface points p to the lights x, as a box [lo, hi]:
// the lights' box less the point (one pixel), or less the points' box (a block of
// pixels, farfield.comp's block cuts). Every bound below is over such a box, so it
// holds for every point and every light in it.
struct Offsets {
    vec3 lo;
    vec3 hi;
};

Offsets point_offsets(vec3 p, vec3 lo, vec3 hi) {
    return Offsets(lo - p, hi - p);
}

// Distances from the origin to the nearest and farthest point of the offsets' box:
// from p to the nearest and farthest point of the lights' box.
Range offset_distance(Offsets o) {
    vec3 near = max(max(o.lo, -o.hi), vec3(0.0));
    vec3 far = max(abs(o.lo), abs(o.hi));
    return Range(length(near), length(far));
}

Range box_distance(vec3 p, vec3 lo, vec3 hi) {
    return offset_distance(point_offsets(p, lo, hi));
}

// <a, l> over the offsets, for an axis a (unit, or the bound scales with |a|);
// d: offset_distance.
Range offset_cos_range(vec3 a, Offsets o, Range d) {
    vec3 u = a * o.lo;
    vec3 w = a * o.hi;
    vec3 mn = min(u, w);
    vec3 mx = max(u, w);
    float num_lo = mn.x + mn.y + mn.z;
    float num_hi = mx.x + mx.y + mx.z;
    float near = max(d.lo, 1e-30);
    float c_lo = num_lo >= 0.0 ? num_lo / d.hi : num_lo / near;
    float c_hi = num_hi >= 0.0 ? num_hi / near : num_hi / d.hi;
    return Range(clamp(c_lo - 1e-6, -1.0, 1.0), clamp(c_hi + 1e-6, -1.0, 1.0));
}

// <a, l> over the lights in the box [lo, hi] seen from p; d: box_distance.
Range cos_range(vec3 a, vec3 p, vec3 lo, vec3 hi, Range d) {
    return offset_cos_range(a, point_offsets(p, lo, hi), d);
}

// att at distance d for parameters (a1, a2, a3, r_min) and inv_range (lighting.glsl's
// attenuation, capped to stay finite).
float att_at(vec4 a, float inv_range, float d) {
    float r = max(d, a.w);
    float x = d * inv_range;
    float x2 = x * x;
    float window = clamp(1.0 - x2 * x2, 0.0, 1.0);
    return min(window / max(a.x + a.y * d + a.z * r * r, 1e-30), 1e30);
}

// pow for a base in [0, 1] and an exponent >= 0, as lighting.glsl's safe_pow.
float pow01(float x, float e) {
    return safe_pow(clamp(x, 0.0, 1.0), e);
}

// <n,h> over the node, from <n,l>, <l,v> and <n,v>.
Range half_range(Range nl, Range lv, float nv) {
    float den_lo = sqrt(max(2.0 + 2.0 * lv.lo, 0.0));
    float den_hi = sqrt(max(2.0 + 2.0 * lv.hi, 0.0));
    float num_lo = nl.lo + nv;
    float num_hi = nl.hi + nv;
    float tiny = 1e-30;
    float lo = num_lo >= 0.0 ? num_lo / max(den_hi, tiny) : num_lo / max(den_lo, tiny);
    float hi = num_hi >= 0.0 ? num_hi / max(den_lo, tiny) : num_hi / max(den_hi, tiny);
    return Range(clamp(lo, -1.0, 1.0), clamp(hi, -1.0, 1.0));
}

// <v,h> over the node.
Range vh_range(Range lv) {
    return Range(sqrt(max((1.0 + lv.lo) * 0.5, 0.0)), sqrt(max((1.0 + lv.hi) * 0.5, 0.0)));
}

// Beckmann's D(c) is unimodal in c = <n,h> (largest at c^2 = 1/(2 a^2) where that is
// below 1): its minimum is at an end of [lo, hi], its maximum at the mode clamped in.
Range d_beckmann_range(Range nh, float a) {
    float lo = max(nh.lo, 1e-6);
    float hi = max(nh.hi, 1e-6);
    float mode = clamp(inversesqrt(2.0 * a * a), lo, hi);
    float d_lo = min(d_beckmann(lo, a), d_beckmann(hi, a));
    return Range(d_lo, d_beckmann(mode, a));
}

// GGX's D is monotone in <n,h>^2 (increasing for a < 1).
Range d_ggx_range(Range nh, float a) {
    float lo = max(nh.lo, 0.0);
    float hi = max(nh.hi, 0.0);
    float d0 = d_ggx(lo, a);
    float d1 = d_ggx(hi, a);
    return Range(min(d0, d1), max(d0, d1));
}

// Ward's lobe without rho_s, 1/(pi ax ay |h|^2 c^4) exp(-tan^2(theta_h) (...)), with
// c = <n,h>: for a fixed alpha, g(c) = exp(-(1/c^2 - 1)/alpha^2)/c^4 is unimodal with
// its mode at c^2 = 1/(2 alpha^2); the anisotropic exponent lies between the
// isotropic ones of the smaller and the larger alpha.
float ward_g(float c, float a) {
    float c2 = c * c;
    return exp(-(1.0 / c2 - 1.0) / (a * a)) / (c2 * c2);
}

Range ward_range(Range nh, Range lv, Material m) {
    if (nh.hi <= 0.0) {
        return Range(0.0, 0.0);
    }
    float a_small = min(m.roughness, m.roughness_y);
    float a_large = max(m.roughness, m.roughness_y);
    float lo = max(nh.lo, 1e-4);
    float hi = nh.hi;
    float mode = clamp(inversesqrt(2.0 * a_large * a_large), lo, hi);
    float g_hi = ward_g(mode, a_large);
    float g_lo = nh.lo > 0.0 ? min(ward_g(lo, a_small), ward_g(hi, a_small)) : 0.0;
    float h2_lo = max(2.0 + 2.0 * lv.lo, 1e-30);
    float h2_hi = max(2.0 + 2.0 * lv.hi, 1e-30);
    float k = 1.0 / (PI * m.roughness * m.roughness_y);
    return Range(k * g_lo / h2_hi, min(k * g_hi / h2_lo, 1e30));
}

// Smith G1, increasing in <n,x>.
float g1(uint model, float c, float a) {
    return model == MODEL_COOK_TORRANCE_BECKMANN ? g1_beckmann(c, a) : g1_ggx(c, a);
}

// G1(c)/c for the Smith masking functions: decreasing in c (so the largest at the
// smallest <n,l>), finite at 0.
float g1_over(uint model, float c, float a) {
    float x = max(c, 1e-6);
    return g1(model, x, a) / x;
}

// The term's factor besides the geometry G = <n,l> att over the node: f_r for the
// radiometric models, lo in .lo and hi in .hi per channel. nl, lv: <n,l> and <l,v>.
// Seed models are handled by term_range, since their specular part is not f_r <n,l>.
void brdf_range(uint model, Material m, float nv, Range nl, Range lv, out vec3 lo, out vec3 hi) {
    float nl_lo = max(nl.lo, 0.0);
    float nl_hi = max(nl.hi, 0.0);
    if (model == MODEL_LAMBERT) {
        lo = m.diffuse / PI;
        hi = lo;
        return;
    }
    Range nh = half_range(nl, lv, nv);
    if (model == MODEL_WARD) {
        Range lobe = nv > 0.0 ? ward_range(nh, lv, m) : Range(0.0, 0.0);
        hi = m.diffuse / PI + m.specular * lobe.hi;
        lo = m.diffuse / PI + m.specular * lobe.lo;
        return;
    }
    // Microfacet models: spec = F D G1(<n,l>) G1(<n,v>) / (4 <n,l> <n,v>).
    Range vh = vh_range(lv);
    bool lobe = nv > 0.0 && nh.hi > 0.0;
    bool lobe_lo = nv > 0.0 && nh.lo > 0.0;
    float a = model == MODEL_GLTF ? max(m.roughness * m.roughness, 1e-3) : m.roughness;
    Range d = model == MODEL_COOK_TORRANCE_BECKMANN ? d_beckmann_range(nh, a) : d_ggx_range(nh, a);
    uint g_model = model == MODEL_GLTF ? MODEL_COOK_TORRANCE_GGX : model;
    float gv = nv > 0.0 ? g1(g_model, nv, a) / (4.0 * nv) : 0.0;
    float s_hi = lobe ? d.hi * g1_over(g_model, nl_lo, a) * gv : 0.0;
    float s_lo = lobe_lo ? d.lo * g1_over(g_model, nl_hi, a) * gv : 0.0;
    // (1 - <v,h>)^5 over the node.
    float k_hi = pow(1.0 - vh.lo, 5.0);
    float k_lo = pow(1.0 - min(vh.hi, 1.0), 5.0);
    if (model == MODEL_GLTF) {
        float fd_lo = 0.04 + 0.96 * k_lo;
        float fd_hi = 0.04 + 0.96 * k_hi;
        vec3 base = m.diffuse / PI;
        vec3 die_hi = (1.0 - fd_lo) * base + vec3(fd_hi * s_hi);
        vec3 die_lo = (1.0 - fd_hi) * base + vec3(fd_lo * s_lo);
        vec3 metal_hi = (m.diffuse + (1.0 - m.diffuse) * k_hi) * s_hi;
        vec3 metal_lo = (m.diffuse + (1.0 - m.diffuse) * k_lo) * s_lo;
        hi = mix(die_hi, metal_hi, m.metallic);
        lo = mix(die_lo, metal_lo, m.metallic);
    } else {
        vec3 f_hi = m.specular + (1.0 - m.specular) * k_hi;
        vec3 f_lo = m.specular + (1.0 - m.specular) * k_lo;
        float gvv = 1.0 - 0.5 * max(nv, 0.0);
        float grazing_v = 1.0 - (gvv * gvv) * (gvv * gvv) * gvv;
        vec3 diffuse = m.diffuse * (28.0 / (23.0 * PI)) * (1.0 - m.specular) * grazing_v;
        // 1 - (1 - <n,l>/2)^5, increasing in <n,l>.
        float g_hi = 1.0 - 0.5 * nl_hi;
        float g_lo = 1.0 - 0.5 * nl_lo;
        hi = diffuse * (1.0 - (g_hi * g_hi) * (g_hi * g_hi) * g_hi) + f_hi * s_hi;
        lo = diffuse * (1.0 - (g_lo * g_lo) * (g_lo * g_lo) * g_lo) + f_lo * s_lo;
    }
}

// spot over the node's lights at every position in its box (kind constant), seen
// from every point of the offsets o (d: offset_distance).
Range spot_range(uint kind, TreeNode t, Offsets o, Range d) {
    if (kind == LIGHT_POINT) {
        return Range(1.0, 1.0);
    }
    // <axis, -l>: the cosine between the weighted axis and the direction to p.
    Range c = offset_cos_range(-t.axis.xyz, o, d);
    float theta_lo = max(acos(c.hi) - t.axis.w, 0.0);
    float theta_hi = min(acos(c.lo) + t.axis.w, PI);
    float cos_hi = cos(theta_lo);
    float cos_lo = cos(theta_hi);
    if (kind == LIGHT_SPOT) {
        // Lit where cos >= cos_cutoff; cos^k is decreasing in k.
        float hi = cos_hi >= t.spot.x ? pow01(cos_hi, t.spot.z) : 0.0;
        float lo = cos_lo >= t.spot.y ? pow01(cos_lo, t.spot.w) : 0.0;
        return Range(lo, hi);
    }
    // Smooth: t^2, t decreasing in cos_outer and cos_inner.
    float s_hi = clamp((cos_hi - t.spot.x) / max(t.spot.z - t.spot.x, 0.001), 0.0, 1.0);
    float s_lo = clamp((cos_lo - t.spot.y) / max(t.spot.w - t.spot.y, 0.001), 0.0, 1.0);
    return Range(s_lo * s_lo, s_hi * s_hi);
}

// The node's contribution at p: estimate, and lower and upper bounds (RGB).
struct NodeEval {
    vec3 est;
    vec3 lo;
    vec3 hi;
};

// Lower and upper bounds of the node's contribution (the estimate is left 0).
NodeEval bound_node(TreeNode t, uint kind, uint model, Material m, vec3 p, vec3 n, vec3 v, Range d) {
    NodeEval e = NodeEval(vec3(0.0), vec3(0.0), vec3(0.0));
    Range nl = cos_range(n, p, t.lo, t.hi, d);
    if (nl.hi <= 0.0) {
        return e; // behind the surface: every light's term is zero
    }
    float att_hi = att_at(t.att_min, t.inv_range_min, d.lo);
    float att_lo = att_at(t.att_max, t.inv_range_max, d.hi);
    // G = <n,l> att.
    Range g = Range(max(nl.lo, 0.0) * att_lo, nl.hi * att_hi);
    float nv = dot(n, v);
    Range lv = cos_range(v, p, t.lo, t.hi, d);
    if (model == MODEL_PHONG || model == MODEL_BLINN_PHONG) {
        // (rho_d <n,l> + rho_s spec) att = rho_d G + rho_s spec att.
        Range s = model == MODEL_PHONG ? cos_range(n * (2.0 * nv) - v, p, t.lo, t.hi, d) : half_range(nl, lv, nv);
        float k = model == MODEL_PHONG ? m.shininess : 4.0 * m.shininess;
        e.hi = m.diffuse * g.hi + m.specular * (pow01(s.hi, k) * att_hi);
        e.lo = m.diffuse * g.lo + m.specular * (pow01(s.lo, k) * att_lo);
    } else {
        vec3 f_lo, f_hi;
        brdf_range(model, m, nv, nl, lv, f_lo, f_hi);
        e.hi = f_hi * g.hi;
        e.lo = f_lo * g.lo;
    }
    if (nl.lo <= 0.0) {
        e.lo = vec3(0.0); // some lights may face away
    }
    Range s = spot_range(kind, t, point_offsets(p, t.lo, t.hi), d);
    vec3 intensity = node_intensity(t);
    e.lo = intensity * e.lo * (s.lo * (1.0 - 1e-4));
    e.hi = min(intensity * e.hi * (s.hi * (1.0 + 1e-4)), vec3(1e30));
    return e;
}

// A block of Lambert surface points (farfield.comp's block cuts): the box of their
// positions, an axis and the largest distance |n - axis| of their normals from it,
// and one of the points with its normal, where the criterion estimates the block's
// value.
struct SurfaceBlock {
    vec3 lo;
    vec3 hi;
    float diagonal;     // |hi - lo|
    vec3 axis;
    float spread;
    vec3 centre;        // a surface point of the block, and its normal
    vec3 centre_normal;
};

// Lambert's factor over the node for every point of the block: each of the node's
// lights adds I (rho_d / pi) f with f = max(0, <n,l>) att spot in [lo, hi], so the
// node adds I_node (rho_d / pi) [lo, hi] (per channel, every factor non-negative).
// <n,l> = <axis,l> + <n - axis,l> lies within the spread of <axis,l>'s range, |l|
// being 1; distances, attenuation and spot are bounded over the offsets from the
// points' box to the lights' box. Widened as bound_node is. `nearest`: the
// distance from the block's box to the node's.
Range block_factor(TreeNode t, uint kind, SurfaceBlock b, out float nearest) {
    Offsets o = Offsets(t.lo - b.hi, t.hi - b.lo);
    Range d = offset_distance(o);
    nearest = d.lo;
    Range c = offset_cos_range(b.axis, o, d);
    Range nl = Range(c.lo - b.spread, c.hi + b.spread);
    if (nl.hi <= 0.0) {
        return Range(0.0, 0.0);
    }
    float att_hi = att_at(t.att_min, t.inv_range_min, d.lo);
    float att_lo = att_at(t.att_max, t.inv_range_max, d.hi);
    Range s = spot_range(kind, t, o, d);
    float lo = max(nl.lo, 0.0) * att_lo * s.lo * (1.0 - 1e-4);
    float hi = min(min(nl.hi, 1.0) * att_hi * s.hi * (1.0 + 1e-4), 1e30);
    return Range(lo, hi);
}

#endif
