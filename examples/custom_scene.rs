//! A scene built in code: meshes, materials of several reflection models, and
//! point, spot and directional lights; checked, rendered and written as PNG.
//!
//! cargo run --release --example custom_scene -- [OUTPUT.png] [WIDTH] [HEIGHT]

use lightsum::glam::{Mat4, Quat, Vec3};
use lightsum::scene::{Attenuation, Camera, Light, Material, Mesh, Object};
use lightsum::{ContextOptions, RenderSettings, Renderer, Scene};
use std::path::PathBuf;

fn main() -> Result<(), lightsum::Error> {
    let mut args = std::env::args().skip(1);
    let output = PathBuf::from(args.next().unwrap_or_else(|| "custom_scene.png".into()));
    let mut size = args.map(|a| a.parse::<u32>().expect("WIDTH and HEIGHT are numbers"));
    let (width, height) = (size.next().unwrap_or(640), size.next().unwrap_or(360));

    let at = |x: f32, y: f32, z: f32| Mat4::from_translation(Vec3::new(x, y, z));
    let object = |mesh, transform, material| Object {
        mesh,
        transform,
        material,
    };
    let scene = Scene {
        // 0: floor, 1: sphere, 2: box.
        meshes: vec![
            Mesh::plane(12.0),
            Mesh::uv_sphere(48, 24),
            Mesh::cuboid(Vec3::splat(0.6)),
        ],
        objects: vec![
            object(0, Mat4::IDENTITY, 0),
            object(1, at(-2.2, 1.0, 0.0), 1),
            object(1, at(0.0, 1.0, 0.0), 2),
            object(1, at(2.2, 1.0, 0.0), 3),
            object(
                2,
                at(0.0, 0.6, 2.2) * Mat4::from_quat(Quat::from_rotation_y(0.6)),
                4,
            ),
        ],
        materials: vec![
            Material::lambert("floor", Vec3::splat(0.45)),
            Material::plastic("red plastic", Vec3::new(0.7, 0.1, 0.1), 0.5, 64.0),
            Material::copper(),
            Material::cook_torrance(
                "rough blue",
                Vec3::new(0.1, 0.2, 0.6),
                Vec3::splat(0.04),
                0.3,
                true,
            ),
            Material::gltf("glTF metal", Vec3::new(0.9, 0.8, 0.5), 1.0, 0.35),
        ],
        lights: vec![
            Light::directional(Vec3::new(-0.3, -1.0, -0.4), Vec3::splat(0.4)),
            Light::point(
                Vec3::new(2.0, 3.0, 3.0),
                Vec3::new(6.0, 5.0, 4.0),
                Attenuation::InverseSquare { r_min: 0.1 },
            ),
            Light::spot(
                Vec3::new(-2.2, 4.0, 1.0),
                Vec3::new(0.0, -1.0, -0.25),
                25.0,
                8.0,
                Vec3::new(2.0, 3.0, 6.0),
                Attenuation::Windowed {
                    r_min: 0.1,
                    range: 8.0,
                },
            ),
        ],
        camera: Camera::look_at(Vec3::new(0.0, 3.5, 7.5), Vec3::new(0.0, 0.8, 0.0)),
        ambient: Vec3::splat(0.03),
        background: Vec3::new(0.05, 0.07, 0.1),
        textures: Vec::new(),
    };
    // The renderer checks this too; checking first names the bad field early.
    scene.validate()?;
    let mut renderer = Renderer::new(&ContextOptions::from_env()?)?;
    let frame = renderer.render(&scene, &RenderSettings::new(width, height))?;
    lightsum::output::write_frame(&frame, &output)?;
    println!("{}", output.display());
    Ok(())
}
