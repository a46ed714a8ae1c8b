//! The benchmark's plot: median frame time against light count, log–log, one line
//! per culling mode and resolution (and distribution, when the runs have several),
//! the baseline's lines dashed beside this run's. SVG only.

use super::{Record, Report};
use crate::error::{Error, Result};
use plotters::coord::combinators::{BindKeyPoints, LogCoord, WithKeyPoints};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::path::Path;

/// Culling modes in legend order, with their colours.
const MODES: [(&str, RGBColor); 4] = [
    ("naive", RGBColor(31, 119, 180)),
    ("tiled", RGBColor(230, 110, 0)),
    ("clustered", RGBColor(44, 150, 44)),
    ("lightcuts", RGBColor(148, 103, 189)),
];
const OTHER: RGBColor = RGBColor(140, 86, 75);

/// What one line stands for.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Line {
    mode: usize,
    culling: String,
    pixels: u64,
    width: u32,
    height: u32,
    distribution: String,
}

impl Line {
    fn of(r: &Record) -> Self {
        Self {
            mode: MODES
                .iter()
                .position(|m| m.0 == r.culling)
                .unwrap_or(MODES.len()),
            culling: r.culling.clone(),
            pixels: u64::from(r.width) * u64::from(r.height),
            width: r.width,
            height: r.height,
            distribution: r.distribution.clone(),
        }
    }

    fn has(&self, r: &Record) -> bool {
        *self == Line::of(r)
    }
}

/// `v` lights as 512, 1k, 2.5k, 10k, 1M.
fn count_label(v: f64) -> String {
    let (x, unit) = if v >= 1e6 {
        (v / 1e6, "M")
    } else if v >= 1e3 {
        (v / 1e3, "k")
    } else {
        (v, "")
    };
    let s = format!("{x:.1}");
    format!("{}{unit}", s.trim_end_matches(".0"))
}

/// `v` ms as 0.5 ms, 2 ms, 1000 ms.
fn ms_label(v: f64) -> String {
    let s = if v >= 1.0 {
        format!("{v:.0}")
    } else if v >= 0.1 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    };
    format!("{s} ms")
}

/// Tick positions on a log axis over `lo..hi`: labelled ones (powers of ten where the
/// range holds three of them, else 1-2-5 steps) and unlabelled grid lines (the rest of
/// 1..9 × 10^k).
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let first = lo.log10().floor() as i32;
    let last = hi.log10().ceil() as i32;
    let at = |steps: &[f64]| -> Vec<f64> {
        (first..=last)
            .flat_map(|k| steps.iter().map(move |m| m * 10f64.powi(k)))
            .filter(|v| (lo..=hi).contains(v))
            .collect()
    };
    let all = at(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    let mut bold = at(&[1.0]);
    if bold.len() < 3 {
        bold = at(&[1.0, 2.0, 5.0]);
    }
    if bold.len() < 2 {
        bold = all.clone();
    }
    let light = all.into_iter().filter(|v| !bold.contains(v)).collect();
    (bold, light)
}

type LogAxis = WithKeyPoints<LogCoord<f64>>;

fn log_axis(lo: f64, hi: f64) -> LogAxis {
    let (bold, light) = log_ticks(lo, hi);
    (lo..hi)
        .log_scale()
        .with_key_points(bold)
        .with_light_points(light)
}

