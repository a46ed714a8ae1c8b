//! The `ash` layer: every `unsafe` Vulkan call of lightsum lives here or in
//! `crate::passes`.
//!
//! One concept per file: [`context`] (instance, device choice, queue, allocator,
//! submission), [`debug`] (validation messenger, object names), [`buffer`] and
//! [`image`] (resources with `Copy + Eq` descriptions), [`shaders`] (the SPIR-V and
//! the bindings `build.rs` reflected from it), [`bind`] (resources bound by their
//! GLSL names), [`recorder`] (commands that declare their reads and writes, and the
//! barriers derived from them), [`pipeline`] (layouts, descriptor sets, compute
//! pipelines), [`specialize`] (specialization constants applied to the SPIR-V) and
//! [`timestamps`]. Resources are plain structs destroyed explicitly
//! through the [`Context`] that made them; every object and allocation is named.

pub mod bind;
pub mod buffer;
pub mod context;
pub mod debug;
pub mod fault;
pub mod image;
pub mod pipeline;
pub mod recorder;
pub mod shaders;
pub mod specialize;
pub mod timestamps;

pub use buffer::{Buffer, BufferDesc};
pub use context::{Context, ContextOptions, DeviceInfo, Validation};
pub use debug::ValidationLog;
pub use fault::{Fault, FaultInjection};
pub use image::{Image, ImageDesc};
