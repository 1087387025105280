//! GPU timestamps around named scopes of a command buffer.
use super::{GpuContext, GpuResult, VkContext};
use ash::vk;

/// GPU timestamps around passes: begin/end scopes in a command buffer,
/// read back in milliseconds after the submission completed.
pub struct GpuTimer {
    pool: vk::QueryPool,
    capacity: u32,
    names: Vec<&'static str>,
    period_ns: f64,
    valid_mask: u64,
    device: ash::Device,
}

impl GpuTimer {
    /// A timer of at most `max_scopes` scopes per command buffer.
    pub fn new(ctx: &GpuContext, max_scopes: u32) -> GpuResult<Self> {
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(max_scopes * 2);
        let pool = unsafe { ctx.device.create_query_pool(&info, None) }.vk("vkCreateQueryPool")?;
        let bits = ctx.caps.timestamp_valid_bits;
        Ok(Self {
            pool,
            capacity: max_scopes,
            names: Vec::new(),
            period_ns: ctx.caps.timestamp_period_ns as f64,
            valid_mask: if bits >= 64 {
                u64::MAX
            } else {
                (1u64 << bits) - 1
            },
            device: ctx.device.clone(),
        })
    }

    /// Whether the queue can write timestamps at all.
    pub fn supported(&self) -> bool {
        self.valid_mask != 0
    }

    /// Starts a new set of scopes, recording the query reset into `cmd`
    /// (before any scope of it): no hostQueryReset needed, so a host's device
    /// does not have to enable it, and the reset is ordered with the GPU's
    /// earlier use of the queries.
    pub fn reset(&mut self, cmd: vk::CommandBuffer) {
        unsafe {
            self.device
                .cmd_reset_query_pool(cmd, self.pool, 0, self.capacity * 2)
        };
        self.names.clear();
    }

    /// Records the start of a scope; returns its index, or None when full.
    pub fn begin(&mut self, cmd: vk::CommandBuffer, name: &'static str) -> Option<u32> {
        let i = self.names.len() as u32;
        if i >= self.capacity || !self.supported() {
            return None;
        }
        self.names.push(name);
        unsafe {
            self.device.cmd_write_timestamp(
                cmd,
                vk::PipelineStageFlags::TOP_OF_PIPE,
                self.pool,
                i * 2,
            )
        };
        Some(i)
    }

    /// Ends `scope` (from [`GpuTimer::begin`]; None is ignored).
    pub fn end(&mut self, cmd: vk::CommandBuffer, scope: Option<u32>) {
        if let Some(i) = scope {
            unsafe {
                self.device.cmd_write_timestamp(
                    cmd,
                    vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                    self.pool,
                    i * 2 + 1,
                )
            };
        }
    }

    /// Milliseconds per scope of the last submitted recording.
    pub fn read_ms(&self) -> GpuResult<Vec<(&'static str, f64)>> {
        if self.names.is_empty() {
            return Ok(Vec::new());
        }
        let mut data = vec![0u64; self.names.len() * 2];
        unsafe {
            self.device.get_query_pool_results(
                self.pool,
                0,
                &mut data,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .vk("vkGetQueryPoolResults")?;
        Ok(self
            .names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let t0 = data[i * 2] & self.valid_mask;
                let t1 = data[i * 2 + 1] & self.valid_mask;
                (*n, t1.wrapping_sub(t0) as f64 * self.period_ns * 1e-6)
            })
            .collect())
    }
}

impl Drop for GpuTimer {
    fn drop(&mut self) {
        unsafe { self.device.destroy_query_pool(self.pool, None) };
    }
}
