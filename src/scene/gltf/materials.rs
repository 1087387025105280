//! Materials and textures: the metallic-roughness model with the KHR
//! material extensions, KHR_texture_transform, the spec-gloss conversion,
//! and images decoded once per glTF image.
use super::*;
use crate::scene::{
    AlphaMode, Material, SamplerDesc, SceneError, SceneResult, Texture, TextureRef, WrapMode,
    IDENTITY_UV_TRANSFORM,
};
use glam::{Vec3, Vec4};
use std::collections::HashMap;

pub(super) fn wrap(mode: gltf::texture::WrappingMode) -> WrapMode {
    match mode {
        gltf::texture::WrappingMode::ClampToEdge => WrapMode::ClampToEdge,
        gltf::texture::WrappingMode::MirroredRepeat => WrapMode::MirroredRepeat,
        gltf::texture::WrappingMode::Repeat => WrapMode::Repeat,
    }
}

pub(super) fn sampler_desc(s: &gltf::texture::Sampler) -> SamplerDesc {
    let (min_linear, mipmaps, mip_linear) = match s.min_filter() {
        Some(gltf::texture::MinFilter::Nearest) => (false, false, false),
        Some(gltf::texture::MinFilter::Linear) => (true, false, false),
        Some(gltf::texture::MinFilter::NearestMipmapNearest) => (false, true, false),
        Some(gltf::texture::MinFilter::LinearMipmapNearest) => (true, true, false),
        Some(gltf::texture::MinFilter::NearestMipmapLinear) => (false, true, true),
        Some(gltf::texture::MinFilter::LinearMipmapLinear) | None => (true, true, true),
    };
    SamplerDesc {
        wrap_s: wrap(s.wrap_s()),
        wrap_t: wrap(s.wrap_t()),
        mag_linear: !matches!(s.mag_filter(), Some(gltf::texture::MagFilter::Nearest)),
        min_linear,
        mip_linear,
        mipmaps,
    }
}

/// A texture reference's KHR_texture_transform, as a row-major 2x3 matrix
/// (T * R * S, with R = [[cos, sin], [-sin, cos]]) and its texCoord override.
#[derive(Clone, Copy)]
pub(super) struct UvTransform {
    matrix: [f32; 6],
    texcoord: Option<u32>,
}

impl UvTransform {
    const IDENTITY: UvTransform = UvTransform {
        matrix: IDENTITY_UV_TRANSFORM,
        texcoord: None,
    };

    fn new(offset: [f32; 2], rotation: f32, scale: [f32; 2], texcoord: Option<u32>) -> Self {
        let [ox, oy] = offset;
        let [sx, sy] = scale;
        let (s, c) = rotation.sin_cos();
        Self {
            matrix: [c * sx, s * sy, ox, -s * sx, c * sy, oy],
            texcoord,
        }
    }

    fn of(t: Option<gltf::texture::TextureTransform>) -> Self {
        t.map_or(Self::IDENTITY, |t| {
            Self::new(t.offset(), t.rotation(), t.scale(), t.tex_coord())
        })
    }

    /// From a textureInfo's raw `extensions` object (extensions the gltf
    /// crate does not parse, such as KHR_materials_clearcoat).
    fn of_json(info: &serde_json::Value) -> Self {
        let Some(t) = info.pointer("/extensions/KHR_texture_transform") else {
            return Self::IDENTITY;
        };
        let pair = |key: &str, default: [f32; 2]| -> [f32; 2] {
            match t.get(key).and_then(|v| v.as_array()) {
                Some(a) if a.len() == 2 => {
                    [0, 1].map(|i| a[i].as_f64().map_or(f32::NAN, |v| v as f32))
                }
                Some(_) => [f32::NAN; 2],
                None => default,
            }
        };
        let rotation = t
            .get("rotation")
            .map_or(0.0, |v| v.as_f64().map_or(f32::NAN, |v| v as f32));
        let texcoord = t
            .get("texCoord")
            .and_then(|v| v.as_u64())
            .map(|v| v.min(u32::MAX as u64) as u32);
        Self::new(
            pair("offset", [0.0; 2]),
            rotation,
            pair("scale", [1.0; 2]),
            texcoord,
        )
    }
}

