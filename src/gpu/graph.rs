//! A small frame graph: every pass declares the images and buffers it reads
//! and writes, and the graph derives the barriers (read-after-write,
//! write-after-read, write-after-write, layout transitions) from the tracked
//! state of each resource. No pass issues a barrier by hand.
use super::{GpuContext, GpuResult, GpuTimer, Image, NanCount, NanWatch};
use ash::vk;
use std::collections::HashMap;

/// How a pass uses an image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageUse {
    /// Read in a shader as a storage image (GENERAL).
    StorageRead,
    /// Written in a shader as a storage image (GENERAL).
    StorageWrite,
    /// Read and written in a shader as a storage image (GENERAL).
    StorageReadWrite,
    /// Sampled in a shader (SHADER_READ_ONLY_OPTIMAL).
    Sampled,
    /// Source of a copy or blit.
    TransferSrc,
    /// Destination of a copy, blit or clear.
    TransferDst,
    /// Drawn to in a render pass whose attachment keeps this layout.
    ColorAttachment,
    /// Handed to the presentation engine (a swapchain image, last use in a frame).
    Present,
}

impl ImageUse {
    fn layout(self) -> vk::ImageLayout {
        match self {
            ImageUse::StorageRead | ImageUse::StorageWrite | ImageUse::StorageReadWrite => {
                vk::ImageLayout::GENERAL
            }
            ImageUse::Sampled => vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            ImageUse::TransferSrc => vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            ImageUse::TransferDst => vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            ImageUse::ColorAttachment => vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            ImageUse::Present => vk::ImageLayout::PRESENT_SRC_KHR,
        }
    }
    fn access(self) -> vk::AccessFlags {
        match self {
            ImageUse::StorageRead | ImageUse::Sampled => vk::AccessFlags::SHADER_READ,
            ImageUse::StorageWrite => vk::AccessFlags::SHADER_WRITE,
            ImageUse::StorageReadWrite => {
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE
            }
            ImageUse::TransferSrc => vk::AccessFlags::TRANSFER_READ,
            ImageUse::TransferDst => vk::AccessFlags::TRANSFER_WRITE,
            ImageUse::ColorAttachment => {
                vk::AccessFlags::COLOR_ATTACHMENT_READ | vk::AccessFlags::COLOR_ATTACHMENT_WRITE
            }
            // Presentation needs no access mask: the semaphore orders it.
            ImageUse::Present => vk::AccessFlags::empty(),
        }
    }
}

/// How a pass uses a buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BufferUse {
    /// Read as a uniform buffer.
    UniformRead,
    /// Read as a storage buffer.
    StorageRead,
    /// Read and written as a storage buffer.
    StorageReadWrite,
    /// Destination of a fill, update or copy.
    TransferDst,
    /// Read by the host after the submission completed.
    HostRead,
}

impl BufferUse {
    fn access(self) -> vk::AccessFlags {
        match self {
            BufferUse::UniformRead => vk::AccessFlags::UNIFORM_READ,
            BufferUse::StorageRead => vk::AccessFlags::SHADER_READ,
            BufferUse::StorageReadWrite => {
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE
            }
            BufferUse::TransferDst => vk::AccessFlags::TRANSFER_WRITE,
            BufferUse::HostRead => vk::AccessFlags::HOST_READ,
        }
    }
}

const WRITES: vk::AccessFlags = vk::AccessFlags::from_raw(
    vk::AccessFlags::SHADER_WRITE.as_raw()
        | vk::AccessFlags::COLOR_ATTACHMENT_WRITE.as_raw()
        | vk::AccessFlags::TRANSFER_WRITE.as_raw()
        | vk::AccessFlags::HOST_WRITE.as_raw()
        | vk::AccessFlags::MEMORY_WRITE.as_raw(),
);

