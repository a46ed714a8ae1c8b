//! Tonemap pass: HDR → display-referred sRGB, 8 bits per channel.
//!
//! Reads: the HDR image. Writes: the LDR image (RGBA8 UNORM holding sRGB-encoded
//! values; the encoding is done in the shader).

use super::compute::ComputePass;
use crate::error::Result;
use crate::gpu::bind::bindings;
use crate::gpu::recorder::Recorder;
use crate::gpu::{shaders, Context, Image};
use crate::gpu_types::TonemapPush;

/// LDR output format.
pub const LDR_FORMAT: ash::vk::Format = ash::vk::Format::R8G8B8A8_UNORM;

bindings! {
    /// What the tonemap pass reads and writes.
    pub struct TonemapBindings {
        hdr: image,
        ldr: image,
    }
}

/// The tonemap pipeline.
pub struct TonemapPass(ComputePass);

impl TonemapPass {
    /// Builds the pipeline.
    pub fn new(ctx: &Context) -> Result<Self> {
        ComputePass::new::<TonemapBindings>(ctx, &shaders::TONEMAP_COMP, "tonemap").map(Self)
    }

    /// Records the pass over the whole of `hdr` into `ldr`.
    pub fn record<'a>(
        &self,
        rec: &mut Recorder<'a>,
        hdr: &'a Image,
        ldr: &'a Image,
        push: &TonemapPush,
    ) -> Result<()> {
        let (w, h) = (hdr.desc.width, hdr.desc.height);
        let bindings = TonemapBindings { hdr, ldr };
        self.0
            .dispatch_image(rec, &bindings, bytemuck::bytes_of(push), w, h)
    }

    /// Destroys the pipeline.
    pub fn destroy(self, ctx: &Context) {
        self.0.destroy(ctx);
    }
}
