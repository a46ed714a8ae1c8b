//! The packed G-buffer of `docs/gbuffer.md`, decoded on the host: what
//! [`super::GBuffer`] holds when a frame reads it back, and so what the CPU reference
//! shades. Written from the document, not from the GLSL (`shaders/gbuffer_pack.glsl`);
//! the tests below measure the encoding's worst angular error.

use crate::gpu_types::NO_MATERIAL;

/// Worst angle, in degrees, between a unit normal and its decoded octahedral
/// 2 × 16-bit snorm encoding (the tests below measure 0.00371°: 6.5e-5 rad).
pub const NORMAL_MAX_ERROR_DEG: f64 = 0.0038;
/// Worst angle, in degrees, between a unit tangent and its decoded octahedral
/// 2 × 15-bit snorm encoding (measured: 0.00742°: 1.3e-4 rad).
pub const TANGENT_MAX_ERROR_DEG: f64 = 0.0075;

/// Largest 16- and 15-bit snorm codes.
const SNORM16: f32 = 32767.0;
const SNORM15: f32 = 16383.0;

fn sign_not_zero(v: f32) -> f32 {
    if v >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// The unit vector of the point (x, y) of the unfolded octahedron, [-1, 1]².
fn oct_decode(x: f32, y: f32) -> [f32; 3] {
    let z = 1.0 - x.abs() - y.abs();
    let (x, y) = if z >= 0.0 {
        (x, y)
    } else {
        (
            (1.0 - y.abs()) * sign_not_zero(x),
            (1.0 - x.abs()) * sign_not_zero(y),
        )
    };
    let len = (x * x + y * y + z * z).sqrt();
    [x / len, y / len, z / len]
}

/// `position.w`: the material index + 1, 0 where nothing covers the pixel.
/// Returns the position with w = 1 (covered) or 0, and the material index
/// ([`NO_MATERIAL`] where nothing is drawn).
pub fn decode_position(p: [f32; 4]) -> ([f32; 4], u32) {
    if p[3] >= 1.0 {
        ([p[0], p[1], p[2], 1.0], p[3] as u32 - 1)
    } else {
        ([p[0], p[1], p[2], 0.0], NO_MATERIAL)
    }
}

/// The normal attachment (R32UI): x in the low 16 bits, y in the high, snorm.
pub fn decode_normal(bits: u32) -> [f32; 4] {
    let snorm = |q: u16| (f32::from(q as i16) / SNORM16).max(-1.0);
    let [x, y, z] = oct_decode(snorm(bits as u16), snorm((bits >> 16) as u16));
    [x, y, z, 0.0]
}

/// The tangent attachment (R32UI): x in bits 0–14, y in 15–29, 15-bit snorms; bit
/// 31 set where the bitangent is −(n × x). Returns the tangent and w = ±1.
pub fn decode_tangent(bits: u32) -> [f32; 4] {
    let snorm15 = |q: u32| {
        let signed = ((q & 0x7fff) as i32) << 17 >> 17;
        (signed as f32 / SNORM15).max(-1.0)
    };
    let [x, y, z] = oct_decode(snorm15(bits), snorm15(bits >> 15));
    let w = if bits & 0x8000_0000 != 0 { -1.0 } else { 1.0 };
    [x, y, z, w]
}

/// sRGB's transfer function (IEC 61966-2-1), code value → linear.
pub(crate) fn srgb_to_linear(c: u8) -> f32 {
    let c = f64::from(c) / 255.0;
    let linear = if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    };
    linear as f32
}

/// The albedo attachment (RGBA8 sRGB): linear rgb, and the ambient occlusion in a
/// (linear).
pub fn decode_albedo(texel: [u8; 4]) -> [f32; 4] {
    [
        srgb_to_linear(texel[0]),
        srgb_to_linear(texel[1]),
        srgb_to_linear(texel[2]),
        f32::from(texel[3]) / 255.0,
    ]
}

/// The optional pbr attachment (RGBA8 UNORM): roughness, metallic, 0, and 1 where
/// the material wrote them.
pub fn decode_pbr(texel: [u8; 4]) -> [f32; 4] {
    texel.map(|b| f32::from(b) / 255.0)
}

