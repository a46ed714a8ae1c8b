//! CPU reference shading, written from `DESIGN.md`'s equations and independently of
//! the GLSL: it works on the scene's own types (not the GPU structs), in `f64`, and
//! returns with every pixel a bound on how far a correct `f32` GPU evaluation may
//! lie from it.
//!
//! # The tolerance, and why
//!
//! The GPU evaluates each light's term in `f32` and sums the terms in order. For a
//! term t_j = (ρ_d ⟨n,l⟩ + ρ_s s_j) · I · spot · att, with ε = 2⁻²³:
//!
//! - the diffuse part and the factors I·spot·att pass through some 30 roundings
//!   (normalize, length, division, products) with the GLSL-allowed 2.5 ulp
//!   division and inverse square root: bounded by 64ε relative;
//! - the specular power x^k: Vulkan's `pow` is `exp2(k·log2 x)`, whose `log2` may be
//!   off by 2⁻²¹ absolute near x = 1, an error k·2⁻²¹·ln 2 relative in x^k; the base
//!   x = ⟨r,v⟩ or ⟨n,h⟩ carries some 8ε absolute, which moves x^k by at most
//!   k·8ε·(its scale ρ_s·I·spot·att), since d(x^k)/dx ≤ k on [0, 1];
//! - the running sum of N terms in `f32` adds at most N·ε·Σ|t_j|;
//! - decisions the model makes with a hard edge — inside or outside a spot cone
//!   (cos θ against cos θ_L) and facing the light or not (⟨n,l⟩ against 0) — may go
//!   either way within 10⁻⁵ of the edge, where positions of magnitude ~10 give cosines
//!   good to ~10⁻⁶ in `f32`. Such a light adds its whole term to the bound.
//!
//! The sum of these is the per-pixel, per-channel tolerance. It is a float-precision
//! bound, not a convenience margin: a wrong exponent, a missing factor or a
//! mis-ordered field changes a pixel by orders of magnitude more.

use crate::gpu_types::NO_MATERIAL;
use crate::renderer::{GBuffer, ToneOperator, Tonemap};
use crate::scene::{Attenuation, Light, LightKind, Material, Scene, ShadingModel};

type V3 = [f64; 3];

fn v3(v: glam::Vec3) -> V3 {
    [v.x as f64, v.y as f64, v.z as f64]
}
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn mul(a: V3, b: V3) -> V3 {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
fn unit(a: V3) -> V3 {
    scale(a, 1.0 / norm(a))
}
fn abs3(a: V3) -> V3 {
    a.map(f64::abs)
}

const EPS32: f64 = f32::EPSILON as f64;
/// Width of the band around a hard edge (spot cone, horizon) where `f32` may decide
/// either way.
pub const EDGE_BAND: f64 = 1e-5;

/// A surface point as the lighting model sees it.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    /// Position p.
    pub p: V3,
    /// Unit normal n.
    pub n: V3,
    /// Unit direction to the viewer v.
    pub v: V3,
}

/// One light's term and the bound on a correct `f32` evaluation's distance from it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Term {
    /// The term's RGB value.
    pub value: V3,
    /// Per-channel error bound (without the summation part).
    pub bound: V3,
}

/// Direction to the light and the product spot·att (as if inside the cone), whether
/// p is inside the cone, and whether that decision is within [`EDGE_BAND`] of its edge.
struct Incidence {
    l: V3,
    factor: f64,
    inside: bool,
    spot_edge: bool,
}

fn attenuation(a: &Attenuation, d: f64) -> f64 {
    match *a {
        Attenuation::None => 1.0,
        Attenuation::InverseSquare { r_min } => 1.0 / d.max(r_min as f64).powi(2),
        Attenuation::Polynomial { a1, a2, a3 } => {
            1.0 / (a1 as f64 + a2 as f64 * d + a3 as f64 * d * d)
        }
    }
}

fn incidence(light: &Light, p: V3) -> Option<Incidence> {
    match light.kind {
        LightKind::Directional { direction } => Some(Incidence {
            l: scale(unit(v3(direction)), -1.0),
            factor: 1.0,
            inside: true,
            spot_edge: false,
        }),
        LightKind::Point { position } => {
            let to = sub(v3(position), p);
            let d = norm(to);
            (d > 0.0).then(|| Incidence {
                l: scale(to, 1.0 / d),
                factor: attenuation(&light.attenuation, d),
                inside: true,
                spot_edge: false,
            })
        }
        LightKind::Spot {
            position,
            direction,
            cutoff_degrees,
            exponent,
        } => {
            let to = sub(v3(position), p);
            let d = norm(to);
            if d == 0.0 {
                return None;
            }
            let l = scale(to, 1.0 / d);
            // θ: between the cone axis and the direction from the light to p.
            let cos_theta = -dot(unit(v3(direction)), l);
            let cos_cutoff = (cutoff_degrees as f64).to_radians().cos();
            let spot_edge = (cos_theta - cos_cutoff).abs() <= EDGE_BAND;
            let inside = cos_theta >= cos_cutoff;
            if !inside && !spot_edge {
                return None;
            }
            let spot = if exponent == 0.0 {
                1.0
            } else {
                cos_theta.max(0.0).powf(exponent as f64)
            };
            Some(Incidence {
                l,
                factor: spot * attenuation(&light.attenuation, d),
                inside,
                spot_edge,
            })
        }
    }
}