#[derive(Clone, Copy, Debug)]
struct State {
    layout: vk::ImageLayout,
    /// The last write (access and stage), made visible to later readers.
    write_access: vk::AccessFlags,
    write_stage: vk::PipelineStageFlags,
    /// Stages that read since the last write (a later writer waits on them).
    read_stages: vk::PipelineStageFlags,
    /// Stages the last write has been made visible to.
    visible_to: vk::PipelineStageFlags,
}

impl Default for State {
    fn default() -> Self {
        Self {
            layout: vk::ImageLayout::UNDEFINED,
            write_access: vk::AccessFlags::empty(),
            write_stage: vk::PipelineStageFlags::empty(),
            read_stages: vk::PipelineStageFlags::empty(),
            visible_to: vk::PipelineStageFlags::empty(),
        }
    }
}

/// An image's state at a hand-over between a host engine and the graph
/// ([`FrameGraph::import_image`], [`FrameGraph::release_image`]): its layout,
/// and the access and pipeline stage of the last use before (import) or of
/// the first use after (release) the hand-over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageState {
    /// The image's layout.
    pub layout: vk::ImageLayout,
    /// The access of the use (before: its writes; after: what it will do).
    pub access: vk::AccessFlags,
    /// The pipeline stage of the use.
    pub stage: vk::PipelineStageFlags,
}

/// What a pass executes.
pub enum Work<'a> {
    /// A compute dispatch with one descriptor set and push constants.
    Dispatch {
        /// The compute pipeline.
        pipeline: vk::Pipeline,
        /// Its layout.
        layout: vk::PipelineLayout,
        /// The set bound at 0.
        set: vk::DescriptorSet,
        /// Push constants (may be empty).
        push: &'a [u8],
        /// Workgroups in x, y, z.
        groups: [u32; 3],
    },
    /// vkCmdTraceRaysKHR with one descriptor set and push constants.
    TraceRays {
        /// The ray-tracing pipeline.
        pipeline: vk::Pipeline,
        /// Its layout.
        layout: vk::PipelineLayout,
        /// The set bound at 0.
        set: vk::DescriptorSet,
        /// Push constants (may be empty).
        push: &'a [u8],
        /// The raygen, miss, hit and callable regions of the shader binding table.
        regions: &'a [vk::StridedDeviceAddressRegionKHR; 4],
        /// Rays in x and y.
        size: [u32; 2],
    },
    /// A compute dispatch with several descriptor sets (no push constants).
    DispatchSets {
        /// The compute pipeline.
        pipeline: vk::Pipeline,
        /// Its layout.
        layout: vk::PipelineLayout,
        /// The sets bound at 0 and 1.
        sets: [vk::DescriptorSet; 2],
        /// Workgroups in x, y, z.
        groups: [u32; 3],
    },
    /// vkCmdFillBuffer of the whole buffer with one word.
    FillBuffer {
        /// The buffer.
        buffer: vk::Buffer,
        /// The word written.
        value: u32,
    },
    /// vkCmdUpdateBuffer at offset 0 (at most 65536 bytes, a multiple of 4):
    /// per-frame constants written in the command stream, so frames recorded
    /// ahead of their execution each keep their own.
    UpdateBuffer {
        /// The buffer.
        buffer: vk::Buffer,
        /// The bytes written.
        data: &'a [u8],
    },
    /// The whole image (mip 0) copied into a buffer, tightly packed.
    CopyImageToBuffer {
        /// The source image.
        image: &'a Image,
        /// The destination buffer.
        buffer: vk::Buffer,
    },
    /// A tightly packed buffer copied into the whole image (mip 0).
    CopyBufferToImage {
        /// The source buffer.
        buffer: vk::Buffer,
        /// The destination image.
        image: &'a Image,
    },
    /// Whole-image copy between two images of the same size and format.
    CopyImage {
        /// The source image.
        src: &'a Image,
        /// The destination image.
        dst: &'a Image,
    },
    /// Scaled blit of the whole source (colour conversion included), e.g.
    /// onto a swapchain image.
    Blit {
        /// The source image.
        src: &'a Image,
        /// The destination image.
        dst: &'a Image,
        /// Where in `dst` it goes (None: all of it).
        dst_rect: Option<vk::Rect2D>,
        /// The filter when scaling.
        filter: vk::Filter,
    },
    /// Clears the whole image (mip 0) to one colour.
    ClearColor {
        /// The image.
        image: &'a Image,
        /// The colour, as the image's format reads it.
        color: [f32; 4],
    },
    /// Commands the graph does not know (a render pass drawing a UI); the
    /// pass's declared uses still get their barriers first.
    Commands {
        /// The stages the commands run in (for the barriers after them).
        stage: vk::PipelineStageFlags,
        /// Records the commands.
        record: Box<dyn FnOnce(vk::CommandBuffer) + 'a>,
    },
    /// Only makes earlier writes visible to the host (after the fence).
    HostRead,
}

