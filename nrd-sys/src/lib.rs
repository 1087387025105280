//! Hand-written FFI declarations for NVIDIA's NRD 4.17 C API (written from the
//! documented ABI: entry points, enums, structs in ABI field order; NRD's
//! headers are not used). The functions exist only when the build script
//! linked a user-supplied NRD (`cfg(nrd_linked)`); the types always exist, so
//! code that fills NRD's descriptions compiles everywhere and its layout is
//! tested without the library.
//!
//! Enums are `#[repr(transparent)]` newtypes with associated constants, so a
//! value the library returns that this crate does not know is not undefined
//! behaviour.
#![allow(non_upper_case_globals)]

use std::ffi::{c_char, c_void};

/// Whether this build links a user-supplied NRD library.
pub const AVAILABLE: bool = cfg!(nrd_linked);

/// The NRD version these declarations describe.
pub const VERSION_MAJOR: u8 = 4;
pub const VERSION_MINOR: u8 = 17;

pub type Identifier = u32;

macro_rules! newtype_enum {
    ($(#[$m:meta])* $name:ident : $repr:ty { $($variant:ident = $value:expr),* $(,)? }) => {
        $(#[$m])*
        #[repr(transparent)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
        pub struct $name(pub $repr);
        impl $name {
            $(pub const $variant: $name = $name($value);)*
        }
    };
}

newtype_enum!(
    /// `nrd::Result`
    NrdResult: u32 { SUCCESS = 0, FAILURE = 1, INVALID_ARGUMENT = 2, UNSUPPORTED = 3, NON_UNIQUE_IDENTIFIER = 4 }
);

newtype_enum!(
    /// `nrd::Denoiser` (v4.17 values).
    Denoiser: u32 {
        REBLUR_DIFFUSE = 0, REBLUR_DIFFUSE_OCCLUSION = 1, REBLUR_DIFFUSE_SH = 2, REBLUR_SPECULAR = 3,
        REBLUR_SPECULAR_OCCLUSION = 4, REBLUR_SPECULAR_SH = 5, REBLUR_DIFFUSE_SPECULAR = 6,
        REBLUR_DIFFUSE_SPECULAR_OCCLUSION = 7, REBLUR_DIFFUSE_SPECULAR_SH = 8, REBLUR_DIFFUSE_DIRECTIONAL_OCCLUSION = 9,
        RELAX_DIFFUSE = 10, RELAX_DIFFUSE_SH = 11, RELAX_SPECULAR = 12, RELAX_SPECULAR_SH = 13,
        RELAX_DIFFUSE_SPECULAR = 14, RELAX_DIFFUSE_SPECULAR_SH = 15, SIGMA_SHADOW = 16,
        SIGMA_SHADOW_TRANSLUCENCY = 17, REFERENCE = 18, MAX_NUM = 19,
    }
);

newtype_enum!(
    /// `nrd::ResourceType` (v4.17 values).
    ResourceType: u32 {
        IN_MV = 0, IN_NORMAL_ROUGHNESS = 1, IN_VIEWZ = 2, IN_DIFF_CONFIDENCE = 3, IN_SPEC_CONFIDENCE = 4,
        IN_DISOCCLUSION_THRESHOLD_MIX = 5, IN_DIFF_RADIANCE_HITDIST = 6, IN_SPEC_RADIANCE_HITDIST = 7,
        IN_DIFF_HITDIST = 8, IN_SPEC_HITDIST = 9, IN_DIFF_DIRECTION_HITDIST = 10, IN_DIFF_SH0 = 11,
        IN_DIFF_SH1 = 12, IN_SPEC_SH0 = 13, IN_SPEC_SH1 = 14, IN_PENUMBRA = 15, IN_TRANSLUCENCY = 16,
        IN_SIGNAL = 17, OUT_DIFF_RADIANCE_HITDIST = 18, OUT_SPEC_RADIANCE_HITDIST = 19, OUT_DIFF_SH0 = 20,
        OUT_DIFF_SH1 = 21, OUT_SPEC_SH0 = 22, OUT_SPEC_SH1 = 23, OUT_DIFF_HITDIST = 24, OUT_SPEC_HITDIST = 25,
        OUT_DIFF_DIRECTION_HITDIST = 26, OUT_SHADOW_TRANSLUCENCY = 27, OUT_SIGNAL = 28, OUT_VALIDATION = 29,
        TRANSIENT_POOL = 30, PERMANENT_POOL = 31, MAX_NUM = 32,
    }
);

newtype_enum!(
    /// `nrd::Format` (0..=43).
    Format: u32 {
        R8_UNORM = 0, R8_SNORM = 1, R8_UINT = 2, R8_SINT = 3, RG8_UNORM = 4, RG8_SNORM = 5, RG8_UINT = 6,
        RG8_SINT = 7, RGBA8_UNORM = 8, RGBA8_SNORM = 9, RGBA8_UINT = 10, RGBA8_SINT = 11, RGBA8_SRGB = 12,
        R16_UNORM = 13, R16_SNORM = 14, R16_UINT = 15, R16_SINT = 16, R16_SFLOAT = 17, RG16_UNORM = 18,
        RG16_SNORM = 19, RG16_UINT = 20, RG16_SINT = 21, RG16_SFLOAT = 22, RGBA16_UNORM = 23,
        RGBA16_SNORM = 24, RGBA16_UINT = 25, RGBA16_SINT = 26, RGBA16_SFLOAT = 27, R32_UINT = 28,
        R32_SINT = 29, R32_SFLOAT = 30, RG32_UINT = 31, RG32_SINT = 32, RG32_SFLOAT = 33, RGB32_UINT = 34,
        RGB32_SINT = 35, RGB32_SFLOAT = 36, RGBA32_UINT = 37, RGBA32_SINT = 38, RGBA32_SFLOAT = 39,
        R10_G10_B10_A2_UNORM = 40, R10_G10_B10_A2_UINT = 41, R11_G11_B10_UFLOAT = 42, R9_G9_B9_E5_UFLOAT = 43,
    }
);

newtype_enum!(
    /// `nrd::DescriptorType`
    DescriptorType: u32 { TEXTURE = 0, STORAGE_TEXTURE = 1 }
);

newtype_enum!(
    /// `nrd::Sampler`: NRD always asks for both, in this order, clamp-to-edge.
    Sampler: u32 { NEAREST_CLAMP = 0, LINEAR_CLAMP = 1 }
);

newtype_enum!(NormalEncoding: u8 { RGBA8_UNORM = 0, RGBA8_SNORM = 1, R10_G10_B10_A2_UNORM = 2, RGBA16_UNORM = 3, RGBA16_SNORM = 4 });
newtype_enum!(RoughnessEncoding: u8 { SQ_LINEAR = 0, LINEAR = 1, SQRT_LINEAR = 2 });
newtype_enum!(CheckerboardMode: u8 { OFF = 0, BLACK = 1, WHITE = 2 });
newtype_enum!(AccumulationMode: u8 { CONTINUE = 0, RESTART = 1, CLEAR_AND_RESTART = 2 });
newtype_enum!(HitDistanceReconstructionMode: u8 { OFF = 0, AREA_3X3 = 1, AREA_5X5 = 2 });

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct AllocationCallbacks {
    pub allocate: Option<
        unsafe extern "C" fn(user: *mut c_void, size: usize, alignment: usize) -> *mut c_void,
    >,
    pub reallocate: Option<
        unsafe extern "C" fn(
            user: *mut c_void,
            memory: *mut c_void,
            size: usize,
            alignment: usize,
        ) -> *mut c_void,
    >,
    pub free: Option<unsafe extern "C" fn(user: *mut c_void, memory: *mut c_void)>,
    pub user_arg: *mut c_void,
}

impl Default for AllocationCallbacks {
    /// All null: NRD uses its internal allocator.
    fn default() -> Self {
        Self {
            allocate: None,
            reallocate: None,
            free: None,
            user_arg: std::ptr::null_mut(),
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SpirvBindingOffsets {
    pub sampler_offset: u32,
    pub texture_offset: u32,
    pub constant_buffer_offset: u32,
    pub storage_texture_and_buffer_offset: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct LibraryDesc {
    pub spirv_binding_offsets: SpirvBindingOffsets,
    pub supported_denoisers: *const Denoiser,
    pub supported_denoisers_num: u32,
    pub version_major: u8,
    pub version_minor: u8,
    pub version_build: u8,
    pub normal_encoding: NormalEncoding,
    pub roughness_encoding: RoughnessEncoding,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DenoiserDesc {
    pub identifier: Identifier,
    pub denoiser: Denoiser,
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct InstanceCreationDesc {
    pub allocation_callbacks: AllocationCallbacks,
    pub denoisers: *const DenoiserDesc,
    pub denoisers_num: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TextureDesc {
    pub format: Format,
    pub downsample_factor: u16,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ResourceDesc {
    pub descriptor_type: DescriptorType,
    pub ty: ResourceType,
    pub index_in_pool: u16,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ResourceRangeDesc {
    pub descriptor_type: DescriptorType,
    pub descriptors_num: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct ComputeShaderDesc {
    pub bytecode: *const c_void,
    pub size: u64,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct PipelineDesc {
    pub compute_shader_dxbc: ComputeShaderDesc,
    pub compute_shader_dxil: ComputeShaderDesc,
    pub compute_shader_spirv: ComputeShaderDesc,
    pub resource_ranges: *const ResourceRangeDesc,
    pub resource_ranges_num: u32,
    pub has_constant_data: bool,
    pub shader_identifier: [c_char; 256],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DescriptorPoolDesc {
    pub per_set_textures_max_num: u32,
    pub per_set_storage_textures_max_num: u32,
    pub total_textures_num: u32,
    pub total_storage_textures_num: u32,
    pub sets_max_num: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct InstanceDesc {
    pub constant_buffer_and_samplers_space_index: u32,
    pub resources_space_index: u32,
    pub constant_buffer_register_index: u32,
    pub samplers_base_register_index: u32,
    pub resources_base_register_index: u32,
    pub constant_buffer_max_data_size: u32,
    pub samplers: *const Sampler,
    pub samplers_num: u32,
    pub shader_entry_point: *const c_char,
    pub pipelines: *const PipelineDesc,
    pub pipelines_num: u32,
    pub permanent_pool: *const TextureDesc,
    pub permanent_pool_size: u32,
    pub transient_pool: *const TextureDesc,
    pub transient_pool_size: u32,
    pub descriptor_pool_desc: DescriptorPoolDesc,
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct DispatchDesc {
    pub name: *const c_char,
    pub identifier: Identifier,
    pub resources: *const ResourceDesc,
    pub resources_num: u32,
    pub constant_buffer_data: *const u8,
    pub constant_buffer_data_size: u32,
    pub constant_buffer_data_matches_previous_dispatch: bool,
    pub pipeline_index: u16,
    pub grid_width: u16,
    pub grid_height: u16,
}

/// `nrd::CommonSettings` (v4.17 field order). Matrices are column-major with
/// column vectors and must not contain the jitter.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct CommonSettings {
    pub view_to_clip_matrix: [f32; 16],
    pub view_to_clip_matrix_prev: [f32; 16],
    pub world_to_view_matrix: [f32; 16],
    pub world_to_view_matrix_prev: [f32; 16],
    pub world_prev_to_world_matrix: [f32; 16],
    pub motion_vector_scale: [f32; 3],
    pub camera_jitter: [f32; 2],
    pub camera_jitter_prev: [f32; 2],
    pub resource_size: [u16; 2],
    pub resource_size_prev: [u16; 2],
    pub rect_size: [u16; 2],
    pub rect_size_prev: [u16; 2],
    pub view_z_scale: f32,
    pub time_delta_between_frames: f32,
    pub denoising_range: f32,
    pub disocclusion_threshold: f32,
    pub disocclusion_threshold_alternate: f32,
    pub camera_attached_reflection_material_id: f32,
    pub strand_material_id: f32,
    pub history_fix_alternate_pixel_stride_material_id: f32,
    pub strand_thickness: f32,
    pub split_screen: f32,
    pub printf_at: [u16; 2],
    pub debug: f32,
    pub rect_origin: [u32; 2],
    pub frame_index: u32,
    pub accumulation_mode: AccumulationMode,
    pub is_motion_vector_in_world_space: bool,
    pub is_history_confidence_available: bool,
    pub is_disocclusion_threshold_mix_available: bool,
    pub enable_validation: bool,
}

const IDENTITY: [f32; 16] = [
    1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
];

impl Default for CommonSettings {
    /// NRD's documented defaults.
    fn default() -> Self {
        Self {
            view_to_clip_matrix: [0.0; 16],
            view_to_clip_matrix_prev: [0.0; 16],
            world_to_view_matrix: [0.0; 16],
            world_to_view_matrix_prev: [0.0; 16],
            world_prev_to_world_matrix: IDENTITY,
            motion_vector_scale: [1.0, 1.0, 0.0],
            camera_jitter: [0.0; 2],
            camera_jitter_prev: [0.0; 2],
            resource_size: [0; 2],
            resource_size_prev: [0; 2],
            rect_size: [0; 2],
            rect_size_prev: [0; 2],
            view_z_scale: 1.0,
            time_delta_between_frames: 0.0,
            denoising_range: 500_000.0,
            disocclusion_threshold: 0.01,
            disocclusion_threshold_alternate: 0.05,
            camera_attached_reflection_material_id: 999.0,
            strand_material_id: 999.0,
            history_fix_alternate_pixel_stride_material_id: 999.0,
            strand_thickness: 80e-6,
            split_screen: 0.0,
            printf_at: [9999, 9999],
            debug: 0.0,
            rect_origin: [0; 2],
            frame_index: 0,
            accumulation_mode: AccumulationMode::CONTINUE,
            is_motion_vector_in_world_space: false,
            is_history_confidence_available: false,
            is_disocclusion_threshold_mix_available: false,
            enable_validation: false,
        }
    }
}

/// Opaque `nrd::Instance`.
#[repr(C)]
pub struct Instance {
    _private: [u8; 0],
}

#[cfg(nrd_linked)]
// NRD's entry points have C linkage inside `namespace nrd` (unmangled names);
// C++ references are pointers in the ABI. The build script links libNRD.
extern "C" {
    pub fn CreateInstance(
        desc: *const InstanceCreationDesc,
        instance: *mut *mut Instance,
    ) -> NrdResult;
    pub fn DestroyInstance(instance: *mut Instance);
    pub fn GetLibraryDesc() -> *const LibraryDesc;
    pub fn GetInstanceDesc(instance: *const Instance) -> *const InstanceDesc;
    pub fn SetCommonSettings(instance: *mut Instance, settings: *const CommonSettings)
        -> NrdResult;
    pub fn SetDenoiserSettings(
        instance: *mut Instance,
        identifier: Identifier,
        settings: *const c_void,
    ) -> NrdResult;
    pub fn GetComputeDispatches(
        instance: *mut Instance,
        identifiers: *const Identifier,
        identifiers_num: u32,
        dispatch_descs: *mut *const DispatchDesc,
        dispatch_descs_num: *mut u32,
    ) -> NrdResult;
}

/// The report of the stand-in libNRD (`nrd-sys/stand-in`, vk-denoise's own
/// test double; nothing of NRD's): the layout its report pass writes into
/// OUT_VALIDATION, one 32-bit word per texel, shared here by the stand-in and
/// the test that reads it (`tests/nrd_stand_in.rs`). Its shaders
/// (`report.comp`, `common.glsl`) spell the same numbers.
#[doc(hidden)]
pub mod stand_in {
    /// Word indices of the constant buffer (the first [`words::COUNT`] words
    /// of the report): the CommonSettings fields, f32 and u32 as their bits.
    pub mod words {
        pub const VIEW_TO_CLIP: usize = 0;
        pub const VIEW_TO_CLIP_PREV: usize = 16;
        pub const WORLD_TO_VIEW: usize = 32;
        pub const WORLD_TO_VIEW_PREV: usize = 48;
        pub const WORLD_PREV_TO_WORLD: usize = 64;
        pub const MOTION_VECTOR_SCALE: usize = 80;
        pub const CAMERA_JITTER: usize = 83;
        pub const CAMERA_JITTER_PREV: usize = 85;
        pub const RESOURCE_SIZE: usize = 87;
        pub const RESOURCE_SIZE_PREV: usize = 89;
        pub const RECT_SIZE: usize = 91;
        pub const RECT_SIZE_PREV: usize = 93;
        pub const VIEW_Z_SCALE: usize = 95;
        pub const TIME_DELTA: usize = 96;
        pub const DENOISING_RANGE: usize = 97;
        pub const DISOCCLUSION_THRESHOLD: usize = 98;
        pub const FRAME_INDEX: usize = 99;
        pub const ACCUMULATION_MODE: usize = 100;
        pub const MOTION_VECTOR_IN_WORLD_SPACE: usize = 101;
        pub const ENABLE_VALIDATION: usize = 102;
        /// Which ping-pong history entry this frame writes (0 or 1).
        pub const HISTORY_PARITY: usize = 103;
        /// 1 when the history restarts this frame (RESTART, CLEAR_AND_RESTART, the first frame).
        pub const RESTART: usize = 104;
        pub const DENOISER: usize = 105;
        pub const RECT_ORIGIN: usize = 106;
        /// GetComputeDispatches calls so far, this one included.
        pub const DISPATCH_CALLS: usize = 108;
        pub const COUNT: usize = 128;
    }

    /// The report's word at which the texture bindings' records start.
    pub const BINDING_BASE: usize = words::COUNT;
    /// Words per binding record: width, height, then three probe texels (RGBA).
    pub const BINDING_STRIDE: usize = 16;
}

#[cfg(test)]
mod layout_tests {
    //! Sizes, alignments and field offsets against the C layout of the
    //! documented structs on a 64-bit target (pointers 8 bytes).
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    #[test]
    fn enums_are_their_repr() {
        assert_eq!(size_of::<Denoiser>(), 4);
        assert_eq!(size_of::<ResourceType>(), 4);
        assert_eq!(size_of::<Format>(), 4);
        assert_eq!(size_of::<NormalEncoding>(), 1);
        assert_eq!(size_of::<AccumulationMode>(), 1);
        assert_eq!(Denoiser::REBLUR_DIFFUSE_SPECULAR.0, 6);
        assert_eq!(Denoiser::RELAX_DIFFUSE_SPECULAR.0, 14);
        assert_eq!(ResourceType::OUT_DIFF_RADIANCE_HITDIST.0, 18);
        assert_eq!(ResourceType::PERMANENT_POOL.0, 31);
        assert_eq!(Format::R9_G9_B9_E5_UFLOAT.0, 43);
    }

    #[cfg(target_pointer_width = "64")]
    #[test]
    fn struct_layouts_match_the_c_abi() {
        assert_eq!(
            (
                size_of::<AllocationCallbacks>(),
                align_of::<AllocationCallbacks>()
            ),
            (32, 8)
        );
        assert_eq!(offset_of!(AllocationCallbacks, user_arg), 24);
        assert_eq!(size_of::<SpirvBindingOffsets>(), 16);
        assert_eq!(offset_of!(LibraryDesc, supported_denoisers), 16);
        assert_eq!(offset_of!(LibraryDesc, supported_denoisers_num), 24);
        assert_eq!(offset_of!(LibraryDesc, version_major), 28);
        assert_eq!(offset_of!(LibraryDesc, roughness_encoding), 32);
        assert_eq!(size_of::<LibraryDesc>(), 40);
        assert_eq!(size_of::<DenoiserDesc>(), 8);
        assert_eq!(offset_of!(InstanceCreationDesc, denoisers), 32);
        assert_eq!(offset_of!(InstanceCreationDesc, denoisers_num), 40);
        assert_eq!(size_of::<InstanceCreationDesc>(), 48);
        assert_eq!(
            (
                size_of::<TextureDesc>(),
                offset_of!(TextureDesc, downsample_factor)
            ),
            (8, 4)
        );
        assert_eq!(
            (
                size_of::<ResourceDesc>(),
                offset_of!(ResourceDesc, index_in_pool)
            ),
            (12, 8)
        );
        assert_eq!(size_of::<ResourceRangeDesc>(), 8);
        assert_eq!(size_of::<ComputeShaderDesc>(), 16);
        assert_eq!(offset_of!(PipelineDesc, compute_shader_spirv), 32);
        assert_eq!(offset_of!(PipelineDesc, resource_ranges), 48);
        assert_eq!(offset_of!(PipelineDesc, resource_ranges_num), 56);
        assert_eq!(offset_of!(PipelineDesc, has_constant_data), 60);
        assert_eq!(offset_of!(PipelineDesc, shader_identifier), 61);
        assert_eq!(size_of::<PipelineDesc>(), 320);
        assert_eq!(size_of::<DescriptorPoolDesc>(), 20);
        assert_eq!(offset_of!(InstanceDesc, samplers), 24);
        assert_eq!(offset_of!(InstanceDesc, samplers_num), 32);
        assert_eq!(offset_of!(InstanceDesc, shader_entry_point), 40);
        assert_eq!(offset_of!(InstanceDesc, pipelines), 48);
        assert_eq!(offset_of!(InstanceDesc, pipelines_num), 56);
        assert_eq!(offset_of!(InstanceDesc, permanent_pool), 64);
        assert_eq!(offset_of!(InstanceDesc, transient_pool), 80);
        assert_eq!(offset_of!(InstanceDesc, descriptor_pool_desc), 92);
        assert_eq!(size_of::<InstanceDesc>(), 112);
        assert_eq!(offset_of!(DispatchDesc, identifier), 8);
        assert_eq!(offset_of!(DispatchDesc, resources), 16);
        assert_eq!(offset_of!(DispatchDesc, constant_buffer_data), 32);
        assert_eq!(
            offset_of!(DispatchDesc, constant_buffer_data_matches_previous_dispatch),
            44
        );
        assert_eq!(offset_of!(DispatchDesc, pipeline_index), 46);
        assert_eq!(offset_of!(DispatchDesc, grid_height), 50);
        assert_eq!(size_of::<DispatchDesc>(), 56);
        assert_eq!(offset_of!(CommonSettings, motion_vector_scale), 320);
        assert_eq!(offset_of!(CommonSettings, resource_size), 348);
        assert_eq!(offset_of!(CommonSettings, view_z_scale), 364);
        assert_eq!(offset_of!(CommonSettings, printf_at), 404);
        assert_eq!(offset_of!(CommonSettings, rect_origin), 412);
        assert_eq!(offset_of!(CommonSettings, frame_index), 420);
        assert_eq!(offset_of!(CommonSettings, accumulation_mode), 424);
        assert_eq!(offset_of!(CommonSettings, enable_validation), 428);
        assert_eq!(size_of::<CommonSettings>(), 432);
    }

    #[test]
    fn common_settings_defaults() {
        let c = CommonSettings::default();
        assert_eq!(c.motion_vector_scale, [1.0, 1.0, 0.0]);
        assert_eq!(c.denoising_range, 500_000.0);
        assert_eq!(c.world_prev_to_world_matrix, IDENTITY);
        assert_eq!(c.accumulation_mode, AccumulationMode::CONTINUE);
    }
}
