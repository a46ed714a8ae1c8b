//! What to render: image size, tonemapping, culling; checked against the device.

use crate::error::{Error, Result};
use crate::gpu::DeviceInfo;
use crate::gpu_types::{CULL_CLUSTERED, CULL_NONE, CULL_TILED};

/// How HDR becomes display-referred.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ToneOperator {
    /// clamp(x·exposure, 0, 1).
    #[default]
    Clamp,
    /// y / (1 + y) with y = x·exposure, per channel.
    Reinhard,
}

/// Tonemapping settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tonemap {
    /// The operator.
    pub operator: ToneOperator,
    /// Linear factor applied before the operator (> 0).
    pub exposure: f32,
}

impl Default for Tonemap {
    fn default() -> Self {
        Self {
            operator: ToneOperator::Clamp,
            exposure: 1.0,
        }
    }
}

/// How the shade pass finds the lights of a pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum CullMode {
    /// Every pixel sums every light (the reference).
    #[default]
    Naive,
    /// Screen tiles of 16×16 pixels with per-tile depth bounds.
    Tiled,
    /// Tiles × 24 exponential depth slices, binned only where there is geometry.
    Clustered,
}

impl CullMode {
    /// The shaders' `CULL_*` constant.
    pub(crate) fn constant(self) -> u32 {
        match self {
            CullMode::Naive => CULL_NONE,
            CullMode::Tiled => CULL_TILED,
            CullMode::Clustered => CULL_CLUSTERED,
        }
    }

    /// The mode's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            CullMode::Naive => "naive",
            CullMode::Tiled => "tiled",
            CullMode::Clustered => "clustered",
        }
    }
}

/// Culling settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Culling {
    /// The mode.
    pub mode: CullMode,
    /// The cut-off ε: a light is dropped where its incident radiance I·spot·att is
    /// below ε in every channel (see [`crate::scene::Light::cull_range`]).
    pub epsilon: f32,
}

impl Default for Culling {
    fn default() -> Self {
        Self {
            mode: CullMode::Naive,
            epsilon: 1e-3,
        }
    }
}

/// What to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// HDR → LDR mapping.
    pub tonemap: Tonemap,
    /// Also read the G-buffer back (for the CPU reference and G-buffer views).
    pub read_gbuffer: bool,
    /// Light culling.
    pub culling: Culling,
}

impl RenderSettings {
    /// `width`×`height`, default tonemap, no G-buffer readback.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            tonemap: Tonemap::default(),
            read_gbuffer: false,
            culling: Culling::default(),
        }
    }

    /// Checks the settings against `info`'s device: image size (its largest image
    /// and its memory), ε and exposure. [`Renderer::draw`] does this first.
    pub fn validate_for(&self, info: &DeviceInfo) -> Result<()> {
        check_size(info, self.width, self.height, self.read_gbuffer)?;
        let eps = self.culling.epsilon;
        if !(eps.is_finite() && eps > 0.0) {
            return Err(Error::invalid(
                "epsilon",
                format!("{eps} is not a finite number > 0"),
            ));
        }
        let e = self.tonemap.exposure;
        if !(e.is_finite() && e > 0.0) {
            return Err(Error::invalid(
                "exposure",
                format!("{e} is not a finite number > 0"),
            ));
        }
        Ok(())
    }
}

/// Bytes of device memory per pixel: the G-buffer's five colour attachments
/// (4 × RGBA32F + R32UI), depth (D32), HDR (RGBA32F), LDR (RGBA8) and the HDR + LDR
/// readback buffers.
const BYTES_PER_PIXEL: u64 = 4 * 16 + 4 + 4 + 16 + 4 + 16 + 4;
/// More bytes per pixel when the G-buffer is read back too.
const GBUFFER_READBACK_BYTES_PER_PIXEL: u64 = 4 * 16 + 4;

/// Checks an image size against the device's largest image and its memory.
pub(crate) fn check_size(
    info: &DeviceInfo,
    width: u32,
    height: u32,
    read_gbuffer: bool,
) -> Result<()> {
    let max = info.max_image_dimension_2d;
    for (name, v) in [("width", width), ("height", height)] {
        if v == 0 || v > max {
            return Err(Error::invalid(
                name,
                format!("{v} is not in 1..={max} (the device's largest image)"),
            ));
        }
    }
    let per_pixel = BYTES_PER_PIXEL
        + if read_gbuffer {
            GBUFFER_READBACK_BYTES_PER_PIXEL
        } else {
            0
        };
    let bytes = u64::from(width) * u64::from(height) * per_pixel;
    if bytes > info.device_local_bytes {
        let gib = |b: u64| b as f64 / f64::from(1u32 << 30);
        return Err(Error::OutOfMemory(format!(
            "{width}×{height} needs {:.2} GiB of render targets and readback buffers \
             ({per_pixel} bytes per pixel); the device's memory is {:.2} GiB",
            gib(bytes),
            gib(info.device_local_bytes)
        )));
    }
    Ok(())
}
