//! Texture sampling as Vulkan specifies it (§16, "Texel Filtering"), on the CPU and in
//! `f64`, written from the specification rather than from the GLSL: the mip chain the
//! device makes by linear blits, the level of detail λ from the coordinates'
//! screen-space derivatives, the choice between the magnification and minification
//! filter, nearest and linear filtering within and between levels, and the wrap
//! modes. Texels are decoded (sRGB → linear) before filtering, as Vulkan does.

use crate::scene::{Filter, Sampler, Texture, Wrap};
use glam::DVec2;

/// One texture as the G-buffer pass samples it: its levels, decoded to linear RGBA.
#[derive(Clone, Debug)]
pub struct MipChain {
    /// Level 0 first; each level's texels row-major, row 0 at v = 0.
    pub levels: Vec<Level>,
}

/// One mip level.
#[derive(Clone, Debug)]
pub struct Level {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Linear RGBA.
    pub texels: Vec<[f64; 4]>,
}

/// sRGB decoding (IEC 61966-2-1) of an 8-bit code's value in [0, 1].
pub fn srgb_decode(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The 8-bit code nearest to linear `x` in the encoding (sRGB for rgb where `srgb`;
/// alpha and linear formats are unorm).
fn quantise(x: f64, srgb: bool) -> u8 {
    let e = if srgb {
        super::srgb_encode(x.clamp(0.0, 1.0))
    } else {
        x.clamp(0.0, 1.0)
    };
    (e * 255.0).round() as u8
}

fn decode(code: u8, srgb: bool) -> f64 {
    let c = code as f64 / 255.0;
    if srgb {
        srgb_decode(c)
    } else {
        c
    }
}

impl MipChain {
    /// `texture` as the device holds it in an sRGB (`srgb`) or unorm image with a
    /// full mip chain: each level from the one above by a linear-filtered blit
    /// (Vulkan §20.5: each destination texel samples the source at its centre mapped
    /// into the source, bilinearly with clamp-to-edge, in linear values), stored
    /// again as 8-bit codes.
    pub fn new(texture: &Texture, srgb: bool) -> Self {
        let channel_srgb = |c: usize| srgb && c < 3;
        let level0 = Level {
            width: texture.width,
            height: texture.height,
            texels: texture
                .rgba
                .chunks_exact(4)
                .map(|t| std::array::from_fn(|c| decode(t[c], channel_srgb(c))))
                .collect(),
        };
        let mut levels = vec![level0];
        while let Some(above) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let (w, h) = ((above.width / 2).max(1), (above.height / 2).max(1));
            let sx = above.width as f64 / w as f64;
            let sy = above.height as f64 / h as f64;
            let mut texels = Vec::with_capacity((w * h) as usize);
            for y in 0..h {
                for x in 0..w {
                    let u = (x as f64 + 0.5) * sx;
                    let v = (y as f64 + 0.5) * sy;
                    let clamp = |i: i64, n: u32| i.clamp(0, n as i64 - 1) as u32;
                    let f = bilinear(
                        above,
                        u,
                        v,
                        |i| clamp(i, above.width),
                        |j| clamp(j, above.height),
                    );
                    texels.push(std::array::from_fn(|c| {
                        decode(quantise(f[c], channel_srgb(c)), channel_srgb(c))
                    }));
                }
            }
            levels.push(Level {
                width: w,
                height: h,
                texels,
            });
        }
        Self { levels }
    }

    /// λ of Vulkan §16.5.6 (with the scale factors ρ as the larger of the two
    /// derivatives' lengths in texels of level 0) for coordinates that change by
    /// `dx` and `dy` from one pixel to the next.
    pub fn lod(&self, dx: DVec2, dy: DVec2) -> f64 {
        let size = DVec2::new(self.levels[0].width as f64, self.levels[0].height as f64);
        let rho = (dx * size).length().max((dy * size).length());
        rho.log2()
    }

    /// The texture sampled with `sampler` at `uv` and level of detail `lambda`
    /// (linear RGBA). Without mipmaps λ is clamped to [0, 0.25] (level 0, the
    /// minification filter where λ > 0), as the G-buffer pass's samplers do.
    pub fn sample(&self, sampler: &Sampler, uv: DVec2, lambda: f64) -> [f64; 4] {
        let q = (self.levels.len() - 1) as f64;
        let max_lod = if sampler.mipmap.is_some() { q } else { 0.25 };
        let lambda = if lambda.is_nan() { 0.0 } else { lambda };
        let lambda = lambda.clamp(0.0, max_lod);
        let filter = if lambda <= 0.0 {
            sampler.mag
        } else {
            sampler.min
        };
        match sampler.mipmap {
            None => self.sample_level(0, filter, sampler, uv),
            Some(Filter::Nearest) => {
                let d = if lambda <= 0.5 {
                    0.0
                } else {
                    (lambda + 0.5).ceil() - 1.0
                };
                self.sample_level(d.min(q) as usize, filter, sampler, uv)
            }
            Some(Filter::Linear) => {
                let hi = lambda.floor().min(q);
                let lo = (hi + 1.0).min(q);
                let delta = lambda - hi;
                let a = self.sample_level(hi as usize, filter, sampler, uv);
                let b = self.sample_level(lo as usize, filter, sampler, uv);
                std::array::from_fn(|c| a[c] * (1.0 - delta) + b[c] * delta)
            }
        }
    }

    fn sample_level(&self, level: usize, filter: Filter, s: &Sampler, uv: DVec2) -> [f64; 4] {
        let l = &self.levels[level];
        let u = uv.x * l.width as f64;
        let v = uv.y * l.height as f64;
        let wrap_u = |i: i64| wrap(i, l.width, s.wrap_u);
        let wrap_v = |j: i64| wrap(j, l.height, s.wrap_v);
        match filter {
            Filter::Nearest => {
                let (i, j) = (wrap_u(u.floor() as i64), wrap_v(v.floor() as i64));
                l.texels[(j * l.width + i) as usize]
            }
            Filter::Linear => bilinear(l, u, v, wrap_u, wrap_v),
        }
    }
}

/// The bilinear filter at unnormalised coordinates (u, v) of `l`, texel indices
/// wrapped by `wu` and `wv`.
fn bilinear(
    l: &Level,
    u: f64,
    v: f64,
    wu: impl Fn(i64) -> u32,
    wv: impl Fn(i64) -> u32,
) -> [f64; 4] {
    let (u, v) = (u - 0.5, v - 0.5);
    let (i0, j0) = (u.floor() as i64, v.floor() as i64);
    let (a, b) = (u - u.floor(), v - v.floor());
    let at = |i: i64, j: i64| l.texels[(wv(j) * l.width + wu(i)) as usize];
    let (t00, t10, t01, t11) = (
        at(i0, j0),
        at(i0 + 1, j0),
        at(i0, j0 + 1),
        at(i0 + 1, j0 + 1),
    );
    std::array::from_fn(|c| {
        (1.0 - a) * (1.0 - b) * t00[c]
            + a * (1.0 - b) * t10[c]
            + (1.0 - a) * b * t01[c]
            + a * b * t11[c]
    })
}

/// Texel index `i` of a level `n` texels wide, wrapped (Vulkan §16.9.1).
pub fn wrap(i: i64, n: u32, mode: Wrap) -> u32 {
    let n = n as i64;
    let w = match mode {
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::ClampToEdge => i.clamp(0, n - 1),
        Wrap::MirroredRepeat => {
            let t = i.rem_euclid(2 * n);
            if t < n {
                t
            } else {
                2 * n - 1 - t
            }
        }
    };
    w as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texture(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 4]) -> Texture {
        Texture {
            name: "t".into(),
            width: w,
            height: h,
            rgba: (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .flat_map(|(x, y)| f(x, y))
                .collect(),
        }
    }

    #[test]
    fn wrap_modes_follow_the_specification() {
        let got: Vec<u32> = (-5..9).map(|i| wrap(i, 4, Wrap::Repeat)).collect();
        assert_eq!(got, [3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0]);
        let got: Vec<u32> = (-5..9).map(|i| wrap(i, 4, Wrap::MirroredRepeat)).collect();
        assert_eq!(got, [3, 3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0]);
        let got: Vec<u32> = (-2..6).map(|i| wrap(i, 4, Wrap::ClampToEdge)).collect();
        assert_eq!(got, [0, 0, 0, 1, 2, 3, 3, 3]);
    }

    #[test]
    fn mips_of_a_checker_approach_its_mean_and_levels_halve() {
        let t = texture(16, 8, |x, y| {
            let v = if (x + y) % 2 == 0 { 255 } else { 0 };
            [v, v, v, 255]
        });
        let linear = MipChain::new(&t, false);
        let sizes: Vec<(u32, u32)> = linear.levels.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sizes, [(16, 8), (8, 4), (4, 2), (2, 1), (1, 1)]);
        // Level 1 averages each 2×2 block: half grey (128 of 255 after rounding).
        for t in &linear.levels[1].texels {
            assert!((t[0] - 128.0 / 255.0).abs() < 1e-9, "{t:?}");
        }
        // In sRGB the mean of black and white is linear 0.5, not code 128.
        let srgb = MipChain::new(&t, true);
        let grey = srgb.levels[1].texels[0][0];
        assert!((grey - 0.5).abs() < 0.005, "{grey}");
        // A 3-texel level: the blit samples at (x + 0.5)·3, between texels.
        let odd = texture(3, 1, |x, _| [[0, 255, 0][x as usize], 0, 0, 255]);
        let m = MipChain::new(&odd, false);
        assert_eq!((m.levels[1].width, m.levels[1].height), (1, 1));
        assert!((m.levels[1].texels[0][0] - 1.0).abs() < 1e-9);
    }

    #[test]
    fn filters_and_levels_are_chosen_by_lambda() {
        let t = texture(4, 4, |x, _| [(x * 85) as u8, 0, 0, 255]);
        let chain = MipChain::new(&t, false);
        let nearest = Sampler {
            mag: Filter::Nearest,
            min: Filter::Linear,
            mipmap: None,
            ..Sampler::default()
        };
        // Magnified (λ ≤ 0): nearest; u = 0.3 lies in texel 1.
        let uv = DVec2::new(0.3, 0.5);
        assert!((chain.sample(&nearest, uv, -1.0)[0] - 85.0 / 255.0).abs() < 1e-12);
        // Minified without mipmaps: linear on level 0, between texels 0 and 1.
        let lin = chain.sample(&nearest, uv, 3.0)[0];
        assert!((lin - 0.7 * 85.0 / 255.0).abs() < 1e-9, "{lin}");
        // λ from derivatives: one texel per pixel is λ = 0; four, 2.
        let d = DVec2::new(0.25, 0.0);
        assert!(chain.lod(d, DVec2::ZERO).abs() < 1e-12);
        assert!((chain.lod(d * 4.0, DVec2::ZERO) - 2.0).abs() < 1e-12);
        // Trilinear at λ = 10 is the last level (the mean).
        let mean = chain.sample(&Sampler::default(), uv, 10.0)[0];
        assert!((mean - chain.levels[2].texels[0][0]).abs() < 1e-12);
    }
}
