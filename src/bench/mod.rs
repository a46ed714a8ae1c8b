//! `lightsum bench`: the headless deferred-shading benchmark.
//!
//! Sweeps light counts, resolutions, culling modes and light distributions; times
//! each configuration's passes with GPU timestamps (min, median, p95 over the timed
//! frames after warm-up); reports light-pixel pairs per second, lights per pixel, and
//! the shade pass's efficiency against an FMA-bound roofline kernel measured in the
//! same run. Reports go to JSON, CSV and an SVG plot ([`plot`]).
//!
//! `--repeat K` runs the whole sweep K times, round after round, and pools each
//! configuration's frames; every record keeps its per-frame times, so that a later
//! run can be compared with it ([`compare`]: ratios of medians with bootstrap
//! confidence intervals and a verdict).

pub mod compare;
pub mod plot;

pub use compare::{Baseline, Change, Verdict};
pub use plot::write_plot;

use crate::error::{Error, Result};
use crate::scene::{Scene, SplitMix64};
use crate::{CullMode, Culling, PassTimings, RenderSettings, Renderer};
use glam::Vec3;
use serde::{Deserialize, Serialize};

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
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    /// Smallest.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl Stat {
    /// The statistics of `v` (not empty).
    pub fn of(mut v: Vec<f64>) -> Self {
        v.sort_by(f64::total_cmp);
        Self {
            min: v[0],
            median: v[quantile_index(v.len(), 0.5)],
            p95: v[quantile_index(v.len(), 0.95)],
        }
    }
}

/// The index of quantile `q` in `n` sorted values (the nearest rank, as [`Stat`]
/// reports it; the median of an even count is the upper middle value).
pub(crate) fn quantile_index(n: usize, q: f64) -> usize {
    ((n - 1) as f64 * q).round() as usize
}

/// The median as [`Stat`] reports it (`v` not empty; reordered).
pub(crate) fn median(v: &mut [f64]) -> f64 {
    let i = quantile_index(v.len(), 0.5);
    *v.select_nth_unstable_by(i, f64::total_cmp).1
}

/// The quantities timed: the whole frame and each pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    /// The whole frame (the sum of the passes).
    Frame,
    /// G-buffer raster pass.
    Gbuffer,
    /// Culling passes.
    Cull,
    /// Shade pass.
    Shade,
    /// Tonemap pass.
    Tonemap,
    /// Readback copies.
    Readback,
}

impl Pass {
    /// Every quantity, the frame first.
    pub const ALL: [Pass; 6] = [
        Pass::Frame,
        Pass::Gbuffer,
        Pass::Cull,
        Pass::Shade,
        Pass::Tonemap,
        Pass::Readback,
    ];

    /// The name in JSON, CSV and tables.
    pub fn name(self) -> &'static str {
        match self {
            Pass::Frame => "frame",
            Pass::Gbuffer => "gbuffer",
            Pass::Cull => "cull",
            Pass::Shade => "shade",
            Pass::Tonemap => "tonemap",
            Pass::Readback => "readback",
        }
    }

    /// This quantity of one frame's timings, ms.
    pub fn of(self, t: &PassTimings) -> f64 {
        match self {
            Pass::Frame => t.total_ms(),
            Pass::Gbuffer => t.gbuffer_ms,
            Pass::Cull => t.cull_ms,
            Pass::Shade => t.shade_ms,
            Pass::Tonemap => t.tonemap_ms,
            Pass::Readback => t.readback_ms,
        }
    }
}

/// One value for the whole frame and one for each pass.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Passes<T> {
    /// The whole frame.
    pub frame: T,
    /// G-buffer pass.
    pub gbuffer: T,
    /// Culling passes.
    pub cull: T,
    /// Shade pass.
    pub shade: T,
    /// Tonemap pass.
    pub tonemap: T,
    /// Readback copies.
    pub readback: T,
}

impl<T> Passes<T> {
    /// `f` of each quantity.
    pub fn from_fn(mut f: impl FnMut(Pass) -> T) -> Self {
        Self {
            frame: f(Pass::Frame),
            gbuffer: f(Pass::Gbuffer),
            cull: f(Pass::Cull),
            shade: f(Pass::Shade),
            tonemap: f(Pass::Tonemap),
            readback: f(Pass::Readback),
        }
    }

    /// The value of `pass`.
    pub fn get(&self, pass: Pass) -> &T {
        match pass {
            Pass::Frame => &self.frame,
            Pass::Gbuffer => &self.gbuffer,
            Pass::Cull => &self.cull,
            Pass::Shade => &self.shade,
            Pass::Tonemap => &self.tonemap,
            Pass::Readback => &self.readback,
        }
    }
}

