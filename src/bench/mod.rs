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
use crate::scene::{Attenuation, Scene, SplitMix64};
use crate::views::CutStatistics;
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

/// How the benchmark's generated lights fall off with distance. The lights' places
/// and intensities are the same for each; only the attenuation differs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Falloff {
    /// KHR_lights_punctual's windowed inverse square, reaching zero at the light's
    /// range (sized so that a point sees about 16 lights): what culling cuts off.
    Windowed,
    /// 1 / max(r, r_min)², with the windowed light's r_min: reaches everywhere.
    InverseSquare,
    /// 1 / (r_min² + r²) (a1 = r_min², a2 = 0, a3 = 1): reaches everywhere, finite at 0.
    Polynomial,
}

impl Falloff {
    /// The name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Falloff::Windowed => "windowed",
            Falloff::InverseSquare => "inverse-square",
            Falloff::Polynomial => "polynomial",
        }
    }

    /// The attenuation that replaces a generated light's windowed `a`.
    pub fn apply(self, a: Attenuation) -> Attenuation {
        let r_min = match a {
            Attenuation::Windowed { r_min, .. } | Attenuation::InverseSquare { r_min } => r_min,
            _ => return a,
        };
        match self {
            Falloff::Windowed => a,
            Falloff::InverseSquare => Attenuation::InverseSquare { r_min },
            Falloff::Polynomial => Attenuation::Polynomial {
                a1: r_min * r_min,
                a2: 0.0,
                a3: 1.0,
            },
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
    /// The generated lights' falloff.
    pub falloff: Falloff,
}

impl Config {
    /// The configuration in words, e.g. `1000 lights 960x540 tiled uniform` (and the
    /// falloff where it is not the windowed default), as [`Record::label`] says it.
    pub fn label(&self) -> String {
        label(
            self.lights,
            (self.width, self.height),
            self.culling.name(),
            self.distribution.name(),
            self.falloff.name(),
        )
    }
}

/// The words of [`Config::label`] and [`Record::label`].
fn label(lights: usize, (w, h): (u32, u32), culling: &str, dist: &str, falloff: &str) -> String {
    let mut s = format!("{lights} lights {w}x{h} {culling} {dist}");
    if falloff != Falloff::Windowed.name() {
        s = format!("{s} {falloff}");
    }
    s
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
    /// The generated lights' falloff: windowed, inverse-square or polynomial.
    #[serde(default = "windowed")]
    pub falloff: String,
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
    /// The light trees' build, ms (in `frame_ms`; zero where no tree is needed).
    #[serde(default)]
    pub tree_ms: Stat,
    /// The far field's passes, ms (in `frame_ms`; zero where it has none).
    #[serde(default)]
    pub far_field_ms: Stat,
    /// The whole frame (sum of the passes), ms.
    pub frame_ms: Stat,
    /// Light-pixel pairs the shade pass evaluated per frame.
    pub pairs: u64,
    /// pairs / (median shade time + median far-field time).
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
    /// The far field's cuts and certified bound (every mode but naive), from the
    /// last frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cut: Option<CutRecord>,
    /// The last frame against naive's of the same configuration, where naive ran in
    /// the same sweep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_vs_naive: Option<ErrorRecord>,
    /// This run against `--baseline`, when given and the baseline has this
    /// configuration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vs_baseline: Option<Passes<Change>>,
}

fn one() -> u32 {
    1
}

fn windowed() -> String {
    Falloff::Windowed.name().to_string()
}

/// The far field's cuts in one frame, over the pixels that have a value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CutRecord {
    /// Mean nodes per pixel's cut (lightcuts: the whole cut; tiled and clustered:
    /// the far field's nodes beside the lists).
    pub nodes_mean: f64,
    /// 99th percentile of the nodes per cut.
    pub nodes_p99: u32,
    /// Pixels whose cut reached the cap.
    pub capped_pixels: usize,
    /// Mean certified error bound, relative to the pixel's value (max over RGB).
    pub bound_mean: f64,
    /// 99th percentile of the relative bound.
    pub bound_p99: f64,
    /// Median of the relative bound (0 in reports written before it was recorded).
    #[serde(default)]
    pub bound_median: f64,
    /// The pixels' bounds summed over their values summed (max over RGB): the share
    /// of the image's light the certificate leaves open (0 in older reports).
    #[serde(default)]
    pub bound_image: f64,
}