/// The term of `light` at surface `s` with material `m`, and its bound.
pub fn light_term(light: &Light, m: &Material, s: &Surface) -> Term {
    let Some(inc) = incidence(light, s.p) else {
        return Term::default();
    };
    let n_dot_l = dot(s.n, inc.l);
    let horizon_edge = n_dot_l.abs() <= EDGE_BAND;
    if n_dot_l <= 0.0 && !horizon_edge {
        return Term::default();
    }
    let (x, k) = match m.model {
        ShadingModel::Phong => {
            // r = 2n⟨n,l⟩ − l, the mirror direction of l.
            let r = sub(scale(s.n, 2.0 * n_dot_l), inc.l);
            (dot(r, s.v), m.shininess as f64)
        }
        ShadingModel::BlinnPhong => {
            let h = add(inc.l, s.v);
            let len = norm(h);
            let x = if len > 0.0 { dot(s.n, h) / len } else { 0.0 };
            (x, 4.0 * m.shininess as f64)
        }
    };
    let spec = x.max(0.0).powf(k);
    let light_scale = scale(v3(light.intensity), inc.factor);
    let diffuse = scale(mul(v3(m.diffuse), light_scale), n_dot_l.max(0.0));
    let specular_scale = mul(v3(m.specular), light_scale);
    let specular = scale(specular_scale, spec);
    let value = add(diffuse, specular);

    let mut bound = add(
        scale(abs3(diffuse), 64.0 * EPS32),
        add(
            scale(
                abs3(specular),
                64.0 * EPS32 + k * 2f64.powi(-21) * std::f64::consts::LN_2,
            ),
            scale(abs3(specular_scale), k * 8.0 * EPS32),
        ),
    );
    if inc.spot_edge || horizon_edge {
        // Either side of the edge is a correct f32 answer: the whole term may be absent.
        bound = add(bound, add(abs3(diffuse), abs3(specular_scale)));
    }
    let value = if n_dot_l > 0.0 && inc.inside {
        value
    } else {
        [0.0; 3]
    };
    Term { value, bound }
}

/// The reference image: linear RGB per pixel and its per-channel tolerance.
#[derive(Clone, Debug)]
pub struct ReferenceImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Expected linear RGB.
    pub value: Vec<[f32; 3]>,
    /// Largest distance of a correct `f32` result from `value`, per channel.
    pub tolerance: Vec<[f32; 3]>,
}

/// The full sum at one surface point: I_e + ρ_a·I_a + Σ_j terms, with its bound.
pub fn shade_point(scene: &Scene, m: &Material, s: &Surface) -> Term {
    let base = add(v3(m.emission), mul(v3(m.ambient), v3(scene.ambient)));
    let mut sum = base;
    let mut bound = scale(abs3(base), 4.0 * EPS32);
    let mut magnitude = abs3(base);
    for light in &scene.lights {
        let t = light_term(light, m, s);
        sum = add(sum, t.value);
        bound = add(bound, t.bound);
        magnitude = add(magnitude, add(abs3(t.value), t.bound));
    }
    let n = scene.lights.len() as f64 + 2.0;
    bound = add(bound, scale(magnitude, n * EPS32));
    Term { value: sum, bound }
}

/// Shades a G-buffer read back from the GPU with `scene`'s materials and lights.
pub fn shade_gbuffer(scene: &Scene, gbuffer: &GBuffer, width: u32, height: u32) -> ReferenceImage {
    let eye = v3(scene.camera.position);
    let count = (width as usize) * (height as usize);
    let mut value = Vec::with_capacity(count);
    let mut tolerance = Vec::with_capacity(count);
    let background = scene.background.to_array();
    for i in 0..count {
        let pos = gbuffer.position[i];
        let mat = gbuffer.material[i];
        if pos[3] == 0.0 || mat == NO_MATERIAL || mat as usize >= scene.materials.len() {
            value.push(background);
            tolerance.push([0.0; 3]);
            continue;
        }
        let p = [pos[0] as f64, pos[1] as f64, pos[2] as f64];
        let nr = gbuffer.normal[i];
        let s = Surface {
            p,
            n: unit([nr[0] as f64, nr[1] as f64, nr[2] as f64]),
            v: unit(sub(eye, p)),
        };
        let t = shade_point(scene, &scene.materials[mat as usize], &s);
        value.push(t.value.map(|x| x as f32));
        // The final f32 rounding of the stored value is one more ulp.
        tolerance.push([0, 1, 2].map(|c| (t.bound[c] + t.value[c].abs() * EPS32) as f32));
    }
    ReferenceImage {
        width,
        height,
        value,
        tolerance,
    }
}

