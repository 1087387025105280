//! The reference renderer: progressive, deterministic path tracing into an
//! accumulation image, with either tracing backend. Also runs the ray-cast
//! ceiling kernel used by the benchmark.
use super::frame::{
    FrameUniforms, DEFAULT_RR_START, FLAG_INDEPENDENT_SAMPLES, FLAG_NO_ENV_LIGHT_SAMPLING,
    FLAG_PIXEL_CENTRE,
};
use super::pipelines::{self, SharedTraceKernel, TraceKernel};
use super::scene_gpu::{EnvParams, GpuScene};
use crate::gpu::graph::{BufferUse, FrameGraph, ImageState, ImageUse, Pass, Work};
use crate::gpu::{
    Backend, Buffer, DescriptorWriter, GpuContext, GpuError, GpuResult, GpuTimer, Image, VkContext,
};
use crate::scene::Camera;
use crate::shaders;
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct PassConstants {
    pub sample_base: u32,
    pub sample_count: u32,
    /// Composition only: where its inputs and output are (`COMPOSE_*` bits,
    /// shaders/include/compose.glsl).
    pub compose_sources: u32,
    pub pad: u32,
}

/// The ray counter buffer (shaders/include/integrator.glsl: RayCounter):
/// ray_count, sanitized_count and the profile counters.
pub(crate) const COUNTER_BYTES: u64 = 8 + 4 * PathProfile::COUNTERS as u64;

/// What a reference render computes.
#[derive(Clone, Debug)]
pub struct RenderSettings {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Maximum path length in bounces (Russian roulette ends most paths earlier).
    pub max_bounces: u32,
    /// Seed of the per-pixel random sequences.
    pub seed: u32,
    /// The camera.
    pub camera: Camera,
    /// Environment intensity and rotation.
    pub env: EnvParams,
    /// Samples per pixel in one submission; None picks about 512k paths per submission.
    pub samples_per_pass: Option<u32>,
    /// Next-event estimation of the environment (off: the sky is found by BSDF
    /// sampling alone; a test of the MIS weights, which must not change the mean).
    pub env_light_sampling: bool,
    /// Camera rays through pixel centres only, as real-time frames without
    /// jitter see the scene (the converged image of the denoisers' input).
    pub pixel_centre: bool,
    /// Bounces before Russian roulette may end a path.
    pub rr_start: u32,
    /// Texture mip level from the ray cone's footprint (off by default). Off,
    /// every texture is sampled at its full resolution, as Mitsuba does, which
    /// is the pixel's true integral: the BRDF is not linear in roughness,
    /// metalness or the normal, so shading an averaged texel is not averaging
    /// the shading. On trades that bias for less texture noise per sample;
    /// the accuracy report's `prefilter` axis measures both.
    pub texture_prefilter: bool,
    /// The random numbers each sample draws (Owen-scrambled Sobol' by default).
    pub sampler: Sampler,
}

/// The random numbers a reference render's samples draw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Sampler {
    /// A padded, Owen-scrambled Sobol' sequence per pixel (Burley 2020): the
    /// pixel's samples stratify every 1-D and 2-D draw (pixel footprint, light
    /// and BSDF samples of each bounce), so error falls faster than with white
    /// noise at the same sample count, most at powers of two.
    #[default]
    Sobol,
    /// Independent white noise (PCG) in every dimension.
    Independent,
}

impl Sampler {
    /// The names `parse` accepts.
    pub const NAMES: [&'static str; 2] = ["sobol", "independent"];

    /// The sampler of a name in [`Sampler::NAMES`].
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "sobol" => Some(Self::Sobol),
            "independent" => Some(Self::Independent),
            _ => None,
        }
    }

    /// The sampler's name, as `parse` reads it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sobol => "sobol",
            Self::Independent => "independent",
        }
    }
}

impl RenderSettings {
    /// The defaults: 64 bounces, Russian roulette from the default depth,
    /// environment sampling on, jittered camera rays, full-resolution textures
    /// (the pixel's true integral).
    pub fn new(width: u32, height: u32, spp: u32, camera: Camera) -> Self {
        Self {
            width,
            height,
            spp,
            max_bounces: 64,
            seed: 0,
            camera,
            env: EnvParams::default(),
            samples_per_pass: None,
            env_light_sampling: true,
            pixel_centre: false,
            rr_start: DEFAULT_RR_START,
            texture_prefilter: false,
            sampler: Sampler::Sobol,
        }
    }
}

