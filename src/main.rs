//! The `lightsum` command line.

use clap::{Parser, Subcommand, ValueEnum};
use glam::Vec3;
use lightsum::gpu::{Context, ContextOptions, Validation};
use lightsum::output::{write_frame, Format};
use lightsum::scene::loaders::{load_file, LoadOptions};
use lightsum::scene::{Attenuation, Light, BUILTIN_SCENES};
use lightsum::{Error, RenderSettings, Renderer, Scene, ToneOperator, Tonemap};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "lightsum",
    version,
    about = "Headless Vulkan deferred shading of many lights"
)]
struct Cli {
    /// Use the first Vulkan device whose name contains this (also LIGHTSUM_DEVICE).
    #[arg(long, global = true, value_name = "SUBSTRING")]
    device: Option<String>,
    /// Turn on VK_LAYER_KHRONOS_validation (also LIGHTSUM_VALIDATION=1 or =sync).
    #[arg(long, global = true)]
    validation: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum ToneArg {
    Clamp,
    Reinhard,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to a PNG (sRGB 8-bit) or EXR (linear HDR) file.
    Render {
        /// A scene file (.gltf, .glb, .obj, .toml) or a built-in scene name
        /// (`lightsum scenes` lists them).
        #[arg(default_value = "default")]
        scene: String,
        #[command(flatten)]
        edit: SceneEdit,
        /// Output file; the extension picks the format (.png or .exr).
        #[arg(short, long, default_value = "lightsum.png")]
        output: PathBuf,
        /// Image width in pixels.
        #[arg(long, default_value_t = 1920)]
        width: u32,
        /// Image height in pixels.
        #[arg(long, default_value_t = 1080)]
        height: u32,
        /// Linear factor applied before tonemapping.
        #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
        exposure: f32,
        /// HDR → LDR operator for PNG output.
        #[arg(long, value_enum, default_value = "clamp")]
        tonemap: ToneArg,
        /// Render this many frames (the first ones warm up the driver's shader
        /// compiler and caches) and report the GPU time of the last.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
        frames: u32,
    },
    /// Render the lecture's figures (PNG each) and a labelled contact sheet.
    Gallery {
        /// Output folder (created if missing).
        #[arg(short, long, default_value = "gallery")]
        output: PathBuf,
        /// Edge of each square panel in pixels.
        #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(16..=2048))]
        panel: u32,
    },
    /// Print the Vulkan device, driver, version and the limits that matter.
    Info,
    /// List the built-in scenes.
    Scenes,
}

/// Changes to any scene, from the command line.
#[derive(clap::Args)]
struct SceneEdit {
    /// Add N random point lights inside the scene's bounds (see the README).
    #[arg(long, value_name = "N")]
    lights: Option<usize>,
    /// Seed of the random lights.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Use the file's camera N (glTF; counted in node order from 0).
    #[arg(long, value_name = "N")]
    camera: Option<usize>,
    /// Camera position, overriding the scene's.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    look_from: Option<Vec3>,
    /// Point the camera looks at.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    look_at: Option<Vec3>,
    /// Vertical field of view in degrees.
    #[arg(long, value_name = "DEG")]
    fov: Option<f32>,
}

fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("`{s}` is not X,Y,Z"));
    }
    let mut v = [0.0f32; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .parse()
            .map_err(|_| format!("`{p}` in `{s}` is not a number"))?;
        if !slot.is_finite() {
            return Err(format!("`{p}` in `{s}` is not finite"));
        }
    }
    Ok(Vec3::from(v))
}

impl SceneEdit {
    fn apply(&self, mut scene: Scene) -> Result<Scene, Error> {
        if let Some(p) = self.look_from {
            scene.camera.position = p;
        }
        if let Some(t) = self.look_at {
            scene.camera.target = t;
        }
        if self.look_from.is_some() || self.look_at.is_some() {
            scene.camera.up = glam::Vec3::Y;
            scene.camera.orthographic = None;
            scene.camera.near = 0.01;
            scene.camera.far = 1000.0;
        }
        if let Some(f) = self.fov {
            if !(f > 0.0 && f < 180.0) {
                return Err(Error::invalid("--fov", format!("{f} is not in (0, 180)")));
            }
            scene.camera.fov_y_degrees = f;
            scene.camera.orthographic = None;
        }
        if let Some(n) = self.lights {
            scene.add_random_lights(n, self.seed)?;
        }
        if scene.lights.is_empty() {
            // A scene with no lights shows only emission and ambient: light it from the eye.
            eprintln!("lightsum: the scene has no lights; adding a headlight at the camera (or use --lights N)");
            let c = scene.camera;
            let d = (c.target - c.position).length().max(1e-3);
            let intensity = if scene
                .materials
                .iter()
                .any(|m| m.model.is_physically_based())
            {
                std::f32::consts::PI
            } else {
                1.0
            };
            scene.lights.push(Light::point(
                c.position,
                Vec3::splat(0.8 * intensity * d * d),
                Attenuation::InverseSquare { r_min: d * 1e-3 },
            ));
        }
        Ok(scene)
    }
}

