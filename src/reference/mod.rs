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
//! - the physically based models add what [`brdf::eval`] derives for each: the
//!   peaked GGX lobe's 32ε/(cos²θ_h(α²−1)+1), the exponentials of Beckmann and Ward
//!   (3 + 2|x| ulp plus their argument's error times |x|), 32 ε absolute on every
//!   Fresnel weight (whose (1 − v·h)⁵ loses its relative precision near v·h = 1), and
//!   the whole lobe where ⟨n,v⟩ or ⟨n,h⟩ is within 10⁻⁵ of 0 (lobe on or off).
//!
//! The sum of these is the per-pixel, per-channel tolerance. It is a float-precision
//! bound, not a convenience margin: a wrong exponent, a missing factor or a
//! mis-ordered field changes a pixel by orders of magnitude more.

use crate::gpu_types::NO_MATERIAL;
use crate::renderer::{GBuffer, ToneOperator, Tonemap};
use crate::scene::{Attenuation, Light, LightKind, Material, Scene, ShadingModel};
use glam::DVec3;

pub mod brdf;
#[cfg(test)]
mod properties;
pub mod surface;
pub mod texture;

pub use brdf::Frame;

const EPS32: f64 = f32::EPSILON as f64;
/// Width of the band around a hard edge (spot cone, horizon) where `f32` may decide
/// either way.
pub const EDGE_BAND: f64 = 1e-5;

/// A surface point as the lighting model sees it.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    /// Position p.
    pub p: DVec3,
    /// Shading frame; `frame.n` is the unit normal.
    pub frame: Frame,
    /// Unit direction to the viewer v.
    pub v: DVec3,
}

impl Surface {
    /// A surface at `p` with normal `n` (made unit), tangent frame from `tangent`
    /// (xyz; w the handedness) as the shade pass builds it, seen by `camera`.
    pub fn new(p: DVec3, n: DVec3, tangent: [f32; 4], camera: &crate::scene::Camera) -> Self {
        let n = n.normalize();
        let eye = camera.position.as_dvec3();
        let v = match camera.orthographic {
            Some(_) => (eye - camera.target.as_dvec3()).normalize(),
            None => (eye - p).normalize(),
        };
        Self {
            p,
            frame: shading_frame(n, tangent),
            v,
        }
    }
}

/// The tangent frame: x = the tangent made orthogonal to n, y = w·(n × x); without a
/// tangent, the basis of Duff et al., "Building an Orthonormal Basis, Revisited"
/// (JCGT 2017), which the shader uses too.
pub fn shading_frame(n: DVec3, tangent: [f32; 4]) -> Frame {
    let t = DVec3::new(tangent[0] as f64, tangent[1] as f64, tangent[2] as f64);
    let t = t - n * n.dot(t);
    if t.length_squared() > 1e-12 {
        let x = t.normalize();
        let w = if tangent[3] < 0.0 { -1.0 } else { 1.0 };
        Frame {
            n,
            x,
            y: n.cross(x) * w,
        }
    } else {
        let s = if n.z >= 0.0 { 1.0 } else { -1.0 };
        let a = -1.0 / (s + n.z);
        let b = n.x * n.y * a;
        let x = DVec3::new(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
        Frame {
            n,
            x,
            y: n.cross(x),
        }
    }
}

/// One light's term and the bound on a correct `f32` evaluation's distance from it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Term {
    /// The term's RGB value.
    pub value: DVec3,
    /// Per-channel error bound (without the summation part).
    pub bound: DVec3,
}

/// Direction to the light, the product spot·att (as if inside the cone), whether p
/// is inside the cone, and whether that decision is within [`EDGE_BAND`] of its edge.
struct Incidence {
    l: DVec3,
    factor: f64,
    /// Relative error of `factor` in f32 beyond the 64 ε of every term.
    factor_rel: f64,
    inside: bool,
    spot_edge: bool,
}

/// att(d) of DESIGN.md.
pub fn attenuation(a: &Attenuation, d: f64) -> f64 {
    match *a {
        Attenuation::None => 1.0,
        Attenuation::InverseSquare { r_min } => 1.0 / d.max(r_min as f64).powi(2),
        Attenuation::Windowed { r_min, range } => {
            let window = (1.0 - (d / range as f64).powi(4)).clamp(0.0, 1.0);
            window / d.max(r_min as f64).powi(2)
        }
        Attenuation::Polynomial { a1, a2, a3 } => {
            1.0 / (a1 as f64 + a2 as f64 * d + a3 as f64 * d * d)
        }
    }
}