impl From<CutStatistics> for CutRecord {
    fn from(c: CutStatistics) -> Self {
        Self {
            nodes_mean: c.mean_nodes,
            nodes_p99: c.p99_nodes,
            capped_pixels: c.capped,
            bound_mean: c.mean_relative_bound,
            bound_p99: c.p99_relative_bound,
            bound_median: c.median_relative_bound,
            bound_image: c.image_relative_bound,
        }
    }
}

/// Per-pixel relative error of a frame against naive's: max over RGB of
/// |mode − naive|, divided by the naive pixel's largest channel, over the pixels whose
/// naive value exceeds 1e-6.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorRecord {
    /// Mean relative error.
    pub mean: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
    /// Pixels compared.
    pub pixels: usize,
}

/// The relative error of `frame` against `naive` (HDR pixels of the same size).
pub fn measured_error(naive: &[[f32; 4]], frame: &[[f32; 4]]) -> ErrorRecord {
    let mut errors: Vec<f64> = naive
        .iter()
        .zip(frame)
        .filter_map(|(n, f)| {
            let value = f64::from(n[0].max(n[1]).max(n[2]));
            (value > 1e-6).then(|| {
                (0..3)
                    .map(|c| f64::from((f[c] - n[c]).abs()))
                    .fold(0.0, f64::max)
                    / value
            })
        })
        .collect();
    errors.sort_by(f64::total_cmp);
    let n = errors.len();
    if n == 0 {
        return ErrorRecord {
            mean: 0.0,
            p99: 0.0,
            max: 0.0,
            pixels: 0,
        };
    }
    ErrorRecord {
        mean: errors.iter().sum::<f64>() / n as f64,
        p99: errors[quantile_index(n, 0.99)],
        max: errors[n - 1],
        pixels: n,
    }
}

/// Fills each record's `error_vs_naive` from the last frames of `rounds` (one list of
/// rounds per record, in the same order), where naive ran with the same lights,
/// size, distribution and falloff.
pub fn attach_errors(records: &mut [Record], rounds: &[Vec<Round>]) {
    let same = |a: &Record, b: &Record| {
        (a.lights, a.width, a.height, &a.distribution, &a.falloff)
            == (b.lights, b.width, b.height, &b.distribution, &b.falloff)
    };
    for i in 0..records.len() {
        if records[i].culling == CullMode::Naive.name() {
            continue;
        }
        let naive = (0..records.len()).find(|&j| {
            records[j].culling == CullMode::Naive.name() && same(&records[i], &records[j])
        });
        let (Some(j), Some(mine)) = (naive, rounds[i].last()) else {
            continue;
        };
        if let Some(theirs) = rounds[j].last() {
            records[i].error_vs_naive = Some(measured_error(&theirs.hdr, &mine.hdr));
        }
    }
}

impl Record {
    /// What identifies a configuration across runs.
    pub fn key(&self) -> (&str, usize, u32, u32, &str, &str, &str) {
        (
            &self.scene,
            self.lights,
            self.width,
            self.height,
            &self.culling,
            &self.distribution,
            &self.falloff,
        )
    }

