//! Many lights in motion: one scene uploaded once, then per frame the lights are
//! moved with `update_lights` and the camera with `set_camera` (no buffer is
//! reallocated), drawn with tiled culling and written as numbered PNGs.
//!
//! cargo run --release --example animation -- [OUT_DIR] [LIGHTS] [FRAMES] [WIDTH] [HEIGHT]

use lightsum::glam::{Mat4, Vec3};
use lightsum::scene::{hue, Attenuation, Camera, Light, Material, SplitMix64};
use lightsum::{ContextOptions, CullMode, Culling, RenderSettings, Renderer, Scene};
use std::path::PathBuf;

/// Light `i` at time `t`: an orbit around the centre at its own radius, height,
/// speed and colour.
fn light(i: usize, t: f32) -> Light {
    let mut rng = SplitMix64::new(i as u64);
    let (radius, height) = (rng.range(0.3, 6.0), rng.range(0.1, 0.6));
    let angle = rng.range(0.0, std::f32::consts::TAU) + t * rng.range(0.2, 1.0);
    let position = Vec3::new(radius * angle.cos(), height, radius * angle.sin());
    let colour = hue(rng.next_f32()) * 0.02;
    Light::point(
        position,
        colour,
        Attenuation::Windowed {
            r_min: 0.05,
            range: 1.5,
        },
    )
}

fn main() -> Result<(), lightsum::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.first().map_or("frames", String::as_str));
    let number = |i: usize, default: usize| {
        args.get(i).map_or(default, |a| {
            a.parse()
                .expect("LIGHTS, FRAMES, WIDTH and HEIGHT are numbers")
        })
    };
    let (lights, frames) = (number(1, 2000), number(2, 24));
    let (width, height) = (number(3, 480) as u32, number(4, 270) as u32);
    std::fs::create_dir_all(&out).map_err(|e| lightsum::Error::Output {
        path: out.display().to_string(),
        reason: e.to_string(),
    })?;

    let scene = Scene {
        lights: (0..lights).map(|i| light(i, 0.0)).collect(),
        camera: Camera::look_at(Vec3::new(0.0, 4.0, 8.0), Vec3::new(0.0, 0.5, 0.0)),
        ambient: Vec3::splat(0.01),
        ..Scene::sphere_on_plane(
            Material::plastic("floor", Vec3::splat(0.5), 0.4, 32.0),
            Material::gold(),
            14.0,
            48,
            Mat4::from_translation(Vec3::Y),
        )
    };
    let mut renderer = Renderer::new(&ContextOptions::from_env()?)?;
    renderer.set_scene(&scene)?;
    let settings = RenderSettings {
        culling: Culling {
            mode: CullMode::Tiled,
            ..Culling::default()
        },
        ..RenderSettings::new(width, height)
    };
    let mut moved = scene.lights.clone();
    for f in 0..frames {
        let t = f as f32 / 12.0;
        for (i, l) in moved.iter_mut().enumerate() {
            *l = light(i, t);
        }
        renderer.update_lights(&moved)?;
        let a = t * 0.3;
        renderer.set_camera(Camera::look_at(
            Vec3::new(8.0 * a.sin(), 4.0, 8.0 * a.cos()),
            Vec3::new(0.0, 0.5, 0.0),
        ))?;
        let frame = renderer.draw(&settings)?;
        let path = out.join(format!("frame_{f:04}.png"));
        lightsum::output::write_frame(&frame, &path)?;
        let t = frame.timings.unwrap_or_default();
        println!(
            "{}: {lights} lights, GPU {:.1} ms (cull {:.1}, shade {:.1}), {:.1} lights per pixel",
            path.display(),
            t.total_ms(),
            t.cull_ms,
            t.shade_ms,
            frame.lights_per_pixel().map(f64::from).sum::<f64>() / frame.hdr.len() as f64
        );
    }
    Ok(())
}
