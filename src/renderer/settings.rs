//! What to render: image size, tonemapping, culling; checked against the device.

use crate::error::{Error, Result};
use crate::gpu::DeviceInfo;
use crate::gpu_types::{CULL_CLUSTERED, CULL_NONE, CULL_TILED};
use crate::scene::Light;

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
    /// Screen tiles of 16×16 pixels with per-tile depth bounds: each pixel sums the
    /// lights whose range reaches it exactly, and the rest from the far field.
    Tiled,
    /// Tiles × 24 exponential depth slices, binned only where there is geometry; the
    /// far field as tiled.
    Clustered,
    /// Every pixel sums a cut of the light trees (Walter et al.'s lightcuts): each node
    /// of the cut is estimated by one light and carries a certified error bound.
    /// Directional and unattenuated lights are summed exactly.
    Lightcuts,
    /// Chosen per frame ([`CullMode::resolve`]): naive where lights × pixels is small,
    /// else tiled where the far field is exactly zero (every culled light's window
    /// ends within its culling range), else lightcuts.
    Auto,
}

/// Light-pixel pairs below which [`CullMode::Auto`] shades naively.
pub const AUTO_NAIVE_PAIRS: u64 = 1 << 28;
/// Lights up to which [`CullMode::Auto`] shades naively at any size.
pub const AUTO_NAIVE_LIGHTS: usize = 256;

impl CullMode {
    /// The shaders' `CULL_*` constant (lightcuts lists nothing).
    pub(crate) fn constant(self) -> u32 {
        match self {
            CullMode::Tiled => CULL_TILED,
            CullMode::Clustered => CULL_CLUSTERED,
            CullMode::Naive | CullMode::Lightcuts | CullMode::Auto => CULL_NONE,
        }
    }

    /// Whether the mode builds cell lists.
    pub(crate) fn lists(self) -> bool {
        matches!(self, CullMode::Tiled | CullMode::Clustered)
    }

    /// The mode's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            CullMode::Naive => "naive",
            CullMode::Tiled => "tiled",
            CullMode::Clustered => "clustered",
            CullMode::Lightcuts => "lightcuts",
            CullMode::Auto => "auto",
        }
    }

    /// The mode a frame of `lights` lights at `pixels` pixels uses: itself, or for
    /// [`CullMode::Auto`] naive where `lights` ≤ [`AUTO_NAIVE_LIGHTS`] or lights ×
    /// pixels ≤ [`AUTO_NAIVE_PAIRS`], else tiled where `far_field_zero` (no culled
    /// light reaches past its culling range), else lightcuts.
    pub fn resolve(self, lights: usize, pixels: u64, far_field_zero: bool) -> CullMode {
        if self != CullMode::Auto {
            return self;
        }
        if lights <= AUTO_NAIVE_LIGHTS || lights as u64 * pixels <= AUTO_NAIVE_PAIRS {
            CullMode::Naive
        } else if far_field_zero {
            CullMode::Tiled
        } else {
            CullMode::Lightcuts
        }
    }
}

/// What tiled and clustered do with the lights their lists leave out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FarField {
    /// Add them from the light trees' cut, with its certified bound.
    #[default]
    Tree,
    /// Drop them (faster); the certified bound is an upper bound of what they add.
    Drop,
}

/// Culling settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Culling {
    /// The mode.
    pub mode: CullMode,
    /// The cut-off ε: tiled and clustered list a light where its incident radiance
    /// I·spot·att reaches ε in some channel (see [`crate::scene::Light::cull_range`]);
    /// with [`FarField::Tree`], lights that reach everywhere use `near_epsilon`
    /// instead ([`Culling::epsilon_for`]).
    pub epsilon: f32,
    /// With [`FarField::Tree`], the cut-off of the lights that never fall to zero
    /// ([`crate::scene::Light::reaches_everywhere`]): tiled and clustered list them
    /// where I·spot·att reaches this, and the light trees' cut adds the rest with its
    /// certified bound. It sets only how the sum is split between the exact lists and
    /// the cut, not what is summed: larger lists more lights exactly (a light's list
    /// entries and the cut's refinement around its range grow as ε falls).
    pub near_epsilon: f32,
    /// The far field's error target E: a node of a cut is refined while its certified
    /// bound exceeds E times a lower bound of the pixel's value.
    pub error: f32,
    /// Tiled and clustered: what becomes of the lights beyond their range.
    pub far_field: FarField,
}

