//! Text labels on images, with the public-domain 8×8 bitmap font of `font8x8`.

use font8x8::{UnicodeFonts, BASIC_FONTS, GREEK_FONTS, LATIN_FONTS};
use image::{Rgb, RgbImage};

/// Pixel width of `text` drawn at `scale`.
pub fn text_width(text: &str, scale: u32) -> u32 {
    text.chars().count() as u32 * 8 * scale
}

fn glyph(c: char) -> [u8; 8] {
    BASIC_FONTS
        .get(c)
        .or_else(|| GREEK_FONTS.get(c))
        .or_else(|| LATIN_FONTS.get(c))
        .or_else(|| BASIC_FONTS.get('?'))
        .unwrap_or([0; 8])
}

/// Draws `text` with its top-left corner at (x, y), each font pixel `scale`² image
/// pixels; characters the font lacks show as `?`; anything outside the image is
/// clipped.
pub fn draw_text(img: &mut RgbImage, x: i64, y: i64, text: &str, scale: u32, color: [u8; 3]) {
    let s = i64::from(scale);
    for (i, c) in text.chars().enumerate() {
        let rows = glyph(c);
        for (row, bits) in rows.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) == 0 {
                    continue;
                }
                for dy in 0..s {
                    for dx in 0..s {
                        let px = x + (i as i64 * 8 + col) * s + dx;
                        let py = y + row as i64 * s + dy;
                        if px >= 0 && py >= 0 && px < img.width() as i64 && py < img.height() as i64
                        {
                            img.put_pixel(px as u32, py as u32, Rgb(color));
                        }
                    }
                }
            }
        }
    }
}

/// Draws `text` centred horizontally in [x, x + width).
pub fn draw_text_centered(
    img: &mut RgbImage,
    x: i64,
    width: u32,
    y: i64,
    text: &str,
    scale: u32,
    color: [u8; 3],
) {
    let w = text_width(text, scale) as i64;
    draw_text(img, x + (width as i64 - w) / 2, y, text, scale, color);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_the_glyph_pixels_and_clips() {
        let mut img = RgbImage::new(20, 10);
        draw_text(&mut img, 1, 1, "I", 1, [255, 0, 0]);
        let lit = img.pixels().filter(|p| p.0 == [255, 0, 0]).count();
        let expected: u32 = BASIC_FONTS
            .get('I')
            .unwrap()
            .iter()
            .map(|b| b.count_ones())
            .sum();
        assert_eq!(lit as u32, expected);
        // Scale 2 quadruples the pixels; off-image text does not panic.
        let mut big = RgbImage::new(40, 40);
        draw_text(&mut big, 0, 0, "I", 2, [0, 255, 0]);
        assert_eq!(
            big.pixels().filter(|p| p.0 == [0, 255, 0]).count() as u32,
            4 * expected
        );
        draw_text(&mut big, -100, 35, "clipped ρ α", 3, [1, 1, 1]);
        assert_eq!(text_width("ρs", 2), 32);
    }
}
