//! `lightsum bench --baseline OLD.json`: this run against an earlier one.
//!
//! Configurations are matched by [`Record::key`] (scene, lights, size, culling,
//! distribution). For the frame and each pass the ratio of medians, this run over the
//! baseline, comes with a percentile bootstrap confidence interval: both runs' frames
//! are resampled with replacement, [`RESAMPLES`] times from a fixed seed, and the
//! ratio of the resampled medians is taken each time. The verdict reads the interval
//! against a noise band of ±`noise` (as criterion.rs does): slower when the interval
//! lies wholly above 1 + noise, faster when wholly below 1 / (1 + noise), else within
//! noise.

use super::{median, quantile_index, Pass, Passes, Record, Report};
use crate::scene::SplitMix64;
use serde::{Deserialize, Serialize};

/// Bootstrap resamples per ratio.
pub const RESAMPLES: usize = 2000;
/// Coverage of the confidence interval.
pub const CONFIDENCE: f64 = 0.95;
/// Seed of the resampler (fixed: the same two runs always give the same intervals).
const SEED: u64 = 0x6c69_6768_7473_756d;
/// A pass counts towards `--fail-if-slower` only where its median is at least this
/// share of the frame's in one of the runs: the naive frames' cull interval, a few
/// microseconds between two timestamps, is noise in any ratio.
pub const NEGLIGIBLE_SHARE: f64 = 0.01;

/// What the interval says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The whole interval is below 1 / (1 + noise).
    Faster,
    /// The whole interval is above 1 + noise.
    Slower,
    /// The interval reaches into the noise band.
    WithinNoise,
    /// No interval: a run lacks per-frame times, or a median is not positive.
    Unknown,
}

impl Verdict {
    /// The name in JSON, CSV and tables.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Faster => "faster",
            Verdict::Slower => "slower",
            Verdict::WithinNoise => "within_noise",
            Verdict::Unknown => "unknown",
        }
    }
}

/// One quantity of one configuration against the baseline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Change {
    /// The baseline's median, ms.
    pub baseline_median_ms: f64,
    /// This run's median, ms.
    pub median_ms: f64,
    /// median_ms / baseline_median_ms (null when the baseline's median is 0).
    pub ratio: Option<f64>,
    /// Lower end of the bootstrap interval of the ratio.
    pub ci_low: Option<f64>,
    /// Upper end.
    pub ci_high: Option<f64>,
    /// Faster, slower or within noise.
    pub verdict: Verdict,
}

/// The `baseline` object of a report compared with an earlier one.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Baseline {
    /// The baseline file, as given.
    pub path: String,
    /// Its device.
    pub device: String,
    /// Its driver.
    pub driver: String,
    /// Its build.
    pub build: String,
    /// Its rounds.
    pub rounds: u32,
    /// Bootstrap resamples per ratio.
    pub resamples: usize,
    /// Coverage of the intervals.
    pub confidence: f64,
    /// The noise band's half-width, as a fraction (0.01 = ±1 %).
    pub noise: f64,
    /// Configurations matched (each record with `vs_baseline`).
    pub matched: usize,
    /// Configurations of the baseline this run lacks.
    pub only_in_baseline: Vec<String>,
    /// Configurations of this run the baseline lacks.
    pub only_in_this_run: Vec<String>,
    /// How the two runs differ beyond their configurations (device, build, ε, seed).
    pub warnings: Vec<String>,
}

/// The percentile bootstrap interval of median(new) / median(old) at `confidence`
/// from `resamples` resamples; `None` when a sample is empty or a resampled median
/// of `old` is not positive.
pub fn bootstrap_ratio(
    new: &[f64],
    old: &[f64],
    resamples: usize,
    confidence: f64,
    rng: &mut SplitMix64,
) -> Option<(f64, f64)> {
    if new.is_empty() || old.is_empty() || resamples == 0 {
        return None;
    }
    let mut draw = |from: &[f64], into: &mut Vec<f64>| {
        into.clear();
        into.extend((0..from.len()).map(|_| from[(rng.next_u64() % from.len() as u64) as usize]));
        median(into)
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut ratios = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        let n = draw(new, &mut a);
        let o = draw(old, &mut b);
        if !o.is_finite() || o <= 0.0 {
            return None;
        }
        ratios.push(n / o);
    }
    ratios.sort_by(f64::total_cmp);
    let tail = (1.0 - confidence) / 2.0;
    Some((
        ratios[quantile_index(resamples, tail)],
        ratios[quantile_index(resamples, 1.0 - tail)],
    ))
}

