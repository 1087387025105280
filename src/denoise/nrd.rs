//! The NRD backend: NVIDIA's REBLUR_DIFFUSE_SPECULAR or RELAX_DIFFUSE_SPECULAR,
//! from a library the user links (see nrd-sys). NRD describes itself as data;
//! this module turns its InstanceDesc into an executor [`Description`](super::executor::Description) (its
//! SPIR-V, resource counts, pools, constant-buffer size) and, every frame, its
//! DispatchDescs into executor dispatches, after SetCommonSettings with the
//! frame's matrices. The executor derives the barriers, as for our denoisers.
//!
//! Compiled only when nrd-sys linked NRD (`cfg(nrd_linked)`); otherwise
//! [`NrdDenoiser::new`] answers "NRD not available in this build".
use super::{DenoiseFrame, DenoiserBackend, NrdSettings};
use crate::gpu::graph::FrameGraph;
use crate::gpu::{GpuContext, GpuError, GpuResult, Image};
use ash::vk;
use std::collections::HashMap;
use std::sync::Arc;

/// Which NRD denoiser runs (both denoise diffuse and specular together).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum NrdKind {
    /// REBLUR_DIFFUSE_SPECULAR: eats REBLUR packing.
    Reblur,
    /// RELAX_DIFFUSE_SPECULAR: eats RELAX packing.
    Relax,
}

impl NrdKind {
    /// The name [`super::DenoiserSettings::name`] gives it.
    #[cfg_attr(not(nrd_linked), allow(dead_code))]
    pub(crate) fn name(self) -> &'static str {
        match self {
            NrdKind::Reblur => "nrd-reblur",
            NrdKind::Relax => "nrd-relax",
        }
    }
}

/// NVIDIA's NRD denoiser (this build has no NRD: it cannot be created).
#[cfg(not(nrd_linked))]
pub struct NrdDenoiser {
    _private: (),
}

#[cfg(not(nrd_linked))]
impl NrdDenoiser {
    pub(crate) fn new(
        _: Arc<GpuContext>,
        _: u32,
        _: u32,
        _: NrdKind,
        _: NrdSettings,
    ) -> GpuResult<Self> {
        Err(GpuError::Unsupported(
            "NRD not available in this build (set NRD_DIR or NRD_LIB_DIR when building; see README)"
                .into(),
        ))
    }
}

#[cfg(not(nrd_linked))]
impl DenoiserBackend for NrdDenoiser {
    fn name(&self) -> &'static str {
        "nrd"
    }

    fn reset_history(&mut self) {}

    fn memory_bytes(&self) -> u64 {
        0
    }

    fn record(
        &mut self,
        _: vk::CommandBuffer,
        _: &mut FrameGraph,
        _: &DenoiseFrame,
        _: &HashMap<u32, &Image>,
    ) -> GpuResult<()> {
        Err(GpuError::Unsupported(
            "NRD not available in this build".into(),
        ))
    }
}

#[cfg(nrd_linked)]
pub use linked::NrdDenoiser;

#[cfg(nrd_linked)]
mod linked {
    use super::*;
    use crate::denoise::executor::{
        Access, Description, Dispatch, Executor, PipelineSpec, ResourceRef, TextureSpec,
    };
    use crate::scene::CameraBasis;
    use nrd_sys as nrd;
    use std::borrow::Cow;
    use std::ffi::CStr;

    /// NRD 4.17's SPIR-V binding offsets, which the executor's layouts follow.
    const OFFSETS: nrd::SpirvBindingOffsets = nrd::SpirvBindingOffsets {
        sampler_offset: 0,
        texture_offset: crate::denoise::executor::TEXTURE_BINDING_OFFSET,
        constant_buffer_offset: crate::denoise::executor::CONSTANT_BUFFER_BINDING,
        storage_texture_and_buffer_offset: crate::denoise::executor::STORAGE_BINDING_OFFSET,
    };
    const IDENTIFIER: nrd::Identifier = 0;

    /// OUT_VALIDATION (NRD 4.17 ResourceType).
    const OUT_VALIDATION: u32 = nrd::ResourceType::OUT_VALIDATION.0;

    /// NVIDIA's NRD denoiser, through the library this build linked.
    pub struct NrdDenoiser {
        instance: *mut nrd::Instance,
        executor: Executor,
        kind: NrdKind,
        frame_index: u32,
        reset: bool,
        /// OUT_VALIDATION, with [`NrdSettings::validation`].
        validation: Option<Image>,
    }

    fn unsupported(what: impl Into<String>) -> GpuError {
        GpuError::Unsupported(what.into())
    }

