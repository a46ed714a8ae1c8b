//! The `lightsum` command line.

use clap::{Parser, Subcommand, ValueEnum};
use glam::Vec3;
use lightsum::output::{write_frame, Format};
use lightsum::scene::loaders::{load_file, LoadOptions};
use lightsum::scene::{Attenuation, Light, BUILTIN_SCENES};
use lightsum::views::{render_view, View};
use lightsum::{ContextOptions, DeviceInfo, Validation};
use lightsum::{
    CullMode, Culling, Error, FarField, RenderSettings, Renderer, Scene, ToneOperator, Tonemap,
};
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
    Lightcuts,
    Auto,
}

impl From<CullArg> for CullMode {
    fn from(c: CullArg) -> Self {
        match c {
            CullArg::Naive => CullMode::Naive,
            CullArg::Tiled => CullMode::Tiled,
            CullArg::Clustered => CullMode::Clustered,
            CullArg::Lightcuts => CullMode::Lightcuts,
            CullArg::Auto => CullMode::Auto,
        }
    }
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum FarArg {
    /// Add the lights beyond their range from the light trees.
    Tree,
    /// Drop them; the error bound says how much they add.
    Drop,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum ViewArg {
    Final,
    LightCount,
    Position,
    Normal,
    Material,
    Depth,
    ErrorBound,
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
    /// Read this run from an earlier --json report instead of measuring (to compare
    /// two saved runs, or plot one again).
    #[arg(long, value_name = "RUN.json", conflicts_with_all = ["lights", "resolution", "culling", "scene", "distribution", "frames", "warmup", "seed", "epsilon", "max_naive_pairs", "repeat"])]
    from: Option<PathBuf>,
    /// Run the whole sweep K times, round after round, and pool each configuration's
    /// frames (spreads the machine's drift over every configuration).
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100))]
    repeat: u32,
    /// Compare with an earlier run's --json report: ratios of medians with bootstrap
    /// intervals and a verdict per configuration, frame and pass.
    #[arg(long, value_name = "OLD.json")]
    baseline: Option<PathBuf>,
    /// With --baseline: exit 1 when some configuration's frame or pass is slower by
    /// more than PCT percent with confidence (the interval's lower end above 1 + PCT/100).
    #[arg(long, value_name = "PCT", requires = "baseline")]
    fail_if_slower: Option<f64>,
    /// With --baseline: the noise band, ±PCT percent; a verdict of slower or faster
    /// needs the whole interval outside it.
    #[arg(long, value_name = "PCT", default_value_t = 1.0)]
    noise: f64,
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
        /// Light culling: auto picks naive for few light-pixel pairs, else the
        /// fastest certified mode.
        #[arg(long, value_enum, default_value = "auto")]
        culling: CullArg,
        /// Tiled and clustered: lights are listed where I·spot·att ≥ EPSILON.
        #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
        epsilon: f32,
        /// The far field's error target E: a node of a pixel's cut is refined while
        /// its certified bound exceeds E times the pixel's value.
        #[arg(long, default_value_t = 0.02, allow_negative_numbers = true)]
        error: f32,
        /// Tiled and clustered: what becomes of the lights beyond their range.
        #[arg(long, value_enum, default_value = "tree")]
        far_field: FarArg,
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

fn run(cli: &Cli) -> Result<ExitCode, Error> {
    if let Command::Bench(args) = &cli.command {
        return bench(cli, args);
    }
    run_other(cli).map(|()| ExitCode::SUCCESS)
}