/// A typed textureInfo as `texture_ref` takes it.
pub(super) fn typed(i: gltf::texture::Info<'_>) -> (gltf::Texture<'_>, u32, UvTransform) {
    let tr = UvTransform::of(i.texture_transform());
    (i.texture(), i.tex_coord(), tr)
}

/// What texture references resolve against while the materials are imported.
pub(super) struct TextureSources<'a> {
    pub(super) doc: &'a gltf::Document,
    pub(super) buffers: &'a [Vec<u8>],
    pub(super) textures: Vec<Texture>,
    /// (glTF texture, sRGB) -> our texture index.
    pub(super) texture_map: HashMap<(usize, bool), u32>,
    /// glTF image -> decoded RGBA8, shared by its textures.
    pub(super) image_cache: HashMap<usize, (u32, u32, std::sync::Arc<Vec<u8>>)>,
}

impl Importer {
    pub(super) fn texture_ref(
        &mut self,
        material: usize,
        name: &str,
        slot: &str,
        (texture, texcoord, transform): (gltf::Texture, u32, UvTransform),
        srgb: bool,
        src: &mut TextureSources,
    ) -> SceneResult<TextureRef> {
        let mut texcoord = transform.texcoord.unwrap_or(texcoord);
        let m = transform.matrix;
        if !finite(&m) {
            return Err(SceneError::Material {
                path: self.path.clone(),
                index: material,
                name: name.into(),
                reason: format!("{slot}: KHR_texture_transform has non-finite or malformed values"),
            });
        }
        if texcoord > 1 {
            self.warn(format!(
                "material {material} '{name}': {slot} uses TEXCOORD_{texcoord}; only sets 0 and 1 are imported, using 0"
            ));
            texcoord = 0;
        }
        let key = (texture.index(), srgb);
        let index = if let Some(i) = src.texture_map.get(&key) {
            *i
        } else {
            let image = texture.source();
            let (w, h, data) = match src.image_cache.get(&image.index()) {
                Some(v) => v.clone(),
                None => {
                    let v = self.decode_image(&image, src.buffers)?;
                    src.image_cache.insert(image.index(), v.clone());
                    v
                }
            };
            let sampler = sampler_desc(&texture.sampler());
            src.textures.push(Texture {
                name: image.name().unwrap_or("").to_string(),
                width: w,
                height: h,
                rgba8: (*data).clone(),
                srgb,
                sampler,
            });
            let i = src.textures.len() as u32 - 1;
            src.texture_map.insert(key, i);
            i
        };
        Ok(TextureRef {
            texture: index,
            texcoord,
            transform: m,
        })
    }

    pub(super) fn decode_image(
        &self,
        image: &gltf::Image,
        buffers: &[Vec<u8>],
    ) -> SceneResult<(u32, u32, std::sync::Arc<Vec<u8>>)> {
        let ierr = |reason: String| SceneError::Image {
            path: self.path.clone(),
            index: image.index(),
            reason,
        };
        let bytes: Vec<u8> = match image.source() {
            gltf::image::Source::View { view, .. } => {
                let range = view.offset()..view.offset().saturating_add(view.length());
                buffers
                    .get(view.buffer().index())
                    .and_then(|b| b.get(range))
                    .ok_or_else(|| {
                        ierr(format!(
                            "bufferView {} (offset {}, length {}) lies outside its buffer",
                            view.index(),
                            view.offset(),
                            view.length()
                        ))
                    })?
                    .to_vec()
            }
            gltf::image::Source::Uri { uri, .. } => self
                .read_uri(uri)
                .map_err(|r| ierr(format!("'{}': {r}", short(uri))))?,
        };
        let reader = image::ImageReader::new(std::io::Cursor::new(&bytes))
            .with_guessed_format()
            .map_err(|e| ierr(format!("cannot read: {e}")))?;
        let (w, h) = reader
            .into_dimensions()
            .map_err(|e| ierr(format!("cannot decode: {e}")))?;
        if w == 0 || h == 0 || w as u64 * h as u64 > MAX_TEXTURE_TEXELS {
            return Err(ierr(format!("size {w}x{h} is empty or too large")));
        }
        let img =
            image::load_from_memory(&bytes).map_err(|e| ierr(format!("cannot decode: {e}")))?;
        let rgba = img.into_rgba8();
        Ok((
            rgba.width(),
            rgba.height(),
            std::sync::Arc::new(rgba.into_raw()),
        ))
    }