/// A built-in scene by name, or a scene file.
fn load_scene(name: &str, camera: Option<usize>) -> Result<Scene, Error> {
    if let Some(s) = Scene::builtin(name) {
        return Ok(s);
    }
    let path = std::path::Path::new(name);
    if path.extension().is_none() && !path.exists() {
        let names: Vec<&str> = BUILTIN_SCENES.iter().map(|s| s.0).collect();
        return Err(Error::invalid(
            "SCENE",
            format!(
                "`{name}` is neither a built-in scene ({}) nor a file",
                names.join(", ")
            ),
        ));
    }
    load_file(path, &LoadOptions { camera })
}

fn context_options(cli: &Cli) -> Result<ContextOptions, Error> {
    let mut options = ContextOptions::from_env()?;
    if let Some(d) = &cli.device {
        options.device = Some(d.clone());
    }
    if cli.validation && options.validation == Validation::Off {
        options.validation = Validation::On;
    }
    Ok(options)
}

fn run(cli: &Cli) -> Result<(), Error> {
    match &cli.command {
        Command::Scenes => {
            for (name, about) in BUILTIN_SCENES {
                println!("{name:10} {about}");
            }
            Ok(())
        }
        Command::Gallery { output, panel } => {
            let mut renderer = Renderer::new(&context_options(cli)?)?;
            eprintln!(
                "lightsum: rendering the gallery into {} on {}",
                output.display(),
                renderer.device_info().name
            );
            lightsum::gallery::write_gallery(&mut renderer, output, *panel, |p| {
                println!("{}", p.display())
            })?;
            Ok(())
        }
        Command::Info => {
            let ctx = Context::new(&context_options(cli)?)?;
            let i = ctx.info();
            println!("device:            {} ({})", i.name, i.device_type);
            println!("driver:            {}", i.driver);
            println!("vulkan:            {}", i.api_version);
            println!(
                "vendor/device id:  {:#06x} / {:#06x}",
                i.vendor_id, i.device_id
            );
            println!(
                "device-local heap: {:.1} GiB",
                i.device_local_bytes as f64 / (1u64 << 30) as f64
            );
            println!("max image 2D:      {}", i.max_image_dimension_2d);
            println!(
                "max storage range: {} bytes ({} lights)",
                i.max_storage_buffer_range,
                i.max_storage_buffer_range / 64
            );
            println!("max workgroups:    {:?}", i.max_compute_work_group_count);
            println!(
                "max invocations:   {}",
                i.max_compute_work_group_invocations
            );
            println!(
                "shared memory:     {} bytes",
                i.max_compute_shared_memory_size
            );
            println!("push constants:    {} bytes", i.max_push_constants_size);
            println!(
                "timestamps:        {}",
                if i.timestamps {
                    format!("yes, {} ns/tick", i.timestamp_period_ns)
                } else {
                    "no".into()
                }
            );
            for other in &i.other_devices {
                println!("also available:    {other}");
            }
            Ok(())
        }
        Command::Render {
            scene,
            output,
            width,
            height,
            exposure,
            tonemap,
            frames,
            edit,
        } => {
            Format::from_path(output)?;
            let scene_value = edit.apply(load_scene(scene, edit.camera)?)?;
            let settings = RenderSettings {
                tonemap: Tonemap {
                    operator: match tonemap {
                        ToneArg::Clamp => ToneOperator::Clamp,
                        ToneArg::Reinhard => ToneOperator::Reinhard,
                    },
                    exposure: *exposure,
                },
                ..RenderSettings::new(*width, *height)
            };
            let mut renderer = Renderer::new(&context_options(cli)?)?;
            eprintln!(
                "lightsum: rendering `{scene}` ({} lights, {} objects) at {width}x{height} on {}",
                scene_value.lights.len(),
                scene_value.objects.len(),
                renderer.device_info().name
            );
            let mut frame = renderer.render(&scene_value, &settings)?;
            for _ in 1..*frames {
                frame = renderer.render(&scene_value, &settings)?;
            }
            write_frame(&frame, output)?;
            if let Some(t) = frame.timings {
                eprintln!(
                    "lightsum: GPU time {:.2} ms: gbuffer {:.2}, shade {:.2}, tonemap {:.2}, readback {:.2}",
                    t.total_ms(),
                    t.gbuffer_ms,
                    t.shade_ms,
                    t.tonemap_ms,
                    t.readback_ms
                );
            }
            println!("{}", output.display());
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lightsum: error: {e}");
            ExitCode::from(if e.is_input_error() { 2 } else { 1 })
        }
    }
}
