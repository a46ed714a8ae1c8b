//! Measures each reflection model's GPU cost per light-pixel pair relative to
//! Blinn-Phong: a plane filling the view, lit by N unattenuated point lights above it
//! (so every light reaches every pixel), timed by the shade pass's GPU timestamps.
//!
//! cargo run --release --example model_cost -- [LIGHTS] [SIZE] [FRAMES]

use glam::{Mat4, Vec3};
use lightsum::scene::*;
use lightsum::ContextOptions;
use lightsum::{RenderSettings, Renderer, Scene};

fn main() -> Result<(), lightsum::Error> {
    let args: Vec<u32> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numbers"))
        .collect();
    let lights = *args.first().unwrap_or(&1024) as usize;
    let size = *args.get(1).unwrap_or(&256);
    let frames = *args.get(2).unwrap_or(&5) as usize;

    let models = [
        (
            "Blinn-Phong",
            Material::plastic("m", Vec3::splat(0.5), 0.5, 16.0)
                .with_model(ShadingModel::BlinnPhong),
        ),
        ("Phong", Material::plastic("m", Vec3::splat(0.5), 0.5, 16.0)),
        ("Lambert", Material::lambert("m", Vec3::splat(0.5))),
        (
            "Cook-Torrance GGX",
            Material::cook_torrance("m", Vec3::splat(0.5), Vec3::splat(0.04), 0.3, true),
        ),
        (
            "Cook-Torrance Beckmann",
            Material::cook_torrance("m", Vec3::splat(0.5), Vec3::splat(0.04), 0.3, false),
        ),
        (
            "Ward anisotropic",
            Material::ward("m", Vec3::splat(0.3), Vec3::splat(0.5), 0.1, 0.3),
        ),
        (
            "glTF metallic-roughness",
            Material::gltf("m", Vec3::splat(0.5), 0.5, 0.5),
        ),
    ];
    let mut rng = SplitMix64::new(1);
    let lights: Vec<Light> = (0..lights)
        .map(|_| {
            let p = Vec3::new(
                rng.range(-3.0, 3.0),
                rng.range(0.5, 3.0),
                rng.range(-3.0, 3.0),
            );
            Light::point(p, Vec3::splat(1.0 / 1024.0), Attenuation::None)
        })
        .collect();

    let mut renderer = Renderer::new(&ContextOptions::from_env()?)?;
    println!("device: {}", renderer.device_info().name);
    println!(
        "{} lights × {size}×{size} pixels, median of {frames} frames after one warm-up",
        lights.len()
    );
    println!(
        "{:<26} {:>10} {:>14} {:>10}",
        "model", "shade ms", "ns/pair", "× Blinn"
    );
    let mut baseline = None;
    for (name, material) in models {
        let scene = Scene {
            meshes: vec![Mesh::plane(40.0)],
            objects: vec![Object {
                mesh: 0,
                transform: Mat4::IDENTITY,
                material: 0,
            }],
            materials: vec![material],
            lights: lights.clone(),
            camera: Camera::look_at(Vec3::new(0.0, 4.0, 0.01), Vec3::ZERO),
            ambient: Vec3::ZERO,
            background: Vec3::ZERO,
            textures: Vec::new(),
        };
        let settings = RenderSettings::new(size, size);
        renderer.render(&scene, &settings)?;
        let mut times: Vec<f64> = (0..frames)
            .map(|_| {
                renderer
                    .render(&scene, &settings)
                    .map(|f| f.timings.expect("timestamps").shade_ms)
            })
            .collect::<Result<_, _>>()?;
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let pairs = (size as f64).powi(2) * scene.lights.len() as f64;
        let ns = median * 1e6 / pairs;
        let base = *baseline.get_or_insert(ns);
        println!("{name:<26} {median:>10.2} {ns:>14.3} {:>10.2}", ns / base);
    }
    Ok(())
}
