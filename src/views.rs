//! Debug views of a frame: lights per pixel and the certified error bound relative to
//! the pixel's value as heat maps with a legend, and the G-buffer's position, normal,
//! material and depth.

use crate::label::{draw_text, text_width};
use crate::scene::Camera;
use crate::Frame;
use glam::Vec3;
use image::{Rgb, RgbImage};

/// What `--view` shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Lights summed per pixel, as a heat map with a legend.
    LightCount,
    /// World position, scaled to the visible bounds.
    Position,
    /// World normal, n·½ + ½.
    Normal,
    /// A colour per material index.
    Material,
    /// View depth, near white to far black.
    Depth,
    /// The certified error bound relative to the pixel's value (the largest channel
    /// of each), as a heat map from 0 to the frame's 99.9th percentile, with a legend;
    /// pixels whose cut reached its cap are white.
    ErrorBound,
}

/// A perceptual ramp (dark blue → cyan → yellow → red) for t in [0, 1].
pub fn heat(t: f32) -> [u8; 3] {
    let stops = [
        Vec3::new(0.05, 0.03, 0.25),
        Vec3::new(0.0, 0.45, 0.85),
        Vec3::new(0.1, 0.85, 0.75),
        Vec3::new(0.95, 0.9, 0.2),
        Vec3::new(0.85, 0.1, 0.05),
    ];
    let x = t.clamp(0.0, 1.0) * (stops.len() - 1) as f32;
    let i = (x as usize).min(stops.len() - 2);
    let c = stops[i].lerp(stops[i + 1], x - i as f32);
    [c.x, c.y, c.z].map(|v| (v * 255.0).round() as u8)
}

const LEGEND_H: u32 = 28;

/// The legend strip below a `w`×`h` heat map: the ramp, labelled `low` and `high`.
fn legend(img: &mut RgbImage, w: u32, h: u32, low: &str, high: &str) {
    let bar_x0 = 8 + text_width(low, 1) as i64 + 6;
    let bar_x1 = (w as i64 - 14 - text_width(high, 1) as i64).max(bar_x0 + 8);
    for x in bar_x0..bar_x1 {
        let t = (x - bar_x0) as f32 / (bar_x1 - bar_x0 - 1).max(1) as f32;
        for y in h + 6..h + LEGEND_H - 6 {
            if x >= 0 && (x as u32) < w {
                img.put_pixel(x as u32, y, Rgb(heat(t)));
            }
        }
    }
    draw_text(img, 8, (h + 10) as i64, low, 1, [230, 230, 230]);
    draw_text(img, bar_x1 + 6, (h + 10) as i64, high, 1, [230, 230, 230]);
}

/// Lights summed per pixel.
fn light_count(frame: &Frame) -> RgbImage {
    let (w, h) = (frame.width, frame.height);
    let counts: Vec<u32> = frame.lights_per_pixel().collect();
    let max = counts.iter().copied().max().unwrap_or(0).max(1);
    let mut img = RgbImage::new(w, h + LEGEND_H);
    for (i, &c) in counts.iter().enumerate() {
        let px = if c == 0 {
            [0, 0, 0]
        } else {
            heat(c as f32 / max as f32)
        };
        img.put_pixel(i as u32 % w, i as u32 / w, Rgb(px));
    }
    legend(&mut img, w, h, "0", &format!("{max} lights"));
    img
}

/// Per pixel, the certified bound relative to the pixel's value (largest channels),
/// where the frame has a bound and the pixel a value.
pub fn relative_bounds(frame: &Frame) -> Vec<Option<f32>> {
    let Some(bound) = frame.error_bound.as_ref() else {
        return vec![None; frame.hdr.len()];
    };
    bound
        .iter()
        .zip(&frame.hdr)
        .map(|(b, v)| bound_and_value(b, v).map(|(b, v)| b / v))
        .collect()
}

/// A pixel's largest channel of the certified bound `b` and of its HDR value `v`,
/// where it has a value (covered, or cut, and above zero).
fn bound_and_value(b: &[f32; 4], v: &[f32; 4]) -> Option<(f32, f32)> {
    let value = v[0].max(v[1]).max(v[2]);
    let covered = v[3] > 0.0 || b[3] != 0.0;
    (covered && value > 0.0).then(|| (b[0].max(b[1]).max(b[2]), value))
}

