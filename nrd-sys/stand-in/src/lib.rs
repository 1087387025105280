//! A stand-in for NVIDIA's libNRD, written by vk-denoise from NRD 4.17's
//! documented C ABI (the entry points, structs and rules in nrd-sys and the
//! project's notes on NRD; none of NRD's code). It exports the seven entry
//! points vk-denoise calls and describes, the NRD way, a tiny but complete
//! denoiser of its own: a CLEAR_AND_RESTART clear, a temporal blend into
//! ping-pong history in the permanent pool (with an R8 history length and a
//! half-resolution transient image), a 3×3 blur into OUT_DIFF/SPEC, and, when
//! CommonSettings::enableValidation is set, a report pass that writes what it
//! was given (the constant buffer, and the size and three texels of every
//! texture it binds) into OUT_VALIDATION, one 32-bit word per texel, for a
//! test to check against the CPU's values.
//!
//! It is not a denoiser anyone should use: it exists so that vk-denoise's NRD
//! backend (`src/denoise/nrd.rs`) runs in CI exactly as it does against a
//! real libNRD, linked through `NRD_LIB_DIR`.
//!
//! `NRD_STAND_IN_FAULT` (read at each call) makes it fail on purpose, for the
//! error-path tests: `version` (GetLibraryDesc reports 4.16), `create`
//! (CreateInstance fails), `pool-format` (a permanent pool entry in
//! R9G9B9E5, which no device writes as a storage image), `set-common`
//! (SetCommonSettings fails) and `dispatches` (GetComputeDispatches fails).
#![allow(non_snake_case)]

use nrd_sys as nrd;
use std::ffi::{c_char, c_void};

/// The constant buffer's word layout (shared with the test that reads the
/// report back, so it lives in nrd-sys).
use nrd::stand_in::words;

const SPIRV_CLEAR: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/clear.spv"));
const SPIRV_TEMPORAL: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/temporal.spv"));
const SPIRV_TEMPORAL_MV_STORAGE: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/temporal_mv_storage.spv"));
const SPIRV_BLUR: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/blur.spv"));
const SPIRV_REPORT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/report.spv"));

const SUPPORTED: [nrd::Denoiser; 2] = [
    nrd::Denoiser::REBLUR_DIFFUSE_SPECULAR,
    nrd::Denoiser::RELAX_DIFFUSE_SPECULAR,
];

/// NRD 4.17's SPIR-V binding offsets (s, t, b, u).
const OFFSETS: nrd::SpirvBindingOffsets = nrd::SpirvBindingOffsets {
    sampler_offset: 0,
    texture_offset: 20,
    constant_buffer_offset: 2,
    storage_texture_and_buffer_offset: 3,
};

/// Static data handed out by pointer (raw pointers are not `Sync` by themselves).
struct Shared<T>(T);
// SAFETY: the wrapped values are immutable and point only at 'static data.
unsafe impl<T> Sync for Shared<T> {}

const fn library(minor: u8) -> nrd::LibraryDesc {
    nrd::LibraryDesc {
        spirv_binding_offsets: OFFSETS,
        supported_denoisers: SUPPORTED.as_ptr(),
        supported_denoisers_num: SUPPORTED.len() as u32,
        version_major: 4,
        version_minor: minor,
        version_build: 0,
        normal_encoding: nrd::NormalEncoding::R10_G10_B10_A2_UNORM,
        roughness_encoding: nrd::RoughnessEncoding::LINEAR,
    }
}

static LIBRARY: Shared<nrd::LibraryDesc> = Shared(library(17));
static LIBRARY_OLD: Shared<nrd::LibraryDesc> = Shared(library(16));
static SAMPLERS: [nrd::Sampler; 2] = [nrd::Sampler::NEAREST_CLAMP, nrd::Sampler::LINEAR_CLAMP];

fn fault(what: &str) -> bool {
    std::env::var_os("NRD_STAND_IN_FAULT").is_some_and(|f| f == what)
}