fn incidence(light: &Light, p: DVec3) -> Option<Incidence> {
    let towards = |position: glam::Vec3| {
        let to = position.as_dvec3() - p;
        let d = to.length();
        (d > 0.0).then(|| (to / d, d))
    };
    match light.kind {
        LightKind::Directional { direction } => Some(Incidence {
            l: -direction.as_dvec3().normalize(),
            factor: 1.0,
            factor_rel: 0.0,
            inside: true,
            spot_edge: false,
        }),
        LightKind::Point { position } => {
            let (l, d) = towards(position)?;
            Some(Incidence {
                l,
                factor: attenuation(&light.attenuation, d),
                factor_rel: 0.0,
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
            let (l, d) = towards(position)?;
            let att = attenuation(&light.attenuation, d);
            spot_incidence(l, att, direction, cutoff_degrees, exponent)
        }
        LightKind::SpotSmooth {
            position,
            direction,
            inner_degrees,
            outer_degrees,
        } => {
            let (l, d) = towards(position)?;
            let att = attenuation(&light.attenuation, d);
            smooth_spot_incidence(l, att, direction, inner_degrees, outer_degrees)
        }
    }
}

/// A spot light's incidence from direction `l` to the light, attenuated by `att`:
/// cos^k θ inside a hard cone.
fn spot_incidence(
    l: DVec3,
    att: f64,
    direction: glam::Vec3,
    cutoff_degrees: f32,
    exponent: f32,
) -> Option<Incidence> {
    // θ: between the cone axis and the direction from the light to p.
    let cos_theta = direction.as_dvec3().normalize().dot(-l);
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
        factor: spot * att,
        factor_rel: 0.0,
        inside,
        spot_edge,
    })
}

/// A smooth spot light's incidence from direction `l` to the light, attenuated by
/// `att`: a ramp from the outer cone to the inner one.
fn smooth_spot_incidence(
    l: DVec3,
    att: f64,
    direction: glam::Vec3,
    inner_degrees: f32,
    outer_degrees: f32,
) -> Option<Incidence> {
    let cos_theta = direction.as_dvec3().normalize().dot(-l);
    let cos_outer = (outer_degrees as f64).to_radians().cos();
    let cos_inner = (inner_degrees as f64).to_radians().cos();
    // KHR_lights_punctual's reference: scale 1 / max(cos_inner − cos_outer, 0.001),
    // then the square of the clamped ramp.
    let width = (cos_inner - cos_outer).max(0.001);
    let t = ((cos_theta - cos_outer) / width).clamp(0.0, 1.0);
    // cos θ − cos θ_outer cancels near the outer edge: its ~32ε absolute error
    // (cos θ, and the host's f32 cosines) becomes 32ε/width in t, 2δt/t in t².
    let delta_t = 32.0 * EPS32 / width;
    (t > 0.0).then(|| Incidence {
        l,
        factor: t * t * att,
        factor_rel: if t < 1.0 {
            2.0 * delta_t / t + (delta_t / t).powi(2)
        } else {
            0.0
        },
        inside: true,
        spot_edge: false,
    })
}

