//! Scene description on the CPU: meshes, instances, materials, textures,
//! lights, cameras and the environment map; imported from glTF or built in code.
//! Everything here is validated before it can reach the GPU.

mod alias;
pub mod animation;
pub mod cornell;
pub(crate) mod envmap;
mod features;
mod gltf;
mod lighting;
pub mod procedural;
mod sky;

mod tangents;

pub use features::Features;

pub use alias::AliasTable;
pub use envmap::EnvMap;
pub use gltf::{
    load_gltf, load_gltf_from_bytes, load_gltf_from_bytes_with, load_gltf_with, ImportOptions,
    SUPPORTED_EXTENSIONS, UNIMPLEMENTED_EXTENSIONS,
};
pub use lighting::{Lighting, LAMP_RADIANCE, NOTICEABLE_EMITTER_RADIANCE};
pub use sky::{Sky, SkyError, SKY_UNITS_PER_NIT};

use glam::{Mat4, Vec3, Vec4};
use std::path::PathBuf;

/// Errors of scene import and validation; each names the file and the element.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{path}: cannot read file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not glTF (JSON or GLB).
    #[error("{path}: not a glTF file: {reason}")]
    NotGltf {
        /// The file.
        path: PathBuf,
        /// Why not.
        reason: String,
    },
    /// The glTF breaks the specification.
    #[error("{path}: invalid glTF: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The file requires an extension this importer does not implement.
    #[error("{path}: required extension {extension} is not supported")]
    UnsupportedRequiredExtension {
        /// The file.
        path: PathBuf,
        /// The extension's name.
        extension: String,
    },
    /// A buffer is missing, short or malformed.
    #[error("{path}: buffer {index}: {reason}")]
    Buffer {
        /// The file.
        path: PathBuf,
        /// The buffer's index.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// An image is missing or cannot be decoded.
    #[error("{path}: image {index}: {reason}")]
    Image {
        /// The file.
        path: PathBuf,
        /// The image's index.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A mesh primitive's accessors or indices are unusable.
    #[error("{path}: mesh {mesh} ('{name}') primitive {primitive}: {reason}")]
    Primitive {
        /// The file.
        path: PathBuf,
        /// The mesh's index.
        mesh: usize,
        /// The mesh's name.
        name: String,
        /// The primitive's index in the mesh.
        primitive: usize,
        /// What is wrong.
        reason: String,
    },
    /// A material's values or textures are unusable.
    #[error("{path}: material {index} ('{name}'): {reason}")]
    Material {
        /// The file.
        path: PathBuf,
        /// The material's index.
        index: usize,
        /// Its name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A node's transform or hierarchy is unusable.
    #[error("{path}: node {index}: {reason}")]
    Node {
        /// The file.
        path: PathBuf,
        /// The node's index.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A camera cannot be used.
    #[error("{path}: camera {index} ('{name}'): {reason}")]
    Camera {
        /// The file.
        path: PathBuf,
        /// The camera's index.
        index: usize,
        /// Its name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// The glTF reader panicked on malformed input (caught).
    #[error(
        "{path}: the glTF reader failed on malformed input ({reason}); please report this file"
    )]
    ReaderPanic {
        /// The file.
        path: PathBuf,
        /// The panic's message.
        reason: String,
    },
    /// The environment map cannot be read.
    #[error("{path}: environment map: {reason}")]
    EnvMap {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The camera asked for does not exist.
    #[error("camera {index} requested, but the scene has {count} camera(s)")]
    CameraIndex {
        /// The index asked for.
        index: usize,
        /// How many cameras the scene has.
        count: usize,
    },
    /// Nothing to render.
    #[error("the scene has no triangles to render")]
    Empty,
}

/// The result of scene import.
pub type SceneResult<T> = Result<T, SceneError>;

/// One vertex as the shaders read it (scalar layout).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// Object-space position.
    pub position: [f32; 3],
    /// Object-space shading normal (unit length).
    pub normal: [f32; 3],
    /// TEXCOORD_0.
    pub uv0: [f32; 2],
    /// TEXCOORD_1.
    pub uv1: [f32; 2],
    /// xyz tangent, w bitangent sign; zero when the primitive has no normal map.
    pub tangent: [f32; 4],
}

/// Indexed triangles with one material.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// The vertices.
    pub vertices: Vec<Vertex>,
    /// Three indices per triangle.
    pub indices: Vec<u32>,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

impl Primitive {
    /// Fills in MikkTSpace tangents (what a normal map needs, and what the
    /// importer does for glTF primitives without a TANGENT attribute), from
    /// texture coordinate set `texcoord` (0 or 1). The triangles are unwelded
    /// first, since a vertex on a UV seam may need a different tangent on
    /// either side. Returns false when MikkTSpace could not run (degenerate
    /// input); the tangents then stay zero and the renderer shades with the
    /// interpolated normal.
    pub fn generate_tangents(&mut self, texcoord: u32) -> bool {
        tangents::generate(&mut self.vertices, &mut self.indices, texcoord)
    }
}

/// A glTF mesh: its primitives.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// Its name in the file.
    pub name: String,
    /// Its primitives.
    pub primitives: Vec<Primitive>,
}

impl Mesh {
    /// Triangles in all its primitives.
    pub fn triangle_count(&self) -> usize {
        self.primitives.iter().map(|p| p.indices.len() / 3).sum()
    }

    /// Object-space bounds of the vertices; None for a mesh without any.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let (min, max) = self
            .primitives
            .iter()
            .flat_map(|p| &p.vertices)
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(min, max), v| {
                (min.min(v.position.into()), max.max(v.position.into()))
            });
        (min.x <= max.x).then_some((min, max))
    }
}