/// Permanent pool: diffuse history A, B; specular history A, B; history length.
const DIFF_HISTORY: u16 = 0;
const SPEC_HISTORY: u16 = 2;
const HISTORY_LENGTH: u16 = 4;
/// Transient pool: half-resolution luminance.
const HALF_LUMINANCE: u16 = 0;

const PIPELINE_CLEAR: u16 = 0;
const PIPELINE_TEMPORAL: u16 = 1;
const PIPELINE_BLUR: u16 = 2;
const PIPELINE_REPORT: u16 = 3;

/// Texture and storage-texture counts of each pipeline, in pipeline order.
fn range_counts(mv_storage: bool) -> [[u32; 2]; 4] {
    [
        [0, 5],
        if mv_storage { [6, 5] } else { [7, 4] },
        [5, 2],
        [13, 1],
    ]
}

/// One instance: what GetInstanceDesc describes and what each frame needs.
struct StandIn {
    identifier: nrd::Identifier,
    denoiser: nrd::Denoiser,
    desc: nrd::InstanceDesc,
    // Owned by the instance, pointed at by `desc` and the dispatches.
    _pipelines: Box<[nrd::PipelineDesc]>,
    _ranges: Box<[[nrd::ResourceRangeDesc; 2]]>,
    _permanent: Box<[nrd::TextureDesc]>,
    _transient: Box<[nrd::TextureDesc]>,
    settings: Option<nrd::CommonSettings>,
    constants: Box<[u32; words::COUNT]>,
    resources: Vec<Box<[nrd::ResourceDesc]>>,
    dispatches: Vec<nrd::DispatchDesc>,
    calls: u32,
    restart: bool,
}

fn pipeline(
    name: &str,
    spirv: &'static [u8],
    ranges: &[nrd::ResourceRangeDesc; 2],
) -> nrd::PipelineDesc {
    let mut shader_identifier = [0 as c_char; 256];
    for (d, s) in shader_identifier.iter_mut().zip(name.bytes()) {
        *d = s as c_char;
    }
    let none = nrd::ComputeShaderDesc {
        bytecode: std::ptr::null(),
        size: 0,
    };
    nrd::PipelineDesc {
        compute_shader_dxbc: none,
        compute_shader_dxil: none,
        compute_shader_spirv: nrd::ComputeShaderDesc {
            bytecode: spirv.as_ptr() as *const c_void,
            size: spirv.len() as u64,
        },
        resource_ranges: ranges.as_ptr(),
        resource_ranges_num: 2,
        has_constant_data: true,
        shader_identifier,
    }
}