/// The verdict of an interval against a noise band of ±`noise` (a fraction).
pub fn verdict(ci: Option<(f64, f64)>, noise: f64) -> Verdict {
    match ci {
        None => Verdict::Unknown,
        Some((low, _)) if low > 1.0 + noise => Verdict::Slower,
        Some((_, high)) if high < 1.0 / (1.0 + noise) => Verdict::Faster,
        Some(_) => Verdict::WithinNoise,
    }
}

/// One quantity: this run's frames `new` (median `new_median`) against the
/// baseline's `old` (median `old_median`; its frames may be missing).
pub fn change(new: &[f64], new_median: f64, old: &[f64], old_median: f64, noise: f64) -> Change {
    let ratio = (old_median > 0.0).then(|| new_median / old_median);
    let ci = ratio
        .and_then(|_| bootstrap_ratio(new, old, RESAMPLES, CONFIDENCE, &mut SplitMix64::new(SEED)));
    Change {
        baseline_median_ms: old_median,
        median_ms: new_median,
        ratio,
        ci_low: ci.map(|c| c.0),
        ci_high: ci.map(|c| c.1),
        verdict: verdict(ci, noise),
    }
}

/// Every quantity of `new` against `old`.
pub fn compare_records(new: &Record, old: &Record, noise: f64) -> Passes<Change> {
    Passes::from_fn(|p| {
        change(
            new.per_frame_ms.get(p),
            new.stat(p).median,
            old.per_frame_ms.get(p),
            old.stat(p).median,
            noise,
        )
    })
}

fn scene_label(r: &Record) -> String {
    format!("{} {}", r.scene, r.label())
}

/// Compares `report` with `baseline` (read from `path`): fills each matched record's
/// `vs_baseline` and the report's `baseline`.
pub fn compare(report: &mut Report, baseline: &Report, path: &str, noise: f64) {
    let mut matched = 0;
    let mut only_in_this_run = Vec::new();
    for r in &mut report.records {
        r.vs_baseline = None;
        match baseline.records.iter().find(|o| o.key() == r.key()) {
            Some(old) => {
                r.vs_baseline = Some(compare_records(r, old, noise));
                matched += 1;
            }
            None => only_in_this_run.push(scene_label(r)),
        }
    }
    let only_in_baseline = baseline
        .records
        .iter()
        .filter(|o| !report.records.iter().any(|r| r.key() == o.key()))
        .map(scene_label)
        .collect();
    let mut warnings = Vec::new();
    let mut differs = |what: &str, old: String, new: String| {
        if old != new {
            warnings.push(format!("{what} differs: baseline {old}, this run {new}"));
        }
    };
    differs("device", baseline.device.clone(), report.device.clone());
    differs("driver", baseline.driver.clone(), report.driver.clone());
    differs("build", baseline.build.clone(), report.build.clone());
    differs(
        "epsilon",
        baseline.epsilon.to_string(),
        report.epsilon.to_string(),
    );
    let near = |e: Option<f32>| e.map_or("unrecorded".into(), |e| e.to_string());
    differs(
        "near epsilon",
        near(baseline.near_epsilon),
        near(report.near_epsilon),
    );
    let seed = |s: Option<u64>| s.map_or("unrecorded".into(), |s| s.to_string());
    differs("seed", seed(baseline.seed), seed(report.seed));
    if baseline
        .records
        .iter()
        .any(|r| r.per_frame_ms.frame.is_empty())
    {
        warnings.push(
            "the baseline has no per-frame times (written by an older lightsum): \
             ratios without intervals, verdicts unknown"
                .into(),
        );
    }
    report.baseline = Some(Baseline {
        path: path.to_string(),
        device: baseline.device.clone(),
        driver: baseline.driver.clone(),
        build: baseline.build.clone(),
        rounds: baseline.rounds,
        resamples: RESAMPLES,
        confidence: CONFIDENCE,
        noise,
        matched,
        only_in_baseline,
        only_in_this_run,
        warnings,
    });
}

