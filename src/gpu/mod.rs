//! The `ash` layer: every `unsafe` Vulkan call of lightsum lives here or in
//! `crate::passes`.
//!
//! One concept per file: [`context`] (instance, device choice, queue, allocator,
//! submission), [`debug`] (validation messenger, object names), [`buffer`] and
//! [`image`] (resources with `Copy + Eq` descriptions), [`barrier`] (the few
//! dependencies the passes need), [`pipeline`] (layouts, descriptor sets, compute
//! pipelines) and [`timestamps`]. Resources are plain structs destroyed explicitly
//! through the [`Context`] that made them; every object and allocation is named.

pub mod barrier;
pub mod buffer;
pub mod context;
pub mod debug;
pub mod fault;
pub mod image;
pub mod pipeline;
pub mod shaders;
pub mod timestamps;

pub use buffer::{Buffer, BufferDesc};
pub use context::{Context, ContextOptions, DeviceInfo, Validation};
pub use debug::ValidationLog;
pub use fault::{Fault, FaultInjection};
pub use image::{Image, ImageDesc};
