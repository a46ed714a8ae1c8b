//! Every reflection model on the GPU against the CPU reference, under every light
//! type, on the test device with validation on.

use crate::common;

use common::*;
use glam::Vec3;
use lightsum::scene::{metal_f0, Attenuation, Light, Material, ShadingModel};

fn lights() -> Vec<Light> {
    vec![
        Light::point(
            Vec3::new(2.0, 2.5, 2.0),
            Vec3::new(6.0, 5.5, 5.0),
            Attenuation::InverseSquare { r_min: 0.2 },
        ),
        Light::directional(Vec3::new(-0.6, -1.0, -0.4), Vec3::new(0.4, 0.5, 0.8)),
        Light::spot(
            Vec3::new(-2.0, 3.0, 1.0),
            Vec3::new(2.0, -2.5, -1.0),
            20.0,
            3.0,
            Vec3::splat(12.0),
            Attenuation::Polynomial {
                a1: 1.0,
                a2: 0.1,
                a3: 0.3,
            },
        ),
        Light::spot_smooth(
            Vec3::new(0.5, 4.0, 2.5),
            Vec3::new(-0.5, -3.5, -2.5),
            8.0,
            18.0,
            Vec3::new(9.0, 6.0, 3.0),
            Attenuation::None,
        ),
    ]
}

fn check(name: &str, ground: Material, sphere: Material) {
    with_renderer(|r| {
        let mut scene = stage(ground, sphere);
        scene.lights = lights();
        let (frame, cmp) = render_and_compare(r, name, &scene, 96, 72);
        assert!(
            lit_fraction(&frame, 0.1) > 0.4,
            "{name}: too dark to test anything"
        );
        eprintln!("{name}: worst |gpu-ref|/tolerance = {:.3}", cmp.worst_ratio);
    });
}

#[test]
fn lambert() {
    check(
        "lambert",
        Material::lambert("ground", Vec3::splat(0.6)),
        Material::lambert("sphere", Vec3::new(0.9, 0.3, 0.2)),
    );
}

#[test]
fn cook_torrance_ggx_rough_and_smooth() {
    for alpha in [0.08, 0.35, 0.9] {
        check(
            &format!("ct_ggx_{alpha}"),
            Material::cook_torrance("ground", Vec3::splat(0.5), Vec3::splat(0.04), alpha, true),
            Material::cook_torrance(
                "gold",
                Vec3::ZERO,
                metal_f0::GOLD.as_dvec3().as_vec3(),
                alpha,
                true,
            ),
        );
    }
}

#[test]
fn cook_torrance_beckmann_rough_and_smooth() {
    for alpha in [0.08, 0.35, 0.9] {
        check(
            &format!("ct_beckmann_{alpha}"),
            Material::cook_torrance("ground", Vec3::splat(0.5), Vec3::splat(0.04), alpha, false),
            Material::cook_torrance("copper", Vec3::ZERO, metal_f0::COPPER, alpha, false),
        );
    }
}

#[test]
fn ward_isotropic_and_anisotropic() {
    for (ax, ay) in [(0.2, 0.2), (0.05, 0.4), (0.5, 0.08)] {
        check(
            &format!("ward_{ax}_{ay}"),
            Material::ward("ground", Vec3::splat(0.4), Vec3::splat(0.3), ax, ay),
            Material::ward(
                "brushed",
                Vec3::new(0.1, 0.1, 0.12),
                Vec3::splat(0.8),
                ax,
                ay,
            ),
        );
    }
}

#[test]
fn gltf_metallic_roughness() {
    for (metallic, roughness) in [(0.0, 0.5), (1.0, 0.3), (0.5, 0.8), (1.0, 0.0)] {
        check(
            &format!("gltf_{metallic}_{roughness}"),
            Material::gltf("ground", Vec3::splat(0.6), 0.0, 0.7),
            Material::gltf("ball", Vec3::new(0.9, 0.6, 0.2), metallic, roughness),
        );
    }
}

#[test]
fn seed_models_under_smooth_spots() {
    for model in [ShadingModel::Phong, ShadingModel::BlinnPhong] {
        check(
            &format!("seed_{model:?}"),
            Material::plastic("ground", Vec3::splat(0.5), 0.2, 8.0).with_model(model),
            Material::metal("gold", metal_f0::GOLD, 40.0).with_model(model),
        );
    }
}

/// Anisotropy follows the tangent frame: swapping α_x and α_y changes the image.
#[test]
fn ward_anisotropy_is_oriented() {
    with_renderer(|r| {
        let render = |r: &mut lightsum::Renderer, ax, ay| {
            let mut scene = stage(
                Material::lambert("ground", Vec3::splat(0.3)),
                Material::ward("brushed", Vec3::ZERO, Vec3::ONE, ax, ay),
            );
            scene.lights = lights();
            render_and_compare(r, &format!("ward_orient_{ax}_{ay}"), &scene, 64, 48).0
        };
        let a = render(r, 0.05, 0.4);
        let b = render(r, 0.4, 0.05);
        let diff: f32 = a
            .hdr
            .iter()
            .zip(&b.hdr)
            .map(|(p, q)| (p[0] - q[0]).abs())
            .sum();
        let total: f32 = a.hdr.iter().map(|p| p[0]).sum();
        assert!(
            diff > 0.05 * total,
            "swapping α_x and α_y should move the highlight: {diff} vs {total}"
        );
    });
}