/// A mesh placed in the world.
#[derive(Clone, Debug)]
pub struct Instance {
    /// Index into [`Scene::meshes`].
    pub mesh: usize,
    /// Object to world.
    pub transform: Mat4,
    /// The node's name (or the mesh's).
    pub name: String,
    /// The glTF node it came from (its animated world transform), if any.
    pub node: Option<usize>,
}

/// glTF's alphaMode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// Alpha ignored.
    Opaque,
    /// Alpha-tested against the material's cutoff.
    Mask,
    /// Rendered as stochastic coverage (alpha = probability the surface is hit).
    Blend,
}

/// A texture reference with its texcoord set and KHR_texture_transform.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// Index into [`Scene::textures`].
    pub texture: u32,
    /// The texture coordinate set (0 or 1).
    pub texcoord: u32,
    /// Row-major 2x3 affine UV transform.
    pub transform: [f32; 6],
}

/// The identity KHR_texture_transform.
pub const IDENTITY_UV_TRANSFORM: [f32; 6] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0];

/// A glTF metallic-roughness material with the extensions the renderer
/// implements (see the README's "What is rendered").
#[derive(Clone, Debug)]
pub struct Material {
    /// Its name in the file.
    pub name: String,
    /// baseColorFactor (linear RGBA).
    pub base_color: Vec4,
    /// baseColorTexture (sRGB).
    pub base_color_texture: Option<TextureRef>,
    /// metallicFactor.
    pub metallic: f32,
    /// roughnessFactor (perceptual roughness).
    pub roughness: f32,
    /// metallicRoughnessTexture: roughness in G, metalness in B.
    pub metallic_roughness_texture: Option<TextureRef>,
    /// normalTexture (tangent space).
    pub normal_texture: Option<TextureRef>,
    /// normalTexture's scale.
    pub normal_scale: f32,
    /// Emissive factor times KHR_materials_emissive_strength.
    pub emissive: Vec3,
    /// emissiveTexture (sRGB).
    pub emissive_texture: Option<TextureRef>,
    /// alphaMode.
    pub alpha_mode: AlphaMode,
    /// alphaCutoff (MASK).
    pub alpha_cutoff: f32,
    /// doubleSided.
    pub double_sided: bool,
    /// KHR_materials_specular specularFactor: weight of the dielectric
    /// specular layer (1 = the plain glTF BRDF, 0 = pure Lambert).
    pub specular: f32,
    /// KHR_materials_specular specularColorFactor: tints the dielectric
    /// layer's normal-incidence reflectance F0 (the grazing one stays 1).
    pub specular_color: Vec3,
    /// KHR_materials_specular specularTexture: its alpha channel scales
    /// `specular`.
    pub specular_texture: Option<TextureRef>,
    /// KHR_materials_specular specularColorTexture (sRGB): scales
    /// `specular_color`.
    pub specular_color_texture: Option<TextureRef>,
    /// KHR_materials_ior index of refraction (1.5 by default): the
    /// dielectric F0 is ((ior - 1) / (ior + 1))², 0.04 at 1.5, and 1 at
    /// ior 0 (the extension's Fresnel term of exactly 1).
    pub ior: f32,
    /// KHR_materials_clearcoat: a smooth dielectric coat over the material.
    pub clearcoat: Clearcoat,
    /// KHR_materials_sheen: a Charlie sheen layer (under the coat).
    pub sheen: Sheen,
    /// KHR_materials_iridescence: a thin film over the base whose
    /// interference tints its specular reflection.
    pub iridescence: Iridescence,
    /// KHR_materials_anisotropy: the base's specular (and transmission)
    /// lobe stretched along a direction in the tangent plane.
    pub anisotropy: Anisotropy,
    /// KHR_materials_transmission transmissionFactor: the share of the
    /// dielectric base that is a microfacet transmission lobe (tinted by the
    /// base colour) instead of the diffuse lobe.
    pub transmission: f32,
    /// transmissionTexture: its red channel scales `transmission`.
    pub transmission_texture: Option<TextureRef>,
    /// KHR_materials_volume: the mesh bounds a refracting, absorbing medium.
    /// Without it a transmissive surface is thin-walled (no refraction).
    pub volume: Option<Volume>,
    /// KHR_materials_unlit: the surface shows its base colour (as emission)
    /// and reflects nothing.
    pub unlit: bool,
}

