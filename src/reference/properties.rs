//! Properties of the reference's models, from the seed and from the BRDFs' physics.

use super::brdf::{self, Frame};
use super::*;
use crate::scene::SplitMix64;
use glam::Vec3;

fn up_frame() -> Frame {
    shading_frame(DVec3::Y, [1.0, 0.0, 0.0, 1.0])
}

fn surface_up() -> Surface {
    Surface {
        p: DVec3::ZERO,
        frame: up_frame(),
        v: DVec3::Y,
    }
}

fn matte() -> Material {
    Material {
        specular: Vec3::ZERO,
        ..Material::plastic("m", Vec3::splat(0.5), 0.0, 1.0)
    }
}

/// One material of every physically based model, white where the model has a colour.
fn physically_based(alpha: f32) -> Vec<Material> {
    vec![
        Material::lambert("lambert", Vec3::ONE),
        Material::cook_torrance("ct ggx", Vec3::ONE, Vec3::splat(0.04), alpha, true),
        Material::cook_torrance("ct ggx metal", Vec3::ZERO, Vec3::ONE, alpha, true),
        Material::cook_torrance("ct beckmann", Vec3::ONE, Vec3::splat(0.04), alpha, false),
        Material::cook_torrance("ct beckmann metal", Vec3::ZERO, Vec3::ONE, alpha, false),
        Material::ward("ward", Vec3::ZERO, Vec3::ONE, alpha, alpha),
        Material::ward(
            "ward aniso",
            Vec3::ZERO,
            Vec3::ONE,
            alpha,
            (alpha * 0.25).max(0.02),
        ),
        Material::ward(
            "ward + diffuse",
            Vec3::splat(0.5),
            Vec3::splat(0.5),
            alpha,
            alpha * 0.5,
        ),
        Material::gltf("gltf dielectric", Vec3::ONE, 0.0, alpha.sqrt()),
        Material::gltf("gltf metal", Vec3::ONE, 1.0, alpha.sqrt()),
        Material::gltf("gltf half", Vec3::ONE, 0.5, alpha.sqrt()),
    ]
}

fn random_unit_above(rng: &mut SplitMix64, n: DVec3) -> DVec3 {
    loop {
        let v = DVec3::new(
            rng.range(-1.0, 1.0) as f64,
            rng.range(-1.0, 1.0) as f64,
            rng.range(-1.0, 1.0) as f64,
        );
        let len2 = v.length_squared();
        if len2 > 1e-4 && len2 <= 1.0 {
            let v = v / len2.sqrt();
            return if v.dot(n) > 0.0 {
                v
            } else {
                v - 2.0 * v.dot(n) * n
            };
        }
    }
}

#[test]
fn lambert_cosine_law() {
    for m in [matte(), Material::lambert("l", Vec3::splat(0.5))] {
        let scale = if m.model == ShadingModel::Lambert {
            1.0 / std::f64::consts::PI
        } else {
            1.0
        };
        for deg in [0.0f32, 30.0, 60.0, 89.0] {
            let dir = Vec3::new(deg.to_radians().sin(), -deg.to_radians().cos(), 0.0);
            let t = light_term(&Light::directional(dir, Vec3::ONE), &m, &surface_up());
            let expected = 0.5 * scale * (deg as f64).to_radians().cos();
            assert!(
                (t.value.x - expected).abs() < 1e-6,
                "{:?} {deg}°: {} vs {expected}",
                m.model,
                t.value.x
            );
        }
    }
}

