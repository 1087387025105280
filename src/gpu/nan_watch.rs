//! The NaN watch: after every pass that writes a floating-point image, the
//! frame graph runs a small compute pass that counts the NaN, ±Inf and (for
//! images declared [`ValueRange::NonNegative`]) negative texels it wrote.
//! Counts are kept per (pass, image), so a bad value is traced to the pass
//! that made it, not to the end of the frame where it has spread.
//!
//! The watch reads images through storage-image loads without a format
//! (shaderStorageImageReadWithoutFormat), so one pipeline serves every
//! format; images without STORAGE usage are not watched.
use super::image::ValueRange;
use super::{Buffer, GpuContext, GpuError, GpuResult, Image, VkContext};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::collections::HashMap;
use std::sync::Arc;

/// Distinct (pass, image) pairs one watch can count.
const SLOTS: u32 = 512;
/// Descriptor sets the pool holds (one per watched image view).
const MAX_SETS: u32 = 512;

/// What the watch counted for one image after one pass.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NanCount {
    /// The pass that wrote the image.
    pub pass: &'static str,
    /// The image's name.
    pub image: String,
    /// Texels with a NaN in any channel.
    pub nan: u32,
    /// Texels with ±Inf in any channel.
    pub inf: u32,
    /// Texels with a negative channel (only for non-negative images).
    pub negative: u32,
}

impl NanCount {
    /// Whether anything was wrong.
    pub fn any(&self) -> bool {
        self.nan + self.inf + self.negative > 0
    }
}

impl std::fmt::Display for NanCount {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} -> {}: {} NaN, {} Inf, {} negative",
            self.pass, self.image, self.nan, self.inf, self.negative
        )
    }
}

