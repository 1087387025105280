//! The scene on the GPU: vertex/index buffers, per-instance geometry records,
//! materials, textures, lights, emissive triangles, the environment map with
//! its sampling table, and the acceleration structures.
use super::accel::{
    build_blas, build_tlas, spatially_coherent_boxes, spatially_coherent_triangles, Aabb,
    AccelStruct, TriangleGeometry,
};
use crate::gpu::{upload_image, Buffer, DescriptorWriter, GpuContext, GpuResult, Image, VkContext};
use crate::scene::{AliasTable, AlphaMode, LightKind, Scene, Vertex, WrapMode};
use ash::vk;
use glam::{Mat3, Vec3};
use std::collections::HashMap;
use std::sync::Arc;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct GeometryRecord {
    vertex_offset: u32,
    index_offset: u32,
    material: u32,
    light_offset: i32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct InstanceRecord {
    object_to_world: [f32; 16],
    normal_to_world: [f32; 16],
    prev_object_to_world: [f32; 16],
    geometry_base: u32,
    pad: [u32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct MaterialRecord {
    base_color: [f32; 4],
    emissive: [f32; 3],
    metallic: f32,
    roughness: f32,
    normal_scale: f32,
    alpha_cutoff: f32,
    alpha_mode: u32,
    flags: u32,
    specular: f32,
    /// Texture index per [`TextureSlot`], -1 = none.
    tex: [i32; TEXTURE_SLOTS],
    /// Texture coordinate set per slot.
    texcoord: [u32; TEXTURE_SLOTS],
    /// Row-major 2x3 UV transform per slot.
    xform: [f32; 6 * TEXTURE_SLOTS],
    /// KHR_materials_specular's specularColorFactor: the shader multiplies in
    /// the colour texture and ((η - 1) / (η + 1))², η the IOR relative to the
    /// medium the ray comes from, then clamps to 1.
    specular_color: [f32; 3],
    /// KHR_materials_clearcoat: weight (0 = none), roughness, normal scale.
    clearcoat: f32,
    clearcoat_roughness: f32,
    clearcoat_normal_scale: f32,
    /// KHR_materials_transmission factor, the IOR refraction uses
    /// (KHR_materials_ior) and KHR_materials_volume's absorption coefficient
    /// σ per world unit (flag MAT_VOLUME: the mesh bounds a medium).
    transmission: f32,
    ior: f32,
    sigma: [f32; 3],
    /// KHR_materials_sheen colour (black: none) and roughness.
    sheen_color: [f32; 3],
    sheen_roughness: f32,
    /// KHR_materials_iridescence: weight (0 = none), the film's IOR and its
    /// thickness range in nanometres.
    iridescence: f32,
    iridescence_ior: f32,
    iridescence_thickness_min: f32,
    iridescence_thickness_max: f32,
    /// KHR_materials_anisotropy strength (0 = isotropic) and rotation (rad).
    anisotropy: f32,
    anisotropy_rotation: f32,
}

/// The material textures the shaders read, in the order of the record's
/// slot arrays (`SLOT_*` in shaders/include/scene.glsl).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum TextureSlot {
    BaseColor,
    MetallicRoughness,
    Normal,
    Emissive,
    Specular,
    SpecularColor,
    Clearcoat,
    ClearcoatRoughness,
    ClearcoatNormal,
    Transmission,
    SheenColor,
    SheenRoughness,
    Iridescence,
    IridescenceThickness,
    Anisotropy,
}

const TEXTURE_SLOTS: usize = 15;

impl TextureSlot {
    const ALL: [TextureSlot; TEXTURE_SLOTS] = [
        TextureSlot::BaseColor,
        TextureSlot::MetallicRoughness,
        TextureSlot::Normal,
        TextureSlot::Emissive,
        TextureSlot::Specular,
        TextureSlot::SpecularColor,
        TextureSlot::Clearcoat,
        TextureSlot::ClearcoatRoughness,
        TextureSlot::ClearcoatNormal,
        TextureSlot::Transmission,
        TextureSlot::SheenColor,
        TextureSlot::SheenRoughness,
        TextureSlot::Iridescence,
        TextureSlot::IridescenceThickness,
        TextureSlot::Anisotropy,
    ];

    /// The GLSL name of the slot's index.
    #[cfg(test)]
    fn glsl_name(self) -> &'static str {
        match self {
            TextureSlot::BaseColor => "SLOT_BASE",
            TextureSlot::MetallicRoughness => "SLOT_MR",
            TextureSlot::Normal => "SLOT_NORMAL",
            TextureSlot::Emissive => "SLOT_EMISSIVE",
            TextureSlot::Specular => "SLOT_SPECULAR",
            TextureSlot::SpecularColor => "SLOT_SPECULAR_COLOR",
            TextureSlot::Clearcoat => "SLOT_CLEARCOAT",
            TextureSlot::ClearcoatRoughness => "SLOT_CLEARCOAT_ROUGHNESS",
            TextureSlot::ClearcoatNormal => "SLOT_CLEARCOAT_NORMAL",
            TextureSlot::Transmission => "SLOT_TRANSMISSION",
            TextureSlot::SheenColor => "SLOT_SHEEN_COLOR",
            TextureSlot::SheenRoughness => "SLOT_SHEEN_ROUGHNESS",
            TextureSlot::Iridescence => "SLOT_IRIDESCENCE",
            TextureSlot::IridescenceThickness => "SLOT_IRIDESCENCE_THICKNESS",
            TextureSlot::Anisotropy => "SLOT_ANISOTROPY",
        }
    }

    fn of(self, m: &crate::scene::Material) -> Option<crate::scene::TextureRef> {
        match self {
            TextureSlot::BaseColor => m.base_color_texture,
            TextureSlot::MetallicRoughness => m.metallic_roughness_texture,
            TextureSlot::Normal => m.normal_texture,
            TextureSlot::Emissive => m.emissive_texture,
            TextureSlot::Specular => m.specular_texture,
            TextureSlot::SpecularColor => m.specular_color_texture,
            TextureSlot::Clearcoat => m.clearcoat.texture,
            TextureSlot::ClearcoatRoughness => m.clearcoat.roughness_texture,
            TextureSlot::ClearcoatNormal => m.clearcoat.normal_texture,
            TextureSlot::Transmission => m.transmission_texture,
            TextureSlot::SheenColor => m.sheen.color_texture,
            TextureSlot::SheenRoughness => m.sheen.roughness_texture,
            TextureSlot::Iridescence => m.iridescence.texture,
            TextureSlot::IridescenceThickness => m.iridescence.thickness_texture,
            TextureSlot::Anisotropy => m.anisotropy.texture,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct LightRecord {
    position: [f32; 3],
    kind: u32,
    direction: [f32; 3],
    range: f32,
    radiance: [f32; 3],
    cos_outer: f32,
    cos_inner: f32,
    pad: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct EmissiveTriangle {
    /// The first vertex, in render space.
    p0: [f32; 3],
    instance: u32,
    /// The edges p1 − p0 and p2 − p0, transformed as vectors from the mesh's
    /// own edges (so a nanometre triangle far from the origin keeps them).
    e1: [f32; 3],
    geometry: u32,
    e2: [f32; 3],
    primitive: u32,
    /// The emitting front's unit normal (glTF's winding rule, mirrored
    /// instances included).
    normal: [f32; 3],
    area: f32,
}

/// The render origin for a scene with world bounds (min, max): its centre when
/// that is further from the world's origin than twice the scene's radius
/// (the float precision there is then much coarser than the scene needs),
/// else zero, which leaves every ordinary scene's numbers untouched.
fn render_origin(min: Vec3, max: Vec3) -> Vec3 {
    crate::scene::far_origin(min.as_dvec3(), max.as_dvec3()).as_vec3()
}

/// Where one primitive lives in the shared buffers: (first vertex, vertex
/// count, first index, index count, material).
type PrimRange = (u32, u32, u32, u32, u32);

/// The scene features the shaders can compile out (specialization constants,
/// `shaders/include/features.glsl`): the GPU-side subset of
/// [`crate::scene::Features`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SceneFeatures {
    /// Alpha-tested (MASK) materials: the any-hit test runs.
    pub alpha_test: bool,
    /// An environment map to sample.
    pub env_map: bool,
    /// Emissive triangles to sample.
    pub emissive_triangles: bool,
    /// Punctual (point, spot, directional) lights.
    pub punctual_lights: bool,
    /// Textures of any kind.
    pub textures: bool,
    /// Normal textures (only read where `textures` is on too).
    pub normal_maps: bool,
    /// Possible perfect mirrors: the real-time PSR loop runs only with them.
    pub mirrors: bool,
    /// KHR_materials_clearcoat layers.
    pub clearcoat: bool,
    /// KHR_materials_transmission: the transmission lobe.
    pub transmission: bool,
    /// KHR_materials_volume: refraction into media and their absorption.
    pub volume: bool,
    /// KHR_materials_sheen layers.
    pub sheen: bool,
    /// KHR_materials_iridescence thin films.
    pub iridescence: bool,
    /// KHR_materials_anisotropy: anisotropic GGX lobes.
    pub anisotropy: bool,
    /// Any specular lobe (reflection, transmission, coat): without one the
    /// real-time mode traces no specular path and denoises no specular signal.
    pub specular_lobes: bool,
    /// Not a scene feature: the reference kernel counts what its paths do
    /// ([`PathProfile`](super::PathProfile), `bench --profile`); off in
    /// [`SceneFeatures::ALL`] and every scene's set.
    pub profile: bool,
}

impl SceneFeatures {
    /// All off: for kernels that trace nothing (the display pass, self-tests).
    pub const NONE: SceneFeatures = SceneFeatures {
        alpha_test: false,
        env_map: false,
        emissive_triangles: false,
        punctual_lights: false,
        textures: false,
        normal_maps: false,
        mirrors: false,
        clearcoat: false,
        transmission: false,
        volume: false,
        sheen: false,
        iridescence: false,
        anisotropy: false,
        specular_lobes: false,
        profile: false,
    };

    /// All on: the unspecialised pipeline, which must give the same image as
    /// the specialised one (see tests/suite/specialization.rs).
    pub const ALL: SceneFeatures = SceneFeatures {
        alpha_test: true,
        env_map: true,
        emissive_triangles: true,
        punctual_lights: true,
        textures: true,
        normal_maps: true,
        mirrors: true,
        clearcoat: true,
        transmission: true,
        volume: true,
        sheen: true,
        iridescence: true,
        anisotropy: true,
        specular_lobes: true,
        profile: false,
    };

    /// The switches for a scene with these features.
    pub fn of(f: &crate::scene::Features) -> Self {
        Self {
            // Blended materials are alpha-tested too (stochastic coverage).
            alpha_test: f.alpha_test || f.alpha_blend,
            env_map: f.env_map,
            // Unlit surfaces show their colour through the emission code.
            emissive_triangles: f.emissive_triangles || f.unlit,
            punctual_lights: f.punctual_lights,
            textures: f.textures,
            normal_maps: f.normal_maps,
            mirrors: f.mirrors,
            clearcoat: f.clearcoat,
            transmission: f.transmission,
            volume: f.volume,
            sheen: f.sheen,
            iridescence: f.iridescence,
            anisotropy: f.anisotropy,
            specular_lobes: f.specular_lobes,
            profile: false,
        }
    }
}

/// The smallest texture array a scene's pipelines are laid out for: scenes
/// with up to 31 textures share one pipeline layout (and so one compile).
pub const MIN_TEXTURE_SLOTS: u32 = 32;

/// Environment parameters that can change without re-uploading the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvParams {
    /// Multiplier of the environment's radiance.
    pub intensity: f32,
    /// Rotation of the environment about +Y, degrees.
    pub rotation_deg: f32,
}

impl Default for EnvParams {
    fn default() -> Self {
        Self {
            intensity: 1.0,
            rotation_deg: 0.0,
        }
    }
}

/// A scene on the GPU: geometry, materials, textures, lights, the environment
/// with its importance-sampling tables, and the acceleration structures.
/// Renderers take it (owned or shared through an `Arc`).
pub struct GpuScene {
    ctx: Arc<GpuContext>,

    /// The feature switches pipelines for this scene are compiled with, from
    /// [`Scene::features`](crate::scene::Scene::features). Set it to
    /// [`SceneFeatures::ALL`] before creating a renderer to run the
    /// unspecialised pipeline.
    pub features: SceneFeatures,
    /// Punctual lights uploaded.
    pub num_lights: u32,
    /// Emissive triangles uploaded (the light-sampling list).
    pub num_emissive: u32,
    /// Environment map size (1×1 without one).
    pub env_size: (u32, u32),
    /// Whether the scene has an environment; without one the GPU holds a
    /// black 1x1 stand-in that must not be sampled (see `FrameUniforms::new`).
    pub(crate) has_env: bool,
    /// Triangles in the scene (all instances).
    pub triangle_count: u64,
    /// The scene's size in metres, at most 1: self-intersection offsets near
    /// the origin scale with it, so a scene 1e-4 m across is not offset
    /// through (larger scenes keep the unit-scale offsets).
    pub ray_offset_scale: f32,
    /// The world point that is the origin of every position the GPU sees
    /// (instance transforms, emissive triangles, lights, cameras): the centre
    /// of a scene that lies far from the world's origin compared with its
    /// size, else zero. A float's step grows with distance from the origin
    /// (7.8 mm at 1e5 m), so tracing relative to the scene keeps hit points
    /// and self-intersection offsets as precise as for a scene at the origin.
    /// Fixed at upload: an animation that carries the scene far away keeps it.
    pub render_origin: Vec3,
    vertices: Option<Buffer>,
    indices: Option<Buffer>,
    geometries: Option<Buffer>,
    instances: Option<Buffer>,
    materials: Option<Buffer>,
    lights: Option<Buffer>,
    emissive: Option<Buffer>,
    emissive_alias: Option<Buffer>,
    env_alias: Option<Buffer>,
    env_image: Option<Image>,
    env_sampler: vk::Sampler,
    sheen_albedo: Option<SheenAlbedoTable>,
    textures: Vec<Image>,
    samplers: Vec<vk::Sampler>,
    texture_bindings: Vec<(vk::ImageView, vk::Sampler)>,
    blases: Vec<AccelStruct>,
    tlas: Option<AccelStruct>,
    /// Per instance: its BLAS address and first geometry record.
    instance_static: Vec<(vk::DeviceAddress, u32)>,
    /// The order of the instances in the TLAS: spatially coherent (as the
    /// triangles of each BLAS) from the first frame's transforms, and kept,
    /// since an in-place rebuild needs the same instance list.
    tlas_order: Vec<u32>,
    emissive_local: Vec<EmissiveLocal>,
    transforms: Vec<glam::Mat4>,
}

#[allow(clippy::excessive_precision)] // the table as build.rs printed it
mod sheen_table {
    include!(concat!(env!("OUT_DIR"), "/sheen_albedo.rs"));
}

/// KHR_materials_sheen's directional albedo table (integrated by build.rs)
/// as the small texture the shaders read at
/// [`binding::SHEEN_ALBEDO`](super::pipelines::binding::SHEEN_ALBEDO), texel
/// by texel (`sheen_albedo` in shaders/include/bsdf.glsl).
pub(crate) struct SheenAlbedoTable {
    image: Image,
    sampler: vk::Sampler,
}

impl SheenAlbedoTable {
    pub(crate) fn new(ctx: &GpuContext) -> GpuResult<Self> {
        let n = sheen_table::SHEEN_TABLE as u32;
        let image = upload_image(
            ctx,
            "sheen albedo",
            vk::Extent2D {
                width: n,
                height: n,
            },
            vk::Format::R32_SFLOAT,
            bytemuck::cast_slice(&sheen_table::SHEEN_ALBEDO),
            1,
        )?;
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::NEAREST)
            .min_filter(vk::Filter::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .max_lod(0.0);
        let sampler = unsafe { ctx.device.create_sampler(&info, None) }.vk("vkCreateSampler")?;
        Ok(Self { image, sampler })
    }

    /// Adds the table's binding to a tracing-set write.
    pub(crate) fn write(&self, w: DescriptorWriter) -> DescriptorWriter {
        w.sampled_images(
            super::pipelines::binding::SHEEN_ALBEDO,
            &[(self.image.view, self.sampler)],
        )
    }

    pub(crate) fn free(self, ctx: &GpuContext) {
        unsafe { ctx.device.destroy_sampler(self.sampler, None) };
    }
}

/// An emissive triangle in its instance's object space.
struct EmissiveLocal {
    instance: u32,
    geometry: u32,
    primitive: u32,
    p: [Vec3; 3],
    /// Emitted luminance times the number of emitting sides.
    power_density: f64,
}

fn address_mode(w: WrapMode) -> vk::SamplerAddressMode {
    match w {
        WrapMode::Repeat => vk::SamplerAddressMode::REPEAT,
        WrapMode::ClampToEdge => vk::SamplerAddressMode::CLAMP_TO_EDGE,
        WrapMode::MirroredRepeat => vk::SamplerAddressMode::MIRRORED_REPEAT,
    }
}

fn mat4_cols(m: glam::Mat4) -> [f32; 16] {
    m.to_cols_array()
}

const STORAGE: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::STORAGE_BUFFER.as_raw()
        | vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR.as_raw(),
);

/// The geometry buffers' contents and addresses, as the later upload steps
/// need them.
struct GeometryUpload {
    vertices: Vec<Vertex>,
    indices: Vec<u32>,
    /// Per mesh, per primitive: (first vertex, vertex count, first index, index count, material).
    prim_ranges: Vec<Vec<PrimRange>>,
    vertex_address: vk::DeviceAddress,
    index_address: vk::DeviceAddress,
}

impl GpuScene {
    /// Uploads `scene` and builds its acceleration structures.
    pub fn new(ctx: Arc<GpuContext>, scene: &Scene) -> GpuResult<Self> {
        let bounds = scene.bounds();
        let mut s = Self {
            ctx: ctx.clone(),
            features: SceneFeatures::of(&scene.features()),
            num_lights: scene.lights.len() as u32,
            num_emissive: 0,
            env_size: (1, 1),
            has_env: false,
            triangle_count: scene.triangle_count() as u64,
            ray_offset_scale: bounds
                .map_or(1.0, |(min, max)| (max - min).max_element())
                .clamp(1e-12, 1.0),
            render_origin: bounds.map_or(Vec3::ZERO, |(min, max)| render_origin(min, max)),
            vertices: None,
            indices: None,
            geometries: None,
            instances: None,
            materials: None,
            lights: None,
            emissive: None,
            emissive_alias: None,
            env_alias: None,
            env_image: None,
            env_sampler: vk::Sampler::null(),
            sheen_albedo: None,
            textures: Vec::new(),
            samplers: Vec::new(),
            texture_bindings: Vec::new(),
            blases: Vec::new(),
            tlas: None,
            instance_static: Vec::new(),
            tlas_order: Vec::new(),
            emissive_local: Vec::new(),
            transforms: Vec::new(),
        };
        // On error, `s` is dropped and frees what was created so far.
        s.sheen_albedo = Some(SheenAlbedoTable::new(&ctx)?);
        s.upload(scene)?;
        Ok(s)
    }

    /// Uploads `scene` step by step; each step's buffers land in `self`.
    fn upload(&mut self, scene: &Scene) -> GpuResult<()> {
        let geometry = self.upload_geometry(scene)?;
        let blas_of_mesh = self.build_blases(scene, &geometry)?;
        self.upload_instances(scene, &geometry, &blas_of_mesh)?;
        self.upload_materials(scene)?;
        self.upload_lights(scene)?;
        self.upload_textures(scene)?;
        self.upload_environment(scene)
    }

    /// All primitives of all meshes in one vertex and one index buffer.
    fn upload_geometry(&mut self, scene: &Scene) -> GpuResult<GeometryUpload> {
        let ctx = self.ctx.clone();
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut prim_ranges: Vec<Vec<PrimRange>> = Vec::new();
        for mesh in &scene.meshes {
            let mut ranges = Vec::new();
            for p in &mesh.primitives {
                ranges.push((
                    vertices.len() as u32,
                    p.vertices.len() as u32,
                    indices.len() as u32,
                    p.indices.len() as u32,
                    p.material,
                ));
                vertices.extend_from_slice(&p.vertices);
                // Spatially coherent triangle order: lavapipe's BVH follows it.
                let positions: Vec<[f32; 3]> = p.vertices.iter().map(|v| v.position).collect();
                indices.extend(spatially_coherent_triangles(&positions, &p.indices));
            }
            prim_ranges.push(ranges);
        }
        let vbuf = Buffer::device_local_from_data(&ctx, "vertices", &vertices, STORAGE)?;
        let ibuf = Buffer::device_local_from_data(&ctx, "indices", &indices, STORAGE)?;
        let (vertex_address, index_address) = (vbuf.address, ibuf.address);
        self.vertices = Some(vbuf);
        self.indices = Some(ibuf);
        Ok(GeometryUpload {
            vertices,
            indices,
            prim_ranges,
            vertex_address,
            index_address,
        })
    }

    /// One BLAS per mesh that is instanced; returns each such mesh's BLAS index.
    fn build_blases(
        &mut self,
        scene: &Scene,
        g: &GeometryUpload,
    ) -> GpuResult<HashMap<usize, usize>> {
        let ctx = self.ctx.clone();
        let mut blas_of_mesh: HashMap<usize, usize> = HashMap::new();
        let stride = std::mem::size_of::<Vertex>() as u64;
        for inst in &scene.instances {
            if blas_of_mesh.contains_key(&inst.mesh) {
                continue;
            }
            let geos: Vec<TriangleGeometry> = g.prim_ranges[inst.mesh]
                .iter()
                .map(|&(voff, vcount, ioff, icount, mat)| {
                    let opaque = scene.materials[mat as usize].alpha_mode == AlphaMode::Opaque;
                    TriangleGeometry {
                        vertex_address: g.vertex_address + voff as u64 * stride,
                        vertex_stride: stride,
                        vertex_count: vcount,
                        index_address: g.index_address + ioff as u64 * 4,
                        triangle_count: icount / 3,
                        opaque,
                    }
                })
                .collect();
            let blas = build_blas(&ctx, &geos, &scene.meshes[inst.mesh].name)?;
            blas_of_mesh.insert(inst.mesh, self.blases.len());
            self.blases.push(blas);
        }
        Ok(blas_of_mesh)
    }

    /// Per-instance geometry records, the emissive triangles in object space
    /// with their emitted radiance (world positions follow the transforms),
    /// and the instances' first state (records, TLAS, emitter table).
    fn upload_instances(
        &mut self,
        scene: &Scene,
        g: &GeometryUpload,
        blas_of_mesh: &HashMap<usize, usize>,
    ) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        let mut geometry_records = Vec::new();
        let mut averages = HashMap::new();
        for (ii, inst) in scene.instances.iter().enumerate() {
            let base = geometry_records.len() as u32;
            for (pi, &(voff, _vcount, ioff, icount, mat)) in
                g.prim_ranges[inst.mesh].iter().enumerate()
            {
                let material = &scene.materials[mat as usize];
                let mut light_offset = -1;
                if material.is_emissive() {
                    light_offset = self.emissive_local.len() as i32;
                    let radiance = scene.emitted_luminance(material, &mut averages);
                    let sides = if material.double_sided { 2.0 } else { 1.0 };
                    for t in 0..icount / 3 {
                        let p = |k: u32| {
                            Vec3::from(
                                g.vertices
                                    [(g.indices[(ioff + t * 3 + k) as usize] + voff) as usize]
                                    .position,
                            )
                        };
                        self.emissive_local.push(EmissiveLocal {
                            instance: ii as u32,
                            geometry: base + pi as u32,
                            primitive: t,
                            p: [p(0), p(1), p(2)],
                            power_density: radiance * sides,
                        });
                    }
                }
                geometry_records.push(GeometryRecord {
                    vertex_offset: voff,
                    index_offset: ioff,
                    material: mat,
                    light_offset,
                });
            }
            self.instance_static
                .push((self.blases[blas_of_mesh[&inst.mesh]].address, base));
        }
        self.num_emissive = self.emissive_local.len() as u32;
        self.geometries = Some(Buffer::device_local_from_data(
            &ctx,
            "geometries",
            &geometry_records,
            STORAGE,
        )?);
        let transforms: Vec<glam::Mat4> = scene.instances.iter().map(|i| i.transform).collect();
        // The TLAS is built like a BLAS (see `spatially_coherent_triangles`),
        // over the instances' world boxes: the box of the mesh box's corners.
        let mesh_bounds: Vec<Option<(Vec3, Vec3)>> =
            scene.meshes.iter().map(|m| m.bounds()).collect();
        let instance_boxes: Vec<Aabb> = scene
            .instances
            .iter()
            .map(|i| {
                let (lo, hi) = mesh_bounds[i.mesh].unwrap_or((Vec3::ZERO, Vec3::ZERO));
                (0..8).fold(Aabb::EMPTY, |mut b, c: u32| {
                    let mask = glam::BVec3::new(c & 1 != 0, c & 2 != 0, c & 4 != 0);
                    let corner = Vec3::select(mask, hi, lo);
                    b.grow(&Aabb::point(
                        i.transform.transform_point3(corner).to_array(),
                    ));
                    b
                })
            })
            .collect();
        self.tlas_order = spatially_coherent_boxes(&instance_boxes);
        self.write_instance_state(&transforms, &transforms)?;
        Ok(())
    }

    /// The material records the shaders index.
    fn upload_materials(&mut self, scene: &Scene) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        let records: Vec<MaterialRecord> = scene
            .materials
            .iter()
            .map(|m| {
                let mut tex = [-1i32; TEXTURE_SLOTS];
                let mut texcoord = [0u32; TEXTURE_SLOTS];
                let mut xform = [0f32; 6 * TEXTURE_SLOTS];
                for (i, slot) in TextureSlot::ALL.iter().enumerate() {
                    let s = slot.of(m);
                    let t = s.unwrap_or(crate::scene::TextureRef {
                        texture: 0,
                        texcoord: 0,
                        transform: crate::scene::IDENTITY_UV_TRANSFORM,
                    });
                    tex[i] = s.map_or(-1, |t| t.texture as i32);
                    texcoord[i] = t.texcoord;
                    xform[i * 6..i * 6 + 6].copy_from_slice(&t.transform);
                }
                MaterialRecord {
                    base_color: m.base_color.to_array(),
                    emissive: m.emissive.to_array(),
                    metallic: m.metallic,
                    roughness: m.roughness,
                    normal_scale: m.normal_scale,
                    alpha_cutoff: m.alpha_cutoff,
                    alpha_mode: match m.alpha_mode {
                        AlphaMode::Opaque => 0,
                        AlphaMode::Mask => 1,
                        AlphaMode::Blend => 2,
                    },
                    flags: m.double_sided as u32
                        | (m.unlit as u32) << 1
                        | (m.volume.is_some() as u32) << 2,
                    specular: m.specular,
                    tex,
                    texcoord,
                    xform,
                    specular_color: m.specular_color.to_array(),
                    clearcoat: m.clearcoat.factor,
                    clearcoat_roughness: m.clearcoat.roughness,
                    clearcoat_normal_scale: m.clearcoat.normal_scale,
                    transmission: m.transmission,
                    ior: m.ior,
                    sigma: m.volume.as_ref().map_or([0.0; 3], |v| v.sigma().to_array()),
                    sheen_color: m.sheen.color.to_array(),
                    sheen_roughness: m.sheen.roughness,
                    iridescence: m.iridescence.factor,
                    iridescence_ior: m.iridescence.ior,
                    iridescence_thickness_min: m.iridescence.thickness_min,
                    iridescence_thickness_max: m.iridescence.thickness_max,
                    anisotropy: m.anisotropy.strength,
                    anisotropy_rotation: m.anisotropy.rotation,
                }
            })
            .collect();
        self.materials = Some(Buffer::device_local_from_data(
            &ctx,
            "materials",
            &records,
            STORAGE,
        )?);
        Ok(())
    }

    /// The punctual lights (a zero record stands in when there are none).
    fn upload_lights(&mut self, scene: &Scene) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        let mut lights: Vec<LightRecord> = scene
            .lights
            .iter()
            .map(|l| {
                let (kind, cos_inner, cos_outer) = match l.kind {
                    LightKind::Point => (0, 1.0, -1.0),
                    LightKind::Spot {
                        inner_cone,
                        outer_cone,
                    } => (1, inner_cone.cos(), outer_cone.cos()),
                    LightKind::Directional => (2, 1.0, -1.0),
                };
                LightRecord {
                    position: (l.position - self.render_origin).to_array(),
                    kind,
                    direction: l.direction.normalize_or(Vec3::NEG_Z).to_array(),
                    range: l.range.unwrap_or(0.0),
                    radiance: l.radiance.to_array(),
                    cos_outer,
                    cos_inner,
                    pad: [0.0; 3],
                }
            })
            .collect();
        if lights.is_empty() {
            lights.push(LightRecord::default());
        }
        self.lights = Some(Buffer::device_local_from_data(
            &ctx, "lights", &lights, STORAGE,
        )?);
        Ok(())
    }

    /// Textures with their mip chains and samplers (shared per sampler
    /// description), and the texture array padded with a 1x1 stand-in.
    fn upload_textures(&mut self, scene: &Scene) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        let mut sampler_cache: HashMap<crate::scene::SamplerDesc, vk::Sampler> = HashMap::new();
        for t in &scene.textures {
            let mips = if t.sampler.mipmaps {
                32 - t.width.max(t.height).leading_zeros()
            } else {
                1
            };
            let format = if t.srgb {
                vk::Format::R8G8B8A8_SRGB
            } else {
                vk::Format::R8G8B8A8_UNORM
            };
            let image = upload_image(
                &ctx,
                &t.name,
                vk::Extent2D {
                    width: t.width,
                    height: t.height,
                },
                format,
                &t.rgba8,
                mips,
            )?;
            let view = image.view;
            self.textures.push(image);
            let sampler = match sampler_cache.get(&t.sampler) {
                Some(s) => *s,
                None => {
                    let d = t.sampler;
                    let filter = |lin: bool| {
                        if lin {
                            vk::Filter::LINEAR
                        } else {
                            vk::Filter::NEAREST
                        }
                    };
                    let info = vk::SamplerCreateInfo::default()
                        .mag_filter(filter(d.mag_linear))
                        .min_filter(filter(d.min_linear))
                        .mipmap_mode(if d.mip_linear {
                            vk::SamplerMipmapMode::LINEAR
                        } else {
                            vk::SamplerMipmapMode::NEAREST
                        })
                        .address_mode_u(address_mode(d.wrap_s))
                        .address_mode_v(address_mode(d.wrap_t))
                        .address_mode_w(vk::SamplerAddressMode::REPEAT)
                        .max_lod(if d.mipmaps { vk::LOD_CLAMP_NONE } else { 0.0 });
                    let s =
                        unsafe { ctx.device.create_sampler(&info, None) }.vk("vkCreateSampler")?;
                    self.samplers.push(s);
                    sampler_cache.insert(d, s);
                    s
                }
            };
            self.texture_bindings.push((view, sampler));
        }
        // The texture array is never empty: a 1x1 white texture stands in.
        let dummy = upload_image(
            &ctx,
            "dummy texture",
            vk::Extent2D {
                width: 1,
                height: 1,
            },
            vk::Format::R8G8B8A8_UNORM,
            &[255, 255, 255, 255],
            1,
        )?;
        let dummy_sampler = unsafe {
            ctx.device
                .create_sampler(&vk::SamplerCreateInfo::default().max_lod(0.0), None)
        }
        .vk("vkCreateSampler")?;
        self.samplers.push(dummy_sampler);
        self.texture_bindings.push((dummy.view, dummy_sampler));
        // The array's length is part of the pipeline layout, and drivers
        // compile shaders per layout (lavapipe: tens of seconds per real-time
        // kernel set from a cold cache): padded with the stand-in to at least
        // MIN_TEXTURE_SLOTS and then to a power of two, most scenes share
        // one layout and so their pipelines. Two of the stage's sampled
        // images are the environment's.
        let len = self.texture_bindings.len() as u32;
        let limit = ctx.caps.max_sampled_images.saturating_sub(2).max(len);
        let padded = len.max(MIN_TEXTURE_SLOTS).next_power_of_two().min(limit);
        self.texture_bindings
            .resize(padded as usize, (dummy.view, dummy_sampler));
        self.textures.push(dummy);
        Ok(())
    }

    /// The environment map and its alias table (a black 1x1 without one).
    fn upload_environment(&mut self, scene: &Scene) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        let (env_texels, w, h, table) = match &scene.env {
            Some(env) => (env.texels.clone(), env.width, env.height, env.importance()),
            None => (vec![[0.0f32; 4]], 1, 1, AliasTable::new(&[1.0])),
        };
        self.env_size = (w, h);
        self.has_env = scene.env.is_some();
        let bytes: &[u8] = bytemuck::cast_slice(&env_texels);
        self.env_image = Some(upload_image(
            &ctx,
            "environment",
            vk::Extent2D {
                width: w,
                height: h,
            },
            vk::Format::R32G32B32A32_SFLOAT,
            bytes,
            1,
        )?);
        let props = unsafe {
            ctx.instance.get_physical_device_format_properties(
                ctx.physical_device,
                vk::Format::R32G32B32A32_SFLOAT,
            )
        };
        let linear = props
            .optimal_tiling_features
            .contains(vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR);
        let filter = if linear {
            vk::Filter::LINEAR
        } else {
            vk::Filter::NEAREST
        };
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(filter)
            .min_filter(filter)
            .address_mode_u(vk::SamplerAddressMode::REPEAT)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .max_lod(0.0);
        self.env_sampler =
            unsafe { ctx.device.create_sampler(&info, None) }.vk("vkCreateSampler")?;
        self.env_alias = Some(Buffer::device_local_from_data(
            &ctx,
            "env alias",
            &table.entries,
            STORAGE,
        )?);
        Ok(())
    }

    /// Writes the instance records (with last frame's transforms for motion
    /// vectors), the TLAS and the world-space emissive triangles with their
    /// sampling table. Buffers and the TLAS are updated in place after the
    /// first call, so descriptors that name them stay valid.
    fn write_instance_state(
        &mut self,
        transforms: &[glam::Mat4],
        prev: &[glam::Mat4],
    ) -> GpuResult<()> {
        let ctx = self.ctx.clone();
        let mut records = Vec::with_capacity(transforms.len());
        let mut tlas_instances = Vec::with_capacity(transforms.len());
        // Relative to the render origin: only the translation changes, by a
        // subtraction (exact for a scene centred there).
        let to_render = glam::Mat4::from_translation(-self.render_origin);
        let relative: Vec<glam::Mat4> = transforms.iter().map(|t| to_render * *t).collect();
        let prev: Vec<glam::Mat4> = prev.iter().map(|t| to_render * *t).collect();
        for (ii, (t, p)) in relative.iter().zip(&prev).enumerate() {
            let (blas, base) = self.instance_static[ii];
            let normal = Mat3::from_mat4(*t).inverse().transpose();
            records.push(InstanceRecord {
                object_to_world: mat4_cols(*t),
                normal_to_world: mat4_cols(glam::Mat4::from_mat3(normal)),
                prev_object_to_world: mat4_cols(*p),
                geometry_base: base,
                pad: [0; 3],
            });
            let c = t.to_cols_array_2d();
            let m = [
                c[0][0], c[1][0], c[2][0], c[3][0], c[0][1], c[1][1], c[2][1], c[3][1], c[0][2],
                c[1][2], c[2][2], c[3][2],
            ];
            tlas_instances.push((m, blas, ii as u32));
        }
        let tlas_instances: Vec<_> = self
            .tlas_order
            .iter()
            .map(|&i| tlas_instances[i as usize])
            .collect();
        let mut emissive = Vec::with_capacity(self.emissive_local.len().max(1));
        let mut power = Vec::with_capacity(self.emissive_local.len());
        for e in &self.emissive_local {
            let t = relative[e.instance as usize];
            // Edges, normal and area in double precision from the mesh's own
            // edges: differences of transformed vertices would cancel to zero
            // for a triangle much smaller than its distance from the origin,
            // and the cross product of tiny edges underflows in f32.
            let linear = Mat3::from_mat4(t).as_dmat3();
            let [v0, v1, v2] = e.p.map(|p| p.as_dvec3());
            let (e1, e2) = (linear * (v1 - v0), linear * (v2 - v0));
            let cross = e1.cross(e2);
            let area = 0.5 * cross.length();
            let front = if t.determinant() < 0.0 { -1.0 } else { 1.0 };
            let normal = if area > 0.0 {
                cross.normalize() * front
            } else {
                glam::DVec3::Z
            };
            emissive.push(EmissiveTriangle {
                p0: t.transform_point3(e.p[0]).to_array(),
                instance: e.instance,
                e1: e1.as_vec3().to_array(),
                geometry: e.geometry,
                e2: e2.as_vec3().to_array(),
                primitive: e.primitive,
                normal: normal.as_vec3().to_array(),
                area: area as f32,
            });
            power.push(area * e.power_density);
        }
        if emissive.is_empty() {
            emissive.push(EmissiveTriangle::default());
        }
        let mut alias = AliasTable::new(&power).entries;
        if alias.is_empty() {
            alias.push(Default::default());
        }
        let put = |slot: &mut Option<Buffer>, name: &str, bytes: &[u8]| -> GpuResult<()> {
            match slot {
                Some(b) => b.write(0, bytes),
                None => *slot = Some(Buffer::from_data(&ctx, name, bytes, STORAGE)?),
            }
            Ok(())
        };
        put(
            &mut self.instances,
            "instances",
            bytemuck::cast_slice(&records),
        )?;
        put(
            &mut self.emissive,
            "emissive triangles",
            bytemuck::cast_slice(&emissive),
        )?;
        put(
            &mut self.emissive_alias,
            "emissive alias",
            bytemuck::cast_slice(&alias),
        )?;
        match &self.tlas {
            Some(t) => {
                build_tlas(&ctx, &tlas_instances, Some(t))?;
            }
            None => self.tlas = build_tlas(&ctx, &tlas_instances, None)?,
        }
        self.transforms = transforms.to_vec();
        Ok(())
    }

    /// Moves the instances (animation). The previous transforms are kept for
    /// motion vectors; `transforms` has one entry per scene instance.
    pub fn set_instance_transforms(&mut self, transforms: &[glam::Mat4]) -> GpuResult<()> {
        if transforms.len() != self.instance_static.len() {
            return Err(crate::gpu::GpuError::Unsupported(format!(
                "{} transforms given for {} instances",
                transforms.len(),
                self.instance_static.len()
            )));
        }
        self.ctx.retire();
        let prev = std::mem::take(&mut self.transforms);
        self.write_instance_state(transforms, &prev)
    }

    /// Makes the previous transforms equal the current ones (no motion), e.g.
    /// after a camera cut or when time stands still.
    pub fn settle_instances(&mut self) -> GpuResult<()> {
        let t = self.transforms.clone();
        self.ctx.retire();
        self.write_instance_state(&t, &t)
    }

    /// The top-level acceleration structure.
    pub fn tlas(&self) -> vk::AccelerationStructureKHR {
        self.tlas
            .as_ref()
            .map_or(vk::AccelerationStructureKHR::null(), |t| t.raw)
    }

    /// Number of entries in the bindless texture array (binding 13): the
    /// scene's textures and a stand-in, padded (at least 32, so scenes with up to 31 textures share one pipeline layout).
    pub fn texture_count(&self) -> u32 {
        self.texture_bindings.len() as u32
    }

    /// Bytes of GPU memory held by the scene (buffers, textures, acceleration structures).
    pub fn memory_bytes(&self) -> u64 {
        let bufs = [
            &self.vertices,
            &self.indices,
            &self.geometries,
            &self.instances,
            &self.materials,
            &self.lights,
            &self.emissive,
            &self.emissive_alias,
            &self.env_alias,
        ];
        let b: u64 = bufs.iter().filter_map(|b| b.as_ref()).map(|b| b.size).sum();
        let a: u64 = self
            .blases
            .iter()
            .chain(self.tlas.iter())
            .map(|a| a.buffer.size)
            .sum();
        b + a
    }

    /// Writes the scene's bindings (0 and 2..=11, 13) of the shared layout.
    pub fn write_bindings(&self, w: DescriptorWriter) -> DescriptorWriter {
        let raw = |b: &Option<Buffer>| b.as_ref().map_or(vk::Buffer::null(), |b| b.raw);
        let env = self
            .env_image
            .as_ref()
            .map_or(vk::ImageView::null(), |i| i.view);
        let w = w
            .acceleration_structure(0, self.tlas())
            .storage_buffer(2, raw(&self.vertices))
            .storage_buffer(3, raw(&self.indices))
            .storage_buffer(4, raw(&self.geometries))
            .storage_buffer(5, raw(&self.instances))
            .storage_buffer(6, raw(&self.materials))
            .storage_buffer(7, raw(&self.lights))
            .storage_buffer(8, raw(&self.emissive))
            .storage_buffer(9, raw(&self.emissive_alias))
            .storage_buffer(10, raw(&self.env_alias))
            .sampled_images(11, &[(env, self.env_sampler)])
            .sampled_images(13, &self.texture_bindings);
        match &self.sheen_albedo {
            Some(t) => t.write(w),
            None => w,
        }
    }
}