impl Work<'_> {
    fn stage(&self) -> vk::PipelineStageFlags {
        match self {
            Work::Dispatch { .. } | Work::DispatchSets { .. } => {
                vk::PipelineStageFlags::COMPUTE_SHADER
            }
            Work::TraceRays { .. } => vk::PipelineStageFlags::RAY_TRACING_SHADER_KHR,
            Work::FillBuffer { .. }
            | Work::UpdateBuffer { .. }
            | Work::CopyImageToBuffer { .. }
            | Work::CopyBufferToImage { .. }
            | Work::CopyImage { .. }
            | Work::Blit { .. }
            | Work::ClearColor { .. } => vk::PipelineStageFlags::TRANSFER,
            Work::Commands { stage, .. } => *stage,
            Work::HostRead => vk::PipelineStageFlags::HOST,
        }
    }
}

/// One pass: its name, what it touches and what it runs.
pub struct Pass<'a> {
    /// The pass's name (timings, pass logs, NaN-watch reports).
    pub name: &'static str,
    /// The images it touches and how.
    pub images: Vec<(&'a Image, ImageUse)>,
    /// The buffers it touches and how.
    pub buffers: Vec<(vk::Buffer, BufferUse)>,
    /// What it runs.
    pub work: Work<'a>,
}

impl<'a> Pass<'a> {
    /// A pass named `name` running `work`; declare what it touches with
    /// [`Pass::image`] and [`Pass::buffer`].
    pub fn new(name: &'static str, work: Work<'a>) -> Self {
        Self {
            name,
            images: Vec::new(),
            buffers: Vec::new(),
            work,
        }
    }
    /// Fills a buffer with a 32-bit value (e.g. clears a counter).
    pub fn fill_buffer(name: &'static str, buffer: vk::Buffer, value: u32) -> Self {
        Self::new(name, Work::FillBuffer { buffer, value }).buffer(buffer, BufferUse::TransferDst)
    }

    /// Writes `data` into a buffer from the command stream (see [`Work::UpdateBuffer`]).
    pub fn update_buffer(name: &'static str, buffer: vk::Buffer, data: &'a [u8]) -> Self {
        Self::new(name, Work::UpdateBuffer { buffer, data }).buffer(buffer, BufferUse::TransferDst)
    }

    /// Makes a buffer's earlier writes visible to the host once the submission completes.
    pub fn host_read(name: &'static str, buffer: vk::Buffer) -> Self {
        Self::new(name, Work::HostRead).buffer(buffer, BufferUse::HostRead)
    }

    /// Declares that the pass uses `image` as `usage`.
    pub fn image(mut self, image: &'a Image, usage: ImageUse) -> Self {
        self.images.push((image, usage));
        self
    }
    /// Declares that the pass uses `buffer` as `usage`.
    pub fn buffer(mut self, buffer: vk::Buffer, usage: BufferUse) -> Self {
        self.buffers.push((buffer, usage));
        self
    }
}

/// Tracks resource state across passes and submissions.
#[derive(Default)]
pub struct FrameGraph {
    images: HashMap<vk::Image, State>,
    buffers: HashMap<vk::Buffer, State>,
    /// When on, every storage write to a watched image is followed by a count
    /// of its NaN/Inf/negative texels (see [`NanWatch`]).
    nan_watch: Option<NanWatch>,
    /// The names of the passes recorded since [`FrameGraph::take_pass_log`]
    /// last emptied it (host reads and buffer fills included).
    pass_log: Vec<&'static str>,
}

