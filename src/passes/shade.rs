//! Shade pass (brute force): every pixel sums every light.
//!
//! Reads: G-buffer position, normal, material (storage images), the material and
//! light storage buffers. Writes: the HDR image (RGBA32F).

use super::compute::ComputePass;
use crate::error::Result;
use crate::gpu::pipeline::Binding;
use crate::gpu::{shaders, Context};
use crate::gpu_types::ShadePush;

/// Positions of each of the shade pass's seven light loops (four global kinds, three
/// list segments) that one dispatch covers. llvmpipe stops every shader after 65535
/// loop iterations in total (`LP_MAX_TGSI_LOOP_ITERATIONS`), silently dropping the
/// rest, so longer loops are split into dispatches that each add to the HDR image.
/// A loop over n lights that the subgroup shares iterates n (1 + 1/8) times on
/// llvmpipe (subgroups of 8): 7 × 7168 × 9/8 < 65535.
pub const LIGHTS_PER_DISPATCH: u32 = 7168;

/// HDR output format.
pub const HDR_FORMAT: ash::vk::Format = ash::vk::Format::R32G32B32A32_SFLOAT;

/// Creates the shade pipeline. Bindings: 0 position, 1 normal, 2 material, 3 tangent,
/// 4 albedo, 5 HDR (storage images), 6 materials, 7 lights, 8 list (texel buffers),
/// 9 offsets, 10 counts, 11 cull statistics, 12 cull frame (storage buffers), 13
/// refined lists (texel buffer), 14 refined list lengths (storage buffer).
pub fn new(ctx: &Context) -> Result<ComputePass> {
    ComputePass::new(
        ctx,
        shaders::SHADE_COMP,
        &[
            Binding::COMPUTE_STORAGE_IMAGE,
            Binding::COMPUTE_STORAGE_IMAGE,
            Binding::COMPUTE_STORAGE_IMAGE,
            Binding::COMPUTE_STORAGE_IMAGE,
            Binding::COMPUTE_STORAGE_IMAGE,
            Binding::COMPUTE_STORAGE_IMAGE,
            Binding::COMPUTE_TEXEL_BUFFER,
            Binding::COMPUTE_TEXEL_BUFFER,
            Binding::COMPUTE_TEXEL_BUFFER,
            Binding::COMPUTE_STORAGE_BUFFER,
            Binding::COMPUTE_STORAGE_BUFFER,
            Binding::COMPUTE_STORAGE_BUFFER,
            Binding::COMPUTE_STORAGE_BUFFER,
            Binding::COMPUTE_TEXEL_BUFFER,
            Binding::COMPUTE_STORAGE_BUFFER,
        ],
        std::mem::size_of::<ShadePush>() as u32,
        "shade",
    )
}