/// The watch's GPU objects and its per-(pass, image) slots.
pub struct NanWatch {
    ctx: Arc<GpuContext>,
    set_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    layout: vk::PipelineLayout,
    watch: vk::Pipeline,
    inject: vk::Pipeline,
    /// By image serial ([`Image::serial`]): a destroyed image's set is never
    /// handed to another image that got its handles.
    sets: HashMap<u64, vk::DescriptorSet>,
    counts: Buffer,
    /// The counts already reported, while frames in flight keep the counts
    /// buffer from being zeroed.
    reported: Vec<u32>,
    slots: Vec<(&'static str, String)>,
    slot_of: HashMap<(&'static str, u64), u32>,
    inject_after: Option<String>,
    /// Watch dispatches skipped because the slots or sets ran out.
    overflow: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct WatchConstants {
    slot: u32,
    check_negative: u32,
}

impl NanWatch {
    /// Creates the watch; fails on devices without storage-image reads and
    /// writes without a format.
    pub fn new(ctx: &Arc<GpuContext>) -> GpuResult<Self> {
        if !ctx.caps.storage_image_without_format {
            return Err(GpuError::Unsupported(
                "the NaN watch needs shaderStorageImageRead/WriteWithoutFormat".into(),
            ));
        }
        let d = &ctx.device;
        let bindings = [
            vk::DescriptorSetLayoutBinding::default()
                .binding(0)
                .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE),
            vk::DescriptorSetLayoutBinding::default()
                .binding(1)
                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE),
        ];
        let set_layout = unsafe {
            d.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
                None,
            )
        }
        .vk("vkCreateDescriptorSetLayout")?;
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_IMAGE,
                descriptor_count: MAX_SETS,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_BUFFER,
                descriptor_count: MAX_SETS,
            },
        ];
        let pool = unsafe {
            d.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(MAX_SETS)
                    .pool_sizes(&sizes),
                None,
            )
        }
        .vk("vkCreateDescriptorPool")?;
        let layouts = [set_layout];
        // ALL, as the graph pushes constants with ALL for every compute pass.
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::ALL)
            .size(std::mem::size_of::<WatchConstants>() as u32)];
        let layout = unsafe {
            d.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default()
                    .set_layouts(&layouts)
                    .push_constant_ranges(&ranges),
                None,
            )
        }
        .vk("vkCreatePipelineLayout")?;
        let pipeline = |shader: super::ShaderStage| {
            super::create_compute_pipeline(ctx, shader.name, shader.spirv, layout, None)
        };
        let watch = pipeline(crate::shaders::NAN_WATCH_COMP)?;
        let inject = pipeline(crate::shaders::NAN_INJECT_COMP)?;
        let mut counts = Buffer::new(
            ctx,
            "nan watch counts",
            SLOTS as u64 * 16,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::GpuToCpu,
        )?;
        counts.write(0, &vec![0u8; SLOTS as usize * 16]);
        Ok(Self {
            ctx: ctx.clone(),
            set_layout,
            pool,
            layout,
            watch,
            inject,
            sets: HashMap::new(),
            counts,
            reported: Vec::new(),
            slots: Vec::new(),
            slot_of: HashMap::new(),
            inject_after: None,
            overflow: 0,
        })
    }

    /// Test hook: after every pass named `pass`, write a NaN into texel (0, 0)
    /// of the first floating-point image it wrote, before the watch looks.
    pub fn inject_after(&mut self, pass: Option<&str>) {
        self.inject_after = pass.map(str::to_string);
    }

    /// Whether `image` is one the watch can look at.
    pub(crate) fn watches(image: &Image) -> bool {
        image.values != ValueRange::Unchecked
            && image.usage.contains(vk::ImageUsageFlags::STORAGE)
            && image.mip_levels >= 1
    }

    fn set_for(&mut self, image: &Image) -> Option<vk::DescriptorSet> {
        let ctx = &*self.ctx;
        if let Some(s) = self.sets.get(&image.serial()) {
            return Some(*s);
        }
        if self.sets.len() as u32 >= MAX_SETS {
            return None;
        }
        let layouts = [self.set_layout];
        let set = unsafe {
            ctx.device.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(self.pool)
                    .set_layouts(&layouts),
            )
        }
        .ok()?[0];
        super::DescriptorWriter::default()
            .storage_image(0, image.view)
            .storage_buffer(1, self.counts.raw)
            .apply(ctx, set);
        self.sets.insert(image.serial(), set);
        Some(set)
    }

    fn slot_for(&mut self, pass: &'static str, image: &Image) -> Option<u32> {
        if let Some(s) = self.slot_of.get(&(pass, image.serial())) {
            return Some(*s);
        }
        let slot = self.slots.len() as u32;
        if slot >= SLOTS {
            return None;
        }
        self.slots.push((pass, image.name.clone()));
        self.slot_of.insert((pass, image.serial()), slot);
        Some(slot)
    }

    /// The counts buffer, which every watch dispatch writes.
    pub(crate) fn counts_buffer(&self) -> vk::Buffer {
        self.counts.raw
    }

    /// Whether a NaN is to be injected after `pass`.
    pub(crate) fn injects_after(&self, pass: &str) -> bool {
        self.inject_after.as_deref() == Some(pass)
    }

    /// The dispatch that counts `image` (written by `pass`), or None when the
    /// slots or descriptor sets ran out.
    pub(crate) fn watch_work(&mut self, pass: &'static str, image: &Image) -> Option<WatchWork> {
        let (Some(set), Some(slot)) = (self.set_for(image), self.slot_for(pass, image)) else {
            self.overflow += 1;
            return None;
        };
        let constants = WatchConstants {
            slot,
            check_negative: (image.values == ValueRange::NonNegative) as u32,
        };
        Some(WatchWork {
            pipeline: self.watch,
            layout: self.layout,
            set,
            push: bytemuck::bytes_of(&constants).to_vec(),
            groups: [
                image.extent.width.div_ceil(8),
                image.extent.height.div_ceil(8),
                1,
            ],
        })
    }

    /// The dispatch that writes one NaN into `image`.
    pub(crate) fn inject_work(&mut self, image: &Image) -> Option<WatchWork> {
        let set = self.set_for(image)?;
        Some(WatchWork {
            pipeline: self.inject,
            layout: self.layout,
            set,
            push: bytemuck::bytes_of(&WatchConstants {
                slot: 0,
                check_negative: 0,
            })
            .to_vec(),
            groups: [1, 1, 1],
        })
    }

    /// The counts since the last call (read after the submission's fence),
    /// every watched (pass, image) listed, clean ones included. With nothing
    /// else in flight it then zeroes them and releases the descriptor sets
    /// and slots; while a caller's later frames may still run
    /// ([`GpuContext::frames_in_flight`]) they stay, and the next call reports
    /// what was counted since this one (a frame still running may have
    /// counted part of its own by now: its rest comes with the next call).
    /// Watch dispatches skipped for lack of slots are an error rather than
    /// silently missing counts.
    pub fn take_counts(&mut self) -> GpuResult<Vec<NanCount>> {
        // Every word of the buffer (four per slot: NaN, Inf, negative, unused).
        let totals: Vec<u32> = self
            .counts
            .read()
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let since = |i: usize| {
            let now = totals.get(i).copied().unwrap_or(0);
            now.wrapping_sub(self.reported.get(i).copied().unwrap_or(0))
        };
        let out = self
            .slots
            .iter()
            .enumerate()
            .map(|(i, (pass, image))| NanCount {
                pass,
                image: image.clone(),
                nan: since(4 * i),
                inf: since(4 * i + 1),
                negative: since(4 * i + 2),
            })
            .collect();
        if self.ctx.unconfirmed_work() {
            self.reported = totals;
        } else {
            self.counts.write(0, &vec![0u8; SLOTS as usize * 16]);
            self.reported.clear();
            self.slots.clear();
            self.slot_of.clear();
            self.sets.clear();
            unsafe {
                self.ctx
                    .device
                    .reset_descriptor_pool(self.pool, vk::DescriptorPoolResetFlags::empty())
            }
            .vk("vkResetDescriptorPool")?;
        }
        if std::mem::take(&mut self.overflow) > 0 {
            return Err(GpuError::Unsupported(format!(
                "the NaN watch ran out of its {SLOTS} slots or {MAX_SETS} descriptor sets"
            )));
        }
        Ok(out)
    }
}

impl Drop for NanWatch {
    fn drop(&mut self) {
        let ctx = self.ctx.clone();
        ctx.retire();
        unsafe {
            ctx.device.destroy_pipeline(self.watch, None);
            ctx.device.destroy_pipeline(self.inject, None);
            ctx.device.destroy_pipeline_layout(self.layout, None);
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device
                .destroy_descriptor_set_layout(self.set_layout, None);
        }
        // The counts buffer frees itself after this.
    }
}

/// One watch or inject dispatch, for the graph to record.
pub(crate) struct WatchWork {
    pub pipeline: vk::Pipeline,
    pub layout: vk::PipelineLayout,
    pub set: vk::DescriptorSet,
    pub push: Vec<u8>,
    pub groups: [u32; 3],
}

impl WatchWork {
    /// The dispatch, for a pass of the graph.
    pub(crate) fn work(&self) -> super::graph::Work<'_> {
        super::graph::Work::Dispatch {
            pipeline: self.pipeline,
            layout: self.layout,
            set: self.set,
            push: &self.push,
            groups: self.groups,
        }
    }
}