fn run_other(cli: &Cli) -> Result<(), Error> {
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
        Command::Bench(_) => unreachable!("run() handles bench"),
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
            error,
            far_field,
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
                ViewArg::ErrorBound => Some(View::ErrorBound),
            };
            let exr = Format::from_path(output)? == Format::Exr;
            if exr && view.is_some_and(|v| v != View::ErrorBound) {
                return Err(Error::invalid(
                    "--view",
                    "debug views are written as PNG (the error bound as PNG or EXR): use a .png output",
                ));
            }
            if view == Some(View::ErrorBound) && *culling == CullArg::Naive {
                return Err(Error::invalid(
                    "--view",
                    "error-bound: naive shading is exact and has no bound; choose another --culling",
                ));
            }
            let settings = RenderSettings {
                culling: Culling {
                    mode: (*culling).into(),
                    epsilon: *epsilon,
                    error: *error,
                    far_field: match far_field {
                        FarArg::Tree => FarField::Tree,
                        FarArg::Drop => FarField::Drop,
                    },
                },
                // What it writes: the 8-bit image (PNG) or the HDR one (EXR), or a
                // view's inputs; the HDR image and the bound for the cut statistics
                // it reports.
                read_ldr: view.is_none() && !exr,
                read_hdr: exr
                    || *culling != CullArg::Naive
                    || matches!(view, Some(View::LightCount | View::ErrorBound)),
                read_gbuffer: view.is_some_and(|v| v != View::LightCount && v != View::ErrorBound),
                read_error_bound: *culling != CullArg::Naive,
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
            match (view, frame.error_bound.as_ref()) {
                (None, _) => write_frame(&frame, output)?,
                (Some(View::ErrorBound), Some(bound)) if exr => {
                    lightsum::output::write_exr(bound, frame.width, frame.height, output)?
                }
                (Some(v), _) => lightsum::output::write_png(
                    &render_view(&frame, &scene_value.camera, v),
                    output,
                )?,
            }
            report_frame(&frame);
            println!("{}", output.display());
            Ok(())
        }
    }
}

/// The mode, the cut statistics and the GPU time of a rendered frame, on stderr.
fn report_frame(frame: &lightsum::Frame) {
    if let Some(stats) = lightsum::views::cut_statistics(frame) {
        eprintln!(
            "lightsum: {}: cut {:.1} nodes mean, {} p99, {} pixels at the cap; certified bound {:.3} % mean, {:.3} % p99 of the pixel",
            frame.culling.name(),
            stats.mean_nodes,
            stats.p99_nodes,
            stats.capped,
            stats.mean_relative_bound * 100.0,
            stats.p99_relative_bound * 100.0
        );
    } else {
        eprintln!("lightsum: {}", frame.culling.name());
    }
    if let Some(t) = frame.timings {
        eprintln!(
            "lightsum: GPU time {:.2} ms: tree {:.2}, gbuffer {:.2}, cull {:.2}, shade {:.2}, far field {:.2}, tonemap {:.2}, readback {:.2}",
            t.total_ms(),
            t.tree_ms,
            t.gbuffer_ms,
            t.cull_ms,
            t.shade_ms,
            t.far_field_ms,
            t.tonemap_ms,
            t.readback_ms
        );
    }
}