impl StandIn {
    fn new(identifier: nrd::Identifier, denoiser: nrd::Denoiser) -> Box<Self> {
        let mv_storage = denoiser == nrd::Denoiser::REBLUR_DIFFUSE_SPECULAR;
        let ranges: Box<[[nrd::ResourceRangeDesc; 2]]> = range_counts(mv_storage)
            .iter()
            .map(|[t, s]| {
                [
                    nrd::ResourceRangeDesc {
                        descriptor_type: nrd::DescriptorType::TEXTURE,
                        descriptors_num: *t,
                    },
                    nrd::ResourceRangeDesc {
                        descriptor_type: nrd::DescriptorType::STORAGE_TEXTURE,
                        descriptors_num: *s,
                    },
                ]
            })
            .collect();
        let temporal = if mv_storage {
            SPIRV_TEMPORAL_MV_STORAGE
        } else {
            SPIRV_TEMPORAL
        };
        let pipelines: Box<[nrd::PipelineDesc]> = Box::new([
            pipeline("StandIn::Clear", SPIRV_CLEAR, &ranges[0]),
            pipeline("StandIn::Temporal", temporal, &ranges[1]),
            pipeline("StandIn::Blur", SPIRV_BLUR, &ranges[2]),
            pipeline("StandIn::Report", SPIRV_REPORT, &ranges[3]),
        ]);
        let full = |format| nrd::TextureDesc {
            format,
            downsample_factor: 1,
        };
        let length_format = if fault("pool-format") {
            nrd::Format::R9_G9_B9_E5_UFLOAT
        } else {
            nrd::Format::R8_UNORM
        };
        let permanent: Box<[nrd::TextureDesc]> = Box::new([
            full(nrd::Format::RGBA16_SFLOAT),
            full(nrd::Format::RGBA16_SFLOAT),
            full(nrd::Format::RGBA16_SFLOAT),
            full(nrd::Format::RGBA16_SFLOAT),
            full(length_format),
        ]);
        let transient: Box<[nrd::TextureDesc]> = Box::new([nrd::TextureDesc {
            format: nrd::Format::R16_SFLOAT,
            downsample_factor: 2,
        }]);
        let per_set = range_counts(mv_storage);
        let desc = nrd::InstanceDesc {
            constant_buffer_and_samplers_space_index: 1,
            resources_space_index: 0,
            constant_buffer_register_index: 0,
            samplers_base_register_index: 0,
            resources_base_register_index: 0,
            constant_buffer_max_data_size: (words::COUNT * 4) as u32,
            samplers: SAMPLERS.as_ptr(),
            samplers_num: SAMPLERS.len() as u32,
            shader_entry_point: c"main".as_ptr(),
            pipelines: pipelines.as_ptr(),
            pipelines_num: pipelines.len() as u32,
            permanent_pool: permanent.as_ptr(),
            permanent_pool_size: permanent.len() as u32,
            transient_pool: transient.as_ptr(),
            transient_pool_size: transient.len() as u32,
            descriptor_pool_desc: nrd::DescriptorPoolDesc {
                per_set_textures_max_num: per_set.iter().map(|r| r[0]).max().unwrap_or(0),
                per_set_storage_textures_max_num: per_set.iter().map(|r| r[1]).max().unwrap_or(0),
                total_textures_num: per_set.iter().map(|r| r[0]).sum(),
                total_storage_textures_num: per_set.iter().map(|r| r[1]).sum(),
                sets_max_num: 4,
            },
        };
        Box::new(Self {
            identifier,
            denoiser,
            desc,
            _pipelines: pipelines,
            _ranges: ranges,
            _permanent: permanent,
            _transient: transient,
            settings: None,
            constants: Box::new([0; words::COUNT]),
            resources: Vec::new(),
            dispatches: Vec::new(),
            calls: 0,
            restart: true,
        })
    }

    /// NRD's documented INVALID_ARGUMENT cases.
    fn valid(s: &nrd::CommonSettings) -> bool {
        let sizes = [
            s.resource_size,
            s.resource_size_prev,
            s.rect_size,
            s.rect_size_prev,
        ];
        let jitter_ok = s
            .camera_jitter
            .iter()
            .chain(&s.camera_jitter_prev)
            .all(|j| (-0.5..=0.5).contains(j));
        sizes.iter().all(|[w, h]| *w > 0 && *h > 0)
            && jitter_ok
            && (s.is_motion_vector_in_world_space
                || (s.motion_vector_scale[0] != 0.0 && s.motion_vector_scale[1] != 0.0))
            && s.denoising_range > 0.0
            && s.disocclusion_threshold > 0.0
            && s.disocclusion_threshold_alternate > 0.0
    }

