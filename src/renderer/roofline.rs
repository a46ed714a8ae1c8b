//! The roofline reference of the benchmark: an FMA-bound compute kernel.

use super::Renderer;
use crate::error::{Error, Result};
use crate::gpu::bind::bindings;
use crate::gpu::timestamps::Timestamps;
use crate::gpu::{BufferDesc, Context};
use crate::passes::compute::ComputePass;
use ash::vk;

bindings! {
    /// Where the kernel's results go (so that they are not optimised away).
    struct RooflineBindings {
        out: buffer,
    }
}

const GROUPS: u32 = 1024;
const ITERATIONS: u32 = 2048;

impl Renderer {
    /// The roofline reference: GFLOP/s of an FMA-bound compute kernel on this device,
    /// from GPU timestamps (fastest of `repeats` runs).
    pub fn measure_roofline(&self, repeats: u32) -> Result<f64> {
        let ctx = &self.ctx;
        let invocations = u64::from(GROUPS) * 64;
        let sink = ctx.create_buffer(
            BufferDesc::gpu_only(invocations * 16, vk::BufferUsageFlags::STORAGE_BUFFER),
            "roofline.sink",
        )?;
        let result = ComputePass::new::<RooflineBindings>(
            ctx,
            &crate::gpu::shaders::ROOFLINE_COMP,
            "roofline",
        )
        .and_then(|pass| {
            let r = match Timestamps::new(ctx, 2, "roofline.timestamps") {
                Ok(Some(stamps)) => {
                    let best = fastest(ctx, &pass, &stamps, &sink, repeats);
                    stamps.destroy(ctx);
                    best
                }
                Ok(None) => Err(Error::Unsupported("the queue has no timestamps".into())),
                Err(e) => Err(e),
            };
            pass.destroy(ctx);
            r
        });
        ctx.destroy_buffer(sink);
        let flops = invocations as f64 * f64::from(ITERATIONS) * 64.0;
        result.map(|best_ms| flops / (best_ms * 1e-3) * 1e-9)
    }
}

/// The fastest of `repeats` runs of the kernel, in milliseconds.
fn fastest(
    ctx: &Context,
    pass: &ComputePass,
    stamps: &Timestamps,
    sink: &crate::gpu::Buffer,
    repeats: u32,
) -> Result<f64> {
    let push = [ITERATIONS.to_ne_bytes(), 1.0f32.to_ne_bytes()].concat();
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        ctx.record_and_wait("roofline", |rec| {
            rec.time_with(Some(stamps));
            rec.stamp(vk::PipelineStageFlags::TOP_OF_PIPE, 0);
            let out = RooflineBindings { out: sink };
            pass.dispatch(rec, pass.pipeline(), &out, &push, [GROUPS, 1, 1])?;
            rec.stamp(vk::PipelineStageFlags::BOTTOM_OF_PIPE, 1);
            Ok::<(), Error>(())
        })??;
        best = best.min(stamps.read_intervals_ms(ctx)?[0]);
    }
    Ok(best)
}