/// The term of `light` at surface `s` with material `m`, and its bound.
pub fn light_term(light: &Light, m: &Material, s: &Surface) -> Term {
    let Some(inc) = incidence(light, s.p) else {
        return Term::default();
    };
    let n = s.frame.n;
    let n_dot_l = n.dot(inc.l);
    let horizon_edge = n_dot_l.abs() <= EDGE_BAND;
    if n_dot_l <= 0.0 && !horizon_edge {
        return Term::default();
    }
    let radiance = light.intensity.as_dvec3() * inc.factor;
    let (value, mut bound, whole) = if m.model.is_physically_based() {
        let e = brdf::eval(m, &s.frame, inc.l, s.v);
        let value = e.f * radiance * n_dot_l.max(0.0);
        let whole = (e.f + e.abs) * radiance * n_dot_l.abs();
        (
            value,
            value.abs() * 64.0 * EPS32 + e.abs * radiance * n_dot_l.abs(),
            whole,
        )
    } else {
        let (x, k) = match m.model {
            ShadingModel::BlinnPhong => {
                let h = inc.l + s.v;
                let x = if h.length_squared() > 0.0 {
                    n.dot(h.normalize())
                } else {
                    0.0
                };
                (x, 4.0 * m.shininess as f64)
            }
            // r = 2n⟨n,l⟩ − l, the mirror direction of l.
            _ => ((2.0 * n_dot_l * n - inc.l).dot(s.v), m.shininess as f64),
        };
        let diffuse = m.diffuse.as_dvec3() * radiance * n_dot_l.max(0.0);
        let specular_scale = m.specular.as_dvec3() * radiance;
        let specular = specular_scale * x.max(0.0).powf(k);
        let bound = diffuse.abs() * 64.0 * EPS32
            + specular.abs() * (64.0 * EPS32 + k * 2f64.powi(-21) * std::f64::consts::LN_2)
            + specular_scale.abs() * (k * 8.0 * EPS32);
        (
            diffuse + specular,
            bound,
            diffuse.abs() + specular_scale.abs(),
        )
    };
    bound += whole * inc.factor_rel;
    if inc.spot_edge || horizon_edge {
        // Either side of the edge is a correct f32 answer: the whole term may be absent.
        bound += whole;
    }
    let value = if n_dot_l > 0.0 && inc.inside {
        value
    } else {
        DVec3::ZERO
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
    let base = m.emission.as_dvec3() + m.ambient.as_dvec3() * scene.ambient.as_dvec3();
    let mut sum = base;
    let mut bound = base.abs() * 4.0 * EPS32;
    let mut magnitude = base.abs();
    for light in &scene.lights {
        let t = light_term(light, m, s);
        sum += t.value;
        bound += t.bound;
        magnitude += t.value.abs() + t.bound;
    }
    let n = scene.lights.len() as f64 + 2.0;
    // Vulkan lets f32 denormals flush to zero: each term may lose up to 2⁻¹²⁶.
    bound += magnitude * n * EPS32 + DVec3::splat(n * 2f64.powi(-126));
    Term { value: sum, bound }
}

/// Shades a G-buffer read back from the GPU with `scene`'s materials and lights.
///
/// # Panics
/// If a G-buffer image does not hold `width`×`height` pixels.
pub fn shade_gbuffer(scene: &Scene, gbuffer: &GBuffer, width: u32, height: u32) -> ReferenceImage {
    let count = (width as usize) * (height as usize);
    for (name, len) in [
        ("position", gbuffer.position.len()),
        ("normal", gbuffer.normal.len()),
        ("material", gbuffer.material.len()),
        ("tangent", gbuffer.tangent.len()),
        ("albedo", gbuffer.albedo.len()),
        ("pbr", gbuffer.pbr.len()),
        ("emissive", gbuffer.emissive.len()),
    ] {
        assert_eq!(
            len, count,
            "G-buffer {name} has {len} pixels, not {width}×{height}"
        );
    }
    let mut value = Vec::with_capacity(count);
    let mut tolerance = Vec::with_capacity(count);
    let background = scene.background.to_array();
    let dvec = |v: [f32; 4]| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
    for i in 0..count {
        let mat = gbuffer.material[i];
        if gbuffer.position[i][3] == 0.0
            || mat == NO_MATERIAL
            || mat as usize >= scene.materials.len()
        {
            value.push(background);
            tolerance.push([0.0; 3]);
            continue;
        }
        let s = Surface::new(
            dvec(gbuffer.position[i]),
            dvec(gbuffer.normal[i]),
            gbuffer.tangent[i],
            &scene.camera,
        );
        // The G-buffer's albedo (vertex colour × texture) multiplies ρ_a and ρ_d, its
        // alpha (the occlusion) ρ_a; where written, the pbr attachment holds the
        // roughness and metallic, the emissive one what multiplies I_e.
        let m = &scene.materials[mat as usize];
        let m = surface_material(m, gbuffer, i);
        let t = shade_point(scene, &m, &s);
        value.push(t.value.as_vec3().to_array());
        // The final f32 rounding of the stored value is one more ulp.
        tolerance.push((t.bound + t.value.abs() * EPS32).as_vec3().to_array());
    }
    ReferenceImage {
        width,
        height,
        value,
        tolerance,
    }
}

/// Pixel `i`'s material: `m` with what the G-buffer holds of the surface there.
fn surface_material(m: &Material, gbuffer: &GBuffer, i: usize) -> Material {
    let albedo = gbuffer.albedo[i];
    let a = glam::Vec3::new(albedo[0], albedo[1], albedo[2]);
    let mut out = Material {
        diffuse: m.diffuse * a,
        ambient: m.ambient * a * albedo[3],
        ..m.clone()
    };
    let pbr = gbuffer.pbr[i];
    if pbr[3] > 0.5 {
        out.roughness = pbr[0];
        out.roughness_y = out.roughness;
        out.metallic = pbr[1];
    }
    let e = gbuffer.emissive[i];
    if e[3] > 0.5 {
        out.emission *= glam::Vec3::new(e[0], e[1], e[2]);
    }
    out
}

/// sRGB encoding (IEC 61966-2-1) of a linear value in [0, 1].
pub fn srgb_encode(c: f64) -> f64 {
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The exact 8-bit code of linear `c` (clamped to [0, 1]; NaN and -0.0 give 0): sRGB's
/// curve in `f64`, times 255, rounded.
pub fn srgb_byte(c: f32) -> u8 {
    (srgb_encode(f64::from(c.clamp(0.0, 1.0))) * 255.0).round() as u8
}

/// The tonemap pass on the CPU: 8-bit sRGB of a linear HDR value, with the shaders'
/// `f32` operations in their order (`tonemap.glsl`), then [`srgb_byte`] of the
/// result, which the shaders read from a table: on a device whose `f32` product and
/// quotient round as IEEE 754 asks, the same bytes.
pub fn tonemap(rgb: [f32; 3], t: &Tonemap) -> [u8; 3] {
    rgb.map(|c| {
        let y = (c * t.exposure).max(0.0);
        let y = match t.operator {
            ToneOperator::Clamp => y,
            ToneOperator::Reinhard => y / (1.0 + y),
        };
        srgb_byte(y)
    })
}