fn transition(
    state: &mut State,
    access: vk::AccessFlags,
    stage: vk::PipelineStageFlags,
    layout: Option<vk::ImageLayout>,
) -> Option<(vk::PipelineStageFlags, vk::AccessFlags, vk::ImageLayout)> {
    let writes = access.intersects(WRITES);
    let layout_change = layout.is_some_and(|l| l != state.layout);
    let pending_write = !state.write_access.is_empty();
    // A write is made visible per destination stage: a reader in a stage the
    // last write was not yet made visible to needs its own barrier (a uniform
    // buffer read by a ray-tracing pass and then by a compute pass).
    let unseen = pending_write && !state.visible_to.contains(stage);
    let need = layout_change
        || (writes && (pending_write || !state.read_stages.is_empty()))
        || (!writes && unseen);
    let old_layout = state.layout;
    let mut src_stage = state.write_stage
        | if writes || layout_change {
            state.read_stages
        } else {
            vk::PipelineStageFlags::empty()
        };
    if src_stage.is_empty() {
        src_stage = vk::PipelineStageFlags::TOP_OF_PIPE;
    }
    if writes || layout_change {
        state.write_access = if writes {
            access & WRITES
        } else {
            vk::AccessFlags::empty()
        };
        state.write_stage = if writes {
            stage
        } else {
            vk::PipelineStageFlags::empty()
        };
        state.read_stages = if writes {
            vk::PipelineStageFlags::empty()
        } else {
            stage
        };
        state.visible_to = if writes {
            vk::PipelineStageFlags::empty()
        } else {
            stage
        };
    } else {
        // A read: after its barrier, the earlier write is visible to this stage.
        state.visible_to |= stage;
        state.read_stages |= stage;
    }
    if let Some(l) = layout {
        state.layout = l;
    }
    need.then_some((src_stage, vk::AccessFlags::empty(), old_layout))
}

impl FrameGraph {
    /// Copies an image back to the host (its own submission) and returns the
    /// tightly packed texels.
    pub fn read_image(
        &mut self,
        ctx: &GpuContext,
        image: &Image,
        bytes_per_texel: u64,
    ) -> super::GpuResult<Vec<u8>> {
        let size = image.extent.width as u64 * image.extent.height as u64 * bytes_per_texel;
        let buffer = super::Buffer::new(
            ctx,
            "readback",
            size,
            vk::BufferUsageFlags::TRANSFER_DST,
            gpu_allocator::MemoryLocation::GpuToCpu,
        )?;
        let r = ctx.submit_and_wait(|cmd| {
            let copy = Work::CopyImageToBuffer {
                image,
                buffer: buffer.raw,
            };
            self.record(
                ctx,
                cmd,
                Pass::new("readback", copy).image(image, ImageUse::TransferSrc),
                None,
            );
            self.record(ctx, cmd, Pass::host_read("host read", buffer.raw), None);
            Ok(())
        });
        r.map(|()| buffer.read()[..size as usize].to_vec())
    }

    /// Uploads tightly packed texels into an image (its own submission).
    pub fn write_image(
        &mut self,
        ctx: &GpuContext,
        image: &Image,
        bytes: &[u8],
    ) -> super::GpuResult<()> {
        let staging =
            super::Buffer::from_data(ctx, "upload", bytes, vk::BufferUsageFlags::TRANSFER_SRC)?;
        let r = ctx.submit_and_wait(|cmd| {
            let copy = Work::CopyBufferToImage {
                buffer: staging.raw,
                image,
            };
            self.record(
                ctx,
                cmd,
                Pass::new("upload", copy).image(image, ImageUse::TransferDst),
                None,
            );
            Ok(())
        });
        r
    }