/// The optional emissive attachment (RGBA8 holding sRGB bytes, as the albedo): the
/// emissive map's sample, linear, and 1 where the material wrote it.
pub fn decode_emissive(texel: [u8; 4]) -> [f32; 4] {
    decode_albedo(texel)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// The encoder, as docs/gbuffer.md states it: the octahedral point of a unit
    /// vector, in f64.
    fn oct_encode(v: DVec3) -> (f64, f64) {
        let s = v.x.abs() + v.y.abs() + v.z.abs();
        let (x, y) = (v.x / s, v.y / s);
        if v.z >= 0.0 {
            (x, y)
        } else {
            let sgn = |a: f64| if a >= 0.0 { 1.0 } else { -1.0 };
            ((1.0 - y.abs()) * sgn(x), (1.0 - x.abs()) * sgn(y))
        }
    }

    fn encode_normal(v: DVec3) -> u32 {
        let (x, y) = oct_encode(v);
        let q = |a: f64| ((a.clamp(-1.0, 1.0) * f64::from(SNORM16)).round() as i16) as u16;
        u32::from(q(x)) | u32::from(q(y)) << 16
    }

    fn encode_tangent(v: DVec3, w: f64) -> u32 {
        let (x, y) = oct_encode(v);
        let q = |a: f64| ((a.clamp(-1.0, 1.0) * f64::from(SNORM15)).round() as i32) as u32 & 0x7fff;
        q(x) | q(y) << 15 | if w < 0.0 { 0x8000_0000 } else { 0 }
    }

    fn dvec(v: [f32; 4]) -> DVec3 {
        DVec3::new(v[0].into(), v[1].into(), v[2].into())
    }

    fn angle_deg(a: DVec3, b: DVec3) -> f64 {
        a.normalize().angle_between(b.normalize()).to_degrees()
    }

    /// A deterministic stream in [0, 1).
    fn uniform(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The worst error of an encoding over `samples` points of the unfolded
    /// octahedron: each point's quantisation cell is probed at its centre's nearest
    /// code and at the four corners (±half a step), where a round-to-nearest cell's
    /// error peaks, plus uniformly random directions on the sphere.
    fn worst_error(samples: usize, step: f64, round_trip: impl Fn(DVec3) -> DVec3) -> f64 {
        let mut state = 0x5eed;
        let mut worst: f64 = 0.0;
        for _ in 0..samples {
            let (px, py) = (
                uniform(&mut state) * 2.0 - 1.0,
                uniform(&mut state) * 2.0 - 1.0,
            );
            let cx = (px / step).round() * step;
            let cy = (py / step).round() * step;
            for (dx, dy) in [
                (-0.5, -0.5),
                (-0.5, 0.4999),
                (0.4999, -0.5),
                (0.4999, 0.4999),
            ] {
                let (x, y) = (cx + dx * step, cy + dy * step);
                let [vx, vy, vz] = oct_decode(x as f32, y as f32);
                let v = DVec3::new(vx.into(), vy.into(), vz.into());
                worst = worst.max(angle_deg(v, round_trip(v)));
            }
            let z = uniform(&mut state) * 2.0 - 1.0;
            let phi = uniform(&mut state) * std::f64::consts::TAU;
            let r = (1.0 - z * z).sqrt();
            let v = DVec3::new(r * phi.cos(), r * phi.sin(), z);
            worst = worst.max(angle_deg(v, round_trip(v)));
        }
        worst
    }

    #[test]
    fn normal_error_is_as_stated() {
        let worst = worst_error(1 << 23, 1.0 / f64::from(SNORM16), |v| {
            dvec(decode_normal(encode_normal(v)))
        });
        eprintln!("normal: worst {worst:.6}°");
        // The stated bound holds, and is tight (not a figure that cannot fail).
        assert!(
            worst <= NORMAL_MAX_ERROR_DEG,
            "{worst}° > {NORMAL_MAX_ERROR_DEG}°"
        );
        assert!(
            worst >= 0.9 * NORMAL_MAX_ERROR_DEG,
            "{worst}° is far below the stated bound"
        );
    }

    #[test]
    fn tangent_error_is_as_stated_and_keeps_the_sign() {
        let worst = worst_error(1 << 23, 1.0 / f64::from(SNORM15), |v| {
            let t = decode_tangent(encode_tangent(v, -1.0));
            assert_eq!(t[3], -1.0);
            assert_eq!(decode_tangent(encode_tangent(v, 1.0))[3], 1.0);
            dvec(t)
        });
        eprintln!("tangent: worst {worst:.6}°");
        assert!(
            worst <= TANGENT_MAX_ERROR_DEG,
            "{worst}° > {TANGENT_MAX_ERROR_DEG}°"
        );
        assert!(
            worst >= 0.9 * TANGENT_MAX_ERROR_DEG,
            "{worst}° is far below the stated bound"
        );
    }

    #[test]
    fn axes_decode_exactly_and_octants_within_the_bound() {
        for v in [
            DVec3::X,
            DVec3::NEG_X,
            DVec3::Y,
            DVec3::NEG_Y,
            DVec3::Z,
            DVec3::NEG_Z,
            DVec3::new(1.0, -1.0, -1.0).normalize(),
            DVec3::new(-1.0, 1.0, -1.0).normalize(),
        ] {
            let normal = angle_deg(v, dvec(decode_normal(encode_normal(v))));
            let tangent = angle_deg(v, dvec(decode_tangent(encode_tangent(v, 1.0))));
            let axis = v.abs().max_element() == 1.0;
            let (n_max, t_max) = if axis {
                (1e-5, 1e-5)
            } else {
                (NORMAL_MAX_ERROR_DEG, TANGENT_MAX_ERROR_DEG)
            };
            assert!(
                normal <= n_max && tangent <= t_max,
                "{v}: {normal}°, {tangent}°"
            );
        }
    }

    #[test]
    fn material_index_and_coverage() {
        assert_eq!(
            decode_position([1.0, 2.0, 3.0, 0.0]),
            ([1.0, 2.0, 3.0, 0.0], NO_MATERIAL)
        );
        assert_eq!(
            decode_position([1.0, 2.0, 3.0, 1.0]),
            ([1.0, 2.0, 3.0, 1.0], 0)
        );
        let last = crate::scene::limits::MAX_MATERIALS as u32 - 1;
        assert_eq!(decode_position([0.0, 0.0, 0.0, (last + 1) as f32]).1, last);
    }

    #[test]
    fn albedo_is_srgb_with_linear_alpha() {
        assert_eq!(decode_albedo([0, 255, 0, 255]), [0.0, 1.0, 0.0, 1.0]);
        let mid = decode_albedo([188, 0, 0, 128]);
        assert!((mid[0] - 0.5029).abs() < 1e-3, "{mid:?}");
        assert!((mid[3] - 128.0 / 255.0).abs() < 1e-7);
    }
}