    /// The configuration in words, e.g. `1000 lights 960x540 tiled uniform` (and the
    /// falloff where it is not the windowed default).
    pub fn label(&self) -> String {
        label(
            self.lights,
            (self.width, self.height),
            &self.culling,
            &self.distribution,
            &self.falloff,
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
    /// The near field's cut-off for lights that never fall to zero (absent from
    /// reports written before it was recorded).
    #[serde(default)]
    pub near_epsilon: Option<f32>,
    /// The far field's error target E (absent from reports written before it was
    /// recorded).
    #[serde(default)]
    pub error: Option<f32>,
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
/// sized (windowed falloff) so a point sees about 16 of them, then given `falloff`.
pub fn scene_with_lights(
    base: &Scene,
    n: usize,
    distribution: Distribution,
    falloff: Falloff,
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
    for l in &mut s.lights {
        l.attenuation = falloff.apply(l.attenuation);
    }
    Ok(s)
}

/// How each configuration is run.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// Culling cut-off ε.
    pub epsilon: f32,
    /// The near field's cut-off for lights that never fall to zero.
    pub near_epsilon: f32,
    /// The far field's error target E (lightcuts' criterion).
    pub error: f32,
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
    /// The far field's cuts in the last frame (every mode but naive).
    pub cut: Option<CutStatistics>,
    /// The last frame's HDR image, for the error against naive.
    pub hdr: Vec<[f32; 4]>,
}

/// The settings a configuration's timed frames render with: the 8-bit image read
/// back, what a viewer shows (the HDR image, error bound and G-buffer not; a frame
/// moves only what it needs).
fn settings(config: &Config, run: &RunOptions) -> RenderSettings {
    RenderSettings {
        culling: Culling {
            mode: config.culling,
            epsilon: run.epsilon,
            near_epsilon: run.near_epsilon,
            error: run.error,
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
    let settings = settings(config, run);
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
    // each pixel summed (the same in every frame), and the far field's bound.
    let frame = renderer.draw(&RenderSettings {
        read_hdr: true,
        read_error_bound: config.culling != CullMode::Naive,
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
        cut: crate::views::cut_statistics(&frame),
        hdr: frame.hdr,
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
    let far_field_ms = Stat::of(
        rounds
            .iter()
            .flat_map(|r| r.timings.iter().map(|t| t.far_field_ms))
            .collect(),
    );
    // The far field's nodes are evaluated by its own passes: they count with them.
    let pairs_per_second = last.pairs as f64 / ((shade.median + far_field_ms.median) * 1e-3);
    let shade_gflops = pairs_per_second * FLOPS_PER_PAIR * 1e-9;
    Record {
        scene: scene_name.to_string(),
        lights,
        width: config.width,
        height: config.height,
        culling: config.culling.name().to_string(),
        distribution: config.distribution.name().to_string(),
        falloff: config.falloff.name().to_string(),
        frames: per_frame_ms.frame.len() as u32,
        gbuffer_ms: stat(Pass::Gbuffer),
        cull_ms: stat(Pass::Cull),
        shade_ms: shade,
        tonemap_ms: stat(Pass::Tonemap),
        readback_ms: stat(Pass::Readback),
        tree_ms: Stat::of(
            rounds
                .iter()
                .flat_map(|r| r.timings.iter().map(|t| t.tree_ms))
                .collect(),
        ),
        far_field_ms,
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
        cut: last.cut.map(CutRecord::from),
        error_vs_naive: None,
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
    "falloff",
    "tree_ms_median",
    "far_field_ms_median",
    "cut_nodes_mean",
    "cut_nodes_p99",
    "cut_capped_pixels",
    "bound_mean",
    "bound_p99",
    "error_mean",
    "error_p99",
    "error_max",
    "bound_median",
    "bound_image",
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
        let cut = r.cut.as_ref();
        let err = r.error_vs_naive.as_ref();
        let opt6 = |v: Option<f64>| v.map(|v| format!("{v:.6}")).unwrap_or_default();
        fields.extend([
            r.falloff.clone(),
            format!("{:.4}", r.tree_ms.median),
            format!("{:.4}", r.far_field_ms.median),
            opt(cut.map(|c| c.nodes_mean)),
            cut.map(|c| c.nodes_p99.to_string()).unwrap_or_default(),
            cut.map(|c| c.capped_pixels.to_string()).unwrap_or_default(),
            opt6(cut.map(|c| c.bound_mean)),
            opt6(cut.map(|c| c.bound_p99)),
            opt6(err.map(|e| e.mean)),
            opt6(err.map(|e| e.p99)),
            opt6(err.map(|e| e.max)),
            opt6(cut.map(|c| c.bound_median)),
            opt6(cut.map(|c| c.bound_image)),
        ]);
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
        if let Some(c) = &r.cut {
            out.push_str(&format!(
                "  cut {:.1} (p99 {}, {} capped) bound {:.2} % (median {:.2} %, p99 {:.2} %, of the image {:.2} %)",
                c.nodes_mean,
                c.nodes_p99,
                c.capped_pixels,
                100.0 * c.bound_mean,
                100.0 * c.bound_median,
                100.0 * c.bound_p99,
                100.0 * c.bound_image
            ));
        }
        if let Some(e) = &r.error_vs_naive {
            out.push_str(&format!(
                "  error vs naive {:.2} % (p99 {:.2} %, max {:.2} %)",
                100.0 * e.mean,
                100.0 * e.p99,
                100.0 * e.max
            ));
        }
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
            cut: None,
            hdr: vec![[0.5, 0.5, 0.5, 1.0]; 8],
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
            falloff: Falloff::Windowed,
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
            falloff: Falloff::InverseSquare,
        };
        let report = Report {
            device: "d".into(),
            driver: "v".into(),
            vulkan: "1.3".into(),
            build: "b".into(),
            roofline_gflops: 1.0,
            flops_per_pair: FLOPS_PER_PAIR,
            epsilon: 1e-3,
            near_epsilon: Some(0.02),
            error: Some(0.02),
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

    #[test]
    fn falloffs_replace_only_the_attenuation() {
        let w = Attenuation::Windowed {
            r_min: 0.1,
            range: 3.0,
        };
        assert_eq!(Falloff::Windowed.apply(w), w);
        assert_eq!(
            Falloff::InverseSquare.apply(w),
            Attenuation::InverseSquare { r_min: 0.1 }
        );
        let Attenuation::Polynomial { a1, a2, a3 } = Falloff::Polynomial.apply(w) else {
            panic!("polynomial");
        };
        assert!((a1 - 0.01).abs() < 1e-6, "a1 = r_min²: {a1}");
        assert_eq!((a2, a3), (0.0, 1.0));
        assert_eq!(
            Falloff::Polynomial.apply(Attenuation::None),
            Attenuation::None
        );
    }

    #[test]
    fn the_error_against_naive_is_relative_to_the_pixel() {
        let naive = [[1.0, 2.0, 0.5, 1.0], [0.0; 4], [4.0, 4.0, 4.0, 1.0]];
        // 0.1 off in red of a pixel whose largest channel is 2; 1 off in blue of 4.
        let frame = [[1.1, 2.0, 0.5, 1.0], [9.0; 4], [4.0, 4.0, 3.0, 1.0]];
        let e = measured_error(&naive, &frame);
        assert_eq!(e.pixels, 2, "the black pixel is not compared");
        assert!((e.max - 0.25).abs() < 1e-6, "{e:?}");
        assert!((e.mean - (0.05 + 0.25) / 2.0).abs() < 1e-6, "{e:?}");
        assert!((e.p99 - 0.25).abs() < 1e-6, "{e:?}");
    }

    #[test]
    fn errors_attach_to_the_matching_naive_record() {
        let config = |culling, lights| Config {
            lights,
            width: 4,
            height: 2,
            culling,
            distribution: Distribution::Uniform,
            falloff: Falloff::InverseSquare,
        };
        let mut dim = round(&[3.0]);
        dim.hdr = vec![[0.4, 0.4, 0.4, 1.0]; 8];
        let rounds = vec![vec![round(&[3.0])], vec![dim.clone()], vec![dim]];
        let mut records = vec![
            record_of_rounds("s", 8, &config(CullMode::Naive, 8), &rounds[0], 1.0),
            record_of_rounds("s", 8, &config(CullMode::Lightcuts, 8), &rounds[1], 1.0),
            record_of_rounds("s", 9, &config(CullMode::Lightcuts, 9), &rounds[2], 1.0),
        ];
        attach_errors(&mut records, &rounds);
        assert!(records[0].error_vs_naive.is_none());
        let e = records[1].error_vs_naive.expect("naive ran with 8 lights");
        assert!((e.max - 0.2).abs() < 1e-6 && e.pixels == 8, "{e:?}");
        assert!(
            records[2].error_vs_naive.is_none(),
            "no naive with 9 lights"
        );
    }
}