    /// Turns the NaN watch on (idempotent).
    pub fn enable_nan_watch(&mut self, ctx: &std::sync::Arc<GpuContext>) -> GpuResult<()> {
        if self.nan_watch.is_none() {
            self.nan_watch = Some(NanWatch::new(ctx)?);
        }
        Ok(())
    }

    /// Turns the NaN watch off, freeing its buffers.
    pub fn disable_nan_watch(&mut self) {
        self.nan_watch = None;
    }

    /// The NaN watch, when on.
    pub fn nan_watch_mut(&mut self) -> Option<&mut NanWatch> {
        self.nan_watch.as_mut()
    }

    /// The NaN watch's counts since the last call (empty when it is off); call
    /// after the frame's fence.
    pub fn take_nan_counts(&mut self) -> GpuResult<Vec<NanCount>> {
        match self.nan_watch.as_mut() {
            Some(w) => w.take_counts(),
            None => Ok(Vec::new()),
        }
    }

    /// After a pass, the watch's dispatches over the images it wrote (and,
    /// under the test hook, a NaN injected into the first of them first).
    fn watch_writes(
        &mut self,
        ctx: &GpuContext,
        cmd: vk::CommandBuffer,
        pass_name: &'static str,
        images: &[(&Image, ImageUse)],
    ) {
        let Some(mut watch) = self.nan_watch.take() else {
            return;
        };
        let counts = watch.counts_buffer();
        let mut inject = watch.injects_after(pass_name);
        for (image, usage) in images {
            let written = matches!(usage, ImageUse::StorageWrite | ImageUse::StorageReadWrite);
            if !written || !NanWatch::watches(image) {
                continue;
            }
            if inject {
                inject = false;
                if let Some(w) = watch.inject_work(image) {
                    let pass =
                        Pass::new("nan inject", w.work()).image(image, ImageUse::StorageWrite);
                    self.record(ctx, cmd, pass, None);
                }
            }
            if let Some(w) = watch.watch_work(pass_name, image) {
                let pass = Pass::new("nan watch", w.work())
                    .image(image, ImageUse::StorageRead)
                    .buffer(counts, BufferUse::StorageReadWrite);
                self.record(ctx, cmd, pass, None);
            }
        }
        self.nan_watch = Some(watch);
    }

    /// Forgets an image (it was destroyed or will be fully overwritten).
    pub fn forget_image(&mut self, image: &Image) {
        self.images.remove(&image.raw);
    }

    /// Takes over an image a host engine owns, in the state its last use
    /// left it: its layout, and that use's access and stage (the host's
    /// barrier or semaphore made it available up to there). Its contents are
    /// kept: the first pass that uses it transitions from `state.layout`, never
    /// from UNDEFINED.
    pub fn import_image(&mut self, image: &Image, state: ImageState) {
        let writes = state.access.intersects(WRITES);
        self.images.insert(
            image.raw,
            State {
                layout: state.layout,
                write_access: if writes {
                    state.access & WRITES
                } else {
                    vk::AccessFlags::empty()
                },
                write_stage: if writes {
                    state.stage
                } else {
                    vk::PipelineStageFlags::empty()
                },
                read_stages: if writes {
                    vk::PipelineStageFlags::empty()
                } else {
                    state.stage
                },
                visible_to: vk::PipelineStageFlags::empty(),
            },
        );
    }

    /// Hands an imported image back to its host: records one barrier from
    /// what the passes left (their writes made available) to the layout,
    /// access and stage the host names, and stops tracking it.
    pub fn release_image(
        &mut self,
        ctx: &GpuContext,
        cmd: vk::CommandBuffer,
        image: &Image,
        to: ImageState,
    ) {
        let state = self.images.remove(&image.raw).unwrap_or_default();
        let mut src_stage = state.write_stage | state.read_stages;
        if src_stage.is_empty() {
            src_stage = vk::PipelineStageFlags::TOP_OF_PIPE;
        }
        let dst_stage = if to.stage.is_empty() {
            vk::PipelineStageFlags::BOTTOM_OF_PIPE
        } else {
            to.stage
        };
        let barrier = [vk::ImageMemoryBarrier::default()
            .image(image.raw)
            .old_layout(state.layout)
            .new_layout(to.layout)
            .src_access_mask(state.write_access)
            .dst_access_mask(to.access)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .subresource_range(image.full_range())];
        // SAFETY: a command buffer in the recording state, an image of this device.
        unsafe {
            ctx.device.cmd_pipeline_barrier(
                cmd,
                src_stage,
                dst_stage,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &barrier,
            )
        };
    }

