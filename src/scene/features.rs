//! Which effects a scene calls for, computed from the imported scene on the
//! CPU. The renderer compiles only these into its pipelines (specialization
//! constants), so a scene pays for nothing it does not use; `vk-denoise info`
//! prints the set.
use super::{AlphaMode, Material, Scene};

/// The effects present in a scene. Only materials that some instance's
/// primitive uses count.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Features {
    /// An environment map lights the scene.
    pub env_map: bool,
    /// KHR_lights_punctual lights.
    pub punctual_lights: bool,
    /// Emissive triangles (sampled by next-event estimation).
    pub emissive_triangles: bool,
    /// Any material reads a texture.
    pub textures: bool,
    /// Any material has a normal map.
    pub normal_maps: bool,
    /// Alpha-masked materials (alphaMode MASK).
    pub alpha_test: bool,
    /// Alpha-blended materials (alphaMode BLEND: stochastic coverage).
    pub alpha_blend: bool,
    /// Materials that may be perfect mirrors (metallic ≥ 0.99 and roughness
    /// at most 0.0447, or lowered to it by a texture): primary surface
    /// replacement can take them.
    pub mirrors: bool,
    /// Any material with a specular lobe (not pure Lambert): reflection,
    /// transmission or a coat.
    pub specular_lobes: bool,
    /// KHR_materials_transmission.
    pub transmission: bool,
    /// KHR_materials_volume.
    pub volume: bool,
    /// KHR_materials_clearcoat layers.
    pub clearcoat: bool,
    /// KHR_materials_sheen.
    pub sheen: bool,
    /// KHR_materials_iridescence.
    pub iridescence: bool,
    /// KHR_materials_anisotropy.
    pub anisotropy: bool,
    /// KHR_materials_unlit materials.
    pub unlit: bool,
    /// Animated nodes.
    pub animation: bool,
}

/// Roughness at or below which a metal counts as a mirror: alpha = r² ≤ 2e-3,
/// the real-time mode's perfect-mirror test.
const MIRROR_ROUGHNESS: f32 = 0.0447;

impl Features {
    /// Every feature on: what an unspecialised pipeline supports.
    pub const ALL: Features = Features {
        env_map: true,
        punctual_lights: true,
        emissive_triangles: true,
        textures: true,
        normal_maps: true,
        alpha_test: true,
        alpha_blend: true,
        mirrors: true,
        specular_lobes: true,
        transmission: true,
        volume: true,
        clearcoat: true,
        sheen: true,
        iridescence: true,
        anisotropy: true,
        unlit: true,
        animation: true,
    };

