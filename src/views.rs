//! Debug views of a frame: lights per pixel as a heat map with a legend, and the
//! G-buffer's position, normal, material and depth.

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

/// Renders `view` of `frame` (which must have its G-buffer read back for every view
/// but the light count). The light-count view is taller by a legend strip.
pub fn render_view(frame: &Frame, camera: &Camera, view: View) -> RgbImage {
    let (w, h) = (frame.width, frame.height);
    let gb = frame.gbuffer.as_ref();
    let covered = |i: usize| gb.is_none_or(|g| g.position[i][3] != 0.0);
    match view {
        View::LightCount => {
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
            // Legend: the ramp from 0 to the maximum, labelled at both ends.
            let bar_x0 = 8 + text_width("0", 1) as i64 + 6;
            let max_label = format!("{max} lights");
            let bar_x1 = (w as i64 - 14 - text_width(&max_label, 1) as i64).max(bar_x0 + 8);
            for x in bar_x0..bar_x1 {
                let t = (x - bar_x0) as f32 / (bar_x1 - bar_x0 - 1).max(1) as f32;
                for y in h + 6..h + LEGEND_H - 6 {
                    if x >= 0 && (x as u32) < w {
                        img.put_pixel(x as u32, y, Rgb(heat(t)));
                    }
                }
            }
            draw_text(&mut img, 8, (h + 10) as i64, "0", 1, [230, 230, 230]);
            draw_text(
                &mut img,
                bar_x1 + 6,
                (h + 10) as i64,
                &max_label,
                1,
                [230, 230, 230],
            );
            img
        }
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