    /// The names of the passes recorded since the last call, in order; the
    /// log starts empty again.
    pub fn take_pass_log(&mut self) -> Vec<&'static str> {
        std::mem::take(&mut self.pass_log)
    }

    /// Records one pass: derives and emits its barriers, then its work,
    /// wrapped in a GPU timestamp scope when a timer is given.
    pub fn record(
        &mut self,
        ctx: &GpuContext,
        cmd: vk::CommandBuffer,
        pass: Pass,
        timer: Option<&mut GpuTimer>,
    ) {
        // Until `cmd` is known to have completed, releasing what it uses waits.
        ctx.note_recorded(cmd);
        self.pass_log.push(pass.name);
        self.barriers(ctx, cmd, &pass);
        let mut timer = timer;
        let scope = timer.as_mut().and_then(|t| {
            (!matches!(pass.work, Work::HostRead))
                .then(|| t.begin(cmd, pass.name))
                .flatten()
        });
        let Pass {
            name, images, work, ..
        } = pass;
        // SAFETY: `cmd` is recording, and every handle `work` names is alive
        // until the command buffer completes (the graph's users guarantee it).
        unsafe { record_work(ctx, cmd, work) };
        if let Some(t) = timer {
            t.end(cmd, scope);
        }
        if self.nan_watch.is_some() {
            self.watch_writes(ctx, cmd, name, &images);
        }
    }

    /// The barrier that orders `pass` after what touched its images and
    /// buffers before it (and moves its images into the layouts it uses).
    fn barriers(&mut self, ctx: &GpuContext, cmd: vk::CommandBuffer, pass: &Pass) {
        let stage = pass.work.stage();
        let mut src_stages = vk::PipelineStageFlags::empty();
        let mut image_barriers = Vec::new();
        let mut memory_src = vk::AccessFlags::empty();
        let mut memory_dst = vk::AccessFlags::empty();
        for (image, usage) in &pass.images {
            let state = self.images.entry(image.raw).or_default();
            let prev_write = state.write_access;
            if let Some((src, _, old)) =
                transition(state, usage.access(), stage, Some(usage.layout()))
            {
                src_stages |= src;
                image_barriers.push(
                    vk::ImageMemoryBarrier::default()
                        .image(image.raw)
                        .old_layout(old)
                        .new_layout(usage.layout())
                        .src_access_mask(prev_write)
                        .dst_access_mask(usage.access())
                        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                        .subresource_range(image.full_range()),
                );
            }
        }
        for (buffer, usage) in &pass.buffers {
            let state = self.buffers.entry(*buffer).or_default();
            let prev_write = state.write_access;
            if let Some((src, _, _)) = transition(state, usage.access(), stage, None) {
                src_stages |= src;
                memory_src |= prev_write;
                memory_dst |= usage.access();
            }
        }
        let d = &ctx.device;
        if !image_barriers.is_empty() || !memory_dst.is_empty() {
            let memory = [vk::MemoryBarrier::default()
                .src_access_mask(memory_src)
                .dst_access_mask(memory_dst)];
            let memory: &[vk::MemoryBarrier] = if memory_dst.is_empty() { &[] } else { &memory };
            unsafe {
                d.cmd_pipeline_barrier(
                    cmd,
                    src_stages,
                    stage,
                    vk::DependencyFlags::empty(),
                    memory,
                    &[],
                    &image_barriers,
                )
            };
        }
    }
}