    /// An NRD result as an error naming the entry point and the result.
    fn check(call: &'static str, r: nrd::NrdResult) -> GpuResult<()> {
        use nrd::NrdResult as R;
        let result = match r {
            R::SUCCESS => return Ok(()),
            R::FAILURE => "FAILURE".to_string(),
            R::INVALID_ARGUMENT => "INVALID_ARGUMENT".to_string(),
            R::UNSUPPORTED => "UNSUPPORTED".to_string(),
            R::NON_UNIQUE_IDENTIFIER => "NON_UNIQUE_IDENTIFIER".to_string(),
            other => format!("result {}", other.0),
        };
        Err(GpuError::Nrd { call, result })
    }

    fn vk_format(f: nrd::Format) -> GpuResult<vk::Format> {
        use nrd::Format as F;
        Ok(match f {
            F::R8_UNORM => vk::Format::R8_UNORM,
            F::R8_SNORM => vk::Format::R8_SNORM,
            F::R8_UINT => vk::Format::R8_UINT,
            F::R8_SINT => vk::Format::R8_SINT,
            F::RG8_UNORM => vk::Format::R8G8_UNORM,
            F::RG8_SNORM => vk::Format::R8G8_SNORM,
            F::RG8_UINT => vk::Format::R8G8_UINT,
            F::RG8_SINT => vk::Format::R8G8_SINT,
            F::RGBA8_UNORM => vk::Format::R8G8B8A8_UNORM,
            F::RGBA8_SNORM => vk::Format::R8G8B8A8_SNORM,
            F::RGBA8_UINT => vk::Format::R8G8B8A8_UINT,
            F::RGBA8_SINT => vk::Format::R8G8B8A8_SINT,
            F::RGBA8_SRGB => vk::Format::R8G8B8A8_SRGB,
            F::R16_UNORM => vk::Format::R16_UNORM,
            F::R16_SNORM => vk::Format::R16_SNORM,
            F::R16_UINT => vk::Format::R16_UINT,
            F::R16_SINT => vk::Format::R16_SINT,
            F::R16_SFLOAT => vk::Format::R16_SFLOAT,
            F::RG16_UNORM => vk::Format::R16G16_UNORM,
            F::RG16_SNORM => vk::Format::R16G16_SNORM,
            F::RG16_UINT => vk::Format::R16G16_UINT,
            F::RG16_SINT => vk::Format::R16G16_SINT,
            F::RG16_SFLOAT => vk::Format::R16G16_SFLOAT,
            F::RGBA16_UNORM => vk::Format::R16G16B16A16_UNORM,
            F::RGBA16_SNORM => vk::Format::R16G16B16A16_SNORM,
            F::RGBA16_UINT => vk::Format::R16G16B16A16_UINT,
            F::RGBA16_SINT => vk::Format::R16G16B16A16_SINT,
            F::RGBA16_SFLOAT => vk::Format::R16G16B16A16_SFLOAT,
            F::R32_UINT => vk::Format::R32_UINT,
            F::R32_SINT => vk::Format::R32_SINT,
            F::R32_SFLOAT => vk::Format::R32_SFLOAT,
            F::RG32_UINT => vk::Format::R32G32_UINT,
            F::RG32_SINT => vk::Format::R32G32_SINT,
            F::RG32_SFLOAT => vk::Format::R32G32_SFLOAT,
            F::RGB32_UINT => vk::Format::R32G32B32_UINT,
            F::RGB32_SINT => vk::Format::R32G32B32_SINT,
            F::RGB32_SFLOAT => vk::Format::R32G32B32_SFLOAT,
            F::RGBA32_UINT => vk::Format::R32G32B32A32_UINT,
            F::RGBA32_SINT => vk::Format::R32G32B32A32_SINT,
            F::RGBA32_SFLOAT => vk::Format::R32G32B32A32_SFLOAT,
            F::R10_G10_B10_A2_UNORM => vk::Format::A2B10G10R10_UNORM_PACK32,
            F::R10_G10_B10_A2_UINT => vk::Format::A2R10G10B10_UINT_PACK32,
            F::R11_G11_B10_UFLOAT => vk::Format::B10G11R11_UFLOAT_PACK32,
            F::R9_G9_B9_E5_UFLOAT => vk::Format::E5B9G9R9_UFLOAT_PACK32,
            other => {
                return Err(unsupported(format!(
                    "NRD texture format {} is unknown",
                    other.0
                )))
            }
        })
    }

    /// # Safety
    /// `ptr` must point at `n` valid elements (or `n` be 0).
    unsafe fn slice<'a, T>(ptr: *const T, n: u32) -> &'a [T] {
        if n == 0 || ptr.is_null() {
            &[]
        } else {
            std::slice::from_raw_parts(ptr, n as usize)
        }
    }