    /// Each feature with its name, in a fixed order (for `info` and reports).
    pub fn list(&self) -> [(&'static str, bool); 17] {
        [
            ("env map", self.env_map),
            ("punctual lights", self.punctual_lights),
            ("emissive triangles", self.emissive_triangles),
            ("textures", self.textures),
            ("normal maps", self.normal_maps),
            ("alpha test", self.alpha_test),
            ("alpha blend", self.alpha_blend),
            ("mirrors", self.mirrors),
            ("specular lobes", self.specular_lobes),
            ("transmission", self.transmission),
            ("volume", self.volume),
            ("clearcoat", self.clearcoat),
            ("sheen", self.sheen),
            ("iridescence", self.iridescence),
            ("anisotropy", self.anisotropy),
            ("unlit", self.unlit),
            ("animation", self.animation),
        ]
    }

    /// The names of the features present, comma-separated ("none" when empty).
    pub fn names(&self) -> String {
        let on: Vec<&str> = self
            .list()
            .iter()
            .filter(|(_, on)| *on)
            .map(|(n, _)| *n)
            .collect();
        if on.is_empty() {
            "none".into()
        } else {
            on.join(", ")
        }
    }
}

fn material_features(m: &Material, f: &mut Features) {
    if m.unlit {
        // Shown as its base colour (possibly textured); nothing else applies.
        f.unlit = true;
        f.textures |= m.base_color_texture.is_some();
        f.alpha_test |= m.alpha_mode == AlphaMode::Mask;
        f.alpha_blend |= m.alpha_mode == AlphaMode::Blend;
        return;
    }
    let coat = m.clearcoat.is_present();
    f.textures |= m.base_color_texture.is_some()
        || m.metallic_roughness_texture.is_some()
        || m.normal_texture.is_some()
        || m.emissive_texture.is_some()
        || m.specular_texture.is_some()
        || m.specular_color_texture.is_some()
        || (coat
            && (m.clearcoat.texture.is_some()
                || m.clearcoat.roughness_texture.is_some()
                || m.clearcoat.normal_texture.is_some()));
    f.normal_maps |= m.normal_texture.is_some() || (coat && m.clearcoat.normal_texture.is_some());
    f.clearcoat |= coat;
    let sheen = m.sheen.is_present();
    f.sheen |= sheen;
    f.textures |= sheen && (m.sheen.color_texture.is_some() || m.sheen.roughness_texture.is_some());
    let iridescent = m.iridescence.is_present();
    f.iridescence |= iridescent;
    f.textures |= iridescent
        && (m.iridescence.texture.is_some() || m.iridescence.thickness_texture.is_some());
    let transmissive = m.transmission > 0.0;
    f.transmission |= transmissive;
    f.volume |= transmissive && m.volume.is_some();
    f.textures |= transmissive && m.transmission_texture.is_some();
    f.alpha_test |= m.alpha_mode == AlphaMode::Mask;
    f.alpha_blend |= m.alpha_mode == AlphaMode::Blend;
    // Textures only scale the factors down (glTF multiplies them), so a
    // metal is a possible mirror when its factor is, or its roughness texture
    // can lower it there.
    f.mirrors |= m.metallic >= 0.99
        && (m.roughness <= MIRROR_ROUGHNESS || m.metallic_roughness_texture.is_some());
    f.specular_lobes |= m.metallic > 0.0
        || m.specular > 0.0
        || m.metallic_roughness_texture.is_some()
        || coat
        || transmissive;
    let anisotropic = m.anisotropy.is_present();
    f.anisotropy |= anisotropic;
    f.textures |= anisotropic && m.anisotropy.texture.is_some();
}

impl Scene {
    /// The effects this scene calls for.
    pub fn features(&self) -> Features {
        let mut f = Features {
            env_map: self.env.is_some(),
            punctual_lights: !self.lights.is_empty(),
            emissive_triangles: self.has_emissive_triangles(),
            animation: self.is_animated(),
            ..Default::default()
        };
        let mut used = vec![false; self.materials.len()];
        for inst in &self.instances {
            for p in &self.meshes[inst.mesh].primitives {
                if let Some(u) = used.get_mut(p.material as usize) {
                    *u = true;
                }
            }
        }
        for (m, _) in self.materials.iter().zip(&used).filter(|(_, u)| **u) {
            material_features(m, &mut f);
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::procedural::{plane, uv_sphere};
    use crate::scene::{EnvMap, Instance, TextureRef, IDENTITY_UV_TRANSFORM};
    use glam::{Mat4, Vec3};

    fn one_material(m: Material) -> Scene {
        Scene {
            meshes: vec![plane("floor", 1.0, 0)],
            instances: vec![Instance {
                mesh: 0,
                transform: Mat4::IDENTITY,
                name: "floor".into(),
                node: None,
            }],
            materials: vec![m],
            ..Default::default()
        }
    }

    #[test]
    fn the_cornell_box_needs_emission_and_specular_only() {
        let f = crate::scene::cornell::cornell_box().features();
        assert!(f.emissive_triangles && f.specular_lobes);
        assert!(!f.env_map && !f.textures && !f.normal_maps && !f.alpha_test && !f.mirrors);
        assert!(!f.animation && !f.transmission && !f.punctual_lights);
    }

    #[test]
    fn each_material_property_turns_its_feature_on() {
        let tex = Some(TextureRef {
            texture: 0,
            texcoord: 0,
            transform: IDENTITY_UV_TRANSFORM,
        });
        let lambert = Material::lambert("l", Vec3::splat(0.5));
        assert_eq!(
            one_material(lambert.clone()).features(),
            Features::default()
        );
        let f = |m: Material| one_material(m).features();
        assert!(f(Material::diffuse("d", Vec3::ONE)).specular_lobes);
        // Transmission is in the specular family even without a reflection lobe.
        let transmitter = f(Material {
            transmission: 1.0,
            ..lambert.clone()
        });
        assert!(transmitter.transmission && transmitter.specular_lobes);
        assert!(
            f(Material {
                normal_texture: tex,
                ..lambert.clone()
            })
            .normal_maps
        );
        assert!(
            f(Material {
                base_color_texture: tex,
                ..lambert.clone()
            })
            .textures
        );
        assert!(
            f(Material {
                alpha_mode: AlphaMode::Mask,
                ..lambert.clone()
            })
            .alpha_test
        );
        assert!(
            f(Material {
                alpha_mode: AlphaMode::Blend,
                ..lambert.clone()
            })
            .alpha_blend
        );
        let mirror = Material {
            metallic: 1.0,
            roughness: 0.0,
            ..lambert.clone()
        };
        assert!(f(mirror.clone()).mirrors);
        assert!(
            !f(Material {
                roughness: 0.2,
                ..mirror.clone()
            })
            .mirrors
        );
        assert!(
            f(Material {
                roughness: 0.2,
                metallic_roughness_texture: tex,
                ..mirror
            })
            .mirrors
        );
        let coated = Material {
            clearcoat: crate::scene::Clearcoat {
                factor: 0.5,
                normal_texture: tex,
                ..Default::default()
            },
            sheen: crate::scene::Sheen {
                color: Vec3::splat(0.5),
                ..Default::default()
            },
            ..lambert.clone()
        };
        let c = f(coated);
        assert!(c.clearcoat && c.sheen && !c.transmission && !c.volume && !c.iridescence);
        let film = f(Material {
            iridescence: crate::scene::Iridescence {
                factor: 1.0,
                thickness_texture: tex,
                ..Default::default()
            },
            ..lambert.clone()
        });
        assert!(film.iridescence && film.textures && !film.anisotropy);
        let brushed = f(Material {
            anisotropy: crate::scene::Anisotropy {
                strength: 0.8,
                ..Default::default()
            },
            ..lambert.clone()
        });
        assert!(brushed.anisotropy && !brushed.textures && !brushed.iridescence);
        // A film of factor 0 is no film, and its textures are not read.
        let no_film = f(Material {
            iridescence: crate::scene::Iridescence {
                factor: 0.0,
                thickness_texture: tex,
                ..Default::default()
            },
            ..lambert.clone()
        });
        assert!(!no_film.iridescence && !no_film.textures);
        assert!(c.normal_maps && c.textures && c.specular_lobes);
        // A coat of factor 0 is no coat, and its textures are not read.
        let uncoated = f(Material {
            clearcoat: crate::scene::Clearcoat {
                factor: 0.0,
                normal_texture: tex,
                ..Default::default()
            },
            ..lambert.clone()
        });
        assert!(!uncoated.clearcoat && !uncoated.normal_maps && !uncoated.textures);
        let unlit = f(Material {
            unlit: true,
            metallic_roughness_texture: tex,
            ..Material::diffuse("u", Vec3::ONE)
        });
        assert!(unlit.unlit && !unlit.specular_lobes && !unlit.textures);
        assert!(
            f(Material {
                specular_color_texture: tex,
                ..lambert
            })
            .textures
        );
    }

    #[test]
    fn unused_materials_do_not_count() {
        let mut s = one_material(Material::lambert("l", Vec3::splat(0.5)));
        s.materials.push(Material {
            alpha_mode: AlphaMode::Mask,
            emissive: Vec3::ONE,
            ..Material::lambert("unused", Vec3::ONE)
        });
        let f = s.features();
        assert!(!f.alpha_test && !f.emissive_triangles);
        // Used by a second instance, they do.
        s.meshes.push(uv_sphere("ball", 0.5, 8, 16, 1));
        s.instances.push(Instance {
            mesh: 1,
            transform: Mat4::IDENTITY,
            name: "ball".into(),
            node: None,
        });
        let f = s.features();
        assert!(f.alpha_test && f.emissive_triangles);
    }

    #[test]
    fn lights_and_environment() {
        let mut s = one_material(Material::lambert("l", Vec3::splat(0.5)));
        s.env = Some(EnvMap::constant([1.0, 1.0, 1.0]));
        s.lights.push(crate::scene::PunctualLight {
            kind: crate::scene::LightKind::Point,
            radiance: Vec3::ONE,
            position: Vec3::Y,
            direction: Vec3::NEG_Y,
            range: None,
        });
        let f = s.features();
        assert!(f.env_map && f.punctual_lights);
        assert_eq!(f.names(), "env map, punctual lights");
        assert_eq!(Features::default().names(), "none");
    }
}