/// A progressive render's state at one of the sample counts asked for.
pub struct Checkpoint<'a> {
    /// Samples per pixel accumulated so far.
    pub spp: u32,
    /// GPU time of all tracing passes so far (timestamps), ms.
    pub gpu_ms: f64,
    /// Rays traced so far.
    pub rays: u64,
    /// Non-finite samples dropped so far.
    pub dropped_samples: u64,
    /// The mean of the samples so far: linear RGB, row-major from the top row.
    pub pixels: &'a [[f32; 3]],
}

/// Which kernel runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// Unidirectional path tracing with next-event estimation and MIS.
    PathTrace,
    /// Camera rays only, closest hit, no shading: the device's ray-cast ceiling.
    RayCast,
}

/// A finished render: linear RGB radiance, row-major from the top row.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The mean radiance: linear RGB, row-major from the top row.
    pub pixels: Vec<[f32; 3]>,
    /// Samples dropped because they were NaN or infinite (should be 0).
    pub dropped_samples: u64,
    /// Rays traced.
    pub rays: u64,
    /// GPU time of the tracing passes (timestamps), ms.
    pub gpu_ms: f64,
    /// Submissions the render took.
    pub passes: u32,
    /// The tracing back end that ran.
    pub backend: Backend,
    /// What the paths did, where the scene's pipelines count it
    /// ([`SceneFeatures::profile`](super::SceneFeatures::profile)).
    pub profile: Option<PathProfile>,
}

/// Counters of a profiled path-tracing run (`bench --profile`), summed over
/// every sample: rays by kind, shaded surfaces, why paths ended and how
/// long they were. Each path ends exactly once, so the `ended_*` counts and
/// the `segments` bins each sum to the number of samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PathProfile {
    /// Closest-hit rays: camera rays and bounce rays.
    pub closest_rays: u64,
    /// Shadow rays of next-event estimation.
    pub shadow_rays: u64,
    /// Shadow rays that something blocked.
    pub shadow_blocked: u64,
    /// Hits whose surface was evaluated (material, textures, normal maps).
    pub surfaces: u64,
    /// Paths that left the scene.
    pub ended_miss: u64,
    /// Paths cut at the maximum bounce count.
    pub ended_max_bounces: u64,
    /// Paths that ended on an unlit (KHR_materials_unlit) surface.
    pub ended_unlit: u64,
    /// Paths whose BSDF sample failed (a lobe sampled below the surface, zero pdf).
    pub ended_bsdf: u64,
    /// Paths ended by Russian roulette.
    pub ended_russian_roulette: u64,
    /// Paths whose throughput became zero.
    pub ended_zero_throughput: u64,
    /// Paths that hit a surface from behind (a single-sided material's
    /// back, black as in glTF and Mitsuba).
    pub ended_back_face: u64,
    /// Paths by closest-hit segments: 1 to 7, and 8 or more in the last bin.
    pub segments: [u64; 8],
}

impl PathProfile {
    /// Counters in the order the shaders keep them (`PROFILE_*` in
    /// shaders/include/integrator.glsl).
    const COUNTERS: usize = 19;

    fn add(&mut self, raw: &[u32; Self::COUNTERS]) {
        let r = |i: usize| raw[i] as u64;
        self.closest_rays += r(0);
        self.shadow_rays += r(1);
        self.shadow_blocked += r(2);
        self.surfaces += r(3);
        self.ended_miss += r(4);
        self.ended_max_bounces += r(5);
        self.ended_unlit += r(6);
        self.ended_bsdf += r(7);
        self.ended_russian_roulette += r(8);
        self.ended_zero_throughput += r(9);
        self.ended_back_face += r(10);
        for (bin, count) in self.segments.iter_mut().enumerate() {
            *count += r(11 + bin);
        }
    }