/// KHR_materials_clearcoat's layer: a dielectric of IOR 1.5 with its own
/// roughness and normal, over the base material, which it attenuates by its
/// Fresnel reflectance at the view angle.
#[derive(Clone, Debug, PartialEq)]
pub struct Clearcoat {
    /// clearcoatFactor, the layer's weight in [0, 1]; 0 (the default) is no coat.
    pub factor: f32,
    /// clearcoatTexture: its red channel scales `factor`.
    pub texture: Option<TextureRef>,
    /// clearcoatRoughnessFactor (perceptual roughness, 0 by default).
    pub roughness: f32,
    /// clearcoatRoughnessTexture: its green channel scales `roughness`.
    pub roughness_texture: Option<TextureRef>,
    /// clearcoatNormalTexture; without it the coat follows the interpolated
    /// vertex normal, not the base layer's normal map (as the extension says).
    pub normal_texture: Option<TextureRef>,
    /// clearcoatNormalTexture's scale.
    pub normal_scale: f32,
}

impl Default for Clearcoat {
    fn default() -> Self {
        Self {
            factor: 0.0,
            texture: None,
            roughness: 0.0,
            roughness_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
        }
    }
}

impl Clearcoat {
    /// Whether the layer is present at all.
    pub fn is_present(&self) -> bool {
        self.factor > 0.0
    }
}

/// KHR_materials_sheen's layer: the Charlie microfacet sheen (Estevez and
/// Kulla 2017) with Ashikhmin's visibility, over the base, which it dims by
/// its directional albedo (the extension's albedo scaling).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sheen {
    /// sheenColorFactor (linear; black, the default, is no sheen).
    pub color: Vec3,
    /// sheenColorTexture (sRGB): scales `color`.
    pub color_texture: Option<TextureRef>,
    /// sheenRoughnessFactor (perceptual).
    pub roughness: f32,
    /// sheenRoughnessTexture: its alpha channel scales `roughness`.
    pub roughness_texture: Option<TextureRef>,
}

impl Sheen {
    /// Whether the layer is present at all.
    pub fn is_present(&self) -> bool {
        self.color.max_element() > 0.0
    }
}