/// A frame's cuts of the far field, over its pixels that have a value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CutStatistics {
    /// Mean nodes (and lights) per pixel's cut.
    pub mean_nodes: f64,
    /// 99th percentile of the nodes per cut.
    pub p99_nodes: u32,
    /// Pixels whose cut reached the cap.
    pub capped: usize,
    /// Mean certified bound relative to the pixel's value (a few near-black pixels,
    /// whose bound is mostly the far light they may or may not see, can make it
    /// large: see `median_relative_bound` and `image_relative_bound`).
    pub mean_relative_bound: f64,
    /// 99th percentile of it.
    pub p99_relative_bound: f64,
    /// Median of it.
    pub median_relative_bound: f64,
    /// The pixels' bounds summed, relative to their values summed (largest channels):
    /// how much of the image's light the certificate leaves open.
    pub image_relative_bound: f64,
}

/// The cut statistics of `frame`, where it has an error bound (a mode but naive).
pub fn cut_statistics(frame: &Frame) -> Option<CutStatistics> {
    let bound = frame.error_bound.as_ref()?;
    Some(statistics_of(bound, &frame.hdr))
}

/// The cut statistics of an error-bound image (rgb: the bound, a: the cut's nodes,
/// negative where capped) over the HDR image's pixels that have a value.
fn statistics_of(bound: &[[f32; 4]], hdr: &[[f32; 4]]) -> CutStatistics {
    let mut nodes: Vec<u32> = Vec::new();
    let mut bounds: Vec<f64> = Vec::new();
    let mut capped = 0;
    let (mut bound_sum, mut value_sum) = (0.0f64, 0.0f64);
    for (b, v) in bound.iter().zip(hdr) {
        let Some((largest, value)) = bound_and_value(b, v) else {
            continue;
        };
        nodes.push(b[3].abs() as u32);
        bounds.push(f64::from(largest / value));
        capped += usize::from(b[3] < 0.0);
        bound_sum += f64::from(largest);
        value_sum += f64::from(value);
    }
    if nodes.is_empty() {
        return CutStatistics {
            mean_nodes: 0.0,
            p99_nodes: 0,
            capped: 0,
            mean_relative_bound: 0.0,
            p99_relative_bound: 0.0,
            median_relative_bound: 0.0,
            image_relative_bound: 0.0,
        };
    }
    nodes.sort_unstable();
    bounds.sort_by(f64::total_cmp);
    let at = |q: f64, n: usize| ((n as f64 * q) as usize).min(n - 1);
    CutStatistics {
        mean_nodes: nodes.iter().map(|&n| f64::from(n)).sum::<f64>() / nodes.len() as f64,
        p99_nodes: nodes[at(0.99, nodes.len())],
        capped,
        mean_relative_bound: bounds.iter().sum::<f64>() / bounds.len() as f64,
        p99_relative_bound: bounds[at(0.99, bounds.len())],
        median_relative_bound: bounds[at(0.5, bounds.len())],
        image_relative_bound: bound_sum / value_sum,
    }
}

/// The error bound relative to the pixel's value.
fn error_bound(frame: &Frame) -> RgbImage {
    let (w, h) = (frame.width, frame.height);
    let rel = relative_bounds(frame);
    let mut sorted: Vec<f32> = rel.iter().flatten().copied().collect();
    sorted.sort_by(f32::total_cmp);
    let top = sorted
        .get((sorted.len() as f64 * 0.999) as usize)
        .or(sorted.last())
        .copied()
        .unwrap_or(0.0)
        .max(1e-6);
    let capped = |i: usize| frame.error_bound.as_ref().is_some_and(|b| b[i][3] < 0.0);
    let mut img = RgbImage::new(w, h + LEGEND_H);
    for (i, r) in rel.iter().enumerate() {
        let px = match r {
            _ if capped(i) => [255, 255, 255],
            Some(r) => heat(r / top),
            None => [0, 0, 0],
        };
        img.put_pixel(i as u32 % w, i as u32 / w, Rgb(px));
    }
    let high = format!("{:.3} % of the pixel (p99.9)", top * 100.0);
    legend(&mut img, w, h, "0", &high);
    img
}