    pub(super) fn material(
        &mut self,
        index: usize,
        m: &gltf::Material,
        src: &mut TextureSources,
    ) -> SceneResult<Material> {
        let name = m.name().unwrap_or("").to_string();
        MaterialReader {
            importer: self,
            src,
            index,
            name,
        }
        .read(m)
    }

    /// Converts a specular-glossiness material; textured ones are baked
    /// texel by texel into a base-colour and a metallic-roughness texture.
    #[allow(clippy::type_complexity)]
    pub(super) fn spec_gloss(
        &mut self,
        index: usize,
        name: &str,
        sg: &gltf::material::PbrSpecularGlossiness,
        buffers: &[Vec<u8>],
        textures: &mut Vec<Texture>,
    ) -> SceneResult<(Vec4, f32, f32, Option<TextureRef>, Option<TextureRef>)> {
        use super::spec_gloss::{convert, srgb_decode, srgb_encode};
        let df = Vec4::from(sg.diffuse_factor());
        let sf = Vec3::from(sg.specular_factor());
        let gf = sg.glossiness_factor();
        if !finite(&df.to_array()) || !finite(&sf.to_array()) || !gf.is_finite() {
            return Err(SceneError::Material {
                path: self.path.clone(),
                index,
                name: name.into(),
                reason: "non-finite specular-glossiness factor".into(),
            });
        }
        let dt = sg.diffuse_texture();
        let st = sg.specular_glossiness_texture();
        if dt.is_none() && st.is_none() {
            let (b, m, r) = convert(df.truncate(), sf, gf);
            return Ok((b.extend(df.w), m, r, None, None));
        }
        let d_img = match &dt {
            Some(i) => Some(self.decode_image(&i.texture().source(), buffers)?),
            None => None,
        };
        let s_img = match &st {
            Some(i) => Some(self.decode_image(&i.texture().source(), buffers)?),
            None => None,
        };
        let lead = dt
            .as_ref()
            .or(st.as_ref())
            .map(|i| (i.texture(), i.tex_coord(), i.texture_transform()));
        let Some((lead_tex, texcoord, transform)) = lead else {
            unreachable!("one of the textures exists")
        };
        if let (Some(a), Some(b)) = (&dt, &st) {
            if a.tex_coord() != b.tex_coord() {
                self.warn(format!("material {index} '{name}': spec-gloss textures use different texcoords; the diffuse one is used"));
            }
        }
        let (w, h) = d_img
            .as_ref()
            .or(s_img.as_ref())
            .map(|(w, h, _)| (*w, *h))
            .unwrap_or((1, 1));
        let fetch = |img: &Option<(u32, u32, std::sync::Arc<Vec<u8>>)>,
                     x: u32,
                     y: u32|
         -> Option<[u8; 4]> {
            img.as_ref().map(|(iw, ih, data)| {
                // Nearest texel when the two textures differ in size.
                let sx = (x as u64 * *iw as u64 / w as u64) as usize;
                let sy = (y as u64 * *ih as u64 / h as u64) as usize;
                let o = (sy * *iw as usize + sx) * 4;
                [data[o], data[o + 1], data[o + 2], data[o + 3]]
            })
        };
        let mut base = Vec::with_capacity((w * h * 4) as usize);
        let mut mr = Vec::with_capacity((w * h * 4) as usize);
        for y in 0..h {
            for x in 0..w {
                let (d, alpha) = match fetch(&d_img, x, y) {
                    Some(p) => (
                        Vec3::new(srgb_decode(p[0]), srgb_decode(p[1]), srgb_decode(p[2]))
                            * df.truncate(),
                        p[3] as f32 / 255.0 * df.w,
                    ),
                    None => (df.truncate(), df.w),
                };
                let (s, g) = match fetch(&s_img, x, y) {
                    Some(p) => (
                        Vec3::new(srgb_decode(p[0]), srgb_decode(p[1]), srgb_decode(p[2])) * sf,
                        p[3] as f32 / 255.0 * gf,
                    ),
                    None => (sf, gf),
                };
                let (b, m, r) = convert(d, s, g);
                base.extend_from_slice(&[
                    srgb_encode(b.x),
                    srgb_encode(b.y),
                    srgb_encode(b.z),
                    (alpha.clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
                ]);
                mr.extend_from_slice(&[255, (r * 255.0 + 0.5) as u8, (m * 255.0 + 0.5) as u8, 255]);
            }
        }
        let sampler = sampler_desc(&lead_tex.sampler());
        let transform = UvTransform::of(transform);
        let tref = |t: u32| -> TextureRef {
            TextureRef {
                texture: t,
                texcoord: transform.texcoord.unwrap_or(texcoord),
                transform: transform.matrix,
            }
        };
        textures.push(Texture {
            name: format!("{name} (base colour from spec-gloss)"),
            width: w,
            height: h,
            rgba8: base,
            srgb: true,
            sampler,
        });
        let bt = tref(textures.len() as u32 - 1);
        textures.push(Texture {
            name: format!("{name} (metal-rough from spec-gloss)"),
            width: w,
            height: h,
            rgba8: mr,
            srgb: false,
            sampler,
        });
        let mt = tref(textures.len() as u32 - 1);
        Ok((Vec4::ONE, 1.0, 1.0, Some(bt), Some(mt)))
    }
}

/// One material's import: the importer, the texture sources, and the
/// material's index and name, which its errors and texture references name.
struct MaterialReader<'i, 's, 'd> {
    importer: &'i mut Importer,
    src: &'s mut TextureSources<'d>,
    index: usize,
    name: String,
}