/// KHR_materials_iridescence's thin film (Belcour and Barla 2017): a
/// dielectric layer of the given IOR and thickness on the base, whose
/// interference replaces the base's Fresnel reflectance by `factor`.
#[derive(Clone, Debug, PartialEq)]
pub struct Iridescence {
    /// iridescenceFactor in [0, 1]; 0 (the default) is no film.
    pub factor: f32,
    /// iridescenceTexture: its red channel scales `factor`.
    pub texture: Option<TextureRef>,
    /// iridescenceIor, the film's index of refraction (1.3 by default).
    pub ior: f32,
    /// iridescenceThicknessMinimum and Maximum, in nanometres (100 and 400):
    /// the thickness texture's green channel picks between them; without the
    /// texture the film is `thickness_max` thick.
    pub thickness_min: f32,
    /// iridescenceThicknessMaximum, nanometres.
    pub thickness_max: f32,
    /// iridescenceThicknessTexture.
    pub thickness_texture: Option<TextureRef>,
}

impl Default for Iridescence {
    fn default() -> Self {
        Self {
            factor: 0.0,
            texture: None,
            ior: 1.3,
            thickness_min: 100.0,
            thickness_max: 400.0,
            thickness_texture: None,
        }
    }
}

impl Iridescence {
    /// Whether the film is present at all.
    pub fn is_present(&self) -> bool {
        self.factor > 0.0
    }
}

/// KHR_materials_anisotropy: the GGX lobe's roughness along the anisotropy
/// direction becomes mix(α, 1, strength²) (α = roughness² across it), the
/// direction given in the tangent frame (tangent = +x) rotated by `rotation`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Anisotropy {
    /// anisotropyStrength in [0, 1]; 0 (the default) is isotropic.
    pub strength: f32,
    /// anisotropyRotation: radians counter-clockwise from the tangent.
    pub rotation: f32,
    /// anisotropyTexture: red and green the direction in [-1, 1] (tangent
    /// space, before the rotation), blue scales `strength`.
    pub texture: Option<TextureRef>,
}

impl Anisotropy {
    /// Whether the lobe is anisotropic at all.
    pub fn is_present(&self) -> bool {
        self.strength > 0.0
    }
}

/// KHR_materials_volume: the medium inside a closed mesh, entered and left by
/// refraction at the material's IOR, absorbing by Beer–Lambert's law with
/// σ = −ln(attenuation_color) / attenuation_distance (per world unit).
#[derive(Clone, Debug, PartialEq)]
pub struct Volume {
    /// thicknessFactor (> 0: a volume at all; a path tracer uses the actual
    /// geometry, so its value and texture are not otherwise needed).
    pub thickness: f32,
    /// attenuationColor: the colour white light takes after `attenuation_distance`.
    pub attenuation_color: Vec3,
    /// attenuationDistance; infinite (no absorption) by default.
    pub attenuation_distance: f32,
}

impl Volume {
    /// The absorption coefficient σ per world unit.
    pub fn sigma(&self) -> Vec3 {
        if !self.attenuation_distance.is_finite() || self.attenuation_distance <= 0.0 {
            return Vec3::ZERO;
        }
        let c = self.attenuation_color.clamp(Vec3::splat(1e-6), Vec3::ONE);
        -Vec3::new(c.x.ln(), c.y.ln(), c.z.ln()) / self.attenuation_distance
    }
}

impl Default for Material {
    /// The glTF default material.
    fn default() -> Self {
        Self {
            name: "default".into(),
            base_color: Vec4::ONE,
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            emissive: Vec3::ZERO,
            emissive_texture: None,
            alpha_mode: AlphaMode::Opaque,
            alpha_cutoff: 0.5,
            double_sided: false,
            specular: 1.0,
            specular_color: Vec3::ONE,
            specular_texture: None,
            specular_color_texture: None,
            ior: 1.5,
            clearcoat: Clearcoat::default(),
            sheen: Sheen::default(),
            iridescence: Iridescence::default(),
            anisotropy: Anisotropy::default(),
            transmission: 0.0,
            transmission_texture: None,
            volume: None,
            unlit: false,
        }
    }
}

