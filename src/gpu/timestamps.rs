//! GPU timestamp queries: one pool of N stamps per frame, read back as durations.
//!
//! Each stamp is followed by a second, discarded one at the bottom of the pipe. A
//! driver flushes its pending work before a bottom-of-pipe timestamp, and lavapipe's
//! llvmpipe records a timestamp only when the raster batch holding it is flushed:
//! without the second stamp, a stamp could be taken after work recorded behind it
//! that does not flush (a compute dispatch on buffers the batch does not use). Seen
//! in a compute-only submission after a frame, whose stamps all came at its end (the
//! roofline measured after a frame read 10⁵–10⁶ GFLOP/s).

use super::Context;
use crate::error::{Result, VkResultExt};
use ash::vk;

/// A query pool of `count` timestamps (and as many flushing ones).
pub struct Timestamps {
    pool: vk::QueryPool,
    count: u32,
    period_ns: f64,
}

impl Timestamps {
    /// `None` where the queue cannot write timestamps.
    pub fn new(ctx: &Context, count: u32, name: &str) -> Result<Option<Self>> {
        if !ctx.info().timestamps {
            return Ok(None);
        }
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(2 * count);
        let pool = unsafe { ctx.device.create_query_pool(&info, None) }.vk("vkCreateQueryPool")?;
        ctx.set_name(pool, name);
        Ok(Some(Self {
            pool,
            count,
            period_ns: f64::from(ctx.info().timestamp_period_ns),
        }))
    }

    /// Resets every query; record before the first `write`.
    pub fn reset(&self, ctx: &Context, cmd: vk::CommandBuffer) {
        unsafe {
            ctx.device
                .cmd_reset_query_pool(cmd, self.pool, 0, 2 * self.count)
        };
    }

    /// Writes stamp `index` once all prior work reaches `stage`, then the flushing one.
    pub fn write(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        stage: vk::PipelineStageFlags,
        index: u32,
    ) {
        let bottom = vk::PipelineStageFlags::BOTTOM_OF_PIPE;
        unsafe {
            ctx.device
                .cmd_write_timestamp(cmd, stage, self.pool, 2 * index);
            ctx.device
                .cmd_write_timestamp(cmd, bottom, self.pool, 2 * index + 1);
        }
    }

    /// Milliseconds between consecutive stamps (`count - 1` values), after the work
    /// that wrote them has finished.
    pub fn read_intervals_ms(&self, ctx: &Context) -> Result<Vec<f64>> {
        let mut ticks = vec![0u64; 2 * self.count as usize];
        unsafe {
            ctx.device.get_query_pool_results(
                self.pool,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .vk("vkGetQueryPoolResults")?;
        let stamps: Vec<u64> = ticks.iter().step_by(2).copied().collect();
        Ok(stamps
            .windows(2)
            .map(|w| w[1].saturating_sub(w[0]) as f64 * self.period_ns * 1e-6)
            .collect())
    }

    /// Destroys the pool.
    pub fn destroy(self, ctx: &Context) {
        unsafe { ctx.device.destroy_query_pool(self.pool, None) };
    }
}
