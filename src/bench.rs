//! `lightsum bench`: the headless deferred-shading benchmark.
//!
//! Sweeps light counts, resolutions, culling modes and light distributions; times
//! each configuration's passes with GPU timestamps (min, median, p95 over the timed
//! frames after warm-up); reports light-pixel pairs per second, lights per pixel, and
//! the shade pass's efficiency against an FMA-bound roofline kernel measured in the
//! same run. Reports go to JSON, CSV and an SVG plot.

use crate::error::{Error, Result};
use crate::scene::{Scene, SplitMix64};
use crate::{CullMode, Culling, PassTimings, RenderSettings, Renderer};
use glam::Vec3;
use serde::Serialize;
use std::path::Path;

/// Floating-point operations of one light-pixel evaluation of the benchmark's
/// workload (a Blinn-Phong or Phong point light), counted from `lighting.glsl`:
/// direction and distance 13, ⟨n,l⟩ 5, attenuation with window 12, half vector and
/// ⟨n,h⟩ 15, the power 3 (exp2, log2, multiply), the RGB products and sum 16.
pub const FLOPS_PER_PAIR: f64 = 64.0;

/// How the benchmark's lights are placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Distribution {
    /// Uniform in the scene's bounds, grown by half.
    Uniform,
    /// Around eight hot spots.
    Clustered,
}

impl Distribution {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Distribution::Uniform => "uniform",
            Distribution::Clustered => "clustered",
        }
    }
}

/// One configuration of the sweep.
#[derive(Clone, Debug)]
pub struct Config {
    /// Lights.
    pub lights: usize,
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// Culling mode.
    pub culling: CullMode,
    /// Light placement.
    pub distribution: Distribution,
}

/// min / median / p95 of one quantity, in milliseconds.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Stat {
    /// Smallest.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl Stat {
    fn of(mut v: Vec<f64>) -> Self {
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Self {
            min: v[0],
            median: at(0.5),
            p95: at(0.95),
        }
    }
}

/// One configuration's measurements. Field names are stable (the README lists them).
#[derive(Clone, Debug, Serialize)]
pub struct Record {
    /// Scene name or file.
    pub scene: String,
    /// Lights in the scene.
    pub lights: usize,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// naive, tiled or clustered.
    pub culling: &'static str,
    /// uniform or clustered.
    pub distribution: &'static str,
    /// Timed frames.
    pub frames: u32,
    /// G-buffer pass, ms.
    pub gbuffer_ms: Stat,
    /// Culling passes, ms.
    pub cull_ms: Stat,
    /// Shade pass, ms.
    pub shade_ms: Stat,
    /// Tonemap pass, ms.
    pub tonemap_ms: Stat,
    /// Readback copies, ms.
    pub readback_ms: Stat,
    /// The whole frame (sum of the passes), ms.
    pub frame_ms: Stat,
    /// Light-pixel pairs the shade pass evaluated per frame.
    pub pairs: u64,
    /// pairs / median shade time.
    pub pairs_per_second: f64,
    /// Mean lights evaluated per covered pixel.
    pub mean_lights_per_pixel: f64,
    /// Most lights evaluated at one pixel.
    pub max_lights_per_pixel: u32,
    /// Entries of all cells' light lists.
    pub list_entries: u64,
    /// pairs_per_second × FLOPS_PER_PAIR, in GFLOP/s.
    pub shade_gflops: f64,
    /// shade_gflops / roofline_gflops.
    pub roofline_efficiency: f64,
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Device name.
    pub device: String,
    /// Driver.
    pub driver: String,
    /// Vulkan version.
    pub vulkan: String,
    /// lightsum version and build profile.
    pub build: String,
    /// The FMA kernel's GFLOP/s on this device: the higher of two measurements, before
    /// and after the sweep.
    pub roofline_gflops: f64,
    /// FLOPs counted per light-pixel pair.
    pub flops_per_pair: f64,
    /// The cut-off ε of culling.
    pub epsilon: f32,
    /// One record per configuration.
    pub records: Vec<Record>,
    /// Configurations skipped, and why.
    pub skipped: Vec<String>,
}