impl Material {
    /// A pure Lambertian reflector (no specular layer), for furnace tests.
    pub fn lambert(name: &str, albedo: Vec3) -> Self {
        Self {
            specular: 0.0,
            ..Self::diffuse(name, albedo)
        }
    }

    /// A double-sided Lambertian material of `color`.
    pub fn diffuse(name: &str, color: Vec3) -> Self {
        Self {
            name: name.into(),
            base_color: color.extend(1.0),
            metallic: 0.0,
            roughness: 1.0,
            double_sided: true,
            ..Default::default()
        }
    }

    /// Whether it emits light.
    pub fn is_emissive(&self) -> bool {
        self.emissive.max_element() > 0.0
    }
}

/// A sampler's wrap mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WrapMode {
    /// Tiled.
    Repeat,
    /// Edge texels extended.
    ClampToEdge,
    /// Tiled, every other tile mirrored.
    MirroredRepeat,
}

/// A glTF sampler.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SamplerDesc {
    /// Wrap mode along u.
    pub wrap_s: WrapMode,
    /// Wrap mode along v.
    pub wrap_t: WrapMode,
    /// Linear magnification (else nearest).
    pub mag_linear: bool,
    /// Linear minification within a level (else nearest).
    pub min_linear: bool,
    /// Linear between mip levels (else nearest).
    pub mip_linear: bool,
    /// Mipmaps are used.
    pub mipmaps: bool,
}

impl Default for SamplerDesc {
    fn default() -> Self {
        Self {
            wrap_s: WrapMode::Repeat,
            wrap_t: WrapMode::Repeat,
            mag_linear: true,
            min_linear: true,
            mip_linear: true,
            mipmaps: true,
        }
    }
}

/// A decoded texture, RGBA8. `srgb` is set for colour data (base colour, emission).
#[derive(Clone, Debug)]
pub struct Texture {
    /// Its name (or URI) in the file.
    pub name: String,
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// RGBA8 texels, row-major from the top row.
    pub rgba8: Vec<u8>,
    /// Colour data (sRGB-encoded), else linear data.
    pub srgb: bool,
    /// How it is sampled.
    pub sampler: SamplerDesc,
}

/// The kind of punctual light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Emits equally in every direction from a point.
    Point,
    /// A point emitting into a cone, with KHR_lights_punctual's smooth falloff.
    Spot {
        /// Angle from the axis where the falloff starts, radians.
        inner_cone: f32,
        /// Angle from the axis where the light ends, radians.
        outer_cone: f32,
    },
    /// Parallel light from infinitely far away (radiance is illuminance, lux).
    Directional,
}

/// KHR_lights_punctual light in world space.
#[derive(Clone, Debug)]
pub struct PunctualLight {
    /// Its kind.
    pub kind: LightKind,
    /// Colour times intensity (intensity for point/spot, illuminance for directional).
    pub radiance: Vec3,
    /// World position (unused for directional lights).
    pub position: Vec3,
    /// Direction the light travels (points and spots: the cone axis).
    pub direction: Vec3,
    /// KHR_lights_punctual's range (None: infinite).
    pub range: Option<f32>,
}

/// A pinhole camera.
#[derive(Clone, Debug)]
pub struct Camera {
    /// World position.
    pub position: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// Unit up direction (orthogonal to `forward`).
    pub up: Vec3,
    /// Vertical field of view, radians.
    pub yfov: f32,
    /// Its name (the glTF camera's, or how it was made).
    pub name: String,
}

impl Camera {
    /// A camera at `from` looking at `at` with +Y up and a vertical field of
    /// view of `yfov_deg` degrees.
    pub fn look_at(from: Vec3, at: Vec3, yfov_deg: f32) -> Self {
        let forward = (at - from).normalize_or(Vec3::Z);
        let mut up = Vec3::Y;
        if forward.cross(up).length_squared() < 1e-8 {
            up = Vec3::Z;
        }
        Self {
            position: from,
            forward,
            up,
            yfov: yfov_deg.to_radians(),
            name: "look-at".into(),
        }
    }