fn bench(cli: &Cli, args: &BenchArgs) -> Result<ExitCode, Error> {
    use lightsum::bench::*;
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
    if !(args.noise.is_finite() && (0.0..100.0).contains(&args.noise)) {
        return Err(Error::invalid(
            "--noise",
            format!("{} is not a percentage in [0, 100)", args.noise),
        ));
    }
    if let Some(pct) = args.fail_if_slower {
        if !(pct.is_finite() && pct >= 0.0) {
            return Err(Error::invalid(
                "--fail-if-slower",
                format!("{pct} is not a percentage >= 0"),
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
    if let Some(p) = &args.plot {
        if p.extension().and_then(|e| e.to_str()) != Some("svg") {
            return Err(Error::invalid(
                format!("--plot {}", p.display()),
                "the plot is written as SVG: use a .svg path",
            ));
        }
    }
    // The baseline is read before anything is measured.
    let baseline = match &args.baseline {
        Some(p) => Some(read_report("--baseline", p)?),
        None => None,
    };
    let mut report = match &args.from {
        Some(p) => read_report("--from", p)?,
        None => measure(cli, args)?,
    };
    if let (Some(b), Some(p)) = (&baseline, &args.baseline) {
        compare::compare(&mut report, b, &p.display().to_string(), args.noise / 100.0);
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
        write_plot(&report, baseline.as_ref(), p)?;
    }
    print!("{}", summary_table(&report));
    if report.baseline.is_some() {
        println!();
        print!("{}", compare::comparison_table(&report));
    }
    if let Some(pct) = args.fail_if_slower {
        let slower = compare::slower_than(&report, pct);
        if !slower.is_empty() {
            eprintln!(
                "lightsum: slower than the baseline by more than {pct} % (with {:.0} % confidence) in {}:",
                100.0 * compare::CONFIDENCE,
                slower.len()
            );
            for s in &slower {
                eprintln!("  {s}");
            }
            return Ok(ExitCode::FAILURE);
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A `lightsum bench --json` report from a file named by `flag`.
fn read_report(flag: &str, path: &std::path::Path) -> Result<lightsum::bench::Report, Error> {
    let field = || format!("{flag} {}", path.display());
    let text = std::fs::read_to_string(path).map_err(|e| Error::invalid(field(), e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| {
        Error::invalid(
            field(),
            format!("not a `lightsum bench --json` report: {e}"),
        )
    })
}

/// Runs the sweep.
fn measure(cli: &Cli, args: &BenchArgs) -> Result<lightsum::bench::Report, Error> {
    use lightsum::bench::*;
    use std::io::IsTerminal;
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
        indicatif::ProgressBar::new(configs.len() as u64 * u64::from(args.repeat))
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
        seed: Some(args.seed),
        rounds: args.repeat,
        baseline: None,
    };
    let run = RunOptions {
        epsilon: args.epsilon,
        warmup: args.warmup,
        frames: args.frames,
        roofline_gflops: roofline,
    };
    let label = |c: &Config| {
        format!(
            "{} lights {}x{} {} {}",
            c.lights,
            c.width,
            c.height,
            c.culling.name(),
            c.distribution.name()
        )
    };
    // Which configurations are measured, and the naive ones skipped as too slow.
    let mut measured = Vec::new();
    for c in &configs {
        let pairs = c.lights as f64 * f64::from(c.width) * f64::from(c.height);
        if c.culling == CullMode::Naive && pairs > args.max_naive_pairs {
            let why = format!(
                "{}: skipped, {pairs:.2e} pairs > --max-naive-pairs {:.2e}",
                label(c),
                args.max_naive_pairs
            );
            bar.println(&why);
            report.skipped.push(why);
            bar.inc(u64::from(args.repeat));
        } else {
            measured.push(c);
        }
    }
    let mut scenes = std::collections::HashMap::new();
    let mut rounds: Vec<Vec<Round>> = vec![Vec::new(); measured.len()];
    // Round after round of the whole sweep, so that a slow spell of the machine falls
    // on every configuration rather than on a few.
    for k in 1..=args.repeat {
        for (c, done) in measured.iter().zip(&mut rounds) {
            let mut text = label(c);
            if args.repeat > 1 {
                text = format!("round {k}/{}: {text}", args.repeat);
            }
            bar.set_message(text.clone());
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
            let r = measure_round(&mut renderer, scene, c, &run)?;
            let median = |p: Pass| Stat::of(r.timings.iter().map(|t| p.of(t)).collect()).median;
            bar.println(format!(
                "{text}: frame {:.1} ms (median; shade {:.1}, cull {:.1}), {:.1} lights/pixel (max {})",
                median(Pass::Frame),
                median(Pass::Shade),
                median(Pass::Cull),
                r.pairs as f64 / r.covered.max(1) as f64,
                r.max_lights_per_pixel,
            ));
            done.push(r);
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    for (c, r) in measured.iter().zip(&rounds) {
        report
            .records
            .push(record_of_rounds(&args.scene, c.lights, c, r, roofline));
    }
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
    Ok(report)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("lightsum: error: {e}");
            ExitCode::from(if e.is_input_error() { 2 } else { 1 })
        }
    }
}