/// How far the rounds of `--repeat` drifted: the smallest and largest of the
/// per-round medians, each divided by the median of the pooled frames.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Smallest round median / pooled median.
    pub min: f64,
    /// Largest round median / pooled median.
    pub max: f64,
}

/// One configuration's measurements. Field names are stable (the README lists them).
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    pub culling: String,
    /// uniform or clustered.
    pub distribution: String,
    /// Timed frames, all rounds together.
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
    /// Rounds of the sweep whose frames were pooled (`--repeat`).
    #[serde(default = "one")]
    pub rounds: u32,
    /// With more than one round: the per-round medians relative to the pooled one.
    #[serde(default)]
    pub round_spread: Option<Passes<Spread>>,
    /// Every timed frame's times in ms, in the order measured (round after round).
    /// Absent from reports written before they were kept.
    #[serde(default)]
    pub per_frame_ms: Passes<Vec<f64>>,
    /// This run against `--baseline`, when given and the baseline has this
    /// configuration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vs_baseline: Option<Passes<Change>>,
}

fn one() -> u32 {
    1
}

impl Record {
    /// What identifies a configuration across runs.
    pub fn key(&self) -> (&str, usize, u32, u32, &str, &str) {
        (
            &self.scene,
            self.lights,
            self.width,
            self.height,
            &self.culling,
            &self.distribution,
        )
    }

    /// The configuration in words, e.g. `1000 lights 960x540 tiled uniform`.
    pub fn label(&self) -> String {
        format!(
            "{} lights {}x{} {} {}",
            self.lights, self.width, self.height, self.culling, self.distribution
        )
    }

    /// The statistics of `pass`.
    pub fn stat(&self, pass: Pass) -> &Stat {
        match pass {
            Pass::Frame => &self.frame_ms,
            Pass::Gbuffer => &self.gbuffer_ms,
            Pass::Cull => &self.cull_ms,
            Pass::Shade => &self.shade_ms,
            Pass::Tonemap => &self.tonemap_ms,
            Pass::Readback => &self.readback_ms,
        }
    }
}

/// The whole report.
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    /// Seed of the lights (absent from reports written before it was recorded).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Rounds of the whole sweep (`--repeat`).
    #[serde(default = "one")]
    pub rounds: u32,
    /// The run compared with (`--baseline`), and what matched.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline: Option<Baseline>,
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

/// One round of one configuration: its timed frames and what the last one counted.
#[derive(Clone, Debug)]
pub struct Round {
    /// Each timed frame's pass times.
    pub timings: Vec<PassTimings>,
    /// Light-pixel pairs the shade pass evaluated.
    pub pairs: u64,
    /// Pixels that some surface covers.
    pub covered: u64,
    /// Most lights evaluated at one pixel.
    pub max_lights_per_pixel: u32,
    /// Entries of all cells' light lists.
    pub list_entries: u64,
}

/// The settings a configuration's timed frames render with: the 8-bit image read
/// back, what a viewer shows (the HDR image, error bound and G-buffer not; a frame
/// moves only what it needs).
fn settings(config: &Config, epsilon: f32) -> RenderSettings {
    RenderSettings {
        culling: Culling {
            mode: config.culling,
            epsilon,
            ..Culling::default()
        },
        read_hdr: false,
        read_ldr: true,
        read_gbuffer: false,
        read_error_bound: false,
        ..RenderSettings::new(config.width, config.height)
    }
}

/// Runs one round of one configuration: `warmup` untimed frames, then `frames` timed
/// ones.
pub fn measure_round(
    renderer: &mut Renderer,
    scene: &Scene,
    config: &Config,
    run: &RunOptions,
) -> Result<Round> {
    let settings = settings(config, run.epsilon);
    renderer.set_scene(scene)?;
    for _ in 0..run.warmup {
        renderer.draw(&settings)?;
    }
    let mut timings: Vec<PassTimings> = Vec::new();
    for _ in 0..run.frames.max(1) {
        let frame = renderer.draw(&settings)?;
        timings.push(
            frame
                .timings
                .ok_or_else(|| Error::Unsupported("the device has no timestamps".into()))?,
        );
    }
    // One more frame, untimed, reads the HDR image, whose alpha counts the lights
    // each pixel summed (the same in every frame).
    let frame = renderer.draw(&RenderSettings {
        read_hdr: true,
        ..settings
    })?;
    let (mut pairs, mut covered, mut max) = (0u64, 0u64, 0u32);
    for c in frame.lights_per_pixel().filter(|&c| c > 0) {
        pairs += u64::from(c);
        covered += 1;
        max = max.max(c);
    }
    Ok(Round {
        timings,
        pairs,
        covered,
        max_lights_per_pixel: max,
        list_entries: frame.list_entries,
    })
}