    fn fill_constants(&mut self, s: &nrd::CommonSettings, parity: u32) {
        use words::*;
        let c = &mut self.constants;
        c.fill(0);
        let floats = |c: &mut [u32; COUNT], at: usize, v: &[f32]| {
            for (i, x) in v.iter().enumerate() {
                c[at + i] = x.to_bits();
            }
        };
        let pair = |c: &mut [u32; COUNT], at: usize, v: [u16; 2]| {
            c[at] = v[0] as u32;
            c[at + 1] = v[1] as u32;
        };
        floats(c, VIEW_TO_CLIP, &s.view_to_clip_matrix);
        floats(c, VIEW_TO_CLIP_PREV, &s.view_to_clip_matrix_prev);
        floats(c, WORLD_TO_VIEW, &s.world_to_view_matrix);
        floats(c, WORLD_TO_VIEW_PREV, &s.world_to_view_matrix_prev);
        floats(c, WORLD_PREV_TO_WORLD, &s.world_prev_to_world_matrix);
        floats(c, MOTION_VECTOR_SCALE, &s.motion_vector_scale);
        floats(c, CAMERA_JITTER, &s.camera_jitter);
        floats(c, CAMERA_JITTER_PREV, &s.camera_jitter_prev);
        pair(c, RESOURCE_SIZE, s.resource_size);
        pair(c, RESOURCE_SIZE_PREV, s.resource_size_prev);
        pair(c, RECT_SIZE, s.rect_size);
        pair(c, RECT_SIZE_PREV, s.rect_size_prev);
        floats(c, VIEW_Z_SCALE, &[s.view_z_scale]);
        floats(c, TIME_DELTA, &[s.time_delta_between_frames]);
        floats(c, DENOISING_RANGE, &[s.denoising_range]);
        floats(c, DISOCCLUSION_THRESHOLD, &[s.disocclusion_threshold]);
        c[FRAME_INDEX] = s.frame_index;
        c[ACCUMULATION_MODE] = s.accumulation_mode.0 as u32;
        c[MOTION_VECTOR_IN_WORLD_SPACE] = s.is_motion_vector_in_world_space as u32;
        c[ENABLE_VALIDATION] = s.enable_validation as u32;
        c[HISTORY_PARITY] = parity;
        c[RESTART] = self.restart as u32;
        c[DENOISER] = self.denoiser.0;
        c[RECT_ORIGIN] = s.rect_origin[0];
        c[RECT_ORIGIN + 1] = s.rect_origin[1];
        c[DISPATCH_CALLS] = self.calls;
    }

    /// This frame's dispatches (NRD swaps its ping-pong entries on every call).
    fn dispatch(&mut self) {
        let Some(s) = self.settings else {
            return;
        };
        self.calls += 1;
        let parity = self.calls & 1;
        self.fill_constants(&s, parity);
        let (cur, prev) = (parity as u16, 1 - parity as u16);
        const S: nrd::DescriptorType = nrd::DescriptorType::STORAGE_TEXTURE;
        const T: nrd::DescriptorType = nrd::DescriptorType::TEXTURE;
        use nrd::ResourceType as R;
        let user = |descriptor_type, ty| nrd::ResourceDesc {
            descriptor_type,
            ty,
            index_in_pool: 0,
        };
        let pool = |descriptor_type, index_in_pool| nrd::ResourceDesc {
            descriptor_type,
            ty: R::PERMANENT_POOL,
            index_in_pool,
        };
        let transient = |descriptor_type, index_in_pool| nrd::ResourceDesc {
            descriptor_type,
            ty: R::TRANSIENT_POOL,
            index_in_pool,
        };
        let mv_storage = self.denoiser == nrd::Denoiser::REBLUR_DIFFUSE_SPECULAR;
        let mut list: Vec<(
            &'static std::ffi::CStr,
            u16,
            Vec<nrd::ResourceDesc>,
            [u16; 2],
        )> = Vec::new();
        let [w, h] = s.resource_size;
        let grid = [w.div_ceil(16), h.div_ceil(16)];
        if self.restart {
            list.push((
                c"StandIn::Clear",
                PIPELINE_CLEAR,
                (0..5).map(|i| pool(S, i)).collect(),
                grid,
            ));
        }
        let mut temporal = Vec::new();
        if !mv_storage {
            temporal.push(user(T, R::IN_MV));
        }
        temporal.extend([
            user(T, R::IN_NORMAL_ROUGHNESS),
            user(T, R::IN_VIEWZ),
            user(T, R::IN_DIFF_RADIANCE_HITDIST),
            user(T, R::IN_SPEC_RADIANCE_HITDIST),
            pool(T, DIFF_HISTORY + prev),
            pool(T, SPEC_HISTORY + prev),
            pool(S, DIFF_HISTORY + cur),
            pool(S, SPEC_HISTORY + cur),
            pool(S, HISTORY_LENGTH),
            transient(S, HALF_LUMINANCE),
        ]);
        if mv_storage {
            temporal.push(user(S, R::IN_MV));
        }
        list.push((c"StandIn::Temporal", PIPELINE_TEMPORAL, temporal, grid));
        list.push((
            c"StandIn::Blur",
            PIPELINE_BLUR,
            vec![
                pool(T, DIFF_HISTORY + cur),
                pool(T, SPEC_HISTORY + cur),
                user(T, R::IN_VIEWZ),
                pool(T, HISTORY_LENGTH),
                transient(T, HALF_LUMINANCE),
                user(S, R::OUT_DIFF_RADIANCE_HITDIST),
                user(S, R::OUT_SPEC_RADIANCE_HITDIST),
            ],
            grid,
        ));
        if s.enable_validation {
            let mut probed = vec![
                user(T, R::IN_MV),
                user(T, R::IN_NORMAL_ROUGHNESS),
                user(T, R::IN_VIEWZ),
                user(T, R::IN_DIFF_RADIANCE_HITDIST),
                user(T, R::IN_SPEC_RADIANCE_HITDIST),
            ];
            probed.extend((0..5).map(|i| pool(T, i)));
            probed.extend([
                transient(T, HALF_LUMINANCE),
                user(T, R::OUT_DIFF_RADIANCE_HITDIST),
                user(T, R::OUT_SPEC_RADIANCE_HITDIST),
                user(S, R::OUT_VALIDATION),
            ]);
            list.push((c"StandIn::Report", PIPELINE_REPORT, probed, [1, 1]));
        }
        self.resources = list
            .iter()
            .map(|(_, _, r, _)| r.clone().into_boxed_slice())
            .collect();
        let constants = self.constants.as_ptr() as *const u8;
        self.dispatches = list
            .iter()
            .zip(&self.resources)
            .enumerate()
            .map(
                |(i, ((name, pipeline, _, grid), resources))| nrd::DispatchDesc {
                    name: name.as_ptr(),
                    identifier: self.identifier,
                    resources: resources.as_ptr(),
                    resources_num: resources.len() as u32,
                    constant_buffer_data: constants,
                    constant_buffer_data_size: (words::COUNT * 4) as u32,
                    constant_buffer_data_matches_previous_dispatch: i > 0,
                    pipeline_index: *pipeline,
                    grid_width: grid[0],
                    grid_height: grid[1],
                },
            )
            .collect();
        self.restart = false;
    }
}

