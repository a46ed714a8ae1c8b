//! Tonemap pass: HDR → display-referred sRGB, 8 bits per channel.
//!
//! Reads: the HDR output, and the sRGB encode table at the end of the material
//! buffer. Writes: the 8-bit output (RGBA8 texels holding sRGB-encoded values, each
//! channel the exact curve's byte from the table: `tonemap.glsl`). The outputs are
//! storage buffers in row order.

use super::compute::ComputePass;
use crate::error::Result;
use crate::gpu::bind::{bindings, Texels};
use crate::gpu::recorder::Recorder;
use crate::gpu::{shaders, Buffer, Context};
use crate::gpu_types::TonemapPush;

/// Bytes per pixel of the 8-bit output (R, G, B, A).
pub const LDR_TEXEL_BYTES: u64 = 4;

bindings! {
    /// What the tonemap pass reads and writes.
    pub struct TonemapBindings {
        hdr: buffer,
        ldr: buffer,
        /// The material buffer, for its sRGB encode table.
        material_texels: texels,
    }
}

/// The tonemap pipeline.
pub struct TonemapPass(ComputePass);

impl TonemapPass {
    /// Builds the pipeline.
    pub fn new(ctx: &Context) -> Result<Self> {
        ComputePass::new::<TonemapBindings>(ctx, &shaders::TONEMAP_COMP, "tonemap").map(Self)
    }

    /// Records the pass over the `push.width`×`push.height` pixels of `hdr` into
    /// `ldr`, with the sRGB encode table of `materials` at texel `table_at`.
    pub fn record<'a>(
        &self,
        rec: &mut Recorder<'a>,
        hdr: &'a Buffer,
        ldr: &'a Buffer,
        materials: Texels<'a>,
        push: &TonemapPush,
        table_at: u32,
    ) -> Result<()> {
        let (w, h) = (push.width, push.height);
        let bindings = TonemapBindings {
            hdr,
            ldr,
            material_texels: materials,
        };
        let mut bytes = bytemuck::bytes_of(push).to_vec();
        bytes.extend_from_slice(&table_at.to_ne_bytes());
        self.0.dispatch_image(rec, &bindings, &bytes, w, h)
    }

    /// Destroys the pipeline.
    pub fn destroy(self, ctx: &Context) {
        self.0.destroy(ctx);
    }
}