/// The configurations and quantities slower than the baseline by more than `pct`
/// percent with confidence (the interval's lower end above 1 + pct/100), in words.
/// Passes under [`NEGLIGIBLE_SHARE`] of the frame in both runs are left out.
pub fn slower_than(report: &Report, pct: f64) -> Vec<String> {
    let mut out = Vec::new();
    for r in &report.records {
        let Some(v) = &r.vs_baseline else { continue };
        for p in Pass::ALL {
            let c = v.get(p);
            let negligible = p != Pass::Frame
                && c.median_ms < NEGLIGIBLE_SHARE * v.frame.median_ms
                && c.baseline_median_ms < NEGLIGIBLE_SHARE * v.frame.baseline_median_ms;
            if let (Some(low), Some(high), Some(ratio)) = (c.ci_low, c.ci_high, c.ratio) {
                if low > 1.0 + pct / 100.0 && !negligible {
                    out.push(format!(
                        "{} {}: {} {:.3} ms -> {:.3} ms, ratio {ratio:.3} [{low:.3}, {high:.3}]",
                        r.scene,
                        r.label(),
                        p.name(),
                        c.baseline_median_ms,
                        c.median_ms
                    ));
                }
            }
        }
    }
    out
}

/// The comparison as a table (stdout of `lightsum bench --baseline`): per
/// configuration the frame's medians, then the frame's and each pass's ratio with its
/// interval, then which of them are slower or faster; empty without a baseline.
pub fn comparison_table(report: &Report) -> String {
    let Some(b) = &report.baseline else {
        return String::new();
    };
    let rounds = |n: u32| format!("{n} round{}", if n == 1 { "" } else { "s" });
    let mut out = format!(
        "against {} ({}, {}; this run {}): ratio of medians this run / baseline [{:.0} % bootstrap interval, {} resamples]; slower or faster where the interval clears ±{} %\n",
        b.path,
        b.device,
        rounds(b.rounds),
        rounds(report.rounds),
        100.0 * b.confidence,
        b.resamples,
        100.0 * b.noise
    );
    for w in &b.warnings {
        out.push_str(&format!("  note: {w}\n"));
    }
    let width = report
        .records
        .iter()
        .map(|r| r.label().len())
        .max()
        .unwrap_or(0)
        .max("configuration".len());
    out.push_str(&format!(
        "{:<width$} {:>20}",
        "configuration", "frame ms base -> new"
    ));
    let cell = |c: &Change| match (c.ratio, c.ci_low, c.ci_high) {
        (Some(r), Some(l), Some(h)) => format!("{r:.2} [{l:.2}, {h:.2}]"),
        (Some(r), _, _) => format!("{r:.2} [-]"),
        _ => "-".into(),
    };
    // Every ratio column as wide as its widest cell.
    let matched = || report.records.iter().filter_map(|r| r.vs_baseline.as_ref());
    let cells = matched()
        .flat_map(|v| Pass::ALL.map(|p| cell(v.get(p)).len()))
        .max()
        .unwrap_or(0)
        .max(20);
    for p in Pass::ALL {
        out.push_str(&format!("  {:<cells$}", p.name()));
    }
    out.push_str("  verdict\n");
    for r in &report.records {
        let Some(v) = &r.vs_baseline else { continue };
        out.push_str(&format!(
            "{:<width$} {:>8.2} -> {:>8.2}",
            r.label(),
            v.frame.baseline_median_ms,
            v.frame.median_ms
        ));
        for p in Pass::ALL {
            out.push_str(&format!("  {:<cells$}", cell(v.get(p))));
        }
        out.push_str(&format!("  {}\n", verdicts(v)));
    }
    for k in &b.only_in_baseline {
        out.push_str(&format!("only in the baseline: {k}\n"));
    }
    for k in &b.only_in_this_run {
        out.push_str(&format!("only in this run:     {k}\n"));
    }
    out
}