/// # Safety
/// Called through the C ABI: no pointer it returns is written to.
#[no_mangle]
pub extern "C" fn GetLibraryDesc() -> *const nrd::LibraryDesc {
    if fault("version") {
        &LIBRARY_OLD.0
    } else {
        &LIBRARY.0
    }
}

/// # Safety
/// `desc` and `instance` must be valid pointers (NRD's contract).
#[no_mangle]
pub unsafe extern "C" fn CreateInstance(
    desc: *const nrd::InstanceCreationDesc,
    instance: *mut *mut nrd::Instance,
) -> nrd::NrdResult {
    if desc.is_null() || instance.is_null() {
        return nrd::NrdResult::INVALID_ARGUMENT;
    }
    if fault("create") {
        return nrd::NrdResult::FAILURE;
    }
    // SAFETY: the caller's description, valid for the call.
    let desc = unsafe { &*desc };
    if desc.denoisers_num != 1 || desc.denoisers.is_null() {
        // One denoiser per instance is all the stand-in describes.
        return nrd::NrdResult::UNSUPPORTED;
    }
    // SAFETY: one element, checked above.
    let d = unsafe { *desc.denoisers };
    if !SUPPORTED.contains(&d.denoiser) {
        return nrd::NrdResult::UNSUPPORTED;
    }
    let stand_in = StandIn::new(d.identifier, d.denoiser);
    // SAFETY: `instance` is a valid out pointer.
    unsafe { *instance = Box::into_raw(stand_in) as *mut nrd::Instance };
    nrd::NrdResult::SUCCESS
}

