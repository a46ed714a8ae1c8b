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
    /// No progress bar and no informational lines on stderr (warnings and errors
    /// still go there).
    #[arg(long, short, global = true)]
    quiet: bool,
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

#[derive(Clone, Copy, clap::ValueEnum)]
enum FalloffArg {
    Windowed,
    InverseSquare,
    Polynomial,
}

impl From<FalloffArg> for lightsum::bench::Falloff {
    fn from(f: FalloffArg) -> Self {
        match f {
            FalloffArg::Windowed => Self::Windowed,
            FalloffArg::InverseSquare => Self::InverseSquare,
            FalloffArg::Polynomial => Self::Polynomial,
        }
    }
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
    /// Falloff of the generated lights: windowed (reaches zero at each light's range),
    /// or inverse-square or polynomial (every light reaches everywhere: the far field).
    #[arg(long, value_enum, default_value = "windowed")]
    falloff: FalloffArg,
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
    #[arg(long, default_value_t = lightsum::Culling::default().epsilon, allow_negative_numbers = true)]
    epsilon: f32,
    /// The near field's cut-off for lights that never fall to zero (tiled and
    /// clustered; see `render --help`).
    #[arg(long, default_value_t = lightsum::Culling::default().near_epsilon, allow_negative_numbers = true)]
    near_epsilon: f32,
    /// The far field's error target E: a node of a cut is refined while its error
    /// bound exceeds E times the pixel's estimated value (lightcuts, and the far field
    /// of tiled and clustered).
    #[arg(long, default_value_t = lightsum::Culling::default().error, allow_negative_numbers = true)]
    error: f32,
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
    #[arg(long, value_name = "RUN.json", conflicts_with_all = ["lights", "resolution", "culling", "scene", "distribution", "falloff", "frames", "warmup", "seed", "epsilon", "near_epsilon", "error", "max_naive_pairs", "repeat"])]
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

#[derive(clap::Args)]
struct RenderArgs {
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
    /// Render this many frames of the scene, uploaded once (the first frames warm up
    /// the driver's shader compiler and caches and build the light trees) and report
    /// the GPU time of the last.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    frames: u32,
    /// Light culling: auto picks naive for few light-pixel pairs, else the
    /// fastest certified mode.
    #[arg(long, value_enum, default_value = "auto")]
    culling: CullArg,
    /// Tiled and clustered: lights are listed where I·spot·att ≥ EPSILON (with
    /// the far field from the trees: windowed lights only; see --near-epsilon).
    #[arg(long, default_value_t = lightsum::Culling::default().epsilon, allow_negative_numbers = true)]
    epsilon: f32,
    /// Tiled and clustered with --far-field tree: lights that never fall to zero
    /// (inverse-square, polynomial) are listed where I·spot·att ≥ NEAR_EPSILON, and the
    /// trees' cut adds the rest. Only the split of the sum: smaller lists more lights.
    #[arg(long, default_value_t = lightsum::Culling::default().near_epsilon, allow_negative_numbers = true)]
    near_epsilon: f32,
    /// The far field's error target E: a node of a pixel's cut is refined while
    /// its certified bound exceeds E times the pixel's value.
    #[arg(long, default_value_t = lightsum::Culling::default().error, allow_negative_numbers = true)]
    error: f32,
    /// Tiled and clustered: what becomes of the lights beyond their range.
    #[arg(long, value_enum, default_value = "tree")]
    far_field: FarArg,
    /// What to write: the shaded image, or a debug view (PNG only).
    #[arg(long, value_enum, default_value = "final")]
    view: ViewArg,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to a PNG (sRGB 8-bit) or EXR (linear HDR) file.
    Render(RenderArgs),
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
    /// How the scene file is read.
    fn load_options(&self) -> LoadOptions {
        LoadOptions {
            camera: self.camera,
            allow_paths: self.files.allow_path.clone(),
            ambient: self.ambient,
            ..LoadOptions::default()
        }
    }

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
    match &cli.command {
        Command::Bench(args) => return bench(cli, args),
        Command::Render(args) => return render(cli, args),
        Command::Gallery { output, panel } => gallery(cli, output, *panel)?,
        Command::Info => print_info(&DeviceInfo::query(&context_options(cli)?)?),
        Command::Scenes => {
            for (name, about) in BUILTIN_SCENES {
                println!("{name:10} {about}");
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `lightsum gallery`.
fn gallery(cli: &Cli, output: &std::path::Path, panel: u32) -> Result<(), Error> {
    let mut renderer = Renderer::new(&context_options(cli)?)?;
    if !cli.quiet {
        eprintln!(
            "lightsum: rendering the gallery into {} on {}",
            output.display(),
            renderer.device_info().name
        );
    }
    lightsum::gallery::write_gallery(&mut renderer, output, panel, |p| {
        println!("{}", p.display())
    })?;
    Ok(())
}

/// `lightsum info`: the device and the limits that matter.
fn print_info(i: &DeviceInfo) {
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
    println!("subgroup size:     {}", i.subgroup_size);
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
}

/// `lightsum render`: loads the scene, renders `--frames` frames and writes the last.
/// Ctrl-C stops it between frames with exit code 130, writing nothing.
fn render(cli: &Cli, args: &RenderArgs) -> Result<ExitCode, Error> {
    interrupt::install();
    let format = Format::from_path(&args.output)?;
    let scene = args
        .edit
        .apply(load_scene(&args.scene, &args.edit.load_options())?)?;
    let view = args.view.view();
    check_view(view, format, args.culling)?;
    let settings = args.settings(view, format);
    let progress = Progress::start(args.frames, cli.quiet);
    progress.stage("opening the device");
    let mut renderer = Renderer::new(&context_options(cli)?)?;
    if interrupt::requested() {
        return Ok(interrupted(renderer, &progress));
    }
    progress.say(&format!(
        "lightsum: rendering `{}` ({} lights, {} objects) at {}x{} on {}",
        args.scene,
        scene.lights.len(),
        scene.objects.len(),
        args.width,
        args.height,
        renderer.device_info().name
    ));
    // Uploaded once: every frame after the first draws the resident scene, as an
    // application's frames would (the light trees are built once, the textures
    // uploaded once), so the GPU time reported is a steady frame's.
    progress.stage("uploading the scene");
    renderer.set_scene(&scene)?;
    let mut frame = None;
    for k in 1..=args.frames {
        if interrupt::requested() {
            break;
        }
        progress.frame(k, args.frames);
        frame = Some(renderer.draw(&settings)?);
        progress.frame_done(k);
    }
    let frame = match frame {
        Some(frame) if !interrupt::requested() => frame,
        _ => return Ok(interrupted(renderer, &progress)),
    };
    progress.stage(&format!("writing {}", args.output.display()));
    interrupt::writing(true);
    write_output(&frame, &scene.camera, view, format, &args.output)?;
    progress.finish();
    if !cli.quiet {
        report_frame(&frame);
        if let Some(bytes) = renderer.texture_bytes().filter(|&b| b > 0) {
            eprintln!(
                "lightsum: textures: {bytes} bytes of device memory ({:.1} MiB, mip chains included)",
                bytes as f64 / (1u64 << 20) as f64
            );
        }
    }
    println!("{}", args.output.display());
    Ok(if interrupt::requested() {
        // Ctrl-C while the file was written: it is whole (written under a temporary
        // name, then renamed), but the run was interrupted.
        ExitCode::from(interrupt::EXIT_CODE)
    } else {
        ExitCode::SUCCESS
    })
}

/// Ends an interrupted render: the renderer waits for the device and destroys
/// everything, and nothing is written.
fn interrupted(renderer: Renderer, progress: &Progress) -> ExitCode {
    drop(renderer);
    progress.finish();
    eprintln!("lightsum: interrupted; nothing was written");
    ExitCode::from(interrupt::EXIT_CODE)
}

/// Ctrl-C during `render`. The first stops the render after the frame in flight
/// (the device finishes it and is idle when the renderer is destroyed) and nothing
/// is written; a second quits at once, leaving the device to the driver. Once the
/// output is being written (to a temporary name, then renamed), the write finishes.
mod interrupt {
    use std::sync::atomic::{AtomicBool, Ordering::SeqCst};

    /// The exit status of an interrupted run (128 + SIGINT, as a shell reports it).
    pub const EXIT_CODE: u8 = 130;

    static REQUESTED: AtomicBool = AtomicBool::new(false);
    static WRITING: AtomicBool = AtomicBool::new(false);

    /// Takes over Ctrl-C (SIGINT) for the rest of the run.
    pub fn install() {
        if let Err(e) = ctrlc::set_handler(on_ctrl_c) {
            eprintln!("lightsum: warning: Ctrl-C will not stop cleanly: {e}");
        }
    }

    fn on_ctrl_c() {
        if REQUESTED.swap(true, SeqCst) {
            if !WRITING.load(SeqCst) {
                // SAFETY: _exit ends the process without running anything more in it.
                unsafe { libc::_exit(i32::from(EXIT_CODE)) };
            }
            return;
        }
        if !WRITING.load(SeqCst) {
            super::say(
                "lightsum: interrupted; stopping after this frame (Ctrl-C again to quit at once)",
            );
        }
    }

    /// Whether Ctrl-C was pressed.
    pub fn requested() -> bool {
        REQUESTED.load(SeqCst)
    }

    /// The output is being written: Ctrl-C no longer quits at once.
    pub fn writing(on: bool) {
        WRITING.store(on, SeqCst);
    }
}

/// The bar or spinner `render` shows on stderr when stderr is a terminal (and not
/// `--quiet`); lines said while it shows are printed above it.
static BAR: std::sync::OnceLock<indicatif::ProgressBar> = std::sync::OnceLock::new();

/// Prints an informational line on stderr, above the progress bar if one shows.
fn say(line: &str) {
    match BAR.get() {
        Some(bar) => bar.suspend(|| eprintln!("{line}")),
        None => eprintln!("{line}"),
    }
}

/// The progress of `render`: a stage, then frame k of N, with the time spent.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    quiet: bool,
}

impl Progress {
    /// A spinner (one frame) or a bar (several) on a terminal, nothing otherwise.
    fn start(frames: u32, quiet: bool) -> Self {
        use std::io::IsTerminal;
        if quiet || !std::io::stderr().is_terminal() {
            return Self { bar: None, quiet };
        }
        let template = if frames > 1 {
            "{spinner} {msg} [{elapsed}] {wide_bar} {pos}/{len}"
        } else {
            "{spinner} {msg} [{elapsed}]"
        };
        let bar = indicatif::ProgressBar::new(u64::from(frames)).with_style(
            indicatif::ProgressStyle::with_template(template).expect("a valid template"),
        );
        // Redrawn while a frame runs, so that the time goes on.
        bar.enable_steady_tick(std::time::Duration::from_millis(100));
        let bar = BAR.get_or_init(|| bar).clone();
        Self {
            bar: Some(bar),
            quiet,
        }
    }

    fn stage(&self, what: &str) {
        if let Some(bar) = &self.bar {
            bar.set_message(what.to_string());
        }
    }

    fn frame(&self, k: u32, frames: u32) {
        self.stage(&format!("frame {k}/{frames}"));
    }

    fn frame_done(&self, k: u32) {
        if let Some(bar) = &self.bar {
            bar.set_position(u64::from(k));
        }
    }

    /// An informational line (none with `--quiet`).
    fn say(&self, line: &str) {
        if !self.quiet {
            say(line);
        }
    }

    /// Clears the bar; lines after it are printed as usual.
    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

impl ViewArg {
    /// The debug view to write, `None` for the shaded image.
    fn view(self) -> Option<View> {
        match self {
            ViewArg::Final => None,
            ViewArg::LightCount => Some(View::LightCount),
            ViewArg::Position => Some(View::Position),
            ViewArg::Normal => Some(View::Normal),
            ViewArg::Material => Some(View::Material),
            ViewArg::Depth => Some(View::Depth),
            ViewArg::ErrorBound => Some(View::ErrorBound),
        }
    }
}

/// Debug views are PNG only (the error bound PNG or EXR), and naive has no bound.
fn check_view(view: Option<View>, format: Format, culling: CullArg) -> Result<(), Error> {
    if format == Format::Exr && view.is_some_and(|v| v != View::ErrorBound) {
        return Err(Error::invalid(
            "--view",
            "debug views are written as PNG (the error bound as PNG or EXR): use a .png output",
        ));
    }
    if view == Some(View::ErrorBound) && culling == CullArg::Naive {
        return Err(Error::invalid(
            "--view",
            "error-bound: naive shading is exact and has no bound; choose another --culling",
        ));
    }
    Ok(())
}

impl RenderArgs {
    /// What each frame is rendered with.
    fn settings(&self, view: Option<View>, format: Format) -> RenderSettings {
        RenderSettings {
            tonemap: Tonemap {
                operator: match self.tonemap {
                    ToneArg::Clamp => ToneOperator::Clamp,
                    ToneArg::Reinhard => ToneOperator::Reinhard,
                },
                exposure: self.exposure,
            },
            culling: Culling {
                mode: self.culling.into(),
                epsilon: self.epsilon,
                near_epsilon: self.near_epsilon,
                error: self.error,
                far_field: match self.far_field {
                    FarArg::Tree => FarField::Tree,
                    FarArg::Drop => FarField::Drop,
                },
            },
            // What it writes: the 8-bit image (PNG) or the HDR one (EXR), or a view's
            // inputs; the HDR image and the bound for the cut statistics it reports.
            read_ldr: view.is_none() && format != Format::Exr,
            read_hdr: format == Format::Exr
                || self.culling != CullArg::Naive
                || matches!(view, Some(View::LightCount | View::ErrorBound)),
            read_gbuffer: view.is_some_and(|v| v != View::LightCount && v != View::ErrorBound),
            read_error_bound: self.culling != CullArg::Naive,
            ..RenderSettings::new(self.width, self.height)
        }
    }
}

/// Writes the frame, or the debug view of it, to `output`.
fn write_output(
    frame: &lightsum::Frame,
    camera: &lightsum::scene::Camera,
    view: Option<View>,
    format: Format,
    output: &std::path::Path,
) -> Result<(), Error> {
    match (view, frame.error_bound.as_ref()) {
        (None, _) => write_frame(frame, output),
        (Some(View::ErrorBound), Some(bound)) if format == Format::Exr => {
            lightsum::output::write_exr(bound, frame.width, frame.height, output)
        }
        (Some(v), _) => lightsum::output::write_png(&render_view(frame, camera, v), output),
    }
}

/// The mode, the cut statistics and the GPU time of a rendered frame, on stderr.
fn report_frame(frame: &lightsum::Frame) {
    if let Some(stats) = lightsum::views::cut_statistics(frame) {
        eprintln!(
            "lightsum: {}: cut {:.1} nodes mean, {} p99, {} pixels at the cap; certified bound {:.3} % mean, {:.3} % median, {:.3} % p99 of the pixel, {:.3} % of the image's light",
            frame.culling.name(),
            stats.mean_nodes,
            stats.p99_nodes,
            stats.capped,
            stats.mean_relative_bound * 100.0,
            stats.median_relative_bound * 100.0,
            stats.p99_relative_bound * 100.0,
            stats.image_relative_bound * 100.0
        );
    } else {
        eprintln!("lightsum: {}", frame.culling.name());
    }
    eprintln!(
        "lightsum: G-buffer {} bytes per pixel",
        frame.gbuffer_bytes_per_pixel
    );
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
    args.check()?;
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
        lightsum::bench::compare::compare(
            &mut report,
            b,
            &p.display().to_string(),
            args.noise / 100.0,
        );
    }
    write_reports(args, &report, baseline.as_ref())?;
    print!("{}", lightsum::bench::summary_table(&report));
    if report.baseline.is_some() {
        println!();
        print!("{}", lightsum::bench::compare::comparison_table(&report));
    }
    Ok(match args.fail_if_slower {
        Some(pct) => slower_verdict(&report, pct),
        None => ExitCode::SUCCESS,
    })
}

impl BenchArgs {
    /// The checks clap cannot make, before anything is read or measured.
    fn check(&self) -> Result<(), Error> {
        if !(self.epsilon.is_finite() && self.epsilon > 0.0) {
            return Err(Error::invalid(
                "--epsilon",
                format!("{} is not > 0", self.epsilon),
            ));
        }
        if !(self.near_epsilon.is_finite() && self.near_epsilon > 0.0) {
            return Err(Error::invalid(
                "--near-epsilon",
                format!("{} is not > 0", self.near_epsilon),
            ));
        }
        if !(self.error.is_finite() && self.error > 0.0 && self.error < 1.0) {
            return Err(Error::invalid(
                "--error",
                format!("{} is not in (0, 1)", self.error),
            ));
        }
        for &n in &self.lights {
            if n == 0 || n > lightsum::scene::limits::MAX_LIGHTS {
                return Err(Error::invalid(
                    "--lights",
                    format!("{n} is not in 1..={}", lightsum::scene::limits::MAX_LIGHTS),
                ));
            }
        }
        if !(self.noise.is_finite() && (0.0..100.0).contains(&self.noise)) {
            return Err(Error::invalid(
                "--noise",
                format!("{} is not a percentage in [0, 100)", self.noise),
            ));
        }
        if let Some(pct) = self.fail_if_slower {
            if !(pct.is_finite() && pct >= 0.0) {
                return Err(Error::invalid(
                    "--fail-if-slower",
                    format!("{pct} is not a percentage >= 0"),
                ));
            }
        }
        self.check_outputs()
    }

    /// Every output's folder exists, and the plot is SVG.
    fn check_outputs(&self) -> Result<(), Error> {
        for path in [&self.json, &self.csv, &self.plot].into_iter().flatten() {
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
        if let Some(p) = &self.plot {
            if p.extension().and_then(|e| e.to_str()) != Some("svg") {
                return Err(Error::invalid(
                    format!("--plot {}", p.display()),
                    "the plot is written as SVG: use a .svg path",
                ));
            }
        }
        Ok(())
    }
}

/// The JSON, CSV and plot that `args` asks for.
fn write_reports(
    args: &BenchArgs,
    report: &lightsum::bench::Report,
    baseline: Option<&lightsum::bench::Report>,
) -> Result<(), Error> {
    let write = |path: &PathBuf, text: String| {
        std::fs::write(path, text).map_err(|e| Error::Output {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
    };
    if let Some(p) = &args.json {
        write(
            p,
            serde_json::to_string_pretty(report).expect("plain data serialises"),
        )?;
    }
    if let Some(p) = &args.csv {
        write(p, lightsum::bench::to_csv(report))?;
    }
    if let Some(p) = &args.plot {
        lightsum::bench::write_plot(report, baseline, p)?;
    }
    Ok(())
}

/// `--fail-if-slower PCT`: failure, naming them, when some configuration is slower
/// than the baseline by more than PCT percent with confidence.
fn slower_verdict(report: &lightsum::bench::Report, pct: f64) -> ExitCode {
    use lightsum::bench::compare;
    let slower = compare::slower_than(report, pct);
    if slower.is_empty() {
        return ExitCode::SUCCESS;
    }
    eprintln!(
        "lightsum: slower than the baseline by more than {pct} % (with {:.0} % confidence) in {}:",
        100.0 * compare::CONFIDENCE,
        slower.len()
    );
    for s in &slower {
        eprintln!("  {s}");
    }
    ExitCode::FAILURE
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
    let options = LoadOptions {
        allow_paths: args.files.allow_path.clone(),
        ..LoadOptions::default()
    };
    let base = load_scene(&args.scene, &options)?;
    let mut renderer = Renderer::new(&context_options(cli)?)?;
    let info = renderer.device_info().clone();
    let say = |line: String| {
        if !cli.quiet {
            eprintln!("{line}");
        }
    };
    say(format!(
        "lightsum: bench on {} ({})",
        info.name, info.driver
    ));
    // Every size is checked before anything is measured.
    for &(width, height) in &args.resolution {
        RenderSettings::new(width, height).validate_for(renderer.device_info())?;
    }
    let roofline = renderer.measure_roofline(3)?;
    say(format!(
        "lightsum: roofline (FMA kernel): {roofline:.1} GFLOP/s"
    ));
    let configs = args.configs();
    let bar = progress_bar(configs.len() as u64 * u64::from(args.repeat), cli.quiet);
    let mut report = empty_report(&info, roofline, args);
    let measured = args.drop_slow_naive(&configs, &bar, &mut report.skipped);
    let run = lightsum::bench::RunOptions {
        epsilon: args.epsilon,
        near_epsilon: args.near_epsilon,
        error: args.error,
        warmup: args.warmup,
        frames: args.frames,
        roofline_gflops: roofline,
    };
    let rounds = measure_rounds(&mut renderer, &base, &measured, args, &run, &bar)?;
    bar.finish_and_clear();
    for (c, r) in measured.iter().zip(&rounds) {
        report.records.push(lightsum::bench::record_of_rounds(
            &args.scene,
            c.lights,
            c,
            r,
            roofline,
        ));
    }
    lightsum::bench::attach_errors(&mut report.records, &rounds);
    let again = roofline_again(&mut renderer, &mut report)?;
    say(again);
    Ok(report)
}

/// A progress bar on a terminal (unless `quiet`), hidden otherwise.
fn progress_bar(len: u64, quiet: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !quiet && std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(len)
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// The report of this run before any record is added.
fn empty_report(info: &DeviceInfo, roofline: f64, args: &BenchArgs) -> lightsum::bench::Report {
    lightsum::bench::Report {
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
        flops_per_pair: lightsum::bench::FLOPS_PER_PAIR,
        epsilon: args.epsilon,
        near_epsilon: Some(args.near_epsilon),
        error: Some(args.error),
        records: Vec::new(),
        skipped: Vec::new(),
        seed: Some(args.seed),
        rounds: args.repeat,
        baseline: None,
    }
}

impl BenchArgs {
    /// Every configuration of the sweep, distribution by resolution by light count
    /// by culling mode.
    fn configs(&self) -> Vec<lightsum::bench::Config> {
        use lightsum::bench::{Config, Distribution};
        let mut configs = Vec::new();
        for &dist in &self.distribution {
            for &(width, height) in &self.resolution {
                for &lights in &self.lights {
                    for &culling in &self.culling {
                        configs.push(Config {
                            lights,
                            width,
                            height,
                            culling: culling.into(),
                            distribution: match dist {
                                DistArg::Uniform => Distribution::Uniform,
                                DistArg::Clustered => Distribution::Clustered,
                            },
                            falloff: self.falloff.into(),
                        });
                    }
                }
            }
        }
        configs
    }

    /// The configurations to measure: all but the naive ones above
    /// `--max-naive-pairs`, which are listed in `skipped`.
    fn drop_slow_naive<'c>(
        &self,
        configs: &'c [lightsum::bench::Config],
        bar: &indicatif::ProgressBar,
        skipped: &mut Vec<String>,
    ) -> Vec<&'c lightsum::bench::Config> {
        let mut measured = Vec::new();
        for c in configs {
            let pairs = c.lights as f64 * f64::from(c.width) * f64::from(c.height);
            if c.culling == CullMode::Naive && pairs > self.max_naive_pairs {
                let why = format!(
                    "{}: skipped, {pairs:.2e} pairs > --max-naive-pairs {:.2e}",
                    c.label(),
                    self.max_naive_pairs
                );
                bar.println(&why);
                skipped.push(why);
                bar.inc(u64::from(self.repeat));
            } else {
                measured.push(c);
            }
        }
        measured
    }
}

/// Measures every configuration `--repeat` times, round after round, so that a slow
/// spell of the machine falls on every configuration rather than on a few; the
/// rounds of each configuration, in the order of `measured`.
fn measure_rounds(
    renderer: &mut Renderer,
    base: &Scene,
    measured: &[&lightsum::bench::Config],
    args: &BenchArgs,
    run: &lightsum::bench::RunOptions,
    bar: &indicatif::ProgressBar,
) -> Result<Vec<Vec<lightsum::bench::Round>>, Error> {
    use lightsum::bench::{measure_round, scene_with_lights, Pass, Stat};
    use std::collections::hash_map::Entry;
    let mut scenes = std::collections::HashMap::new();
    let mut rounds = vec![Vec::new(); measured.len()];
    for k in 1..=args.repeat {
        for (c, done) in measured.iter().zip(&mut rounds) {
            let mut text = c.label();
            if args.repeat > 1 {
                text = format!("round {k}/{}: {text}", args.repeat);
            }
            bar.set_message(text.clone());
            let scene = match scenes.entry((c.lights, c.distribution.name())) {
                Entry::Occupied(e) => e.into_mut(),
                Entry::Vacant(e) => e.insert(scene_with_lights(
                    base,
                    c.lights,
                    c.distribution,
                    c.falloff,
                    args.seed,
                )?),
            };
            let mut r = measure_round(renderer, scene, c, run)?;
            let median = |p: Pass| Stat::of(r.timings.iter().map(|t| p.of(t)).collect()).median;
            bar.println(format!(
                "{text}: frame {:.1} ms (median; shade {:.1}, cull {:.1}), {:.1} lights/pixel (max {})",
                median(Pass::Frame),
                median(Pass::Shade),
                median(Pass::Cull),
                r.pairs as f64 / r.covered.max(1) as f64,
                r.max_lights_per_pixel,
            ));
            if let Some(cut) = &r.cut {
                bar.println(format!(
                    "{text}: cut {:.1} nodes (p99 {}, {} pixels at the cap), certified bound {:.2} % of the pixel (median {:.2} %, p99 {:.2} %; {:.2} % of the image's light)",
                    cut.mean_nodes,
                    cut.p99_nodes,
                    cut.capped,
                    100.0 * cut.mean_relative_bound,
                    100.0 * cut.median_relative_bound,
                    100.0 * cut.p99_relative_bound,
                    100.0 * cut.image_relative_bound
                ));
            }
            // Only the last round's images are compared with naive's.
            if k < args.repeat {
                r.hdr = Vec::new();
            }
            done.push(r);
            bar.inc(1);
        }
    }
    Ok(rounds)
}

/// The roofline is the most the device showed: measured again after the sweep, the
/// higher figure is the one efficiencies are quoted against (a shared machine can be
/// slowed for a while by others' work). The line that says which was used.
fn roofline_again(
    renderer: &mut Renderer,
    report: &mut lightsum::bench::Report,
) -> Result<String, Error> {
    let again = renderer.measure_roofline(3)?;
    let mut line = format!("lightsum: roofline again after the sweep: {again:.1} GFLOP/s");
    if again > report.roofline_gflops {
        line.push_str(" (used)");
        report.roofline_gflops = again;
        for r in &mut report.records {
            r.roofline_efficiency = r.shade_gflops / again;
        }
    }
    Ok(line)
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