impl Drop for GpuScene {
    fn drop(&mut self) {
        let ctx = self.ctx.clone();
        ctx.retire();
        // Buffers and images free themselves after this; the acceleration
        // structures, the sheen table's sampler and the samplers do not.
        if let Some(t) = self.tlas.take() {
            t.free(&ctx);
        }
        for b in self.blases.drain(..) {
            b.free(&ctx);
        }
        if let Some(t) = self.sheen_albedo.take() {
            t.free(&ctx);
        }
        unsafe {
            for s in self.samplers.drain(..) {
                ctx.device.destroy_sampler(s, None);
            }
            if self.env_sampler != vk::Sampler::null() {
                ctx.device.destroy_sampler(self.env_sampler, None);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{MaterialRecord, TextureSlot, TEXTURE_SLOTS};

    /// The slot order and the record's size must be those the shaders use.
    #[test]
    fn texture_slots_and_material_record_match_scene_glsl() {
        let glsl = include_str!("../../shaders/include/scene.glsl");
        for (i, slot) in TextureSlot::ALL.iter().enumerate() {
            let define = format!("#define {} {i}\n", slot.glsl_name());
            assert!(glsl.contains(&define), "scene.glsl lacks `{define}`");
        }
        assert!(glsl.contains(&format!("#define TEXTURE_SLOTS {TEXTURE_SLOTS}\n")));
        // Scalar layout: 4-byte fields, no padding.
        assert_eq!(std::mem::size_of::<MaterialRecord>() % 4, 0);
        assert_eq!(
            std::mem::size_of::<MaterialRecord>(),
            4 * (4 + 3 + 7 + 8 * TEXTURE_SLOTS + 3 + 3 + 5 + 4 + 4 + 2)
        );
    }
}