/// sRGB encoding (IEC 61966-2-1) of a linear value in [0, 1].
pub fn srgb_encode(c: f64) -> f64 {
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The tonemap pass on the CPU: 8-bit sRGB of a linear HDR value.
pub fn tonemap(rgb: [f32; 3], t: &Tonemap) -> [u8; 3] {
    rgb.map(|c| {
        let y = (c as f64 * t.exposure as f64).max(0.0);
        let y = match t.operator {
            ToneOperator::Clamp => y,
            ToneOperator::Reinhard => y / (1.0 + y),
        };
        (srgb_encode(y.clamp(0.0, 1.0)) * 255.0).round() as u8
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn surface_up() -> Surface {
        Surface {
            p: [0.0; 3],
            n: [0.0, 1.0, 0.0],
            v: [0.0, 1.0, 0.0],
        }
    }

    fn matte() -> Material {
        Material {
            specular: Vec3::ZERO,
            ..Material::plastic("m", Vec3::splat(0.5), 0.0, 1.0)
        }
    }

    #[test]
    fn lambert_cosine_law() {
        let m = matte();
        for deg in [0.0f32, 30.0, 60.0, 89.0] {
            let dir = Vec3::new(deg.to_radians().sin(), -deg.to_radians().cos(), 0.0);
            let t = light_term(&Light::directional(dir, Vec3::ONE), &m, &surface_up());
            let expected = 0.5 * (deg as f64).to_radians().cos();
            assert!(
                (t.value[0] - expected).abs() < 1e-6,
                "{deg}°: {} vs {expected}",
                t.value[0]
            );
        }
    }

    #[test]
    fn facing_away_gets_nothing() {
        let m = Material::plastic("m", Vec3::ONE, 1.0, 1.0);
        let t = light_term(&Light::directional(Vec3::Y, Vec3::ONE), &m, &surface_up());
        assert_eq!(t.value, [0.0; 3]);
    }

    #[test]
    fn attenuation_forms() {
        let m = matte();
        let at = |a| {
            light_term(
                &Light::point(Vec3::new(0.0, 2.0, 0.0), Vec3::ONE, a),
                &m,
                &surface_up(),
            )
            .value[0]
        };
        assert!((at(Attenuation::None) - 0.5).abs() < 1e-12);
        assert!((at(Attenuation::InverseSquare { r_min: 0.1 }) - 0.5 / 4.0).abs() < 1e-12);
        assert!((at(Attenuation::InverseSquare { r_min: 4.0 }) - 0.5 / 16.0).abs() < 1e-12);
        let poly = Attenuation::Polynomial {
            a1: 1.0,
            a2: 0.5,
            a3: 0.25,
        };
        assert!((at(poly) - 0.5 / (1.0 + 1.0 + 1.0)).abs() < 1e-12);
    }

    #[test]
    fn spot_cone_and_falloff() {
        let m = matte();
        let spot = |x: f32| {
            let l = Light::spot(
                Vec3::new(0.0, 1.0, 0.0),
                -Vec3::Y,
                30.0,
                2.0,
                Vec3::ONE,
                Attenuation::None,
            );
            let s = Surface {
                p: [x as f64, 0.0, 0.0],
                ..surface_up()
            };
            light_term(&l, &m, &s).value[0]
        };
        // On the axis: cos θ = 1.
        assert!((spot(0.0) - 0.5).abs() < 1e-12);
        // θ = 20°: cos²θ · ⟨n,l⟩ (= cos θ) · ρ_d.
        let x = 20f32.to_radians().tan();
        let c = 20f64.to_radians().cos();
        assert!((spot(x) - 0.5 * c * c * c).abs() < 1e-6);
        // θ = 40° is outside the 30° cone.
        assert_eq!(spot(40f32.to_radians().tan()), 0.0);
    }

    #[test]
    fn phong_peak_in_mirror_direction() {
        let m = Material::plastic("m", Vec3::ZERO, 1.0, 50.0);
        let l = Light::directional(Vec3::new(-1.0, -1.0, 0.0), Vec3::ONE);
        let at = |vx: f64| {
            let v = unit([vx, 1.0, 0.0]);
            light_term(&l, &m, &Surface { v, ..surface_up() }).value[0]
        };
        // The mirror direction of l = (1,1,0)/√2 is v = (−1,1,0)/√2.
        let peak = at(-1.0);
        assert!((peak - 1.0).abs() < 1e-9, "peak {peak}");
        assert!(at(-0.8) < peak && at(-1.2) < peak);
    }

    #[test]
    fn tonemap_encodes_srgb() {
        let t = Tonemap::default();
        assert_eq!(tonemap([0.0, 1.0, 2.0], &t), [0, 255, 255]);
        // Linear 18 % grey is sRGB 0.461, i.e. 117.6 of 255.
        assert_eq!(tonemap([0.18, 0.0, 0.0], &t)[0], 118);
        let r = Tonemap {
            operator: ToneOperator::Reinhard,
            exposure: 1.0,
        };
        // Reinhard maps 1 to 1/2, sRGB-encoded as 188.
        assert_eq!(tonemap([1.0, 0.0, 0.0], &r)[0], 188);
    }
}