    /// NRD's dispatch names, leaked once each: the frame graph labels passes
    /// with `&'static str`, and NRD has a few dozen distinct names.
    fn intern(name: *const std::ffi::c_char) -> &'static str {
        use std::collections::HashSet;
        use std::sync::{Mutex, OnceLock};
        static NAMES: OnceLock<Mutex<HashSet<&'static str>>> = OnceLock::new();
        if name.is_null() {
            return "nrd dispatch";
        }
        // SAFETY: NRD's names are NUL-terminated strings owned by the instance.
        let s = unsafe { CStr::from_ptr(name) }.to_string_lossy();
        let mut set = NAMES
            .get_or_init(|| Mutex::new(HashSet::new()))
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if let Some(k) = set.get(s.as_ref()) {
            return k;
        }
        let leaked: &'static str = Box::leak(s.into_owned().into_boxed_str());
        set.insert(leaked);
        leaked
    }

    /// NRD's world-to-view (x right, y up, z forward) and view-to-clip matrices,
    /// column-major, without jitter.
    fn matrices(c: &CameraBasis) -> ([f32; 16], [f32; 16]) {
        use glam::{Mat4, Vec4};
        let p = c.position;
        let world_to_view = Mat4::from_cols(
            Vec4::new(c.right.x, c.up.x, c.forward.x, 0.0),
            Vec4::new(c.right.y, c.up.y, c.forward.y, 0.0),
            Vec4::new(c.right.z, c.up.z, c.forward.z, 0.0),
            Vec4::new(-c.right.dot(p), -c.up.dot(p), -c.forward.dot(p), 1.0),
        );
        let fov_y = 2.0 * c.tan_half_fov_y.atan();
        let view_to_clip = Mat4::perspective_lh(fov_y, c.aspect, 0.01, 1000.0);
        (world_to_view.to_cols_array(), view_to_clip.to_cols_array())
    }

    impl NrdDenoiser {
        pub(crate) fn new(
            ctx: Arc<GpuContext>,
            width: u32,
            height: u32,
            kind: NrdKind,
            settings: NrdSettings,
        ) -> GpuResult<Self> {
            // SAFETY: GetLibraryDesc returns static data owned by the library.
            let lib = unsafe { nrd::GetLibraryDesc().as_ref() }.ok_or(GpuError::Nrd {
                call: "GetLibraryDesc",
                result: "a null description".into(),
            })?;
            if (lib.version_major, lib.version_minor) != (nrd::VERSION_MAJOR, nrd::VERSION_MINOR) {
                return Err(GpuError::NrdVersion {
                    linked: format!(
                        "{}.{}.{}",
                        lib.version_major, lib.version_minor, lib.version_build
                    ),
                    expected: format!("{}.{}", nrd::VERSION_MAJOR, nrd::VERSION_MINOR),
                });
            }
            if !ctx.caps.storage_image_without_format {
                return Err(unsupported(format!(
                    "{} lacks shaderStorageImageRead/WriteWithoutFormat, which NRD's shaders need",
                    ctx.caps.device_name
                )));
            }
            if lib.spirv_binding_offsets != OFFSETS {
                return Err(unsupported(format!(
                    "NRD was built with SPIR-V binding offsets {:?}; vk-denoise binds NRD 4.17's {OFFSETS:?}",
                    lib.spirv_binding_offsets
                )));
            }
            if lib.normal_encoding != nrd::NormalEncoding::R10_G10_B10_A2_UNORM
                || lib.roughness_encoding != nrd::RoughnessEncoding::LINEAR
            {
                return Err(unsupported(format!(
                    "NRD was built with normal encoding {} and roughness encoding {}; vk-denoise writes R10G10B10A2 normals with linear roughness",
                    lib.normal_encoding.0, lib.roughness_encoding.0
                )));
            }
            if width > u16::MAX as u32 || height > u16::MAX as u32 {
                return Err(unsupported("NRD resource sizes are 16-bit"));
            }
            let denoisers = [nrd::DenoiserDesc {
                identifier: IDENTIFIER,
                denoiser: match kind {
                    NrdKind::Reblur => nrd::Denoiser::REBLUR_DIFFUSE_SPECULAR,
                    NrdKind::Relax => nrd::Denoiser::RELAX_DIFFUSE_SPECULAR,
                },
            }];
            let creation = nrd::InstanceCreationDesc {
                allocation_callbacks: nrd::AllocationCallbacks::default(),
                denoisers: denoisers.as_ptr(),
                denoisers_num: 1,
            };
            let mut instance = std::ptr::null_mut();
            // SAFETY: the creation description and its array outlive the call.
            check("CreateInstance", unsafe {
                nrd::CreateInstance(&creation, &mut instance)
            })?;
            let validation = |ctx: &Arc<GpuContext>| -> GpuResult<Option<Image>> {
                if !settings.validation {
                    return Ok(None);
                }
                Image::new(
                    ctx,
                    "OUT_VALIDATION",
                    vk::Extent2D { width, height },
                    vk::Format::R8G8B8A8_UNORM,
                    vk::ImageUsageFlags::STORAGE
                        | vk::ImageUsageFlags::SAMPLED
                        | vk::ImageUsageFlags::TRANSFER_SRC,
                    1,
                )
                .map(Some)
            };
            let objects = Self::describe(instance).and_then(|(desc, max_dispatches)| {
                let executor = Executor::new(ctx.clone(), &desc, width, height, max_dispatches)?;
                Ok((executor, validation(&ctx)?))
            });
            match objects {
                Ok((executor, validation)) => Ok(Self {
                    instance,
                    executor,
                    kind,
                    frame_index: 0,
                    reset: true,
                    validation,
                }),
                Err(e) => {
                    // SAFETY: the instance was created above and is not used again.
                    unsafe { nrd::DestroyInstance(instance) };
                    Err(e)
                }
            }
        }

        /// NRD's InstanceDesc as an executor description.
        fn describe(instance: *mut nrd::Instance) -> GpuResult<(Description, u32)> {
            // SAFETY: a live instance; the description is owned by it.
            let d = unsafe { nrd::GetInstanceDesc(instance).as_ref() }
                .ok_or_else(|| unsupported("NRD GetInstanceDesc returned null"))?;
            if d.constant_buffer_and_samplers_space_index != 1 || d.resources_space_index != 0 {
                return Err(unsupported(format!(
                    "NRD puts constants/samplers in space {} and resources in space {}; vk-denoise binds sets 1 and 0",
                    d.constant_buffer_and_samplers_space_index, d.resources_space_index
                )));
            }
            // SAFETY: NRD's arrays with their counts, owned by the instance.
            let samplers = unsafe { slice(d.samplers, d.samplers_num) };
            if samplers != [nrd::Sampler::NEAREST_CLAMP, nrd::Sampler::LINEAR_CLAMP] {
                return Err(unsupported(
                    "NRD asks for samplers other than nearest and linear clamp",
                ));
            }
            // SAFETY: as above.
            let entry = unsafe { CStr::from_ptr(d.shader_entry_point) };
            if entry != c"main" {
                return Err(unsupported(format!(
                    "NRD's entry point is {entry:?}, not main"
                )));
            }
            let mut pipelines = Vec::new();
            // SAFETY: as above.
            for (i, p) in unsafe { slice(d.pipelines, d.pipelines_num) }
                .iter()
                .enumerate()
            {
                let spirv = &p.compute_shader_spirv;
                if spirv.bytecode.is_null() || spirv.size == 0 {
                    return Err(unsupported(format!(
                        "NRD pipeline {i} has no SPIR-V (NRD built without NRD_EMBEDS_SPIRV?)"
                    )));
                }
                // SAFETY: `size` bytes of SPIR-V owned by the library.
                let bytes = unsafe {
                    std::slice::from_raw_parts(spirv.bytecode as *const u8, spirv.size as usize)
                };
                let (mut textures, mut storage) = (0, 0);
                // SAFETY: as above.
                for r in unsafe { slice(p.resource_ranges, p.resource_ranges_num) } {
                    match r.descriptor_type {
                        nrd::DescriptorType::TEXTURE => textures += r.descriptors_num,
                        _ => storage += r.descriptors_num,
                    }
                }
                pipelines.push(PipelineSpec {
                    name: Cow::Owned(format!("NRD pipeline {i}")),
                    spirv: Cow::Owned(bytes.to_vec()),
                    textures,
                    storage_textures: storage,
                    constants: Vec::new(),
                });
            }
            let pool = |ptr, n| -> GpuResult<Vec<TextureSpec>> {
                // SAFETY: as above.
                unsafe { slice::<nrd::TextureDesc>(ptr, n) }
                    .iter()
                    .map(|t| {
                        Ok(TextureSpec {
                            format: vk_format(t.format)?,
                            downsample: t.downsample_factor.max(1),
                        })
                    })
                    .collect()
            };
            Ok((
                Description {
                    pipelines,
                    permanent_pool: pool(d.permanent_pool, d.permanent_pool_size)?,
                    transient_pool: pool(d.transient_pool, d.transient_pool_size)?,
                    constant_buffer_max_size: d.constant_buffer_max_data_size,
                },
                d.descriptor_pool_desc.sets_max_num.max(1),
            ))
        }
    }

    impl DenoiserBackend for NrdDenoiser {
        fn name(&self) -> &'static str {
            self.kind.name()
        }

        fn reset_history(&mut self) {
            self.reset = true;
        }

        fn memory_bytes(&self) -> u64 {
            self.executor.memory_bytes() + self.validation.as_ref().map_or(0, |v| v.memory_bytes())
        }

        fn validation(&self) -> Option<&Image> {
            self.validation.as_ref()
        }

        /// SetCommonSettings for this frame, GetComputeDispatches, then the
        /// dispatches through the executor.
        fn record(
            &mut self,
            cmd: vk::CommandBuffer,
            graph: &mut FrameGraph,
            frame: &DenoiseFrame,
            images: &HashMap<u32, &Image>,
        ) -> GpuResult<()> {
            let (w, h) = (self.executor.width as u16, self.executor.height as u16);
            let (world_to_view, view_to_clip) = matrices(frame.camera);
            let (world_to_view_prev, view_to_clip_prev) = matrices(frame.prev_camera);
            let settings = nrd::CommonSettings {
                view_to_clip_matrix: view_to_clip,
                view_to_clip_matrix_prev: view_to_clip_prev,
                world_to_view_matrix: world_to_view,
                world_to_view_matrix_prev: world_to_view_prev,
                // Our motion vectors: uv_prev − uv in xy, viewZ_prev − viewZ in z (2.5D).
                motion_vector_scale: [1.0, 1.0, 1.0],
                camera_jitter: frame.jitter,
                camera_jitter_prev: frame.prev_jitter,
                resource_size: [w, h],
                resource_size_prev: [w, h],
                rect_size: [w, h],
                rect_size_prev: [w, h],
                frame_index: self.frame_index,
                accumulation_mode: if self.reset {
                    nrd::AccumulationMode::CLEAR_AND_RESTART
                } else {
                    nrd::AccumulationMode::CONTINUE
                },
                enable_validation: self.validation.is_some(),
                ..Default::default()
            };
            // SAFETY: a live instance and a settings struct that outlives the call.
            check("SetCommonSettings", unsafe {
                nrd::SetCommonSettings(self.instance, &settings)
            })?;
            let mut descs: *const nrd::DispatchDesc = std::ptr::null();
            let mut n = 0u32;
            let ids = [IDENTIFIER];
            // SAFETY: as above; the dispatch array is owned by the instance until the next call.
            check("GetComputeDispatches", unsafe {
                nrd::GetComputeDispatches(self.instance, ids.as_ptr(), 1, &mut descs, &mut n)
            })?;
            // SAFETY: NRD's array with its count.
            let descs = unsafe { slice(descs, n) };
            let mut dispatches = Vec::with_capacity(descs.len());
            for d in descs {
                // SAFETY: as above.
                let resources = unsafe { slice(d.resources, d.resources_num) }
                    .iter()
                    .map(|r| {
                        let access = if r.descriptor_type == nrd::DescriptorType::TEXTURE {
                            Access::Texture
                        } else {
                            Access::StorageTexture
                        };
                        let at = match r.ty {
                            nrd::ResourceType::PERMANENT_POOL => {
                                ResourceRef::Permanent(r.index_in_pool)
                            }
                            nrd::ResourceType::TRANSIENT_POOL => {
                                ResourceRef::Transient(r.index_in_pool)
                            }
                            user => ResourceRef::User(user.0),
                        };
                        (access, at)
                    })
                    .collect();
                // SAFETY: NRD's constant data with its size.
                let constants =
                    unsafe { slice(d.constant_buffer_data, d.constant_buffer_data_size) };
                dispatches.push(Dispatch {
                    name: intern(d.name),
                    pipeline: d.pipeline_index as usize,
                    resources,
                    constants,
                    grid: [d.grid_width as u32, d.grid_height as u32],
                });
            }
            let mut images = images.clone();
            if let Some(v) = self.validation.as_ref() {
                images.insert(OUT_VALIDATION, v);
            }
            self.executor.record(cmd, graph, &dispatches, &images)?;
            self.frame_index += 1;
            self.reset = false;
            Ok(())
        }
    }

    impl Drop for NrdDenoiser {
        fn drop(&mut self) {
            // SAFETY: the instance was created by CreateInstance and is dropped once.
            unsafe { nrd::DestroyInstance(self.instance) };
        }
    }
}