#[test]
fn no_light_reaches_a_surface_facing_away() {
    let mut models = physically_based(0.3);
    models.push(Material::plastic("phong", Vec3::ONE, 1.0, 1.0));
    models
        .push(Material::plastic("blinn", Vec3::ONE, 1.0, 1.0).with_model(ShadingModel::BlinnPhong));
    for m in models {
        for dir in [Vec3::Y, Vec3::new(0.3, 0.2, 0.1)] {
            let t = light_term(&Light::directional(dir, Vec3::ONE), &m, &surface_up());
            assert_eq!(t.value, DVec3::ZERO, "{}", m.name);
        }
    }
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
        .value
        .x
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
fn directional_lights_do_not_attenuate() {
    let m = matte();
    // Whatever attenuation a directional light is given, and wherever the point is.
    let mut light = Light::directional(-Vec3::Y, Vec3::ONE);
    light.attenuation = Attenuation::InverseSquare { r_min: 0.01 };
    for x in [0.0, 10.0, 1000.0] {
        let s = Surface {
            p: DVec3::new(x, -x, 0.0),
            ..surface_up()
        };
        assert!((light_term(&light, &m, &s).value.x - 0.5).abs() < 1e-12);
    }
}

#[test]
fn spot_is_zero_outside_the_cone_and_cos_k_inside() {
    let m = matte();
    let at = |light: &Light, x: f32| {
        let s = Surface {
            p: DVec3::new(x as f64, 0.0, 0.0),
            ..surface_up()
        };
        light_term(light, &m, &s).value.x
    };
    let seed = Light::spot(Vec3::Y, -Vec3::Y, 30.0, 2.0, Vec3::ONE, Attenuation::None);
    assert!((at(&seed, 0.0) - 0.5).abs() < 1e-12);
    // θ = 20°: cos²θ (spot) · cos θ (⟨n,l⟩) · ρ_d.
    let c = 20f64.to_radians().cos();
    assert!((at(&seed, 20f32.to_radians().tan()) - 0.5 * c * c * c).abs() < 1e-6);
    for deg in [30.5f32, 40.0, 80.0] {
        assert_eq!(at(&seed, deg.to_radians().tan()), 0.0, "{deg}°");
    }
    let smooth = Light::spot_smooth(Vec3::Y, -Vec3::Y, 10.0, 30.0, Vec3::ONE, Attenuation::None);
    let c5 = 5f64.to_radians().cos();
    assert!(
        (at(&smooth, 5f32.to_radians().tan()) - 0.5 * c5).abs() < 1e-6,
        "inside the inner cone: full"
    );
    assert_eq!(
        at(&smooth, 31f32.to_radians().tan()),
        0.0,
        "outside the outer cone: zero"
    );
    let c20 = 20f64.to_radians().cos();
    let t =
        (c20 - 30f64.to_radians().cos()) / (10f64.to_radians().cos() - 30f64.to_radians().cos());
    assert!((at(&smooth, 20f32.to_radians().tan()) - 0.5 * c20 * t * t).abs() < 1e-6);
}

#[test]
fn phong_peak_lies_in_the_mirror_direction() {
    let m = Material::plastic("m", Vec3::ZERO, 1.0, 50.0);
    let l = Light::directional(Vec3::new(-1.0, -1.0, 0.0), Vec3::ONE);
    let at = |vx: f64| {
        let v = DVec3::new(vx, 1.0, 0.0).normalize();
        light_term(&l, &m, &Surface { v, ..surface_up() }).value.x
    };
    // The mirror direction of l = (1,1,0)/√2 is v = (−1,1,0)/√2: the peak, 1.
    let peak = at(-1.0);
    assert!((peak - 1.0).abs() < 1e-9, "peak {peak}");
    for vx in [-0.8, -0.9, -1.1, -1.25, 0.0] {
        assert!(at(vx) < peak);
    }
}

/// The seed: with h the half vector, β = ∠(n, h) equals α/2 = ∠(r, v)/2 when v, l,
/// n, r are coplanar and exceeds it otherwise, and cos α ≈ cos⁴ β, so Blinn-Phong
/// with 4k approximates Phong with k (equal at the peak).
#[test]
fn blinn_phong_half_angle_relation() {
    let mut rng = SplitMix64::new(3);
    let n = DVec3::Y;
    let angles = |l: DVec3, v: DVec3| {
        let r = 2.0 * n.dot(l) * n - l;
        let h = (l + v).normalize();
        (
            r.dot(v).clamp(-1.0, 1.0).acos(),
            n.dot(h).clamp(-1.0, 1.0).acos(),
        )
    };
    for _ in 0..1000 {
        let l = random_unit_above(&mut rng, n);
        let v = random_unit_above(&mut rng, n);
        let (alpha, beta) = angles(l, v);
        assert!(beta >= alpha / 2.0 - 1e-9, "β {beta} < α/2 {alpha}");
        // Coplanar: v in the plane of n and l, on the other side.
        let in_plane = (l - n * n.dot(l)).normalize();
        let phi = rng.range(0.05, 1.5) as f64;
        let v = n * phi.cos() - in_plane * phi.sin();
        let (alpha, beta) = angles(l, v);
        assert!(
            (beta - alpha / 2.0).abs() < 1e-9,
            "coplanar: β {beta} vs α/2 {}",
            alpha / 2.0
        );
    }
    // Intensities: equal at the peak, within 1 % of each other for small α.
    let phong = Material::plastic("p", Vec3::ZERO, 1.0, 20.0);
    let blinn = phong.clone().with_model(ShadingModel::BlinnPhong);
    let light = Light::directional(Vec3::new(-0.3, -1.0, 0.0), Vec3::ONE);
    let l = DVec3::new(0.3, 1.0, 0.0).normalize();
    for offset in [0.0, 0.02, 0.05] {
        let mirror = 2.0 * n.dot(l) * n - l;
        let v = (mirror + DVec3::new(0.0, 0.0, offset)).normalize();
        let s = Surface { v, ..surface_up() };
        let (p, b) = (
            light_term(&light, &phong, &s).value.x,
            light_term(&light, &blinn, &s).value.x,
        );
        assert!(
            (p - b).abs() <= 0.01 * p.max(b),
            "offset {offset}: phong {p} vs blinn {b}"
        );
    }
}

#[test]
fn channels_are_independent() {
    let mut models = physically_based(0.4);
    models.push(Material::plastic(
        "phong",
        Vec3::new(0.2, 0.5, 0.8),
        0.5,
        10.0,
    ));
    let s = Surface {
        v: DVec3::new(0.3, 1.0, 0.2).normalize(),
        ..surface_up()
    };
    for mut m in models {
        m.diffuse = Vec3::new(0.2, 0.5, 0.8) * m.diffuse.max_element().min(1.0);
        let light = |i: Vec3| Light::point(Vec3::new(1.0, 2.0, 0.5), i, Attenuation::None);
        let base = light_term(&light(Vec3::ONE), &m, &s).value;
        // Doubling the red of the light doubles red and leaves green and blue.
        let red = light_term(&light(Vec3::new(2.0, 1.0, 1.0)), &m, &s).value;
        assert!(
            (red.x - 2.0 * base.x).abs() < 1e-12 && red.y == base.y && red.z == base.z,
            "{}",
            m.name
        );
    }
}

#[test]
fn physically_based_brdfs_are_reciprocal_and_non_negative() {
    let mut rng = SplitMix64::new(11);
    let frame = shading_frame(DVec3::new(0.2, 1.0, -0.1).normalize(), [1.0, 0.3, 0.0, 1.0]);
    for alpha in [0.05, 0.3, 1.0] {
        for m in physically_based(alpha) {
            for _ in 0..2000 {
                let l = random_unit_above(&mut rng, frame.n);
                let v = random_unit_above(&mut rng, frame.n);
                let a = brdf::eval(&m, &frame, l, v).f;
                let b = brdf::eval(&m, &frame, v, l).f;
                assert!(a.min_element() >= 0.0, "{} negative: {a}", m.name);
                assert!(
                    (a - b).abs().max_element() <= 1e-9 * a.max_element().max(1.0),
                    "{}: f(l,v) {a} ≠ f(v,l) {b}",
                    m.name
                );
            }
        }
    }
}

/// Samples l for directional-albedo estimates: half the samples cosine-weighted, half
/// from reflecting v about a half vector drawn from the anisotropic Beckmann
/// distribution of roughness (α_x, α_y) (Ward's 1992 sampling formulas); combined
/// with the balance heuristic, so both diffuse and peaked lobes converge.
struct AlbedoSampler {
    ax: f64,
    ay: f64,
}

impl AlbedoSampler {
    /// pdf of the half-vector technique, over solid angle of l.
    fn pdf_lobe(&self, fr: &Frame, v: DVec3, l: DVec3) -> f64 {
        let h = (l + v).normalize();
        let c = h.dot(fr.n);
        let v_h = v.dot(h);
        if c <= 0.0 || v_h <= 0.0 {
            return 0.0;
        }
        let (hx, hy) = (h.dot(fr.x), h.dot(fr.y));
        let e = ((hx / self.ax).powi(2) + (hy / self.ay).powi(2)) / (c * c);
        let d = (-e).exp() / (std::f64::consts::PI * self.ax * self.ay * c.powi(4));
        d * c / (4.0 * v_h)
    }

    fn pdf_cos(fr: &Frame, l: DVec3) -> f64 {
        fr.n.dot(l).max(0.0) / std::f64::consts::PI
    }

    /// l for uniform (u1, u2), by the technique `lobe`.
    fn sample(&self, fr: &Frame, v: DVec3, u1: f64, u2: f64, lobe: bool) -> DVec3 {
        use std::f64::consts::TAU;
        if lobe {
            let phi = (self.ay / self.ax * (TAU * u2).tan()).atan()
                + if u2 > 0.25 && u2 <= 0.75 {
                    std::f64::consts::PI
                } else {
                    0.0
                };
            let (cp, sp) = (phi.cos(), phi.sin());
            let tan2 = -(1.0 - u1).max(1e-300).ln()
                / (cp * cp / (self.ax * self.ax) + sp * sp / (self.ay * self.ay));
            let cos_t = 1.0 / (1.0 + tan2).sqrt();
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let h = fr.x * (sin_t * cp) + fr.y * (sin_t * sp) + fr.n * cos_t;
            2.0 * v.dot(h) * h - v
        } else {
            let r = u1.sqrt();
            let phi = TAU * u2;
            fr.x * (r * phi.cos()) + fr.y * (r * phi.sin()) + fr.n * (1.0 - u1).max(0.0).sqrt()
        }
    }
}

/// Directional albedo E(v) = ∫ f_r(l, v) ⟨n,l⟩ dω_l of white materials of every
/// physically based model, for α in {0.1, 0.3, 0.6, 1} and view angles 0°, 30°, 60°,
/// 85°, estimated with N = 2 × 256² stratified samples (see [`AlbedoSampler`]). The
/// estimate's standard error s comes from the samples; the test asserts E − 4s ≤ 1
/// (a 4σ bound: a model exceeding 1 by more than 4s fails) and s < 0.01, so the bound
/// means something.
///
/// The classic models are exempt: in the seed's convention (no 1/π) ρ_d = 1 already
/// reflects π times the incoming energy, and the Phong lobe is not normalised.
///
/// The glTF 2.0 BRDF (Appendix B) is tested as the specification defines it, and
/// it conserves energy for metals and for dielectrics seen within 30° of the normal.
/// For white dielectrics seen at grazing angles it does not — its diffuse weight
/// 1 − F(v·h) does not account for what the specular lobe takes at grazing (measured
/// here: 1.025 at 60° and 1.27 at 85° with α = 0.1). The test pins that excess so a
/// change in it is noticed, and lightsum keeps the specification's BRDF exact.
#[test]
fn energy_conservation_of_white_materials() {
    const SIDE: u32 = 256;
    let frame = up_frame();
    let mut rng = SplitMix64::new(5);
    for alpha in [0.1f32, 0.3, 0.6, 1.0] {
        for m in physically_based(alpha) {
            let (ax, ay) = match m.model {
                ShadingModel::Ward => (m.roughness as f64, m.roughness_y as f64),
                ShadingModel::Gltf => (
                    (m.roughness as f64).powi(2).max(1e-3),
                    (m.roughness as f64).powi(2).max(1e-3),
                ),
                _ => (m.roughness as f64, m.roughness as f64),
            };
            let sampler = AlbedoSampler { ax, ay };
            for view_deg in [0.0f64, 30.0, 60.0, 85.0] {
                let v = DVec3::new(
                    view_deg.to_radians().sin(),
                    view_deg.to_radians().cos(),
                    0.0,
                );
                let (mut sum, mut sum2, mut n) = (0.0, 0.0, 0.0);
                for lobe in [false, true] {
                    for i in 0..SIDE {
                        for j in 0..SIDE {
                            let u1 = (i as f64 + rng.next_f32() as f64) / SIDE as f64;
                            let u2 = (j as f64 + rng.next_f32() as f64) / SIDE as f64;
                            let l = sampler.sample(&frame, v, u1, u2, lobe);
                            let cos_l = frame.n.dot(l);
                            let x = if cos_l > 0.0 {
                                let pdf = 0.5 * AlbedoSampler::pdf_cos(&frame, l)
                                    + 0.5 * sampler.pdf_lobe(&frame, v, l);
                                // Green channel: every material here is white or grey.
                                brdf::eval(&m, &frame, l, v).f.y * cos_l / pdf
                            } else {
                                0.0
                            };
                            sum += x;
                            sum2 += x * x;
                            n += 1.0;
                        }
                    }
                }
                let e = sum / n;
                let se = ((sum2 / n - e * e).max(0.0) / n).sqrt();
                assert!(
                    se < 0.01,
                    "{} α={alpha} θv={view_deg}: standard error {se} too large",
                    m.name
                );
                let gltf_grazing_dielectric =
                    m.model == ShadingModel::Gltf && m.metallic < 1.0 && view_deg > 30.0;
                if !gltf_grazing_dielectric {
                    assert!(
                        e - 4.0 * se <= 1.0,
                        "{} α={alpha} θv={view_deg}: albedo {e} ± {se} exceeds 1",
                        m.name
                    );
                } else if m.metallic == 0.0 && alpha == 0.1 && view_deg == 85.0 {
                    assert!(
                        (1.2..1.33).contains(&e),
                        "glTF's known grazing excess changed: {e}"
                    );
                }
                if m.model == ShadingModel::Lambert {
                    assert!(
                        (e - 1.0).abs() < 4.0 * se + 1e-3,
                        "white Lambert reflects everything: {e}"
                    );
                }
            }
        }
    }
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
