//! The 8-bit image's sRGB encode as a table the shaders read (`tonemap.glsl`'s
//! `srgb_byte`), so that a tonemapped channel is the exact curve's byte of its `f32`
//! value on every device, without the `pow` a shader would otherwise take per
//! channel (whose precision is the driver's: llvmpipe's is a polynomial) and faster.
//!
//! A linear value `c` in [2⁻¹³, 1) falls in bucket `(bits(c) >> 16) − FIRST`: its
//! exponent and the top 7 bits of its mantissa, 128 buckets an octave over 13 octaves.
//! The encode rises by less than one code value across any bucket (checked when the
//! table is built), so a bucket holds its first value's byte and the smallest `f32`
//! in it with the next byte (or +∞): `byte = lo + (c ≥ threshold)`. Values below 2⁻¹³
//! (code value 0.40 and less) take bucket 0, whose byte is 0 and whose threshold lies
//! above them; 1.0 takes the last bucket, whose byte or threshold gives 255; -0.0
//! and NaN give 0 (their bits would name the last bucket).

use crate::gpu_types::{SRGB_ENCODE_ENTRIES, SRGB_ENCODE_FIRST as FIRST};
use crate::reference::srgb_byte;

/// Buckets.
const ENTRIES: usize = SRGB_ENCODE_ENTRIES as usize;
/// Texels of the table (two entries of two words each per texel).
pub(crate) const TEXELS: u64 = ENTRIES as u64 / 2;

/// Per bucket: its first value's byte and the bits of the smallest value in it with
/// the next byte (+∞ where none). Built once per process (about 30,000 `powf`s).
pub(crate) fn table() -> &'static [[u32; 2]] {
    static TABLE: std::sync::OnceLock<Vec<[u32; 2]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(build)
}

fn build() -> Vec<[u32; 2]> {
    (0..ENTRIES as u32)
        .map(|i| {
            let lo = (FIRST + i) << 16;
            let hi = lo + (1 << 16); // the next bucket's first value
            let first = srgb_byte(f32::from_bits(lo));
            let last = srgb_byte(f32::from_bits(hi - 1));
            assert!(last - first <= 1, "bucket {i} spans bytes {first}..={last}");
            let threshold = if last == first {
                f32::INFINITY.to_bits()
            } else {
                // The encode is monotone in c: the smallest bits with byte `last`.
                let (mut a, mut b) = (lo, hi - 1);
                while a < b {
                    let mid = a + (b - a) / 2;
                    if srgb_byte(f32::from_bits(mid)) == last {
                        b = mid;
                    } else {
                        a = mid + 1;
                    }
                }
                a
            };
            [u32::from(first), threshold]
        })
        .collect()
}

/// The table as the shaders read it, for `c` in [0, 1] (the host's mirror of
/// `tonemap.glsl`'s `srgb_byte`).
#[cfg(test)]
fn byte_from(table: &[[u32; 2]], c: f32) -> u8 {
    if c.is_nan() || c <= 0.0 {
        return 0; // -0.0 (whose bits would name the last bucket) and NaN
    }
    let i = (c.to_bits() >> 16).clamp(FIRST, FIRST + ENTRIES as u32 - 1) - FIRST;
    let [first, threshold] = table[i as usize];
    (first + u32::from(c >= f32::from_bits(threshold))) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table gives the exact byte at every bucket's edges and thresholds (and a
    /// few values either side), at 0, the smallest values and 1, and at 200,000 values
    /// spread over [0, 1]. Off by one value in the threshold's search, or one octave
    /// in FIRST, and it fails.
    #[test]
    fn the_table_gives_the_exact_byte() {
        let t = table();
        let check = |c: f32| {
            assert_eq!(
                byte_from(t, c),
                srgb_byte(c),
                "c = {c:e} ({:#x})",
                c.to_bits()
            );
        };
        for (i, &[_, threshold]) in t.iter().enumerate() {
            let lo = (FIRST + i as u32) << 16;
            for bits in lo.saturating_sub(2)..lo + 3 {
                check(f32::from_bits(bits));
            }
            if threshold != f32::INFINITY.to_bits() {
                for bits in threshold - 2..threshold + 3 {
                    check(f32::from_bits(bits));
                }
            }
        }
        for c in [
            0.0,
            -0.0,
            f32::NAN,
            f32::MIN_POSITIVE,
            1e-30,
            1e-4,
            0.0031308,
            0.5,
            1.0,
        ] {
            check(c);
        }
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            check((x >> 40) as f32 / (1u64 << 24) as f32);
        }
        assert_eq!(byte_from(t, 1.0), 255);
        assert_eq!(byte_from(t, 0.0), 0);
        // Some buckets hold a step of the curve and some do not.
        assert!(t.iter().any(|e| e[1] == f32::INFINITY.to_bits()));
        assert!(t.iter().filter(|e| e[1] != f32::INFINITY.to_bits()).count() > 200);
    }
}
