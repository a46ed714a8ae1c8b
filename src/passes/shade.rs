//! Shade pass: every pixel sums its lights (all of them, naive; the global ones and
//! its cell's list, culled).
//!
//! Reads: the G-buffer (`passes::gbuffer::GbufferReads`), the material and light buffers, and when
//! culling the cells' lists. Writes: the HDR image (RGBA32F), adding to it in every
//! dispatch after the first.

use super::compute::ComputePass;
use crate::error::Result;
use crate::gpu::bind::bindings;
use crate::gpu::pipeline::group_count;
use crate::gpu::recorder::Recorder;
use crate::gpu::{shaders, Context};
use crate::gpu_types::{ShadePush, BLOCK_SIZE};
use crate::passes::gbuffer::GbufferReads;
use ash::vk;

/// Positions of each of the shade pass's seven light loops (four global kinds, three
/// list segments) that one dispatch covers. llvmpipe stops every shader after 65535
/// loop iterations in total (`LP_MAX_TGSI_LOOP_ITERATIONS`), silently dropping the
/// rest, so longer loops are split into dispatches that each add to the HDR image.
/// A loop over n lights that the subgroup shares iterates n (1 + 1/8) times on
/// llvmpipe (subgroups of 8): 7 × 7168 × 9/8 < 65535.
pub const LIGHTS_PER_DISPATCH: u32 = 7168;

/// Bytes per pixel of the HDR output: RGBA32F, a storage buffer of `vec4`s in row
/// order (the pixel's light count in alpha).
pub const HDR_TEXEL_BYTES: u64 = 16;

bindings! {
    /// What the shade pass reads and writes.
    pub struct ShadeBindings {
        gbuffer: group GbufferReads,
        /// The optional emissive attachment (`surface.glsl`'s SURFACE_EMISSIVE), or
        /// the placeholder.
        g_emissive: image,
        hdr: buffer,
        material_texels: texels,
        light_texels: texels,
        list_texels: texels,
        offset_texels: texels,
        count_texels: texels,
        stats: buffer,
        frame: buffer,
        refined_texels: texels,
        refined_count_texels: texels,
        ldr: buffer,
    }
}

/// The shade pipeline and its specialized variants.
pub struct ShadePass(pub ComputePass);

impl ShadePass {
    /// The pass's descriptor set; its variants are built on first use.
    pub fn new(ctx: &Context) -> Result<Self> {
        ComputePass::specialized::<ShadeBindings>(ctx, &shaders::SHADE_COMP, "shade").map(Self)
    }

    /// The variant for these specialization constants (see `shade.comp`).
    pub fn variant(&mut self, ctx: &Context, constants: &[u32]) -> Result<vk::Pipeline> {
        self.0.variant(ctx, constants)
    }

    /// The variants for several sets of constants, all valid together.
    pub fn variants<const N: usize>(
        &mut self,
        ctx: &Context,
        constants: [&[u32]; N],
    ) -> Result<[vk::Pipeline; N]> {
        self.0.variants(ctx, constants)
    }

    /// Records `dispatches` dispatches of `pipeline` over the whole image (the push
    /// constants' size), the k-th with `push(k)`: each covers
    /// [`LIGHTS_PER_DISPATCH`] positions of every loop.
    pub fn record<'a>(
        &self,
        rec: &mut Recorder<'a>,
        pipeline: vk::Pipeline,
        bindings: &ShadeBindings<'a>,
        dispatches: u32,
        push: impl Fn(u32) -> ShadePush,
    ) -> Result<()> {
        let first = push(0);
        let (w, h) = (first.width, first.height);
        let groups = [group_count(w, BLOCK_SIZE), group_count(h, BLOCK_SIZE), 1];
        for k in 0..dispatches {
            let p = push(k);
            self.0
                .dispatch(rec, pipeline, bindings, bytemuck::bytes_of(&p), groups)?;
        }
        Ok(())
    }

    /// Destroys the pipelines.
    pub fn destroy(self, ctx: &Context) {
        self.0.destroy(ctx);
    }
}