/// `base` with its lights replaced by `n` point lights placed by `distribution` and
/// sized (windowed falloff) so a point sees about 16 of them.
pub fn scene_with_lights(
    base: &Scene,
    n: usize,
    distribution: Distribution,
    seed: u64,
) -> Result<Scene> {
    let mut s = base.clone();
    s.lights.clear();
    s.add_random_lights(n, seed)?;
    if distribution == Distribution::Clustered {
        let (min, max) = s.bounds().unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
        let mut rng = SplitMix64::new(seed ^ 0x5eed);
        let centres: Vec<Vec3> = (0..8)
            .map(|_| {
                Vec3::new(
                    rng.range(min.x, max.x),
                    rng.range(min.y, max.y),
                    rng.range(min.z, max.z),
                )
            })
            .collect();
        let spread = (max - min).length() * 0.06;
        for l in &mut s.lights {
            if let crate::scene::LightKind::Point { position } = &mut l.kind {
                let c = centres[(rng.next_u64() % 8) as usize];
                *position = c + Vec3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                ) * spread;
            }
        }
    }
    Ok(s)
}

/// How each configuration is run.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// Culling cut-off ε.
    pub epsilon: f32,
    /// Untimed frames first.
    pub warmup: u32,
    /// Timed frames.
    pub frames: u32,
    /// The roofline kernel's GFLOP/s, for the efficiency figure.
    pub roofline_gflops: f64,
}

/// Runs one configuration: `warmup` untimed frames, then `frames` timed ones.
pub fn run_config(
    renderer: &mut Renderer,
    scene: &Scene,
    scene_name: &str,
    config: &Config,
    run: &RunOptions,
) -> Result<Record> {
    let RunOptions {
        epsilon,
        warmup,
        frames,
        roofline_gflops,
    } = *run;
    let settings = RenderSettings {
        culling: Culling {
            mode: config.culling,
            epsilon,
            ..Culling::default()
        },
        read_gbuffer: false,
        ..RenderSettings::new(config.width, config.height)
    };
    renderer.set_scene(scene)?;
    for _ in 0..warmup {
        renderer.draw(&settings)?;
    }
    let mut timings: Vec<PassTimings> = Vec::new();
    let mut last = None;
    for _ in 0..frames.max(1) {
        let frame = renderer.draw(&settings)?;
        timings.push(
            frame
                .timings
                .ok_or_else(|| Error::Unsupported("the device has no timestamps".into()))?,
        );
        last = Some(frame);
    }
    let frame = last.expect("at least one frame");
    let counts: Vec<u32> = frame.lights_per_pixel().collect();
    let covered: Vec<u32> = counts.iter().copied().filter(|&c| c > 0).collect();
    let pairs: u64 = covered.iter().map(|&c| u64::from(c)).sum();
    let stat = |f: fn(&PassTimings) -> f64| Stat::of(timings.iter().map(f).collect());
    let shade = stat(|t| t.shade_ms);
    let pairs_per_second = pairs as f64 / (shade.median * 1e-3);
    let shade_gflops = pairs_per_second * FLOPS_PER_PAIR * 1e-9;
    Ok(Record {
        scene: scene_name.to_string(),
        lights: scene.lights.len(),
        width: config.width,
        height: config.height,
        culling: config.culling.name(),
        distribution: config.distribution.name(),
        frames: frames.max(1),
        gbuffer_ms: stat(|t| t.gbuffer_ms),
        cull_ms: stat(|t| t.cull_ms),
        shade_ms: shade,
        tonemap_ms: stat(|t| t.tonemap_ms),
        readback_ms: stat(|t| t.readback_ms),
        frame_ms: stat(|t| t.total_ms()),
        pairs,
        pairs_per_second,
        mean_lights_per_pixel: pairs as f64 / covered.len().max(1) as f64,
        max_lights_per_pixel: covered.iter().copied().max().unwrap_or(0),
        list_entries: frame.list_entries,
        shade_gflops,
        roofline_efficiency: shade_gflops / roofline_gflops,
    })
}

