//! GPU timestamps around named scopes of a command buffer.
use super::{GpuContext, GpuResult, VkContext};
use ash::vk;

/// GPU timestamps around passes: begin/end scopes in a command buffer,
/// read back in milliseconds after the submission completed. One region of
/// queries per frame in flight ([`GpuContext::frames_in_flight`]), used in
/// turn, so a frame's timestamps survive the recording of the next ones.
pub struct GpuTimer {
    pool: vk::QueryPool,
    capacity: u32,
    /// The scopes of each region; `slot` is the one being recorded.
    names: Vec<Vec<&'static str>>,
    slot: usize,
    period_ns: f64,
    valid_mask: u64,
    device: ash::Device,
}

impl GpuTimer {
    /// A timer of at most `max_scopes` scopes per command buffer.
    pub fn new(ctx: &GpuContext, max_scopes: u32) -> GpuResult<Self> {
        let regions = ctx.frames_in_flight() as usize;
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(max_scopes * 2 * regions as u32);
        let pool = unsafe { ctx.device.create_query_pool(&info, None) }.vk("vkCreateQueryPool")?;
        let bits = ctx.caps.timestamp_valid_bits;
        Ok(Self {
            pool,
            capacity: max_scopes,
            names: vec![Vec::new(); regions],
            slot: regions - 1,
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

    /// Starts a new set of scopes in the next region, recording its query
    /// reset into `cmd` (before any scope of it): no hostQueryReset needed,
    /// so a host's device does not have to enable it, and the reset is
    /// ordered with the GPU's earlier use of the queries. Returns the region,
    /// for [`Self::read_ms_of`].
    pub fn reset(&mut self, cmd: vk::CommandBuffer) -> usize {
        self.slot = (self.slot + 1) % self.names.len();
        unsafe {
            self.device.cmd_reset_query_pool(
                cmd,
                self.pool,
                self.first_query(self.slot),
                self.capacity * 2,
            )
        };
        self.names[self.slot].clear();
        self.slot
    }

    /// The first query of region `slot`.
    fn first_query(&self, slot: usize) -> u32 {
        slot as u32 * self.capacity * 2
    }

    /// Records the start of a scope; returns its index, or None when full.
    pub fn begin(&mut self, cmd: vk::CommandBuffer, name: &'static str) -> Option<u32> {
        let i = self.names[self.slot].len() as u32;
        if i >= self.capacity || !self.supported() {
            return None;
        }
        self.names[self.slot].push(name);
        unsafe {
            self.device.cmd_write_timestamp(
                cmd,
                vk::PipelineStageFlags::TOP_OF_PIPE,
                self.pool,
                self.first_query(self.slot) + i * 2,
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
                    self.first_query(self.slot) + i * 2 + 1,
                )
            };
        }
    }

    /// Milliseconds per scope of the last submitted recording.
    pub fn read_ms(&self) -> GpuResult<Vec<(&'static str, f64)>> {
        self.read_ms_of(self.slot)
    }

    /// Milliseconds per scope of region `slot` (from [`Self::reset`]), once
    /// the submission that recorded it completed.
    pub fn read_ms_of(&self, slot: usize) -> GpuResult<Vec<(&'static str, f64)>> {
        let Some(names) = self.names.get(slot).filter(|n| !n.is_empty()) else {
            return Ok(Vec::new());
        };
        let mut data = vec![0u64; names.len() * 2];
        unsafe {
            self.device.get_query_pool_results(
                self.pool,
                self.first_query(slot),
                &mut data,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .vk("vkGetQueryPoolResults")?;
        Ok(names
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