/// A configuration's verdicts in words: which quantities are slower, faster or
/// unknown (the verdict alone where it is every quantity's), else "within noise".
fn verdicts(v: &Passes<Change>) -> String {
    let named = |verdict: Verdict| {
        Pass::ALL
            .iter()
            .filter(|p| v.get(**p).verdict == verdict)
            .map(|p| p.name())
            .collect::<Vec<_>>()
    };
    let mut said = Vec::new();
    for verdict in [Verdict::Slower, Verdict::Faster, Verdict::Unknown] {
        let names = named(verdict);
        if names.len() == Pass::ALL.len() {
            said.push(verdict.name().to_string());
        } else if !names.is_empty() {
            said.push(format!("{} {}", verdict.name(), names.join(", ")));
        }
    }
    if said.is_empty() {
        said.push("within noise".into());
    }
    said.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` frames of `ms` ± 3 %, deterministic.
    fn frames(ms: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = SplitMix64::new(seed);
        (0..n)
            .map(|_| ms * (1.0 + 0.03 * (2.0 * f64::from(rng.next_f32()) - 1.0)))
            .collect()
    }

    fn med(v: &[f64]) -> f64 {
        median(&mut v.to_vec())
    }

    #[test]
    fn identical_samples_are_within_noise() {
        let a = frames(10.0, 9, 1);
        let c = change(&a, med(&a), &a, med(&a), 0.01);
        assert_eq!(c.ratio, Some(1.0));
        let (low, high) = (c.ci_low.unwrap(), c.ci_high.unwrap());
        assert!(low <= 1.0 && high >= 1.0, "[{low}, {high}]");
        assert_eq!(c.verdict, Verdict::WithinNoise);
        // A single frame each: an interval of one point, still within noise.
        let c = change(&[5.0], 5.0, &[5.0], 5.0, 0.0);
        assert_eq!((c.ci_low, c.ci_high), (Some(1.0), Some(1.0)));
        assert_eq!(c.verdict, Verdict::WithinNoise);
    }

    #[test]
    fn twice_the_time_is_slower_and_half_is_faster() {
        let old = frames(10.0, 7, 2);
        let new: Vec<f64> = frames(10.0, 7, 3).iter().map(|t| 2.0 * t).collect();
        let c = change(&new, med(&new), &old, med(&old), 0.01);
        // The ratio is new over old: 2, not 0.5.
        let r = c.ratio.unwrap();
        assert!((r - 2.0).abs() < 0.15, "{r}");
        assert!(c.ci_low.unwrap() > 1.8 && c.ci_high.unwrap() < 2.2, "{c:?}");
        assert_eq!(c.verdict, Verdict::Slower);
        let back = change(&old, med(&old), &new, med(&new), 0.01);
        assert!((back.ratio.unwrap() - 0.5).abs() < 0.05);
        assert_eq!(back.verdict, Verdict::Faster);
    }

    #[test]
    fn overlapping_samples_are_within_noise() {
        // 2 % slower with 3 % jitter over five frames: not resolved.
        let old = frames(10.0, 5, 4);
        let new: Vec<f64> = frames(10.0, 5, 5).iter().map(|t| 1.02 * t).collect();
        let c = change(&new, med(&new), &old, med(&old), 0.01);
        assert_eq!(c.verdict, Verdict::WithinNoise, "{c:?}");
    }

    #[test]
    fn the_noise_band_and_missing_frames() {
        assert_eq!(verdict(Some((1.02, 1.05)), 0.01), Verdict::Slower);
        assert_eq!(verdict(Some((1.02, 1.05)), 0.03), Verdict::WithinNoise);
        assert_eq!(verdict(Some((0.90, 0.95)), 0.03), Verdict::Faster);
        assert_eq!(verdict(Some((0.90, 1.01)), 0.0), Verdict::WithinNoise);
        assert_eq!(verdict(None, 0.01), Verdict::Unknown);
        // A baseline written before per-frame times: a ratio, no interval.
        let c = change(&[2.0, 2.0], 2.0, &[], 1.0, 0.01);
        assert_eq!(
            (c.ratio, c.ci_low, c.verdict),
            (Some(2.0), None, Verdict::Unknown)
        );
        // A baseline median of zero: no ratio.
        let c = change(&[2.0], 2.0, &[0.0], 0.0, 0.01);
        assert_eq!((c.ratio, c.verdict), (None, Verdict::Unknown));
    }

    #[test]
    fn the_interval_is_reproducible() {
        let (a, b) = (frames(3.0, 20, 6), frames(3.3, 20, 7));
        let run = || bootstrap_ratio(&a, &b, 500, 0.95, &mut SplitMix64::new(9)).unwrap();
        assert_eq!(run(), run());
        let (low, high) = run();
        let point = med(&a) / med(&b);
        assert!(
            low < high && low <= point && point <= high,
            "{low} {point} {high}"
        );
    }
}
