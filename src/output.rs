//! Writing frames to files. The format follows the extension: `.png` is the
//! tonemapped sRGB 8-bit image, `.exr` the linear HDR one (32-bit float RGB, alpha 1).
//! Files are written to a temporary name beside the target and renamed, so a failed
//! write never leaves a partial file.

use crate::error::{Error, Result};
use crate::renderer::Frame;
use std::path::{Path, PathBuf};

/// The output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// 8-bit sRGB PNG.
    Png,
    /// Linear 32-bit float OpenEXR.
    Exr,
}

impl Format {
    /// The format for `path`'s extension.
    pub fn from_path(path: &Path) -> Result<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(Format::Png),
            Some("exr") => Ok(Format::Exr),
            other => Err(Error::invalid(
                format!("output path {}", path.display()),
                format!(
                    "unknown extension {}; use .png (8-bit sRGB) or .exr (linear HDR)",
                    other.map_or("(none)".to_string(), |e| format!(".{e}"))
                ),
            )),
        }
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = format!(".{name}.{}.tmp", std::process::id());
    path.with_file_name(tmp)
}

/// Runs `save` on a temporary path beside `path`, then renames it to `path`; on any
/// failure the temporary file is removed and nothing is left at `path`.
fn write_atomically(path: &Path, save: impl FnOnce(&Path) -> Result<(), String>) -> Result<()> {
    let fail = |reason: String| Error::Output {
        path: path.display().to_string(),
        reason,
    };
    let tmp = temp_path(path);
    if let Err(e) = save(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(fail(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        fail(e.to_string())
    })
}

/// Writes an 8-bit RGB image as PNG.
pub fn write_png(img: &image::RgbImage, path: &Path) -> Result<()> {
    write_atomically(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| e.to_string())
    })
}

/// Writes linear RGB pixels (alpha dropped) of a `width`×`height` image as OpenEXR.
pub fn write_exr(pixels: &[[f32; 4]], width: u32, height: u32, path: &Path) -> Result<()> {
    write_atomically(path, |tmp| {
        image::Rgba32FImage::from_raw(
            width,
            height,
            pixels
                .iter()
                .flat_map(|p| [p[0], p[1], p[2], 1.0])
                .collect(),
        )
        .ok_or_else(|| "image size does not match its pixels".to_string())?
        .save_with_format(tmp, image::ImageFormat::OpenExr)
        .map_err(|e| e.to_string())
    })
}

/// Writes `frame` to `path` in the format its extension names.
pub fn write_frame(frame: &Frame, path: &Path) -> Result<()> {
    let format = Format::from_path(path)?;
    let size_error = || "frame size does not match its pixels".to_string();
    write_atomically(path, |tmp| match format {
        Format::Png => image::RgbaImage::from_raw(
            frame.width,
            frame.height,
            bytemuck::cast_slice(&frame.ldr).to_vec(),
        )
        .ok_or_else(size_error)?
        .save_with_format(tmp, image::ImageFormat::Png)
        .map_err(|e| e.to_string()),
        // The HDR image's alpha carries lights per pixel; files get alpha 1.
        Format::Exr => image::Rgba32FImage::from_raw(
            frame.width,
            frame.height,
            frame
                .hdr
                .iter()
                .flat_map(|p| [p[0], p[1], p[2], 1.0])
                .collect(),
        )
        .ok_or_else(size_error)?
        .save_with_format(tmp, image::ImageFormat::OpenExr)
        .map_err(|e| e.to_string()),
    })
}
