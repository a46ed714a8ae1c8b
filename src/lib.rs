//! lightsum: headless Vulkan deferred shading of many lights.
//!
//! A raster pass writes a G-buffer (world position, normal, material index); a GLSL
//! compute pass sums the seed's lighting model over a storage buffer of lights of
//! any length; a tonemap pass encodes sRGB. [`reference`](mod@reference) shades the same G-buffer on
//! the CPU, independently, with an error bound per pixel.
//!
//! ```
//! use lightsum::{ContextOptions, RenderSettings, Renderer, Scene};
//! // LIGHTSUM_DEVICE picks a device by name (the tests use lavapipe's `llvmpipe`).
//! let mut renderer = Renderer::new(&ContextOptions::from_env()?)?;
//! let frame = renderer.render(&Scene::default_scene(), &RenderSettings::new(64, 36))?;
//! assert_eq!(frame.ldr.len(), 64 * 36);
//! let out = std::env::temp_dir().join("lightsum-doctest.png");
//! lightsum::output::write_frame(&frame, &out)?;
//! # std::fs::remove_file(&out).ok();
//! # Ok::<(), lightsum::Error>(())
//! ```
//!
//! For animation, upload once with [`Renderer::set_scene`] and change lights,
//! materials and camera in place between [`Renderer::draw`] calls; to render on a
//! Vulkan device you already have, see [`interop`].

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
pub(crate) mod test_hooks;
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
    CullMode, Culling, FarField, Frame, GBuffer, PassTimings, RenderSettings, Renderer,
    ToneOperator, Tonemap,
};
pub use scene::Scene;