    /// A camera looking at the bounds from the -Z side, framing them.
    pub fn framing(min: Vec3, max: Vec3) -> Self {
        let center = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(1e-3);
        let yfov = 45f32.to_radians();
        let dist = radius / (yfov * 0.5).sin();
        let mut c = Self::look_at(center + Vec3::new(0.0, radius * 0.25, dist), center, 45.0);
        c.name = "framing".into();
        c
    }
}

/// An orthonormal camera frame: image right, image up, forward.
#[derive(Clone, Copy, Debug)]
pub struct CameraBasis {
    /// World position.
    pub position: Vec3,
    /// Unit image right.
    pub right: Vec3,
    /// Unit image up.
    pub up: Vec3,
    /// Unit forward.
    pub forward: Vec3,
    /// tan(vertical field of view / 2).
    pub tan_half_fov_y: f32,
    /// Width over height.
    pub aspect: f32,
}

impl CameraBasis {
    /// The frame of `c` for a `width` × `height` image.
    pub fn new(c: &Camera, width: u32, height: u32) -> Self {
        let forward = c.forward.normalize_or(Vec3::Z);
        let right = forward.cross(c.up).normalize_or(Vec3::X);
        let up = right.cross(forward);
        Self {
            position: c.position,
            right,
            up,
            forward,
            tan_half_fov_y: (c.yfov * 0.5).tan(),
            aspect: width as f32 / height as f32,
        }
    }

    /// The same camera in coordinates whose origin is the world point `origin`.
    pub fn relative_to(mut self, origin: Vec3) -> Self {
        self.position -= origin;
        self
    }

    /// Projects a world point to \[0,1\]² image coordinates (row 0 at the top);
    /// None behind the camera.
    pub fn project(&self, p: Vec3) -> Option<glam::Vec2> {
        let d = p - self.position;
        let z = d.dot(self.forward);
        (z > 1e-6).then(|| {
            glam::Vec2::new(
                0.5 + 0.5 * d.dot(self.right) / (z * self.tan_half_fov_y * self.aspect),
                0.5 - 0.5 * d.dot(self.up) / (z * self.tan_half_fov_y),
            )
        })
    }
}

/// A feature found in the file and not rendered (or rendered approximately).
#[derive(Clone, Debug, Default)]
pub struct ImportReport {
    /// What was not rendered, or rendered approximately.
    pub warnings: Vec<String>,
    /// extensionsUsed of the file.
    pub extensions_used: Vec<String>,
}

/// A scene ready to upload: meshes, instances, materials, textures, lights,
/// cameras, an environment and animations, from glTF or made by code.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// Its name (the file's stem for a loaded scene).
    pub name: String,
    /// Its meshes.
    pub meshes: Vec<Mesh>,
    /// Mesh instances in the world.
    pub instances: Vec<Instance>,
    /// Its materials.
    pub materials: Vec<Material>,
    /// Its decoded textures.
    pub textures: Vec<Texture>,
    /// KHR_lights_punctual lights in world space.
    pub lights: Vec<PunctualLight>,
    /// Its cameras (world space).
    pub cameras: Vec<Camera>,
    /// The environment map, if any.
    pub env: Option<EnvMap>,
    /// What the importer could not render.
    pub report: ImportReport,
    /// Node hierarchy (for animation), and the animations.
    pub nodes: Vec<animation::Node>,
    /// The animations.
    pub animations: Vec<animation::Animation>,
    /// Where this scene's origin lies in the coordinates of its file: every
    /// position here (instances, cameras, lights) is relative to it. The
    /// importer composes the file's node transforms in double precision and
    /// moves the origin to the scene's centre when the scene lies far from
    /// the file's origin (geospatial tiles, a model placed kilometres away),
    /// so that single precision keeps the scene's own detail; zero otherwise.
    pub origin: glam::DVec3,
}

/// The origin that keeps a scene of bounds (min, max) precise in f32: its
/// centre when that lies further from the coordinates' origin than twice
/// the scene's radius (the float precision there is then much coarser than
/// the scene needs), else zero, which leaves every ordinary scene's numbers
/// untouched. The importer's [`Scene::origin`] and the GPU's render origin
/// both follow it.
pub(crate) fn far_origin(min: glam::DVec3, max: glam::DVec3) -> glam::DVec3 {
    let centre = 0.5 * (min + max);
    let radius = 0.5 * (max - min).length();
    if centre.length() > 2.0 * radius {
        centre
    } else {
        glam::DVec3::ZERO
    }
}