impl Default for Culling {
    fn default() -> Self {
        Self {
            mode: CullMode::Naive,
            epsilon: 1e-3,
            near_epsilon: 0.02,
            error: 0.02,
            far_field: FarField::Tree,
        }
    }
}

impl Culling {
    /// The cut-off that tiled and clustered list the lights that reach everywhere
    /// with: `near_epsilon` when the far field is summed from the trees, `epsilon`
    /// when it is dropped (what is dropped is what ε drops).
    pub fn unbounded_epsilon(&self) -> f32 {
        match self.far_field {
            FarField::Tree => self.near_epsilon,
            FarField::Drop => self.epsilon,
        }
    }

    /// The cut-off ε that tiled and clustered list `light` with:
    /// [`Culling::unbounded_epsilon`] for a light that reaches everywhere, `epsilon`
    /// otherwise (a windowed light's far field stays zero).
    pub fn epsilon_for(&self, light: &Light) -> f32 {
        if light.reaches_everywhere() {
            self.unbounded_epsilon()
        } else {
            self.epsilon
        }
    }

    /// The distance to which tiled and clustered list `light` exactly.
    pub fn cull_range(&self, light: &Light) -> f32 {
        light.cull_range(self.epsilon_for(light))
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
    /// Read the linear HDR image back into [`super::Frame::hdr`] (default true;
    /// otherwise that is empty, and so is [`super::Frame::lights_per_pixel`]).
    pub read_hdr: bool,
    /// Read the tonemapped 8-bit image back into [`super::Frame::ldr`] (default true;
    /// otherwise that is empty, and the frame skips the tonemapping too).
    pub read_ldr: bool,
    /// Also read the G-buffer back, decoded (for the CPU reference and G-buffer views).
    pub read_gbuffer: bool,
    /// Read the certified error bound back into [`super::Frame::error_bound`] in a
    /// mode other than naive (default true; otherwise that is `None`).
    pub read_error_bound: bool,
    /// Light culling.
    pub culling: Culling,
}

/// What a frame copies to the host.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Outputs {
    pub hdr: bool,
    pub ldr: bool,
    pub gbuffer: bool,
    pub error_bound: bool,
}