    /// Paths counted (one per sample).
    pub fn paths(&self) -> u64 {
        self.ended_miss
            + self.ended_max_bounces
            + self.ended_unlit
            + self.ended_bsdf
            + self.ended_russian_roulette
            + self.ended_zero_throughput
            + self.ended_back_face
    }
}

/// The reference renderer: progressive path tracing into an accumulation
/// image (see [`ReferenceRenderer::render_progressive`] and, recording into a
/// host's command buffer, [`ReferenceRenderer::record_samples`]).
pub struct ReferenceRenderer {
    ctx: Arc<GpuContext>,
    scene: Arc<GpuScene>,
    /// The tracing back end it runs.
    pub backend: Backend,
    set_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
    layout: vk::PipelineLayout,
    /// The context's shared kernels (see [`TraceKernel::shared`]).
    path_trace: Option<Arc<SharedTraceKernel>>,
    ray_cast: Option<Arc<SharedTraceKernel>>,
    accum: Option<Image>,
    readback: Option<Buffer>,
    uniforms: Option<Buffer>,
    counter: Option<Buffer>,
    graph: FrameGraph,
    timer: GpuTimer,
    extent: vk::Extent2D,
}

impl ReferenceRenderer {
    /// A renderer of `scene` with either back end (None: the best the device has).
    pub fn new(
        ctx: Arc<GpuContext>,
        scene: Arc<GpuScene>,
        backend: Option<Backend>,
    ) -> GpuResult<Self> {
        let backend = ctx.caps.resolve_backend(backend)?;
        let set_layout = pipelines::tracing_set_layout(&ctx, scene.texture_count())?;
        let timer = GpuTimer::new(&ctx, 4)?;
        let mut r = Self {
            ctx: ctx.clone(),
            scene,
            backend,
            set_layout,
            pool: vk::DescriptorPool::null(),
            set: vk::DescriptorSet::null(),
            layout: vk::PipelineLayout::null(),
            path_trace: None,
            ray_cast: None,
            accum: None,
            readback: None,
            uniforms: None,
            counter: None,
            graph: FrameGraph::default(),
            timer,
            extent: vk::Extent2D {
                width: 0,
                height: 0,
            },
        };
        r.init()?;
        Ok(r)
    }