/// The driver without the words the device's name already has (so that the title
/// names the device once): `llvmpipe Mesa 22.3.6 (LLVM 15.0.6)` beside
/// `llvmpipe (LLVM 15.0.6, 256 bits)` is `Mesa 22.3.6`.
fn driver_beyond_device(device: &str, driver: &str) -> String {
    let bare = |w: &str| {
        w.trim_matches(|c: char| "(),;".contains(c))
            .to_ascii_lowercase()
    };
    let known: Vec<String> = device.split_whitespace().map(bare).collect();
    driver
        .split_whitespace()
        .filter(|w| !known.contains(&bare(w)))
        .map(|w| w.trim_matches(|c: char| "(),;".contains(c)))
        .filter(|w| !w.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

type Area<'b> = DrawingArea<SVGBackend<'b>, Shift>;
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<LogAxis, LogAxis>>;
/// A line's label, colour and marker shape, for the legend.
type LegendEntry = (String, RGBColor, usize);

/// A drawing error as a failure to write `path`.
fn draw_error<E: std::error::Error + Send + Sync>(
    path: &Path,
) -> impl Fn(DrawingAreaErrorKind<E>) -> Error + '_ {
    move |e| Error::Output {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// Writes the plot of `report`, with `baseline`'s medians dashed beside it.
pub fn write_plot(report: &Report, baseline: Option<&Report>, path: &Path) -> Result<()> {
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
    let old: &[Record] = baseline.map_or(&[], |b| &b.records);
    let (lights, times) =
        extent(recs, old).ok_or_else(|| fail("no positive frame time to plot".into()))?;
    let mut lines: Vec<Line> = recs.iter().chain(old).map(Line::of).collect();
    lines.sort();
    lines.dedup();

    let root = SVGBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_error(path))?;
    let (top, body) = root.split_vertically(56);
    draw_title(&top, report, baseline, path)?;
    let (plot_area, legend_area) = body.split_horizontally(760);
    let mut chart = chart(&plot_area, lights, times, path)?;
    let legend = draw_lines(&mut chart, &root, &lines, recs, old, path)?;
    draw_legend(&legend_area, &legend, baseline.is_some(), path)?;
    root.present().map_err(|e| fail(e.to_string()))
}

/// The light counts' and the positive frame times' ranges over both runs; `None`
/// without a positive frame time.
fn extent(recs: &[Record], old: &[Record]) -> Option<((f64, f64), (f64, f64))> {
    let all = || recs.iter().chain(old);
    let lights = all().fold((f64::MAX, 0.0f64), |(a, b), r| {
        (a.min(r.lights as f64), b.max(r.lights as f64))
    });
    let times = all()
        .map(|r| r.frame_ms.median)
        .filter(|&t| t > 0.0)
        .fold((f64::MAX, 0.0f64), |(a, b), t| (a.min(t), b.max(t)));
    (times.1 > 0.0).then_some((lights, times))
}

/// The title (the device named once) and the line under it: frames, rounds, build,
/// and which file the dashed lines are.
fn draw_title(top: &Area, report: &Report, baseline: Option<&Report>, path: &Path) -> Result<()> {
    let extra = driver_beyond_device(&report.device, &report.driver);
    let title = if extra.is_empty() {
        format!("lightsum bench on {}", report.device)
    } else {
        format!("lightsum bench on {}, {extra}", report.device)
    };
    top.draw(&Text::new(title, (16, 10), ("sans-serif", 24).into_font()))
        .map_err(draw_error(path))?;
    let frames = report.records.iter().map(|r| r.frames).max().unwrap_or(0);
    let mut sub = format!(
        "median GPU frame time of {frames} frames{}; {}",
        if report.rounds > 1 {
            format!(" in {} rounds", report.rounds)
        } else {
            String::new()
        },
        report.build
    );
    if let Some(b) = baseline {
        // The file's name, not its folder (which the title has no room for).
        let name = report.baseline.as_ref().map_or("baseline".into(), |b| {
            Path::new(&b.path)
                .file_name()
                .map_or(b.path.clone(), |n| n.to_string_lossy().into_owned())
        });
        sub.push_str(&format!("; dashed: {name}"));
        if b.device != report.device {
            sub.push_str(&format!(" on {}", b.device));
        }
    }
    top.draw(&Text::new(
        sub,
        (16, 34),
        ("sans-serif", 16).into_font().color(&RGBColor(90, 90, 90)),
    ))
    .map_err(draw_error(path))?;
    Ok(())
}

/// The log–log chart over the light counts' and frame times' ranges, with its grid
/// and labelled axes.
fn chart<'a, 'b>(
    area: &'a Area<'b>,
    (lmin, lmax): (f64, f64),
    (tmin, tmax): (f64, f64),
    path: &Path,
) -> Result<Chart<'a, 'b>> {
    let x = log_axis(lmin / 1.3, lmax * 1.3);
    let y = log_axis(tmin / 1.5, tmax * 1.5);
    let mut chart = ChartBuilder::on(area)
        .margin_left(12)
        .margin_right(8)
        .margin_bottom(12)
        .x_label_area_size(44)
        .y_label_area_size(78)
        .build_cartesian_2d(x, y)
        .map_err(draw_error(path))?;
    chart
        .configure_mesh()
        .x_desc("lights")
        .y_desc("frame time (median)")
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", 16))
        .x_label_formatter(&|v| count_label(*v))
        .y_label_formatter(&|v| ms_label(*v))
        .bold_line_style(RGBColor(200, 200, 200))
        .light_line_style(RGBColor(236, 236, 236))
        .draw()
        .map_err(draw_error(path))?;
    Ok(chart)
}

/// Draws each line of this run (solid, filled markers) and of the baseline (dashed,
/// hollow); the legend's entries, in line order.
fn draw_lines(
    chart: &mut Chart,
    root: &Area,
    lines: &[Line],
    recs: &[Record],
    old: &[Record],
    path: &Path,
) -> Result<Vec<LegendEntry>> {
    let several_distributions = lines
        .iter()
        .any(|l| l.distribution != lines[0].distribution);
    let label = |l: &Line| {
        let mut s = format!("{} {}x{}", l.culling, l.width, l.height);
        if several_distributions {
            s = format!("{s} {}", l.distribution);
        }
        s
    };
    let mut legend = Vec::new();
    let mut variant = vec![0usize; MODES.len() + 1];
    let mut resolutions: Vec<u64> = lines.iter().map(|l| l.pixels).collect();
    resolutions.sort();
    resolutions.dedup();
    for line in lines {
        let base = MODES.get(line.mode).map_or(OTHER, |m| m.1);
        // Variants of one mode (resolutions, distributions) darken step by step.
        let shade = 1.0 - 0.28 * variant[line.mode] as f64;
        variant[line.mode] += 1;
        let color = RGBColor(
            (f64::from(base.0) * shade) as u8,
            (f64::from(base.1) * shade) as u8,
            (f64::from(base.2) * shade) as u8,
        );
        let marker = resolutions
            .iter()
            .position(|&p| p == line.pixels)
            .unwrap_or(0);
        let points = |rs: &[Record]| -> Vec<(f64, f64)> {
            let mut pts: Vec<(f64, f64)> = rs
                .iter()
                .filter(|r| line.has(r) && r.frame_ms.median > 0.0)
                .map(|r| (r.lights as f64, r.frame_ms.median))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            pts
        };
        let (new, base_pts) = (points(recs), points(old));
        if !base_pts.is_empty() {
            chart
                .draw_series(DashedLineSeries::new(
                    base_pts.clone(),
                    7,
                    5,
                    color.stroke_width(2),
                ))
                .map_err(draw_error(path))?;
            for p in &base_pts {
                draw_marker_px(root, chart.backend_coord(p), marker, color, false)?;
            }
        }
        if !new.is_empty() {
            chart
                .draw_series(LineSeries::new(new.clone(), color.stroke_width(2)))
                .map_err(draw_error(path))?;
            for p in &new {
                draw_marker_px(root, chart.backend_coord(p), marker, color, true)?;
            }
        }
        legend.push((label(line), color, marker));
    }
    Ok(legend)
}

/// The legend beside the plot, and with a baseline, which lines are which run.
fn draw_legend(area: &Area, legend: &[LegendEntry], baseline: bool, path: &Path) -> Result<()> {
    let font = ("sans-serif", 17).into_font();
    let mut y = 24;
    for (text, color, marker) in legend {
        area.draw(&PathElement::new(
            vec![(12, y), (44, y)],
            color.stroke_width(2),
        ))
        .map_err(draw_error(path))?;
        draw_marker_px(area, (28, y), *marker, *color, true)?;
        area.draw(&Text::new(text.clone(), (54, y - 8), font.clone()))
            .map_err(draw_error(path))?;
        y += 24;
    }
    if baseline {
        y += 10;
        let grey = RGBColor(60, 60, 60);
        area.draw(&PathElement::new(
            vec![(12, y), (44, y)],
            grey.stroke_width(2),
        ))
        .map_err(draw_error(path))?;
        draw_marker_px(area, (28, y), 0, grey, true)?;
        area.draw(&Text::new("this run", (54, y - 8), font.clone()))
            .map_err(draw_error(path))?;
        y += 24;
        area.draw(&DashedPathElement::new(
            vec![(12, y), (44, y)],
            7,
            5,
            grey.stroke_width(2),
        ))
        .map_err(draw_error(path))?;
        draw_marker_px(area, (28, y), 0, grey, false)?;
        area.draw(&Text::new("baseline", (54, y - 8), font.clone()))
            .map_err(draw_error(path))?;
    }
    Ok(())
}

/// One marker at pixel `p` of `area`: the shape tells the resolution; filled for
/// this run, hollow for the baseline.
fn draw_marker_px(
    area: &Area,
    p: (i32, i32),
    shape: usize,
    color: RGBColor,
    filled: bool,
) -> Result<()> {
    let fail = |e: DrawingAreaErrorKind<_>| Error::Output {
        path: "plot".into(),
        reason: e.to_string(),
    };
    let at = EmptyElement::at(p);
    let (outer, inner) = (color.filled(), WHITE.filled());
    let hollow = !filled;
    match shape % 4 {
        0 => {
            area.draw(&(at + Circle::new((0, 0), 5, outer)))
                .map_err(fail)?;
            if hollow {
                area.draw(&(EmptyElement::at(p) + Circle::new((0, 0), 3, inner)))
                    .map_err(fail)?;
            }
        }
        1 => {
            area.draw(&(at + TriangleMarker::new((0, 0), 7, outer)))
                .map_err(fail)?;
            if hollow {
                area.draw(&(EmptyElement::at(p) + TriangleMarker::new((0, 0), 3, inner)))
                    .map_err(fail)?;
            }
        }
        2 => {
            area.draw(&(at + Rectangle::new([(-4, -4), (4, 4)], outer)))
                .map_err(fail)?;
            if hollow {
                area.draw(&(EmptyElement::at(p) + Rectangle::new([(-2, -2), (2, 2)], inner)))
                    .map_err(fail)?;
            }
        }
        _ => {
            area.draw(&(at + Cross::new((0, 0), 5, color.stroke_width(2))))
                .map_err(fail)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_read_as_counts_and_milliseconds() {
        assert_eq!(count_label(1000.0), "1k");
        assert_eq!(count_label(2500.0), "2.5k");
        assert_eq!(count_label(100_000.0), "100k");
        assert_eq!(count_label(1e6), "1M");
        assert_eq!(count_label(512.0), "512");
        assert_eq!(ms_label(20.0), "20 ms");
        assert_eq!(ms_label(0.5), "0.5 ms");
    }

    #[test]
    fn log_ticks_are_decades_or_one_two_five() {
        let (bold, light) = log_ticks(800.0, 1.3e6);
        assert_eq!(bold, vec![1e3, 1e4, 1e5, 1e6]);
        assert!(light.contains(&2e3) && light.contains(&5e5));
        let (bold, _) = log_ticks(50.0, 650.0);
        assert_eq!(bold, vec![50.0, 100.0, 200.0, 500.0]);
        let (bold, _) = log_ticks(46.0, 7600.0);
        assert_eq!(bold, vec![50.0, 100.0, 200.0, 500.0, 1e3, 2e3, 5e3]);
    }

    #[test]
    fn the_device_is_named_once() {
        assert_eq!(
            driver_beyond_device(
                "llvmpipe (LLVM 15.0.6, 256 bits)",
                "llvmpipe Mesa 22.3.6 (LLVM 15.0.6)"
            ),
            "Mesa 22.3.6"
        );
    }
}