/// Records what a pass runs into `cmd` (its barrier already recorded).
///
/// # Safety
/// `cmd` must be recording, and the handles `work` names must outlive it.
unsafe fn record_work(ctx: &GpuContext, cmd: vk::CommandBuffer, work: Work) {
    let d = &ctx.device;
    let compute = vk::PipelineBindPoint::COMPUTE;
    match work {
        Work::Dispatch {
            pipeline,
            layout,
            set,
            push,
            groups,
        } => {
            bind(ctx, cmd, compute, pipeline, layout, &[set], push);
            d.cmd_dispatch(cmd, groups[0], groups[1], groups[2]);
        }
        Work::TraceRays {
            pipeline,
            layout,
            set,
            push,
            regions,
            size,
        } => {
            let point = vk::PipelineBindPoint::RAY_TRACING_KHR;
            bind(ctx, cmd, point, pipeline, layout, &[set], push);
            if let Some(rt) = ctx.rt_pipeline.as_ref() {
                let [raygen, miss, hit, callable] = &regions;
                rt.cmd_trace_rays(cmd, raygen, miss, hit, callable, size[0], size[1], 1);
            }
        }
        Work::DispatchSets {
            pipeline,
            layout,
            sets,
            groups,
        } => {
            bind(ctx, cmd, compute, pipeline, layout, &sets, &[]);
            d.cmd_dispatch(cmd, groups[0], groups[1], groups[2]);
        }
        Work::Commands { record, .. } => record(cmd),
        Work::HostRead => {}
        Work::FillBuffer { buffer, value } => {
            d.cmd_fill_buffer(cmd, buffer, 0, vk::WHOLE_SIZE, value);
        }
        Work::UpdateBuffer { buffer, data } => {
            d.cmd_update_buffer(cmd, buffer, 0, data);
        }
        Work::CopyImageToBuffer { image, buffer } => {
            let region = [Image::copy_region_of(image.extent)];
            let layout = vk::ImageLayout::TRANSFER_SRC_OPTIMAL;
            d.cmd_copy_image_to_buffer(cmd, image.raw, layout, buffer, &region);
        }
        Work::CopyBufferToImage { buffer, image } => {
            let region = [Image::copy_region_of(image.extent)];
            let layout = vk::ImageLayout::TRANSFER_DST_OPTIMAL;
            d.cmd_copy_buffer_to_image(cmd, buffer, image.raw, layout, &region);
        }
        Work::CopyImage { src, dst } => {
            let region = [copy_region(src)];
            let (src_layout, dst_layout) = TRANSFER_LAYOUTS;
            d.cmd_copy_image(cmd, src.raw, src_layout, dst.raw, dst_layout, &region);
        }
        Work::Blit {
            src,
            dst,
            dst_rect,
            filter,
        } => {
            let region = [blit_region(src, dst, dst_rect)];
            let (src_layout, dst_layout) = TRANSFER_LAYOUTS;
            d.cmd_blit_image(
                cmd, src.raw, src_layout, dst.raw, dst_layout, &region, filter,
            );
        }
        Work::ClearColor { image, color } => {
            let range = [Image::full_range_of(1)];
            let layout = vk::ImageLayout::TRANSFER_DST_OPTIMAL;
            let color = vk::ClearColorValue { float32: color };
            d.cmd_clear_color_image(cmd, image.raw, layout, &color, &range);
        }
    }
}

/// The layouts of a copy's or blit's source and destination.
const TRANSFER_LAYOUTS: (vk::ImageLayout, vk::ImageLayout) = (
    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
);

/// Binds a pass's pipeline, descriptor sets and push constants (none when
/// `push` is empty).
///
/// # Safety
/// As [`record_work`].
unsafe fn bind(
    ctx: &GpuContext,
    cmd: vk::CommandBuffer,
    point: vk::PipelineBindPoint,
    pipeline: vk::Pipeline,
    layout: vk::PipelineLayout,
    sets: &[vk::DescriptorSet],
    push: &[u8],
) {
    let d = &ctx.device;
    d.cmd_bind_pipeline(cmd, point, pipeline);
    d.cmd_bind_descriptor_sets(cmd, point, layout, 0, sets, &[]);
    if !push.is_empty() {
        d.cmd_push_constants(cmd, layout, vk::ShaderStageFlags::ALL, 0, push);
    }
}

