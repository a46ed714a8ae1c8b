//! The `lightsum` command line.

use clap::{Parser, Subcommand, ValueEnum};
use glam::Vec3;
use lightsum::output::{write_frame, Format};
use lightsum::scene::loaders::{load_file, LoadOptions};
use lightsum::scene::{Attenuation, Light, BUILTIN_SCENES};
use lightsum::views::{render_view, View};
use lightsum::{ContextOptions, DeviceInfo, Validation};
use lightsum::{CullMode, Culling, Error, RenderSettings, Renderer, Scene, ToneOperator, Tonemap};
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

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum CullArg {
    Naive,
    Tiled,
    Clustered,
}

impl From<CullArg> for CullMode {
    fn from(c: CullArg) -> Self {
        match c {
            CullArg::Naive => CullMode::Naive,
            CullArg::Tiled => CullMode::Tiled,
            CullArg::Clustered => CullMode::Clustered,
        }
    }
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum ViewArg {
    Final,
    LightCount,
    Position,
    Normal,
    Material,
    Depth,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum DistArg {
    Uniform,
    Clustered,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Light counts to sweep.
    #[arg(long, value_delimiter = ',', default_values_t = [1000usize, 10000, 100000])]
    lights: Vec<usize>,
    /// Resolutions to sweep, WxH.
    #[arg(long, value_delimiter = ',', value_parser = parse_resolution, default_values = ["960x540"])]
    resolution: Vec<(u32, u32)>,
    /// Culling modes to sweep.
    #[arg(long, value_enum, value_delimiter = ',', default_values = ["naive", "tiled", "clustered"])]
    culling: Vec<CullArg>,
    /// Built-in scene or scene file whose lights are replaced by the sweep's.
    #[arg(long, default_value = "default")]
    scene: String,
    /// Light placements to sweep.
    #[arg(long, value_enum, value_delimiter = ',', default_values = ["uniform"])]
    distribution: Vec<DistArg>,
    /// Timed frames per configuration.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=10000))]
    frames: u32,
    /// Untimed frames first.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(0..=1000))]
    warmup: u32,
    /// Seed of the lights.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Culling cut-off ε.
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    epsilon: f32,
    /// Skip naive configurations above this many light-pixel pairs (they take minutes
    /// on a CPU device).
    #[arg(long, default_value_t = 5e9)]
    max_naive_pairs: f64,
    /// Write the report as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write one CSV line per configuration.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Plot frame time against light count (SVG).
    #[arg(long)]
    plot: Option<PathBuf>,
    #[command(flatten)]
    files: FileAccess,
}

fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}` is not WxH"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| format!("`{v}` in `{s}` is not a size > 0"))
    };
    Ok((parse(w)?, parse(h)?))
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
        /// Light culling.
        #[arg(long, value_enum, default_value = "naive")]
        culling: CullArg,
        /// Culling cut-off: lights are dropped where I·spot·att < EPSILON.
        #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
        epsilon: f32,
        /// What to write: the shaded image, or a debug view (PNG only).
        #[arg(long, value_enum, default_value = "final")]
        view: ViewArg,
    },
    /// The headless deferred-shading benchmark (see the README).
    Bench(BenchArgs),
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
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    fov: Option<f32>,
    /// Global ambient intensity I_a, overriding the scene's (glTF scenes have none).
    #[arg(long, value_name = "R,G,B", value_parser = parse_vec3, allow_hyphen_values = true)]
    ambient: Option<Vec3>,
    #[command(flatten)]
    files: FileAccess,
}

/// Where a scene file's references may lead.
#[derive(clap::Args)]
struct FileAccess {
    /// Let the scene's files name files inside DIR too (repeatable); by default they
    /// may name only files in the scene file's folder and below.
    #[arg(long = "allow-path", value_name = "DIR")]
    allow_path: Vec<PathBuf>,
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
fn load_scene(name: &str, options: &LoadOptions) -> Result<Scene, Error> {
    if let Some(a) = options.ambient {
        if a.min_element() < 0.0 {
            return Err(Error::invalid("--ambient", format!("{a} is negative")));
        }
    }
    if let Some(mut s) = Scene::builtin(name) {
        if let Some(n) = options.camera {
            return Err(Error::invalid(
                "--camera",
                format!(
                    "the built-in scene `{name}` has one camera; {n} names a file's camera (glTF)"
                ),
            ));
        }
        if let Some(a) = options.ambient {
            s.ambient = a;
        }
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
    load_file(path, options)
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
        Command::Bench(args) => bench(cli, args),
        Command::Info => {
            let i = &DeviceInfo::query(&context_options(cli)?)?;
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
                i.max_storage_buffer_range as usize / lightsum::GPU_LIGHT_BYTES
            );
            println!(
                "max texel buffer:  {} texels ({} lights)",
                i.max_texel_buffer_elements,
                i.max_texel_buffer_elements as usize / (lightsum::GPU_LIGHT_BYTES / 16)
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
            culling,
            epsilon,
            view,
        } => {
            Format::from_path(output)?;
            let options = LoadOptions {
                camera: edit.camera,
                allow_paths: edit.files.allow_path.clone(),
                ambient: edit.ambient,
                ..LoadOptions::default()
            };
            let scene_value = edit.apply(load_scene(scene, &options)?)?;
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
            let view = match view {
                ViewArg::Final => None,
                ViewArg::LightCount => Some(View::LightCount),
                ViewArg::Position => Some(View::Position),
                ViewArg::Normal => Some(View::Normal),
                ViewArg::Material => Some(View::Material),
                ViewArg::Depth => Some(View::Depth),
            };
            if view.is_some() && Format::from_path(output)? != Format::Png {
                return Err(Error::invalid(
                    "--view",
                    "debug views are written as PNG: use a .png output",
                ));
            }
            let settings = RenderSettings {
                culling: Culling {
                    mode: (*culling).into(),
                    epsilon: *epsilon,
                },
                read_gbuffer: view.is_some_and(|v| v != View::LightCount),
                ..settings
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
            match view {
                None => write_frame(&frame, output)?,
                Some(v) => lightsum::output::write_png(
                    &render_view(&frame, &scene_value.camera, v),
                    output,
                )?,
            }
            if let Some(t) = frame.timings {
                eprintln!(
                    "lightsum: GPU time {:.2} ms: gbuffer {:.2}, cull {:.2}, shade {:.2}, tonemap {:.2}, readback {:.2}",
                    t.total_ms(),
                    t.gbuffer_ms,
                    t.cull_ms,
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

fn bench(cli: &Cli, args: &BenchArgs) -> Result<(), Error> {
    use lightsum::bench::*;
    use std::io::IsTerminal;
    if !(args.epsilon.is_finite() && args.epsilon > 0.0) {
        return Err(Error::invalid(
            "--epsilon",
            format!("{} is not > 0", args.epsilon),
        ));
    }
    for &n in &args.lights {
        if n == 0 || n > lightsum::scene::limits::MAX_LIGHTS {
            return Err(Error::invalid(
                "--lights",
                format!("{n} is not in 1..={}", lightsum::scene::limits::MAX_LIGHTS),
            ));
        }
    }
    for path in [&args.json, &args.csv, &args.plot].into_iter().flatten() {
        if path
            .parent()
            .is_some_and(|p| !p.as_os_str().is_empty() && !p.is_dir())
        {
            return Err(Error::invalid(
                format!("output {}", path.display()),
                "its folder does not exist",
            ));
        }
    }
    let options = LoadOptions {
        allow_paths: args.files.allow_path.clone(),
        ..LoadOptions::default()
    };
    let base = load_scene(&args.scene, &options)?;
    let mut renderer = Renderer::new(&context_options(cli)?)?;
    let info = renderer.device_info().clone();
    eprintln!("lightsum: bench on {} ({})", info.name, info.driver);
    // Every size is checked before anything is measured.
    for &(width, height) in &args.resolution {
        RenderSettings::new(width, height).validate_for(renderer.device_info())?;
    }
    let roofline = renderer.measure_roofline(3)?;
    eprintln!("lightsum: roofline (FMA kernel): {roofline:.1} GFLOP/s");
    let mut configs = Vec::new();
    for &dist in &args.distribution {
        for &(width, height) in &args.resolution {
            for &lights in &args.lights {
                for &culling in &args.culling {
                    configs.push(Config {
                        lights,
                        width,
                        height,
                        culling: culling.into(),
                        distribution: match dist {
                            DistArg::Uniform => Distribution::Uniform,
                            DistArg::Clustered => Distribution::Clustered,
                        },
                    });
                }
            }
        }
    }
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(configs.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut report = Report {
        device: info.name.clone(),
        driver: info.driver.clone(),
        vulkan: info.api_version.clone(),
        build: format!(
            "lightsum {} ({})",
            env!("CARGO_PKG_VERSION"),
            if cfg!(debug_assertions) {
                "debug"
            } else {
                "release"
            }
        ),
        roofline_gflops: roofline,
        flops_per_pair: FLOPS_PER_PAIR,
        epsilon: args.epsilon,
        records: Vec::new(),
        skipped: Vec::new(),
    };
    let mut scenes = std::collections::HashMap::new();
    for c in &configs {
        let label = format!(
            "{} lights {}x{} {} {}",
            c.lights,
            c.width,
            c.height,
            c.culling.name(),
            c.distribution.name()
        );
        bar.set_message(label.clone());
        let key = (c.lights, c.distribution.name());
        let scene = match scenes.entry(key) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => e.insert(scene_with_lights(
                &base,
                c.lights,
                c.distribution,
                args.seed,
            )?),
        };
        let scene = &*scene;
        let pairs = c.lights as f64 * f64::from(c.width) * f64::from(c.height);
        if c.culling == CullMode::Naive && pairs > args.max_naive_pairs {
            let why = format!(
                "{label}: skipped, {pairs:.2e} pairs > --max-naive-pairs {:.2e}",
                args.max_naive_pairs
            );
            bar.println(&why);
            report.skipped.push(why);
            bar.inc(1);
            continue;
        }
        let run = RunOptions {
            epsilon: args.epsilon,
            warmup: args.warmup,
            frames: args.frames,
            roofline_gflops: roofline,
        };
        let r = run_config(&mut renderer, scene, &args.scene, c, &run)?;
        bar.println(format!(
            "{label}: frame {:.1} ms (median; shade {:.1}, cull {:.1}), {:.2e} pairs/s, {:.1} lights/pixel (max {}), {:.0} % of roofline",
            r.frame_ms.median,
            r.shade_ms.median,
            r.cull_ms.median,
            r.pairs_per_second,
            r.mean_lights_per_pixel,
            r.max_lights_per_pixel,
            100.0 * r.roofline_efficiency
        ));
        report.records.push(r);
        bar.inc(1);
    }
    bar.finish_and_clear();
    // The roofline is the most the device showed: measured again after the sweep, the
    // higher figure is the one efficiencies are quoted against (a shared machine can
    // be slowed for a while by others' work).
    let again = renderer.measure_roofline(3)?;
    if again > roofline {
        eprintln!("lightsum: roofline again after the sweep: {again:.1} GFLOP/s (used)");
        report.roofline_gflops = again;
        for r in &mut report.records {
            r.roofline_efficiency = r.shade_gflops / again;
        }
    } else {
        eprintln!("lightsum: roofline again after the sweep: {again:.1} GFLOP/s");
    }
    let write = |path: &PathBuf, text: String| {
        std::fs::write(path, text).map_err(|e| Error::Output {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
    };
    if let Some(p) = &args.json {
        write(
            p,
            serde_json::to_string_pretty(&report).expect("plain data serialises"),
        )?;
    }
    if let Some(p) = &args.csv {
        write(p, to_csv(&report))?;
    }
    if let Some(p) = &args.plot {
        write_plot(&report, p)?;
    }
    for r in &report.records {
        println!(
            "{:>8} lights {:>4}x{:<4} {:<9} {:<9} frame {:>9.2} ms  shade {:>9.2} ms  cull {:>7.2} ms  {:>9.3e} pairs/s  {:>6.1} lights/px  {:>5.1} % roofline",
            r.lights, r.width, r.height, r.culling, r.distribution, r.frame_ms.median, r.shade_ms.median, r.cull_ms.median,
            r.pairs_per_second, r.mean_lights_per_pixel, 100.0 * r.roofline_efficiency
        );
    }
    Ok(())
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