/// The CSV columns, in order (stable; documented in the README).
pub const CSV_COLUMNS: &[&str] = &[
    "scene",
    "lights",
    "width",
    "height",
    "culling",
    "distribution",
    "frames",
    "gbuffer_ms_median",
    "cull_ms_median",
    "shade_ms_min",
    "shade_ms_median",
    "shade_ms_p95",
    "tonemap_ms_median",
    "readback_ms_median",
    "frame_ms_min",
    "frame_ms_median",
    "frame_ms_p95",
    "pairs",
    "pairs_per_second",
    "mean_lights_per_pixel",
    "max_lights_per_pixel",
    "list_entries",
    "shade_gflops",
    "roofline_efficiency",
];

/// The report as CSV, one line per record.
pub fn to_csv(report: &Report) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    for r in &report.records {
        let fields = [
            r.scene.replace(',', ";"),
            r.lights.to_string(),
            r.width.to_string(),
            r.height.to_string(),
            r.culling.to_string(),
            r.distribution.to_string(),
            r.frames.to_string(),
            format!("{:.4}", r.gbuffer_ms.median),
            format!("{:.4}", r.cull_ms.median),
            format!("{:.4}", r.shade_ms.min),
            format!("{:.4}", r.shade_ms.median),
            format!("{:.4}", r.shade_ms.p95),
            format!("{:.4}", r.tonemap_ms.median),
            format!("{:.4}", r.readback_ms.median),
            format!("{:.4}", r.frame_ms.min),
            format!("{:.4}", r.frame_ms.median),
            format!("{:.4}", r.frame_ms.p95),
            r.pairs.to_string(),
            format!("{:.0}", r.pairs_per_second),
            format!("{:.3}", r.mean_lights_per_pixel),
            r.max_lights_per_pixel.to_string(),
            r.list_entries.to_string(),
            format!("{:.3}", r.shade_gflops),
            format!("{:.4}", r.roofline_efficiency),
        ];
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

/// An SVG plot: median frame time against light count, log axes, one line per
/// culling mode (and resolution and distribution, when the sweep has several).
pub fn write_plot(report: &Report, path: &Path) -> Result<()> {
    use plotters::prelude::*;
    let fail = |e: String| Error::Output {
        path: path.display().to_string(),
        reason: e,
    };
    if path.extension().and_then(|e| e.to_str()) != Some("svg") {
        return Err(Error::invalid(
            format!("--plot {}", path.display()),
            "the plot is written as SVG: use a .svg path",
        ));
    }
    let recs = &report.records;
    if recs.is_empty() {
        return Err(fail("no records to plot".into()));
    }
    let (lmin, lmax) = recs.iter().fold((f64::MAX, 0.0f64), |(a, b), r| {
        (a.min(r.lights as f64), b.max(r.lights as f64))
    });
    let (tmin, tmax) = recs.iter().fold((f64::MAX, 0.0f64), |(a, b), r| {
        (a.min(r.frame_ms.median), b.max(r.frame_ms.median))
    });
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let title = format!("lightsum bench — {} ({})", report.device, report.driver);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(
            (lmin * 0.8..lmax * 1.25).log_scale(),
            (tmin * 0.7..tmax * 1.4).log_scale(),
        )
        .map_err(|e| fail(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("lights")
        .y_desc("frame time, median (ms)")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| {
            if *v >= 10.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        })
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    let mut keys: Vec<(String, u32, u32, &str)> = recs
        .iter()
        .map(|r| (r.culling.to_string(), r.width, r.height, r.distribution))
        .collect();
    keys.sort();
    keys.dedup();
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(23, 190, 207),
    ];
    for (i, key) in keys.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> = recs
            .iter()
            .filter(|r| {
                (r.culling, r.width, r.height, r.distribution)
                    == (key.0.as_str(), key.1, key.2, key.3)
            })
            .map(|r| (r.lights as f64, r.frame_ms.median))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let color = palette[i % palette.len()];
        let label = format!("{} {}x{} {}", key.0, key.1, key.2, key.3);
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(|e| fail(e.to_string()))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled())))
            .map_err(|e| fail(e.to_string()))?;
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.9))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    root.present().map_err(|e| fail(e.to_string()))
}
