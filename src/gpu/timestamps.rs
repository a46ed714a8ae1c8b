//! GPU timestamp queries: one pool of N stamps per frame, read back as durations.

use super::Context;
use crate::error::{Result, VkResultExt};
use ash::vk;

/// A query pool of `count` timestamps.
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
            .query_count(count);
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
                .cmd_reset_query_pool(cmd, self.pool, 0, self.count)
        };
    }

    /// Writes stamp `index` once all prior work reaches `stage`.
    pub fn write(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        stage: vk::PipelineStageFlags,
        index: u32,
    ) {
        unsafe { ctx.device.cmd_write_timestamp(cmd, stage, self.pool, index) };
    }

    /// Milliseconds between consecutive stamps (`count - 1` values), after the work
    /// that wrote them has finished.
    pub fn read_intervals_ms(&self, ctx: &Context) -> Result<Vec<f64>> {
        let mut ticks = vec![0u64; self.count as usize];
        unsafe {
            ctx.device.get_query_pool_results(
                self.pool,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .vk("vkGetQueryPoolResults")?;
        Ok(ticks
            .windows(2)
            .map(|w| w[1].saturating_sub(w[0]) as f64 * self.period_ns * 1e-6)
            .collect())
    }

    /// Destroys the pool.
    pub fn destroy(self, ctx: &Context) {
        unsafe { ctx.device.destroy_query_pool(self.pool, None) };
    }
}