/// The record of a configuration measured in `rounds` (not empty): the rounds'
/// frames pooled, the counts of the last round (every round renders the same image).
pub fn record_of_rounds(
    scene_name: &str,
    lights: usize,
    config: &Config,
    rounds: &[Round],
    roofline_gflops: f64,
) -> Record {
    let last = rounds.last().expect("at least one round");
    let per_frame_ms = Passes::from_fn(|p| {
        rounds
            .iter()
            .flat_map(|r| r.timings.iter().map(move |t| p.of(t)))
            .collect::<Vec<f64>>()
    });
    let stat = |p: Pass| Stat::of(per_frame_ms.get(p).clone());
    let round_spread = (rounds.len() > 1).then(|| {
        Passes::from_fn(|p| {
            let pooled = stat(p).median;
            let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
            for r in rounds {
                let mut v: Vec<f64> = r.timings.iter().map(|t| p.of(t)).collect();
                let m = median(&mut v) / pooled;
                min = min.min(m);
                max = max.max(m);
            }
            Spread { min, max }
        })
    });
    let shade = stat(Pass::Shade);
    let pairs_per_second = last.pairs as f64 / (shade.median * 1e-3);
    let shade_gflops = pairs_per_second * FLOPS_PER_PAIR * 1e-9;
    Record {
        scene: scene_name.to_string(),
        lights,
        width: config.width,
        height: config.height,
        culling: config.culling.name().to_string(),
        distribution: config.distribution.name().to_string(),
        frames: per_frame_ms.frame.len() as u32,
        gbuffer_ms: stat(Pass::Gbuffer),
        cull_ms: stat(Pass::Cull),
        shade_ms: shade,
        tonemap_ms: stat(Pass::Tonemap),
        readback_ms: stat(Pass::Readback),
        frame_ms: stat(Pass::Frame),
        pairs: last.pairs,
        pairs_per_second,
        mean_lights_per_pixel: last.pairs as f64 / last.covered.max(1) as f64,
        max_lights_per_pixel: last.max_lights_per_pixel,
        list_entries: last.list_entries,
        shade_gflops,
        roofline_efficiency: shade_gflops / roofline_gflops,
        rounds: rounds.len() as u32,
        round_spread,
        per_frame_ms,
        vs_baseline: None,
    }
}

/// Runs one configuration once: `warmup` untimed frames, then `frames` timed ones.
pub fn run_config(
    renderer: &mut Renderer,
    scene: &Scene,
    scene_name: &str,
    config: &Config,
    run: &RunOptions,
) -> Result<Record> {
    let round = measure_round(renderer, scene, config, run)?;
    Ok(record_of_rounds(
        scene_name,
        scene.lights.len(),
        config,
        &[round],
        run.roofline_gflops,
    ))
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
    "rounds",
    "frame_round_spread_min",
    "frame_round_spread_max",
    "baseline_frame_ms_median",
    "frame_ratio",
    "frame_ratio_ci_low",
    "frame_ratio_ci_high",
    "frame_verdict",
    "gbuffer_ratio",
    "gbuffer_ratio_ci_low",
    "gbuffer_ratio_ci_high",
    "gbuffer_verdict",
    "cull_ratio",
    "cull_ratio_ci_low",
    "cull_ratio_ci_high",
    "cull_verdict",
    "shade_ratio",
    "shade_ratio_ci_low",
    "shade_ratio_ci_high",
    "shade_verdict",
    "tonemap_ratio",
    "tonemap_ratio_ci_low",
    "tonemap_ratio_ci_high",
    "tonemap_verdict",
    "readback_ratio",
    "readback_ratio_ci_low",
    "readback_ratio_ci_high",
    "readback_verdict",
];

