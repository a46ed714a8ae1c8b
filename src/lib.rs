//! lightsum: headless Vulkan deferred shading of many lights.
//!
//! A raster pass writes a G-buffer (world position, normal, material index); a GLSL
//! compute pass sums the seed's lighting model over a storage buffer of lights of
//! any length; a tonemap pass encodes sRGB. [`reference`](mod@reference) shades the same G-buffer on
//! the CPU, independently, with an error bound per pixel.
//!
//! ```no_run
//! use lightsum::{ContextOptions, RenderSettings, Renderer, Scene};
//! let mut renderer = Renderer::new(&ContextOptions::default())?;
//! let frame = renderer.render(&Scene::default_scene(), &RenderSettings::new(640, 360))?;
//! lightsum::output::write_frame(&frame, "out.png".as_ref())?;
//! # Ok::<(), lightsum::Error>(())
//! ```

#![deny(missing_docs)]

pub mod bench;
pub mod error;
pub mod gallery;
pub(crate) mod gpu;
pub(crate) mod gpu_types;
pub mod interop;
pub mod label;
pub mod output;
pub(crate) mod passes;
pub mod reference;
pub mod renderer;
pub mod scene;
pub mod views;

pub use error::{Error, Result};
pub use gpu_types::NO_MATERIAL;

/// Bytes one light takes in the device's light buffer (the light count a device can
/// bind is its largest storage buffer range divided by this).
pub const GPU_LIGHT_BYTES: usize = std::mem::size_of::<gpu_types::GpuLight>();
/// The vector and matrix types of lightsum's API.
pub use glam;
pub use gpu::{ContextOptions, DeviceInfo, Fault, FaultInjection, Validation, ValidationLog};
pub use renderer::{
    CullMode, Culling, Frame, GBuffer, PassTimings, RenderSettings, Renderer, ToneOperator, Tonemap,
};
pub use scene::Scene;