impl RenderSettings {
    /// `width`×`height`, default tonemap, the HDR and 8-bit images and the error
    /// bound read back, the G-buffer not.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            tonemap: Tonemap::default(),
            read_hdr: true,
            read_ldr: true,
            read_gbuffer: false,
            read_error_bound: true,
            culling: Culling::default(),
        }
    }

    pub(crate) fn outputs(&self) -> Outputs {
        Outputs {
            hdr: self.read_hdr,
            ldr: self.read_ldr,
            gbuffer: self.read_gbuffer,
            error_bound: self.read_error_bound && self.culling.mode != CullMode::Naive,
        }
    }

    /// Checks the settings against `info`'s device: image size (its largest image
    /// and its memory), ε, E and exposure. [`super::Renderer::draw`] does this first.
    pub fn validate_for(&self, info: &DeviceInfo) -> Result<()> {
        let bound = self.culling.mode != CullMode::Naive;
        check_size(info, self.width, self.height, self.outputs(), bound)?;
        let eps = self.culling.epsilon;
        if !(eps.is_finite() && eps > 0.0) {
            return Err(Error::invalid(
                "epsilon",
                format!("{eps} is not a finite number > 0"),
            ));
        }
        let near = self.culling.near_epsilon;
        if !(near.is_finite() && near > 0.0) {
            return Err(Error::invalid(
                "near_epsilon",
                format!("{near} is not a finite number > 0"),
            ));
        }
        let error = self.culling.error;
        if !(error.is_finite() && error > 0.0) {
            return Err(Error::invalid(
                "error",
                format!("{error} is not a finite number > 0"),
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

/// Bytes of device memory per pixel: the largest G-buffer layout (`docs/gbuffer.md`:
/// full with the optional pbr and emissive attachments, depth included), HDR
/// (RGBA32F) and LDR (RGBA8).
const BYTES_PER_PIXEL: u64 = crate::passes::gbuffer::MAX_BYTES_PER_PIXEL as u64 + 16 + 4;
/// More bytes per pixel for a mode other than naive: the error bound (RGBA32F) and
/// its readback buffer.
const BOUND_BYTES_PER_PIXEL: u64 = 16 + 16;
/// More bytes per pixel for each readback buffer: HDR, LDR, the G-buffer's images
/// (every attachment of the largest layout but depth).
const READBACK_BYTES_PER_PIXEL: [u64; 3] = [16, 4, gbuffer_readback_bytes()];

const fn gbuffer_readback_bytes() -> u64 {
    let (mut sum, mut i) = (0, 0);
    while i < super::targets::GBUFFER_TEXEL_BYTES.len() {
        sum += super::targets::GBUFFER_TEXEL_BYTES[i];
        i += 1;
    }
    sum
}

/// Checks an image size against the device's largest image, the range of its storage
/// buffers (the HDR output is one) and its memory.
pub(crate) fn check_size(
    info: &DeviceInfo,
    width: u32,
    height: u32,
    read: Outputs,
    bound: bool,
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
    // The shaders store the HDR output as one storage buffer.
    let hdr_texel = crate::passes::shade::HDR_TEXEL_BYTES;
    let hdr = u64::from(width) * u64::from(height) * hdr_texel;
    let range = u64::from(info.max_storage_buffer_range);
    if hdr > range {
        return Err(Error::Unsupported(format!(
            "{width}×{height} needs an HDR output of {hdr} bytes; this device's storage \
             buffers reach {range} bytes ({} pixels at most)",
            range / hdr_texel
        )));
    }
    let per_pixel = BYTES_PER_PIXEL
        + [read.hdr, read.ldr, read.gbuffer]
            .into_iter()
            .zip(READBACK_BYTES_PER_PIXEL)
            .map(|(read, bytes)| if read { bytes } else { 0 })
            .sum::<u64>()
        + if bound { BOUND_BYTES_PER_PIXEL } else { 0 }
        - if bound && !read.error_bound { 16 } else { 0 };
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

#[cfg(test)]
mod tests {
    use super::*;

    fn device(max_storage_buffer_range: u32, device_local_bytes: u64) -> DeviceInfo {
        DeviceInfo {
            name: "test".into(),
            device_type: "cpu".into(),
            api_version: "1.3.0".into(),
            driver: String::new(),
            vendor_id: 0,
            device_id: 0,
            timestamp_period_ns: 1.0,
            timestamps: true,
            max_image_dimension_2d: 16384,
            max_storage_buffer_range,
            max_texel_buffer_elements: 1 << 27,
            max_compute_work_group_count: [65535; 3],
            max_compute_work_group_invocations: 1024,
            max_compute_shared_memory_size: 32768,
            max_push_constants_size: 256,
            subgroup_size: 8,
            device_local_bytes,
            other_devices: Vec::new(),
        }
    }

    /// The HDR output is one storage buffer: an image beyond the device's range is
    /// refused, naming both sizes, whatever the memory; within it, the memory decides.
    #[test]
    fn the_storage_buffer_range_and_the_memory_bound_the_image() {
        let read = Outputs {
            hdr: true,
            ldr: true,
            ..Outputs::default()
        };
        let lavapipe = device(1 << 27, 1 << 40);
        assert!(check_size(&lavapipe, 4096, 2048, read, false).is_ok());
        let e = check_size(&lavapipe, 4096, 2049, read, false).unwrap_err();
        assert!(matches!(e, Error::Unsupported(_)), "{e}");
        let text = e.to_string();
        assert!(
            text.contains("4096×2049") && text.contains("134217728") && text.contains("8388608"),
            "{text}"
        );
        // A range of 4 GiB - 1: 8192×8192 fits it, not 1 GiB of memory.
        let small = device(u32::MAX, 1 << 30);
        let e = check_size(&small, 8192, 8192, read, false).unwrap_err();
        assert!(matches!(e, Error::OutOfMemory(_)), "{e}");
        assert!(e.to_string().contains("GiB"), "{e}");
        assert!(check_size(&device(u32::MAX, 1 << 40), 8192, 8192, read, false).is_ok());
    }
}
