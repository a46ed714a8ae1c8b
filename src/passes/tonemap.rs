//! Tonemap pass: HDR → display-referred sRGB, 8 bits per channel.
//!
//! Reads: the HDR image. Writes: the LDR image (RGBA8 UNORM holding sRGB-encoded
//! values; the encoding is done in the shader).

use super::compute::ComputePass;
use crate::error::Result;
use crate::gpu::pipeline::Binding;
use crate::gpu::{shaders, Context};
use crate::gpu_types::TonemapPush;

/// LDR output format.
pub const LDR_FORMAT: ash::vk::Format = ash::vk::Format::R8G8B8A8_UNORM;

/// Creates the tonemap pipeline. Bindings: 0 HDR in, 1 LDR out.
pub fn new(ctx: &Context) -> Result<ComputePass> {
    ComputePass::new(
        ctx,
        shaders::TONEMAP_COMP,
        &[
            Binding::COMPUTE_STORAGE_IMAGE,
            Binding::COMPUTE_STORAGE_IMAGE,
        ],
        std::mem::size_of::<TonemapPush>() as u32,
        "tonemap",
    )
}