/// The report as CSV, one line per record. The columns after
/// `roofline_efficiency` are empty where they do not apply (one round; no
/// `--baseline`, or a configuration the baseline lacks).
pub fn to_csv(report: &Report) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    let opt = |v: Option<f64>| v.map(|v| format!("{v:.4}")).unwrap_or_default();
    for r in &report.records {
        let mut fields = vec![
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
            r.rounds.to_string(),
            opt(r.round_spread.as_ref().map(|s| s.frame.min)),
            opt(r.round_spread.as_ref().map(|s| s.frame.max)),
            opt(r.vs_baseline.as_ref().map(|v| v.frame.baseline_median_ms)),
        ];
        for p in Pass::ALL {
            match &r.vs_baseline {
                Some(v) => {
                    let c = v.get(p);
                    fields.extend([
                        opt(c.ratio),
                        opt(c.ci_low),
                        opt(c.ci_high),
                        c.verdict.name().to_string(),
                    ]);
                }
                None => fields.extend(std::iter::repeat_n(String::new(), 4)),
            }
        }
        debug_assert_eq!(fields.len(), CSV_COLUMNS.len());
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

/// The sweep's table, one line per record (stdout of `lightsum bench`).
pub fn summary_table(report: &Report) -> String {
    let mut out = String::new();
    for r in &report.records {
        out.push_str(&format!(
            "{:>8} lights {:>4}x{:<4} {:<9} {:<9} frame {:>9.2} ms  shade {:>9.2} ms  cull {:>7.2} ms  {:>9.3e} pairs/s  {:>6.1} lights/px  {:>5.1} % roofline",
            r.lights, r.width, r.height, r.culling, r.distribution, r.frame_ms.median, r.shade_ms.median, r.cull_ms.median,
            r.pairs_per_second, r.mean_lights_per_pixel, 100.0 * r.roofline_efficiency
        ));
        if let Some(s) = &r.round_spread {
            out.push_str(&format!(
                "  rounds {}: {:+.1}..{:+.1} %",
                r.rounds,
                100.0 * (s.frame.min - 1.0),
                100.0 * (s.frame.max - 1.0)
            ));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round(frames: &[f64]) -> Round {
        Round {
            timings: frames
                .iter()
                .map(|&ms| PassTimings {
                    gbuffer_ms: 1.0,
                    shade_ms: ms - 1.0,
                    ..PassTimings::default()
                })
                .collect(),
            pairs: 100,
            covered: 10,
            max_lights_per_pixel: 12,
            list_entries: 7,
        }
    }

    #[test]
    fn rounds_are_pooled_and_their_spread_kept() {
        let config = Config {
            lights: 8,
            width: 4,
            height: 2,
            culling: CullMode::Tiled,
            distribution: Distribution::Uniform,
        };
        let rounds = [round(&[10.0, 11.0, 12.0]), round(&[20.0, 21.0, 22.0])];
        let r = record_of_rounds("default", 8, &config, &rounds, 1.0);
        assert_eq!((r.frames, r.rounds), (6, 2));
        assert_eq!(r.per_frame_ms.frame, [10.0, 11.0, 12.0, 20.0, 21.0, 22.0]);
        assert_eq!(r.per_frame_ms.gbuffer, [1.0; 6]);
        // The pooled median is the upper middle frame, 20 ms; the rounds' are 11 and 21.
        assert_eq!(r.frame_ms.median, 20.0);
        let s = r.round_spread.unwrap().frame;
        assert_eq!((s.min, s.max), (11.0 / 20.0, 21.0 / 20.0));
        let one = record_of_rounds("default", 8, &config, &rounds[..1], 1.0);
        assert!(one.round_spread.is_none());
        assert_eq!(one.frame_ms.median, 11.0);
    }

    #[test]
    fn a_report_reads_back_what_it_wrote() {
        let config = Config {
            lights: 8,
            width: 4,
            height: 2,
            culling: CullMode::Naive,
            distribution: Distribution::Clustered,
        };
        let report = Report {
            device: "d".into(),
            driver: "v".into(),
            vulkan: "1.3".into(),
            build: "b".into(),
            roofline_gflops: 1.0,
            flops_per_pair: FLOPS_PER_PAIR,
            epsilon: 1e-3,
            records: vec![record_of_rounds(
                "default",
                8,
                &config,
                &[round(&[3.0, 4.0])],
                1.0,
            )],
            skipped: vec![],
            seed: Some(1),
            rounds: 1,
            baseline: None,
        };
        let text = serde_json::to_string(&report).unwrap();
        assert!(!text.contains("vs_baseline") && !text.contains("\"baseline\""));
        let back: Report = serde_json::from_str(&text).unwrap();
        assert_eq!(back.records[0].per_frame_ms, report.records[0].per_frame_ms);
        assert_eq!(back.records[0].key(), report.records[0].key());
        // A report written before per-frame times and rounds were kept still reads.
        let mut old: serde_json::Value = serde_json::from_str(&text).unwrap();
        for field in ["rounds", "round_spread", "per_frame_ms"] {
            old["records"][0].as_object_mut().unwrap().remove(field);
        }
        for field in ["rounds", "seed"] {
            old.as_object_mut().unwrap().remove(field);
        }
        let back: Report = serde_json::from_value(old).unwrap();
        assert_eq!((back.rounds, back.records[0].rounds), (1, 1));
        assert!(back.records[0].per_frame_ms.frame.is_empty());
    }
}