/// Renders `view` of `frame` (which must have its G-buffer read back for the
/// G-buffer views, and an error bound for that view). The light-count and
/// error-bound views are taller by a legend strip.
pub fn render_view(frame: &Frame, camera: &Camera, view: View) -> RgbImage {
    let (w, h) = (frame.width, frame.height);
    let gb = frame.gbuffer.as_ref();
    let covered = |i: usize| gb.is_none_or(|g| g.position[i][3] != 0.0);
    match view {
        View::LightCount => light_count(frame),
        View::ErrorBound => error_bound(frame),
        _ => {
            let g = gb.expect("G-buffer views need the G-buffer read back");
            let mut img = RgbImage::new(w, h);
            let forward = (camera.target - camera.position).normalize();
            let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            let (mut zlo, mut zhi) = (f32::MAX, f32::MIN);
            for i in 0..g.position.len() {
                if covered(i) {
                    let p = Vec3::from_slice(&g.position[i][..3]);
                    lo = lo.min(p);
                    hi = hi.max(p);
                    let z = (p - camera.position).dot(forward);
                    zlo = zlo.min(z);
                    zhi = zhi.max(z);
                }
            }
            for i in 0..g.position.len() {
                let px = if !covered(i) {
                    [0, 0, 0]
                } else {
                    let p = Vec3::from_slice(&g.position[i][..3]);
                    let c = match view {
                        View::Position => (p - lo) / (hi - lo).max(Vec3::splat(1e-6)),
                        View::Normal => Vec3::from_slice(&g.normal[i][..3]) * 0.5 + 0.5,
                        View::Material => {
                            let m = g.material[i].wrapping_mul(0x9e37_79b9);
                            crate::scene::hue((m >> 8) as f32 / (1u32 << 24) as f32)
                                .lerp(Vec3::ONE, 0.15)
                        }
                        _ => Vec3::splat(
                            1.0 - ((p - camera.position).dot(forward) - zlo)
                                / (zhi - zlo).max(1e-6),
                        ),
                    };
                    [c.x, c.y, c.z].map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
                };
                img.put_pixel(i as u32 % w, i as u32 / w, Rgb(px));
            }
            img
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 99 pixels of value 1 with bounds 0, 0.1 %, … 9.8 %, one near-black pixel
    /// (value 10⁻⁶) whose bound is 10⁻³, one background pixel: the mean relative
    /// bound is ten times the pixel's value, the median 5 %, the image's bound 4.9 %.
    #[test]
    fn a_near_black_pixel_moves_the_mean_not_the_median_or_the_image() {
        let mut bound: Vec<[f32; 4]> = (0..99)
            .map(|i| [0.001 * i as f32, 0.0, 0.0, 12.0])
            .collect();
        let mut hdr = vec![[1.0, 0.5, 0.25, 40.0]; 99];
        bound.push([1e-3, 0.0, 0.0, -300.0]);
        hdr.push([1e-6, 0.0, 0.0, 10.0]);
        bound.push([0.0; 4]);
        hdr.push([0.02, 0.02, 0.03, 0.0]);
        let s = statistics_of(&bound, &hdr);
        assert_eq!(s.capped, 1);
        assert_eq!(s.p99_nodes, 300);
        assert!((s.mean_nodes - (99.0 * 12.0 + 300.0) / 100.0).abs() < 1e-9);
        let sum: f64 = (0..99).map(|i| f64::from(0.001 * i as f32)).sum();
        assert!(
            (s.mean_relative_bound - (sum + 1000.0) / 100.0).abs() < 1e-3,
            "{s:?}"
        );
        assert!((s.median_relative_bound - 0.05).abs() < 1e-6, "{s:?}");
        assert!((s.p99_relative_bound - 1000.0).abs() < 1e-3, "{s:?}");
        let image = (sum + 1e-3) / (99.0 + 1e-6);
        assert!((s.image_relative_bound - image).abs() < 1e-9, "{s:?}");
    }
}
