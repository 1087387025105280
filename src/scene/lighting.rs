//! What lights a scene, and whether it needs the default sky: most glTF
//! models carry no lights (they expect the viewer to light them), and an
//! emissive visor or a lit screen does not light a model either.
use super::{envmap, Material, Scene, Texture};
use glam::Vec3;
use std::collections::HashMap;

/// Emitters light a scene noticeably where the lamps among them (emitters
/// brighter than [`LAMP_RADIANCE`]), their power spread over the scene's whole
/// surface, would give a white Lambertian surface at least this radiance
/// (renderer units: 1.0 saturates at exposure 0). The Cornell box's ceiling
/// light (radiance 12.5) gives 0.088; Khronos' EmissiveStrengthTest 0.196.
pub const NOTICEABLE_EMITTER_RADIANCE: f64 = 0.02;

/// An emitter brighter than a white surface in full sun at exposure 0 is a
/// lamp; dimmer ones are glowing surfaces (screens, labels, DamagedHelmet's
/// visor at 0.003, ClearCoatTest's labels at 0.90) that light nothing much.
pub const LAMP_RADIANCE: f64 = 1.0;

/// What a scene brings to light itself.
#[derive(Clone, Debug, PartialEq)]
pub struct Lighting {
    /// KHR_lights_punctual lights.
    pub punctual_lights: usize,
    /// Emissive materials used by some instance.
    pub emissive_materials: usize,
    /// Emissive triangles (instanced).
    pub emissive_triangles: usize,
    /// The emitters' power spread over the scene's surface area: emitted
    /// radiance × area (both sides where double-sided) over the total area,
    /// the mean radiance a white Lambertian scene would reflect if all the
    /// emitted light landed on it evenly.
    pub emitter_radiance: f64,
    /// The largest emitted radiance (luminance) of an emissive material.
    pub brightest_emitter: f64,
    /// [`Self::emitter_radiance`] counting only the lamps (emitters brighter
    /// than [`LAMP_RADIANCE`]).
    pub lamp_radiance: f64,
    /// An environment map is set.
    pub environment: bool,
}

impl Lighting {
    /// Whether the scene lights itself: a punctual light, an environment, or
    /// lamps giving at least [`NOTICEABLE_EMITTER_RADIANCE`].
    pub fn lights_the_scene(&self) -> bool {
        self.punctual_lights > 0
            || self.environment
            || self.lamp_radiance >= NOTICEABLE_EMITTER_RADIANCE
    }

    /// A short description, e.g. "2 punctual lights, 1 emissive material (12 triangles)".
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.punctual_lights > 0 {
            parts.push(plural(self.punctual_lights, "punctual light"));
        }
        if self.emissive_materials > 0 {
            parts.push(format!(
                "{} ({}, radiance up to {:.2}, {:.3} spread over the scene)",
                plural(self.emissive_materials, "emissive material"),
                plural(self.emissive_triangles, "triangle"),
                self.brightest_emitter,
                self.emitter_radiance
            ));
        }
        if self.environment {
            parts.push("the environment map".to_string());
        }
        if parts.is_empty() {
            "nothing".to_string()
        } else {
            parts.join(", ")
        }
    }
}

fn plural(n: usize, what: &str) -> String {
    format!("{n} {what}{}", if n == 1 { "" } else { "s" })
}

impl Texture {
    /// The mean of its texels, linear (sRGB-decoded where colour data).
    pub fn average_linear(&self) -> Vec3 {
        let mut sum = [0f64; 3];
        let n = (self.rgba8.len() / 4).max(1) as f64;
        for px in self.rgba8.chunks_exact(4) {
            for c in 0..3 {
                sum[c] += if self.srgb {
                    crate::image_io::srgb_to_linear(px[c] as f32 / 255.0) as f64
                } else {
                    px[c] as f64 / 255.0
                };
            }
        }
        Vec3::new(
            (sum[0] / n) as f32,
            (sum[1] / n) as f32,
            (sum[2] / n) as f32,
        )
    }
}

impl Scene {
    /// The luminance `material` emits: its emissive factor times its emissive
    /// texture's mean, 0 for a material that emits nothing. `averages` caches
    /// the texture means by texture index across calls.
    pub(crate) fn emitted_luminance(
        &self,
        material: &Material,
        averages: &mut HashMap<u32, Vec3>,
    ) -> f64 {
        if !material.is_emissive() {
            return 0.0;
        }
        let avg = material.emissive_texture.map_or(Vec3::ONE, |t| {
            *averages.entry(t.texture).or_insert_with(|| {
                self.textures
                    .get(t.texture as usize)
                    .map_or(Vec3::ONE, Texture::average_linear)
            })
        });
        envmap::luminance((material.emissive * avg).extend(1.0).to_array()) as f64
    }

    /// What lights it (see [`Lighting`]).
    pub fn lighting(&self) -> Lighting {
        let mut total_area = 0f64;
        let mut emitted = 0f64;
        let mut emissive_triangles = 0;
        let mut brightest = 0f64;
        let mut lamps = 0f64;
        let mut emissive_materials = std::collections::HashSet::new();
        let mut averages = HashMap::new();
        for inst in &self.instances {
            let Some(mesh) = self.meshes.get(inst.mesh) else {
                continue;
            };
            for prim in &mesh.primitives {
                let Some(material) = self.materials.get(prim.material as usize) else {
                    continue;
                };
                let radiance = self.emitted_luminance(material, &mut averages);
                let sides = if material.double_sided { 2.0 } else { 1.0 };
                for tri in prim.indices.chunks_exact(3) {
                    let p = |k: usize| {
                        prim.vertices.get(tri[k] as usize).map_or(Vec3::ZERO, |v| {
                            inst.transform.transform_point3(Vec3::from(v.position))
                        })
                    };
                    let area = 0.5 * (p(1) - p(0)).cross(p(2) - p(0)).length() as f64;
                    if !area.is_finite() {
                        continue;
                    }
                    total_area += area;
                    if radiance > 0.0 {
                        brightest = brightest.max(radiance);
                        emitted += radiance * area * sides;
                        if radiance > LAMP_RADIANCE {
                            lamps += radiance * area * sides;
                        }
                        emissive_triangles += 1;
                        emissive_materials.insert(prim.material);
                    }
                }
            }
        }
        Lighting {
            punctual_lights: self.lights.len(),
            emissive_materials: emissive_materials.len(),
            emissive_triangles,
            emitter_radiance: emitted / total_area.max(f64::MIN_POSITIVE),
            lamp_radiance: lamps / total_area.max(f64::MIN_POSITIVE),
            brightest_emitter: brightest,
            environment: self.env.is_some(),
        }
    }
}
