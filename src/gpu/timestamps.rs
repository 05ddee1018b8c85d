//! GPU timestamps around each pass, read back in nanoseconds.

use std::sync::Arc;

use ash::vk;

use super::context::{GpuContext, Shared};
use crate::error::{Result, VkContext};

/// A pool of `2 × passes` timestamp queries: a begin and an end per pass.
pub struct Timestamps {
    shared: Arc<Shared>,
    pool: vk::QueryPool,
    count: u32,
    period_ns: f64,
    supported: bool,
}

impl Timestamps {
    pub fn new(ctx: &GpuContext, name: &str, count: u32) -> Result<Timestamps> {
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(count);
        let pool = unsafe { ctx.device().create_query_pool(&info, None) }.vk("vkCreateQueryPool")?;
        ctx.shared.name(pool, name);
        let ts = Timestamps {
            shared: ctx.shared.clone(),
            pool,
            count,
            period_ns: ctx.info.timestamp_period as f64,
            supported: ctx.info.timestamp_valid_bits > 0,
        };
        ctx.submit("reset timestamps", |device, cmd| ts.record_reset(device, cmd))?;
        Ok(ts)
    }

    pub fn record_reset(&self, device: &ash::Device, cmd: vk::CommandBuffer) {
        unsafe { device.cmd_reset_query_pool(cmd, self.pool, 0, self.count) };
    }

    /// Records timestamp `index` once all earlier commands have finished.
    pub fn record(&self, device: &ash::Device, cmd: vk::CommandBuffer, index: u32) {
        if self.supported && index < self.count {
            unsafe { device.cmd_write_timestamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, self.pool, index) };
        }
    }

    /// Resets the pool (between tiles, so the same pair of queries is reused).
    pub fn reset(&self, ctx: &GpuContext) -> Result<()> {
        ctx.submit("reset timestamps", |device, cmd| self.record_reset(device, cmd))
    }

    /// Nanoseconds between timestamps `begin` and `end`, or None without timestamp support.
    pub fn elapsed_ns(&self, ctx: &GpuContext, begin: u32, end: u32) -> Result<Option<f64>> {
        if !self.supported {
            return Ok(None);
        }
        // Only the queries up to `end`: the others may not have been written this time.
        let mut data = vec![0u64; (begin.max(end) + 1).min(self.count) as usize];
        unsafe {
            ctx.device().get_query_pool_results(
                self.pool,
                0,
                &mut data,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .vk("vkGetQueryPoolResults")?;
        let (b, e) = (data[begin as usize], data[end as usize]);
        Ok(Some(e.saturating_sub(b) as f64 * self.period_ns))
    }
}

impl Drop for Timestamps {
    fn drop(&mut self) {
        if self.shared.is_abandoned() {
            return; // an unfinished submission may still write its queries
        }
        unsafe { self.shared.device.destroy_query_pool(self.pool, None) };
    }
}