/// 64-bit FNV-1a, fed in pieces (a cache key, not a cryptographic hash).
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a(pub u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Feeds `bytes`, then their length (so that pieces cannot run together).
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes.iter().chain(&(bytes.len() as u64).to_le_bytes()) {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
}

impl Scene {
    /// A hash of everything that decides what the scene looks like: geometry,
    /// instances, materials, textures, lights, cameras and the environment
    /// map (not its name or import warnings). Two scenes with equal hashes
    /// render the same image for the same settings.
    pub fn content_hash(&self) -> u64 {
        let mut h = Fnv1a::default();
        for m in &self.meshes {
            for p in &m.primitives {
                h.write(bytemuck::cast_slice(&p.vertices));
                h.write(bytemuck::cast_slice(&p.indices));
                h.write(&p.material.to_le_bytes());
            }
        }
        for i in &self.instances {
            h.write(&i.mesh.to_le_bytes());
            h.write(bytemuck::cast_slice(&i.transform.to_cols_array()));
        }
        h.write(bytemuck::cast_slice(&self.origin.to_array()));
        for m in &self.materials {
            h.write(
                format!(
                    "{:?}",
                    Material {
                        name: String::new(),
                        ..m.clone()
                    }
                )
                .as_bytes(),
            );
        }
        for t in &self.textures {
            h.write(&t.width.to_le_bytes());
            h.write(&t.height.to_le_bytes());
            h.write(&t.rgba8);
            h.write(format!("{:?} {:?}", t.srgb, t.sampler).as_bytes());
        }
        h.write(format!("{:?}", self.lights).as_bytes());
        for c in &self.cameras {
            h.write(format!("{:?} {:?} {:?} {}", c.position, c.forward, c.up, c.yfov).as_bytes());
        }
        if let Some(env) = &self.env {
            h.write(&env.width.to_le_bytes());
            h.write(&env.height.to_le_bytes());
            h.write(bytemuck::cast_slice(&env.texels));
        }
        h.0
    }

    /// Triangles of all instances.
    pub fn triangle_count(&self) -> usize {
        self.instances
            .iter()
            .map(|i| self.meshes[i.mesh].triangle_count())
            .sum()
    }

    /// World-space bounds of all instances; None for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for inst in &self.instances {
            for p in &self.meshes[inst.mesh].primitives {
                for v in &p.vertices {
                    let w = inst.transform.transform_point3(Vec3::from(v.position));
                    min = min.min(w);
                    max = max.max(w);
                }
            }
        }
        (min.x <= max.x).then_some((min, max))
    }

    /// The camera to render with: index `n`, else the first one, else one framing the bounds.
    pub fn camera(&self, index: Option<usize>) -> SceneResult<Camera> {
        match index {
            Some(i) => self.cameras.get(i).cloned().ok_or(SceneError::CameraIndex {
                index: i,
                count: self.cameras.len(),
            }),
            None => match self.cameras.first() {
                Some(c) => Ok(c.clone()),
                None => {
                    let (min, max) = self.bounds().ok_or(SceneError::Empty)?;
                    Ok(Camera::framing(min, max))
                }
            },
        }
    }

    /// World transform of every instance at time `t` (seconds) of the first
    /// animation; instances without a node keep their transform.
    pub fn instance_transforms_at(&self, t: f32) -> Vec<Mat4> {
        if !self.is_animated() {
            return self.instances.iter().map(|i| i.transform).collect();
        }
        // Animated node transforms are in the file's coordinates.
        let to_origin = Mat4::from_translation(-self.origin.as_vec3());
        let world: Vec<Mat4> = animation::world_transforms(&self.nodes, self.animations.first(), t)
            .into_iter()
            .map(|m| to_origin * m)
            .collect();
        self.instances
            .iter()
            .map(|i| {
                i.node
                    .and_then(|n| world.get(n).copied())
                    .unwrap_or(i.transform)
            })
            .collect()
    }

    /// Whether it has an animation with any channel.
    pub fn is_animated(&self) -> bool {
        self.animations.iter().any(|a| !a.channels.is_empty())
    }

    /// Whether any instanced primitive's material emits.
    pub fn has_emissive_triangles(&self) -> bool {
        self.instances.iter().any(|i| {
            self.meshes[i.mesh]
                .primitives
                .iter()
                .any(|p| self.materials[p.material as usize].is_emissive())
        })
    }

    /// A human-readable summary of what was imported.
    pub fn summary(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let emissive = self.materials.iter().filter(|m| m.is_emissive()).count();
        let masked = self
            .materials
            .iter()
            .filter(|m| m.alpha_mode != AlphaMode::Opaque)
            .count();
        let _ = writeln!(s, "scene: {}", self.name);
        let _ = writeln!(
            s,
            "meshes: {} ({} primitives)",
            self.meshes.len(),
            self.meshes
                .iter()
                .map(|m| m.primitives.len())
                .sum::<usize>()
        );
        let _ = writeln!(s, "instances: {}", self.instances.len());
        let _ = writeln!(s, "triangles: {}", self.triangle_count());
        let _ = writeln!(
            s,
            "materials: {} ({} emissive, {} alpha-masked/blended)",
            self.materials.len(),
            emissive,
            masked
        );
        let texels: u64 = self
            .textures
            .iter()
            .map(|t| t.width as u64 * t.height as u64)
            .sum();
        let _ = writeln!(
            s,
            "textures: {} ({:.1} Mtexels)",
            self.textures.len(),
            texels as f64 / 1e6
        );
        let (p, sp, d) = self
            .lights
            .iter()
            .fold((0, 0, 0), |(p, s, d), l| match l.kind {
                LightKind::Point => (p + 1, s, d),
                LightKind::Spot { .. } => (p, s + 1, d),
                LightKind::Directional => (p, s, d + 1),
            });
        let _ = writeln!(
            s,
            "punctual lights: {} (point {p}, spot {sp}, directional {d})",
            self.lights.len()
        );
        let lighting = self.lighting();
        let _ = writeln!(
            s,
            "lit by: {}{}",
            lighting.describe(),
            if lighting.lights_the_scene() {
                ""
            } else {
                " (not enough: renders get the default sky)"
            }
        );
        let _ = writeln!(s, "cameras: {}", self.cameras.len());
        for a in &self.animations {
            let _ = writeln!(
                s,
                "animation '{}': {} channels, {:.2} s",
                a.name,
                a.channels.len(),
                a.duration()
            );
        }
        for (i, c) in self.cameras.iter().enumerate() {
            let _ = writeln!(
                s,
                "  camera {i} '{}': position {:.3?}, forward {:.3?}, yfov {:.2} deg",
                c.name,
                c.position.to_array(),
                c.forward.to_array(),
                c.yfov.to_degrees()
            );
        }
        if let Some((min, max)) = self.bounds() {
            let _ = writeln!(
                s,
                "bounds: {:.3?} .. {:.3?}",
                min.to_array(),
                max.to_array()
            );
        }
        if let Some(env) = &self.env {
            let _ = writeln!(s, "environment: {}x{}", env.width, env.height);
        }
        let _ = writeln!(s, "features: {}", self.features().names());
        if !self.report.extensions_used.is_empty() {
            let used: Vec<String> = self
                .report
                .extensions_used
                .iter()
                .map(|e| {
                    if SUPPORTED_EXTENSIONS.contains(&e.as_str()) {
                        e.clone()
                    } else {
                        format!("{e} (not implemented, ignored)")
                    }
                })
                .collect();
            let _ = writeln!(s, "extensions used: {}", used.join(", "));
        }
        if self.report.warnings.is_empty() {
            let _ = writeln!(s, "unsupported features: none");
        } else {
            let _ = writeln!(s, "unsupported features / warnings:");
            for w in &self.report.warnings {
                let _ = writeln!(s, "  - {w}");
            }
        }
        s
    }
}