/// # Safety
/// `instance` must come from CreateInstance and not be used afterwards.
#[no_mangle]
pub unsafe extern "C" fn DestroyInstance(instance: *mut nrd::Instance) {
    if !instance.is_null() {
        // SAFETY: created by Box::into_raw in CreateInstance, destroyed once.
        drop(unsafe { Box::from_raw(instance as *mut StandIn) });
    }
}

/// # Safety
/// `instance` must be a live instance.
#[no_mangle]
pub unsafe extern "C" fn GetInstanceDesc(
    instance: *const nrd::Instance,
) -> *const nrd::InstanceDesc {
    if instance.is_null() {
        return std::ptr::null();
    }
    // SAFETY: a live instance (the caller's contract).
    unsafe { &(*(instance as *const StandIn)).desc }
}

/// # Safety
/// `instance` must be a live instance and `settings` valid for the call.
#[no_mangle]
pub unsafe extern "C" fn SetCommonSettings(
    instance: *mut nrd::Instance,
    settings: *const nrd::CommonSettings,
) -> nrd::NrdResult {
    if instance.is_null() || settings.is_null() {
        return nrd::NrdResult::INVALID_ARGUMENT;
    }
    if fault("set-common") {
        return nrd::NrdResult::FAILURE;
    }
    // SAFETY: the caller's contract.
    let (s, settings) = unsafe { (&mut *(instance as *mut StandIn), *settings) };
    if !StandIn::valid(&settings) {
        return nrd::NrdResult::INVALID_ARGUMENT;
    }
    // The first settings restart the history whatever they say, as NRD's do.
    s.restart |=
        s.settings.is_none() || settings.accumulation_mode != nrd::AccumulationMode::CONTINUE;
    s.settings = Some(settings);
    nrd::NrdResult::SUCCESS
}

/// # Safety
/// `instance` must be a live instance.
#[no_mangle]
pub unsafe extern "C" fn SetDenoiserSettings(
    instance: *mut nrd::Instance,
    identifier: nrd::Identifier,
    settings: *const c_void,
) -> nrd::NrdResult {
    if instance.is_null() || settings.is_null() {
        return nrd::NrdResult::INVALID_ARGUMENT;
    }
    // SAFETY: the caller's contract.
    let s = unsafe { &*(instance as *const StandIn) };
    if identifier != s.identifier {
        return nrd::NrdResult::INVALID_ARGUMENT;
    }
    // The stand-in's denoiser has no settings of its own.
    nrd::NrdResult::SUCCESS
}

/// # Safety
/// `instance` must be a live instance, the identifiers `identifiers_num`
/// valid elements, and the two out pointers valid.
#[no_mangle]
pub unsafe extern "C" fn GetComputeDispatches(
    instance: *mut nrd::Instance,
    identifiers: *const nrd::Identifier,
    identifiers_num: u32,
    dispatch_descs: *mut *const nrd::DispatchDesc,
    dispatch_descs_num: *mut u32,
) -> nrd::NrdResult {
    if instance.is_null() || dispatch_descs.is_null() || dispatch_descs_num.is_null() {
        return nrd::NrdResult::INVALID_ARGUMENT;
    }
    if fault("dispatches") {
        return nrd::NrdResult::FAILURE;
    }
    // SAFETY: the caller's contract.
    let s = unsafe { &mut *(instance as *mut StandIn) };
    let ids = if identifiers.is_null() || identifiers_num == 0 {
        &[][..]
    } else {
        // SAFETY: the caller's array with its count.
        unsafe { std::slice::from_raw_parts(identifiers, identifiers_num as usize) }
    };
    if s.settings.is_none() || ids.iter().any(|&i| i != s.identifier) {
        return nrd::NrdResult::INVALID_ARGUMENT;
    }
    if ids.is_empty() {
        s.dispatches.clear();
    } else {
        s.dispatch();
    }
    // SAFETY: valid out pointers (checked non-null).
    unsafe {
        *dispatch_descs = s.dispatches.as_ptr();
        *dispatch_descs_num = s.dispatches.len() as u32;
    }
    nrd::NrdResult::SUCCESS
}
