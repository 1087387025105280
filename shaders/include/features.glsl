// Specialization constants: one per scene feature the shaders can compile
// out, so that a scene pays for no effect it does not use. The ids are named
// here and in src/render/pipelines.rs (`SpecId`, checked against this file by
// a unit test). The defaults (all on) are the unspecialised pipeline.
#ifndef FEATURES_GLSL
#define FEATURES_GLSL

#define SC_ID_ALPHA_TEST 0
#define SC_ID_ENV_MAP 1
#define SC_ID_EMISSIVE_TRIANGLES 2
#define SC_ID_PUNCTUAL_LIGHTS 3
#define SC_ID_TEXTURES 4
#define SC_ID_NORMAL_MAPS 5
#define SC_ID_MIRRORS 6
#define SC_ID_CLEARCOAT 7
#define SC_ID_TRANSMISSION 8
#define SC_ID_VOLUME 9
#define SC_ID_SHEEN 10
#define SC_ID_IRIDESCENCE 11
#define SC_ID_ANISOTROPY 12
#define SC_ID_SPECULAR_LOBES 13
#define SC_ID_PROFILE 14

layout(constant_id = SC_ID_ALPHA_TEST) const bool SC_ALPHA_TEST = true;
layout(constant_id = SC_ID_ENV_MAP) const bool SC_ENV_MAP = true;
layout(constant_id = SC_ID_EMISSIVE_TRIANGLES) const bool SC_EMISSIVE_TRIANGLES = true;
layout(constant_id = SC_ID_PUNCTUAL_LIGHTS) const bool SC_PUNCTUAL_LIGHTS = true;
layout(constant_id = SC_ID_TEXTURES) const bool SC_TEXTURES = true;
// Any material with a normal texture (within SC_TEXTURES).
layout(constant_id = SC_ID_NORMAL_MAPS) const bool SC_NORMAL_MAPS = true;
// Any material that may be a perfect mirror: without one, the real-time
// primary surface replacement loop is compiled out.
layout(constant_id = SC_ID_MIRRORS) const bool SC_MIRRORS = true;
// Any material with a KHR_materials_clearcoat layer.
layout(constant_id = SC_ID_CLEARCOAT) const bool SC_CLEARCOAT = true;
// KHR_materials_transmission: the microfacet transmission lobe.
layout(constant_id = SC_ID_TRANSMISSION) const bool SC_TRANSMISSION = true;
// KHR_materials_volume: refraction into closed meshes and their absorption.
layout(constant_id = SC_ID_VOLUME) const bool SC_VOLUME = true;
// KHR_materials_sheen: the Charlie sheen layer.
layout(constant_id = SC_ID_SHEEN) const bool SC_SHEEN = true;
// KHR_materials_iridescence: thin-film interference in the Fresnel terms.
layout(constant_id = SC_ID_IRIDESCENCE) const bool SC_IRIDESCENCE = true;
// KHR_materials_anisotropy: anisotropic GGX for the base's lobes.
layout(constant_id = SC_ID_ANISOTROPY) const bool SC_ANISOTROPY = true;
// Any specular lobe at all (reflection, transmission or coat): without one,
// real-time mode traces no specular secondary path (its weight would be 0).
layout(constant_id = SC_ID_SPECULAR_LOBES) const bool SC_SPECULAR_LOBES = true;
// Not a scene feature: the reference kernel counts what its paths do
// (`bench --profile`); off, the counting is compiled out.
layout(constant_id = SC_ID_PROFILE) const bool SC_PROFILE = false;

#endif