    fn init(&mut self) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        self.pool = pipelines::tracing_pool(&ctx, self.scene.texture_count(), 1)?;
        let layouts = [self.set_layout];
        let counts = [self.scene.texture_count()];
        let mut variable = vk::DescriptorSetVariableDescriptorCountAllocateInfo::default()
            .descriptor_counts(&counts);
        let _ = &mut variable; // layout uses a fixed count; kept for clarity of intent
        let alloc = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(self.pool)
            .set_layouts(&layouts);
        self.set = unsafe { ctx.device.allocate_descriptor_sets(&alloc) }
            .vk("vkAllocateDescriptorSets")?[0];
        self.layout = pipelines::pipeline_layout(
            &ctx,
            self.set_layout,
            std::mem::size_of::<PassConstants>() as u32,
        )?;
        let features = self.scene.features;
        self.path_trace = Some(TraceKernel::shared(
            &ctx,
            self.scene.texture_count(),
            std::mem::size_of::<PassConstants>() as u32,
            self.backend,
            shaders::PATHTRACE_QUERY_COMP,
            shaders::PATHTRACE_RGEN,
            features,
        )?);
        self.ray_cast = Some(TraceKernel::shared(
            &ctx,
            self.scene.texture_count(),
            std::mem::size_of::<PassConstants>() as u32,
            self.backend,
            shaders::RAYCAST_QUERY_COMP,
            shaders::RAYCAST_RGEN,
            features,
        )?);
        // Written in the command stream (vkCmdUpdateBuffer), so batches can
        // be recorded before earlier ones ran.
        self.uniforms = Some(Buffer::new(
            &ctx,
            "frame uniforms",
            std::mem::size_of::<FrameUniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?);
        self.counter = Some(Buffer::new(
            &ctx,
            "ray counter",
            COUNTER_BYTES,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?);
        Ok(())
    }

    fn ensure_size(&mut self, width: u32, height: u32) -> GpuResult<()> {
        if self.extent.width == width && self.extent.height == height && self.accum.is_some() {
            return Ok(());
        }
        let ctx = self.ctx.clone();
        ctx.retire();
        if let Some(a) = self.accum.take() {
            self.graph.forget_image(&a);
        }
        self.readback = None;
        let extent = vk::Extent2D { width, height };
        let accum = Image::new(
            &ctx,
            "accumulation",
            extent,
            vk::Format::R32G32B32A32_SFLOAT,
            vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC,
            1,
        )?;
        let readback = Buffer::new(
            &ctx,
            "readback",
            width as u64 * height as u64 * 16,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let raw = |b: &Option<Buffer>| b.as_ref().map_or(vk::Buffer::null(), |b| b.raw);
        let w = self
            .scene
            .write_bindings(DescriptorWriter::default())
            .uniform_buffer(pipelines::binding::FRAME, raw(&self.uniforms))
            .storage_image(pipelines::binding::ACCUM, accum.view)
            .storage_buffer(pipelines::binding::RAY_COUNTER, raw(&self.counter));
        w.apply(&ctx, self.set);
        self.accum = Some(accum);
        self.readback = Some(readback);
        self.extent = extent;
        Ok(())
    }

    fn uniforms_of(&self, s: &RenderSettings) -> FrameUniforms {
        let mut u = FrameUniforms::new(&self.scene, &s.camera, s.width, s.height, s.env);
        u.max_bounces = s.max_bounces;
        u.seed = s.seed;
        u.set_path_options(s.rr_start, s.texture_prefilter);
        if !s.env_light_sampling {
            u.flags |= FLAG_NO_ENV_LIGHT_SAMPLING;
        }
        if s.pixel_centre {
            u.flags |= FLAG_PIXEL_CENTRE;
        }
        if s.sampler == Sampler::Independent {
            u.flags |= FLAG_INDEPENDENT_SAMPLES;
        }
        u
    }

    /// Records one batch into `cmd`: the frame constants, `count` samples
    /// per pixel from sample `sample_base` on (0 restarts the accumulation)
    /// added to the accumulation image, the ray counter made host-visible,
    /// and with `readback` the image copied into the readback buffer.
    fn record_batch(
        &mut self,
        cmd: vk::CommandBuffer,
        uniforms: &FrameUniforms,
        kernel: Kernel,
        sample_base: u32,
        count: u32,
        readback: bool,
    ) -> GpuResult<()> {
        let push = PassConstants {
            sample_base,
            sample_count: count,
            ..Default::default()
        };
        let (Some(accum), Some(counter), Some(readback_buffer), Some(uniform_buffer)) =
            (&self.accum, &self.counter, &self.readback, &self.uniforms)
        else {
            return Err(GpuError::Unsupported("renderer not initialised".into()));
        };
        let kernels = match kernel {
            Kernel::PathTrace => &self.path_trace,
            Kernel::RayCast => &self.ray_cast,
        };
        let Some(kernels) = kernels.as_ref() else {
            return Err(GpuError::Unsupported("renderer not initialised".into()));
        };
        let ctx = &self.ctx;
        let graph = &mut self.graph;
        let (counter, uniform_buffer) = (counter.raw, uniform_buffer.raw);
        self.timer.reset(cmd);
        graph.record(
            ctx,
            cmd,
            Pass::update_buffer(
                "frame constants",
                uniform_buffer,
                bytemuck::bytes_of(uniforms),
            ),
            None,
        );
        graph.record(
            ctx,
            cmd,
            Pass::fill_buffer("clear ray counter", counter, 0),
            None,
        );
        let push_bytes = bytemuck::bytes_of(&push);
        let extent = self.extent;
        let work = kernels.work(
            self.layout,
            self.set,
            push_bytes,
            [extent.width, extent.height],
        );
        let name = match kernel {
            Kernel::PathTrace => "path trace",
            Kernel::RayCast => "ray cast",
        };
        graph.record(
            ctx,
            cmd,
            Pass::new(name, work)
                .image(accum, ImageUse::StorageReadWrite)
                .buffer(uniform_buffer, BufferUse::UniformRead)
                .buffer(counter, BufferUse::StorageReadWrite),
            Some(&mut self.timer),
        );
        if readback {
            graph.record(
                ctx,
                cmd,
                Pass::new(
                    "readback",
                    Work::CopyImageToBuffer {
                        image: accum,
                        buffer: readback_buffer.raw,
                    },
                )
                .image(accum, ImageUse::TransferSrc),
                None,
            );
            graph.record(
                ctx,
                cmd,
                Pass::host_read("host read", readback_buffer.raw),
                None,
            );
        }
        graph.record(
            ctx,
            cmd,
            Pass::host_read("host read counter", counter),
            None,
        );
        Ok(())
    }

    /// Records `count` more path-traced samples per pixel of `settings` (its
    /// size, camera and path options; `spp` is not read) into the caller's
    /// command buffer, which the caller submits. They are added to the
    /// accumulation image, where `sample_base` samples already are (0
    /// restarts it): RGBA32F, the sum of the samples' radiance in RGB and
    /// the count of dropped non-finite samples in A, so the mean is the sum
    /// over `sample_base + count`. The image is left in the state
    /// [`ReferenceRenderer::ACCUMULATION_STATE`] names, for a host's frame
    /// graph to import, read and release back into. Batches run in the
    /// order recorded, on one queue (they share the image).
    pub fn record_samples(
        &mut self,
        cmd: vk::CommandBuffer,
        settings: &RenderSettings,
        sample_base: u32,
        count: u32,
    ) -> GpuResult<&Image> {
        if settings.width == 0 || settings.height == 0 || count == 0 {
            return Err(GpuError::Unsupported(
                "image size and sample count must be positive".into(),
            ));
        }
        self.ensure_size(settings.width, settings.height)?;
        let uniforms = self.uniforms_of(settings);
        self.record_batch(cmd, &uniforms, Kernel::PathTrace, sample_base, count, false)?;
        self.accum
            .as_ref()
            .ok_or_else(|| GpuError::Unsupported("renderer not initialised".into()))
    }

    /// The accumulation image (None before the first batch).
    pub fn accumulation(&self) -> Option<&Image> {
        self.accum.as_ref()
    }

    /// The mean of the `samples` samples per pixel the accumulation holds
    /// (after [`Self::record_samples`] batches completed): linear RGB,
    /// row-major from the top row.
    pub fn read_mean(&mut self, samples: u32) -> GpuResult<Vec<[f32; 3]>> {
        let Some(accum) = self.accum.as_ref() else {
            return Err(GpuError::Unsupported("nothing accumulated yet".into()));
        };
        let raw = self.graph.read_image(&self.ctx, accum, 16)?;
        let inv = 1.0 / samples.max(1) as f32;
        Ok(bytemuck::pod_collect_to_vec::<u8, f32>(&raw)
            .chunks_exact(4)
            .map(|p| [p[0] * inv, p[1] * inv, p[2] * inv])
            .collect())
    }

    /// The accumulation image's state after [`Self::record_samples`]: GENERAL,
    /// last written by a compute or ray-tracing shader.
    pub const ACCUMULATION_STATE: ImageState = ImageState {
        layout: vk::ImageLayout::GENERAL,
        access: vk::AccessFlags::SHADER_WRITE,
        stage: vk::PipelineStageFlags::from_raw(
            vk::PipelineStageFlags::COMPUTE_SHADER.as_raw()
                | vk::PipelineStageFlags::RAY_TRACING_SHADER_KHR.as_raw(),
        ),
    };

    /// Renders `settings.spp` samples per pixel in passes; `progress(done, total)`
    /// is called after each pass.
    pub fn render(
        &mut self,
        settings: &RenderSettings,
        kernel: Kernel,
        progress: &mut dyn FnMut(u32, u32),
    ) -> GpuResult<RenderOutput> {
        self.render_progressive(settings, kernel, &[], progress, &mut |_| Ok(()))
    }

    /// Renders `settings.spp` samples per pixel as one progressive run and hands
    /// `at_checkpoint` the mean image each time the sample count reaches one of
    /// `checkpoints` (those above `settings.spp` are ignored; the last pass
    /// always ends at `settings.spp`, which is a checkpoint too). Passes are cut
    /// at the checkpoints, so each image is read back exactly there. Returns
    /// the final image, as [`ReferenceRenderer::render`] does.
    pub fn render_progressive(
        &mut self,
        settings: &RenderSettings,
        kernel: Kernel,
        checkpoints: &[u32],
        progress: &mut dyn FnMut(u32, u32),
        at_checkpoint: &mut dyn FnMut(Checkpoint<'_>) -> GpuResult<()>,
    ) -> GpuResult<RenderOutput> {
        if settings.width == 0 || settings.height == 0 || settings.spp == 0 {
            return Err(GpuError::Unsupported(
                "image size and spp must be positive".into(),
            ));
        }
        self.ensure_size(settings.width, settings.height)?;
        let uniforms = self.uniforms_of(settings);
        let mut stops: Vec<u32> = checkpoints
            .iter()
            .copied()
            .filter(|&c| c > 0 && c < settings.spp)
            .chain([settings.spp])
            .collect();
        stops.sort_unstable();
        stops.dedup();
        let pixels = settings.width as u64 * settings.height as u64;
        let per_pass = settings
            .samples_per_pass
            .unwrap_or(((1u64 << 19) / pixels).clamp(1, 256) as u32)
            .clamp(1, settings.spp);
        let mut done = 0u32;
        let mut rays = 0u64;
        let mut gpu_ms = 0.0;
        let mut passes = 0u32;
        let mut dropped = 0u64;
        let mut next_stop = 0usize;
        let mut final_pixels = Vec::new();
        let mut profile =
            (self.scene.features.profile && kernel == Kernel::PathTrace).then(PathProfile::default);
        let ctx = self.ctx.clone();
        while done < settings.spp {
            let count = per_pass.min(stops[next_stop] - done);
            let at_stop = done + count == stops[next_stop];
            // The counter is read after every batch; the image only at a stop.
            ctx.submit_and_wait(|cmd| {
                self.record_batch(cmd, &uniforms, kernel, done, count, at_stop)
            })?;
            if let Some(c) = &self.counter {
                rays += c.read_u32(0) as u64;
                if let Some(p) = profile.as_mut() {
                    // After ray_count and sanitized_count.
                    p.add(&std::array::from_fn(|i| c.read_u32(8 + 4 * i)));
                }
            }
            gpu_ms += self.timer.read_ms()?.iter().map(|(_, ms)| ms).sum::<f64>();
            done += count;
            passes += 1;
            progress(done, settings.spp);
            if at_stop {
                let data: &[f32] = match &self.readback {
                    Some(r) => bytemuck::cast_slice(&r.read()[..(pixels * 16) as usize]),
                    None => &[],
                };
                let inv = 1.0 / done as f32;
                // Dropped (non-finite) samples count as zero radiance; they
                // are reported, and the tests assert there are none.
                let mut dropped_now = 0u64;
                let mean: Vec<[f32; 3]> = data
                    .chunks_exact(4)
                    .map(|p| {
                        dropped_now += p[3] as u64;
                        [p[0] * inv, p[1] * inv, p[2] * inv]
                    })
                    .collect();
                if kernel == Kernel::PathTrace {
                    dropped = dropped_now;
                }
                at_checkpoint(Checkpoint {
                    spp: done,
                    gpu_ms,
                    rays,
                    dropped_samples: dropped,
                    pixels: &mean,
                })?;
                next_stop += 1;
                if done == settings.spp {
                    final_pixels = mean;
                }
            }
        }
        Ok(RenderOutput {
            width: settings.width,
            height: settings.height,
            pixels: final_pixels,
            dropped_samples: dropped,
            rays,
            gpu_ms,
            passes,
            backend: self.backend,
            profile,
        })
    }
}

impl Drop for ReferenceRenderer {
    fn drop(&mut self) {
        let ctx = self.ctx.clone();
        ctx.retire();
        unsafe {
            ctx.device.destroy_pipeline_layout(self.layout, None);
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device
                .destroy_descriptor_set_layout(self.set_layout, None);
        }
        // The images and buffers free themselves after this.
    }
}