/// The whole of `src` onto the same texels of an image of its size.
fn copy_region(src: &Image) -> vk::ImageCopy {
    let subresource = Image::color_layers(0);
    vk::ImageCopy {
        src_subresource: subresource,
        dst_subresource: subresource,
        extent: vk::Extent3D {
            width: src.extent.width,
            height: src.extent.height,
            depth: 1,
        },
        ..Default::default()
    }
}

/// The whole of `src` onto `dst_rect` of `dst` (all of `dst` when `None`).
fn blit_region(src: &Image, dst: &Image, dst_rect: Option<vk::Rect2D>) -> vk::ImageBlit {
    let subresource = Image::color_layers(0);
    let rect = dst_rect.unwrap_or(vk::Rect2D {
        offset: vk::Offset2D::default(),
        extent: dst.extent,
    });
    vk::ImageBlit {
        src_subresource: subresource,
        src_offsets: [
            vk::Offset3D::default(),
            vk::Offset3D {
                x: src.extent.width as i32,
                y: src.extent.height as i32,
                z: 1,
            },
        ],
        dst_subresource: subresource,
        dst_offsets: [
            vk::Offset3D {
                x: rect.offset.x,
                y: rect.offset.y,
                z: 0,
            },
            vk::Offset3D {
                x: rect.offset.x + rect.extent.width as i32,
                y: rect.offset.y + rect.extent.height as i32,
                z: 1,
            },
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn read_after_read_needs_no_barrier_but_write_after_read_does() {
        let mut s = State::default();
        let cs = vk::PipelineStageFlags::COMPUTE_SHADER;
        // First use: layout transition.
        assert!(transition(
            &mut s,
            vk::AccessFlags::SHADER_WRITE,
            cs,
            Some(vk::ImageLayout::GENERAL)
        )
        .is_some());
        // Read after write: barrier.
        assert!(transition(
            &mut s,
            vk::AccessFlags::SHADER_READ,
            cs,
            Some(vk::ImageLayout::GENERAL)
        )
        .is_some());
        // Read after read: none.
        assert!(transition(
            &mut s,
            vk::AccessFlags::SHADER_READ,
            cs,
            Some(vk::ImageLayout::GENERAL)
        )
        .is_none());
        // Write after read: barrier waiting on the readers.
        let b = transition(
            &mut s,
            vk::AccessFlags::SHADER_WRITE,
            cs,
            Some(vk::ImageLayout::GENERAL),
        );
        assert_eq!(b.map(|b| b.0), Some(cs));
        // Write after write: barrier.
        assert!(transition(
            &mut s,
            vk::AccessFlags::SHADER_WRITE,
            cs,
            Some(vk::ImageLayout::GENERAL)
        )
        .is_some());
    }

    #[test]
    fn a_write_is_made_visible_to_each_reading_stage() {
        // A buffer written by a transfer, read by a ray-tracing pass and then
        // by a compute pass: each reader's stage gets its own barrier.
        let mut s = State::default();
        let transfer = vk::PipelineStageFlags::TRANSFER;
        let rt = vk::PipelineStageFlags::RAY_TRACING_SHADER_KHR;
        let cs = vk::PipelineStageFlags::COMPUTE_SHADER;
        assert!(transition(&mut s, vk::AccessFlags::TRANSFER_WRITE, transfer, None).is_none());
        let read = vk::AccessFlags::UNIFORM_READ;
        assert_eq!(
            transition(&mut s, read, rt, None).map(|b| b.0),
            Some(transfer)
        );
        assert_eq!(
            transition(&mut s, read, cs, None).map(|b| b.0),
            Some(transfer)
        );
        assert!(transition(&mut s, read, cs, None).is_none());
        assert!(transition(&mut s, read, rt, None).is_none());
    }
}