/// The textures of the core metallic-roughness model.
struct CoreTextures {
    base_color: Option<TextureRef>,
    metallic_roughness: Option<TextureRef>,
    normal: Option<TextureRef>,
    normal_scale: f32,
    emissive: Option<TextureRef>,
}

const CLEARCOAT: &str = "KHR_materials_clearcoat";
const SHEEN: &str = "KHR_materials_sheen";
const IRIDESCENCE: &str = "KHR_materials_iridescence";
const ANISOTROPY: &str = "KHR_materials_anisotropy";

impl MaterialReader<'_, '_, '_> {
    /// The material, its factors checked and its textures resolved.
    fn read(mut self, m: &gltf::Material) -> SceneResult<Material> {
        let pbr = m.pbr_metallic_roughness();
        let base = pbr.base_color_factor();
        let emissive = m.emissive_factor();
        let strength = m.emissive_strength().unwrap_or(1.0);
        let scalars = [
            pbr.metallic_factor(),
            pbr.roughness_factor(),
            strength,
            m.alpha_cutoff().unwrap_or(0.5),
        ];
        if !finite(&base) || !finite(&emissive) || !finite(&scalars) {
            return Err(self.error("non-finite factor".into()));
        }
        if strength < 0.0 || emissive.iter().any(|c| *c < 0.0) {
            return Err(self.error("negative emission".into()));
        }
        let core = self.core_textures(m)?;
        let (specular_texture, specular_color_texture) = match m.specular() {
            Some(sp) => (
                self.texture("specularTexture", sp.specular_texture().map(typed), false)?,
                self.texture(
                    "specularColorTexture",
                    sp.specular_color_texture().map(typed),
                    true,
                )?,
            ),
            None => (None, None),
        };
        let (transmission, transmission_texture) = self.transmission(m)?;
        let volume = self.volume(m)?;
        // Extensions the gltf crate does not parse are read from the JSON,
        // with the same range checks the typed ones get.
        let raw = m.extensions();
        let clearcoat = self.extension(raw, CLEARCOAT, Self::clearcoat)?;
        let sheen = self.extension(raw, SHEEN, Self::sheen)?;
        let iridescence = self.extension(raw, IRIDESCENCE, Self::iridescence)?;
        let anisotropy = self.extension(raw, ANISOTROPY, Self::anisotropy)?;
        let specular_color = m.specular().map_or(Vec3::ONE, |s| {
            let c = Vec3::from(s.specular_color_factor());
            if c.is_finite() {
                c.max(Vec3::ZERO)
            } else {
                Vec3::ONE
            }
        });
        let ior = self.ior(m);
        if m.occlusion_texture().is_some() {
            self.importer
                .warn("occlusionTexture is ignored (a path tracer computes occlusion)".into());
        }
        let mut base_color = Vec4::from(base);
        let mut metallic = pbr.metallic_factor().clamp(0.0, 1.0);
        let mut roughness = pbr.roughness_factor().clamp(0.0, 1.0);
        let (mut base_color_texture, mut metallic_roughness_texture) =
            (core.base_color, core.metallic_roughness);
        if let Some(sg) = m.pbr_specular_glossiness() {
            let src = &mut *self.src;
            let converted = self.importer.spec_gloss(
                self.index,
                &self.name,
                &sg,
                src.buffers,
                &mut src.textures,
            )?;
            (base_color, metallic, roughness) = (converted.0, converted.1, converted.2);
            (base_color_texture, metallic_roughness_texture) = (converted.3, converted.4);
        }
        let alpha_mode = match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => AlphaMode::Mask,
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        };
        Ok(Material {
            name: self.name,
            base_color,
            base_color_texture,
            metallic,
            roughness,
            metallic_roughness_texture,
            normal_texture: core.normal,
            normal_scale: core.normal_scale,
            emissive: Vec3::from(emissive) * strength,
            emissive_texture: core.emissive,
            alpha_mode,
            alpha_cutoff: m.alpha_cutoff().unwrap_or(0.5),
            double_sided: m.double_sided(),
            specular: m
                .specular()
                .map_or(1.0, |s| s.specular_factor().clamp(0.0, 1.0)),
            specular_color,
            specular_texture,
            specular_color_texture,
            ior,
            clearcoat,
            sheen,
            iridescence,
            anisotropy,
            transmission,
            transmission_texture,
            volume,
            unlit: m.unlit(),
        })
    }

    fn error(&self, reason: String) -> SceneError {
        SceneError::Material {
            path: self.importer.path.clone(),
            index: self.index,
            name: self.name.clone(),
            reason,
        }
    }

    /// The texture a material slot names, when it names one.
    fn texture(
        &mut self,
        slot: &str,
        info: Option<(gltf::Texture, u32, UvTransform)>,
        srgb: bool,
    ) -> SceneResult<Option<TextureRef>> {
        info.map(|info| {
            self.importer
                .texture_ref(self.index, &self.name, slot, info, srgb, self.src)
        })
        .transpose()
    }

    /// Extension `name` of the material's JSON `extensions`, read by `read`;
    /// its default (off) when the material does not use it.
    fn extension<T: Default>(
        &mut self,
        extensions: Option<&serde_json::Map<String, serde_json::Value>>,
        name: &str,
        read: fn(&mut Self, &serde_json::Value) -> SceneResult<T>,
    ) -> SceneResult<T> {
        match extensions.and_then(|e| e.get(name)) {
            None => Ok(T::default()),
            Some(object) => read(self, object),
        }
    }

    /// A number of an extension's JSON object (`default` when absent).
    fn number(
        &self,
        ext: &str,
        obj: &serde_json::Value,
        key: &str,
        default: f32,
    ) -> SceneResult<f32> {
        match obj.get(key) {
            None => Ok(default),
            Some(v) => match v.as_f64() {
                Some(x) if x.is_finite() => Ok(x as f32),
                _ => Err(self.error(format!("{ext} {key} is not a finite number"))),
            },
        }
    }

    /// A texture info of an extension's JSON object (None when absent).
    fn json_texture(
        &mut self,
        ext: &str,
        obj: &serde_json::Value,
        key: &str,
        srgb: bool,
    ) -> SceneResult<Option<TextureRef>> {
        let Some(info) = obj.get(key) else {
            return Ok(None);
        };
        let doc = self.src.doc;
        let t = info
            .get("index")
            .and_then(|v| v.as_u64())
            .and_then(|i| doc.textures().nth(i as usize))
            .ok_or_else(|| self.error(format!("{ext} {key} names no texture")))?;
        let texcoord = info.get("texCoord").and_then(|v| v.as_u64()).unwrap_or(0);
        let transform = UvTransform::of_json(info);
        let texcoord = texcoord.min(u32::MAX as u64) as u32;
        self.texture(key, Some((t, texcoord, transform)), srgb)
    }

    fn core_textures(&mut self, m: &gltf::Material) -> SceneResult<CoreTextures> {
        let pbr = m.pbr_metallic_roughness();
        let normal = m.normal_texture();
        let normal_scale = normal.as_ref().map_or(1.0, |n| n.scale());
        Ok(CoreTextures {
            base_color: self.texture(
                "baseColorTexture",
                pbr.base_color_texture().map(typed),
                true,
            )?,
            metallic_roughness: self.texture(
                "metallicRoughnessTexture",
                pbr.metallic_roughness_texture().map(typed),
                false,
            )?,
            normal: self.texture(
                "normalTexture",
                normal.map(|n| (n.texture(), n.tex_coord(), UvTransform::IDENTITY)),
                false,
            )?,
            normal_scale,
            emissive: self.texture("emissiveTexture", m.emissive_texture().map(typed), true)?,
        })
    }

    /// KHR_materials_transmission: the factor, clamped to \[0, 1\], and its texture.
    fn transmission(&mut self, m: &gltf::Material) -> SceneResult<(f32, Option<TextureRef>)> {
        let Some(t) = m.transmission() else {
            return Ok((0.0, None));
        };
        let f = t.transmission_factor();
        if !f.is_finite() {
            return Err(
                self.error("KHR_materials_transmission transmissionFactor is not finite".into())
            );
        }
        let texture = self.texture(
            "transmissionTexture",
            t.transmission_texture().map(typed),
            false,
        )?;
        Ok((f.clamp(0.0, 1.0), texture))
    }

    /// KHR_materials_volume, where its thickness is positive.
    fn volume(&self, m: &gltf::Material) -> SceneResult<Option<crate::scene::Volume>> {
        let Some(v) = m.volume().filter(|v| v.thickness_factor() > 0.0) else {
            return Ok(None);
        };
        let c = Vec3::from(v.attenuation_color());
        let d = v.attenuation_distance();
        if !v.thickness_factor().is_finite() || !c.is_finite() || d.is_nan() || d <= 0.0 {
            return Err(self.error(
                "KHR_materials_volume: thicknessFactor and attenuationColor must be finite, attenuationDistance positive".into(),
            ));
        }
        Ok(Some(crate::scene::Volume {
            thickness: v.thickness_factor(),
            attenuation_color: c.clamp(Vec3::ZERO, Vec3::ONE),
            attenuation_distance: d,
        }))
    }

    /// KHR_materials_ior: 1.5 by default, at least 1, or exactly 0 (the
    /// extension's Fresnel term of 1: all light reflected); any other value
    /// is reported and replaced by the default.
    fn ior(&mut self, m: &gltf::Material) -> f32 {
        match m.ior() {
            None => 1.5,
            Some(v) if v.is_finite() && (v >= 1.0 || v == 0.0) => v,
            Some(v) => {
                let (index, name) = (self.index, &self.name);
                self.importer.warn(format!(
                    "material {index} '{name}': KHR_materials_ior ior {v} is neither 0 nor a finite value of at least 1; 1.5 is used"
                ));
                1.5
            }
        }
    }

    fn clearcoat(&mut self, cc: &serde_json::Value) -> SceneResult<crate::scene::Clearcoat> {
        let normal_scale = match cc.get("clearcoatNormalTexture") {
            Some(info) => self.number(CLEARCOAT, info, "scale", 1.0)?,
            None => 1.0,
        };
        Ok(crate::scene::Clearcoat {
            factor: self
                .number(CLEARCOAT, cc, "clearcoatFactor", 0.0)?
                .clamp(0.0, 1.0),
            texture: self.json_texture(CLEARCOAT, cc, "clearcoatTexture", false)?,
            roughness: self
                .number(CLEARCOAT, cc, "clearcoatRoughnessFactor", 0.0)?
                .clamp(0.0, 1.0),
            roughness_texture: self.json_texture(
                CLEARCOAT,
                cc,
                "clearcoatRoughnessTexture",
                false,
            )?,
            normal_texture: self.json_texture(CLEARCOAT, cc, "clearcoatNormalTexture", false)?,
            normal_scale,
        })
    }

    fn sheen(&mut self, sh: &serde_json::Value) -> SceneResult<crate::scene::Sheen> {
        let color = match sh.get("sheenColorFactor") {
            None => Vec3::ZERO,
            Some(v) => {
                let c: Option<Vec<f32>> = v.as_array().filter(|a| a.len() == 3).map(|a| {
                    a.iter()
                        .map(|x| x.as_f64().map_or(f32::NAN, |x| x as f32))
                        .collect()
                });
                match c {
                    Some(c) if finite(&c) => {
                        Vec3::new(c[0], c[1], c[2]).clamp(Vec3::ZERO, Vec3::ONE)
                    }
                    _ => {
                        return Err(self.error(format!(
                            "{SHEEN} sheenColorFactor is not three finite numbers"
                        )))
                    }
                }
            }
        };
        Ok(crate::scene::Sheen {
            color,
            color_texture: self.json_texture(SHEEN, sh, "sheenColorTexture", true)?,
            roughness: self
                .number(SHEEN, sh, "sheenRoughnessFactor", 0.0)?
                .clamp(0.0, 1.0),
            roughness_texture: self.json_texture(SHEEN, sh, "sheenRoughnessTexture", false)?,
        })
    }

    fn anisotropy(&mut self, an: &serde_json::Value) -> SceneResult<crate::scene::Anisotropy> {
        Ok(crate::scene::Anisotropy {
            strength: self
                .number(ANISOTROPY, an, "anisotropyStrength", 0.0)?
                .clamp(0.0, 1.0),
            rotation: self.number(ANISOTROPY, an, "anisotropyRotation", 0.0)?,
            texture: self.json_texture(ANISOTROPY, an, "anisotropyTexture", false)?,
        })
    }

    fn iridescence(&mut self, ir: &serde_json::Value) -> SceneResult<crate::scene::Iridescence> {
        let ior = self.number(IRIDESCENCE, ir, "iridescenceIor", 1.3)?;
        let thickness_min = self.number(IRIDESCENCE, ir, "iridescenceThicknessMinimum", 100.0)?;
        let thickness_max = self.number(IRIDESCENCE, ir, "iridescenceThicknessMaximum", 400.0)?;
        if ior < 1.0 {
            return Err(self.error(format!("{IRIDESCENCE} iridescenceIor {ior} is below 1")));
        }
        if thickness_min < 0.0 || thickness_max < 0.0 {
            return Err(self.error(format!(
                "{IRIDESCENCE} has a negative thickness ({thickness_min}, {thickness_max} nm)"
            )));
        }
        Ok(crate::scene::Iridescence {
            factor: self
                .number(IRIDESCENCE, ir, "iridescenceFactor", 0.0)?
                .clamp(0.0, 1.0),
            texture: self.json_texture(IRIDESCENCE, ir, "iridescenceTexture", false)?,
            ior,
            thickness_min,
            thickness_max,
            thickness_texture: self.json_texture(
                IRIDESCENCE,
                ir,
                "iridescenceThicknessTexture",
                false,
            )?,
        })
    }
}
