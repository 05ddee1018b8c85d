//! glTF metallic-roughness materials to radioray's mix of Lambertian diffuse, perfect
//! mirror and smooth dielectric. The rules (README, "glTF 2.0 import"):
//!
//! - base colour b = baseColorFactor.rgb (clamped to [0, 1]); a base colour texture
//!   multiplies it (the renderer samples it; the factor is `diffuse`).
//! - metallic is snapped: ≤ 0.1 → 0, ≥ 0.9 → 1, in between kept (m). Roughness ≥ 0.9
//!   makes m = 0: a rough surface shows no mirror image, so even a rough metal is diffuse
//!   in its base colour (rule M2). Otherwise (rule M1 for a polished metal, exact; rule
//!   M3 for the rest) diffuse = (1 − m)(1 − t)·b, mirror = m·b, transmission = (1 − m)·t,
//!   with t the KHR_materials_transmission factor. A dielectric's own specular reflection
//!   (about 4 %) is dropped: the method has no glossy lobe.
//! - emission = emissiveFactor × KHR_materials_emissive_strength, taken as radiance L_e.
//!
//! Per channel the weights sum to (1−m)(1−t)b + (1−m)t + mb ≤ 1 because b ≤ 1.

use std::collections::HashMap;

use glam::Vec3;

use super::extras::source_mark;
use super::texture::{load_texture, texture_key};
use super::warnings::{Kind, Warnings};
use super::Source;
use crate::scene::model::{Material, Texture};

/// The material of primitives without one. The glTF default material is a rough white
/// metal, which rule M2 would make a perfect white diffuser (ρ = 1: the energy reduction
/// rejects an average reflectance of 1), so a light grey stands in for it.
pub const DEFAULT_GREY: f32 = 0.8;

static GLOSSY: Kind = Kind {
    what: "metallic materials with roughness between 0.1 and 0.9",
    then: "rendered as diffuse + perfect mirror split by metallic (rule M3)",
};
static PARTLY_METAL: Kind = Kind {
    what: "materials with metallic between 0.1 and 0.9",
    then: "rendered as (1 − metallic) diffuse + metallic mirror (rule M3)",
};
static ROUGH_METAL: Kind = Kind {
    what: "rough metals (metallic > 0.1, roughness ≥ 0.9)",
    then: "rendered as diffuse in the base colour (rule M2)",
};
static FROSTED: Kind =
    Kind { what: "transmissive materials with roughness above 0.1", then: "rendered as smooth glass" };
static TINTED_GLASS: Kind = Kind {
    what: "transmissive materials with a coloured base colour",
    then: "the transmission is not tinted (the dielectric lobe has one weight for reflection and refraction)",
};
static TEXTURED_MIRROR: Kind = Kind {
    what: "textured metallic materials",
    then: "the base colour texture tints the diffuse part only; the mirror uses the factor",
};
static CLAMPED: Kind = Kind { what: "materials with a base colour outside [0, 1]", then: "clamped to [0, 1]" };
static ALPHA: Kind =
    Kind { what: "materials with alpha mode MASK or BLEND", then: "rendered opaque (radioray has no alpha)" };
static IGNORED_TEXTURES: Kind =
    Kind { what: "material textures other than base colour", then: "ignored; the factors are used" };
static EMISSIVE_TEXTURE: Kind =
    Kind { what: "emissive textures", then: "ignored: the emissive factor is emitted uniformly over the surface" };
static TWO_SIDED_EMITTER: Kind = Kind {
    what: "double-sided emissive materials",
    then: "emit from the front face only (radioray's emitters are one-sided)",
};
static UNSUPPORTED: Kind = Kind { what: "material extensions radioray does not read", then: "ignored" };
static IOR_ZERO: Kind =
    Kind { what: "materials with ior 0 (the extension's 'no refraction' value)", then: "given ior 1.5" };

/// A glTF material converted, with what the mesh reader needs to know about it.
#[derive(Clone, Copy)]
pub struct Converted {
    /// Index into `Materials::list`.
    pub index: usize,
    /// The texture coordinate set the base colour texture uses, if it has one.
    pub tex_coord: Option<u32>,
    /// `extras.radioray.source` of the material.
    pub source: Option<bool>,
}

/// Materials and textures, converted the first time a primitive uses them, so warnings
/// speak only of what is imported.
#[derive(Default)]
pub struct Materials {
    pub list: Vec<Material>,
    pub textures: Vec<Texture>,
    by_gltf: HashMap<Option<usize>, Converted>,
    textures_by_key: HashMap<usize, usize>,
}

fn label(m: &gltf::Material) -> String {
    match (m.index(), m.name()) {
        (_, Some(name)) => name.to_string(),
        (Some(i), None) => format!("material {i}"),
        (None, None) => "default".to_string(),
    }
}

/// metallic snapped at both ends (README rule M1–M3).
fn snap_metallic(m: f32) -> f32 {
    if m <= 0.1 {
        0.0
    } else if m >= 0.9 {
        1.0
    } else {
        m
    }
}

impl Materials {
    pub fn get(&mut self, src: &Source, m: gltf::Material, w: &mut Warnings) -> Result<Converted, String> {
        if let Some(c) = self.by_gltf.get(&m.index()) {
            return Ok(*c);
        }
        let c = self.convert(src, &m, w)?;
        self.by_gltf.insert(m.index(), c);
        Ok(c)
    }

    fn convert(&mut self, src: &Source, m: &gltf::Material, w: &mut Warnings) -> Result<Converted, String> {
        let name = label(m);
        let whose = format!("material '{name}'");
        let source = source_mark(m.extras(), &whose)?;
        if m.index().is_none() {
            let grey = Vec3::splat(DEFAULT_GREY);
            self.list.push(Material { name, diffuse: grey, ior: 1.5, ..Default::default() });
            return Ok(Converted { index: self.list.len() - 1, tex_coord: None, source });
        }
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, _alpha] = pbr.base_color_factor();
        let raw = Vec3::new(r, g, b);
        if !raw.is_finite() {
            return Err(format!("{whose}: baseColorFactor is not finite"));
        }
        let base = raw.clamp(Vec3::ZERO, Vec3::ONE);
        if base != raw {
            w.add(&CLAMPED, &name);
        }
        let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
        let metallic_raw = pbr.metallic_factor().clamp(0.0, 1.0);
        let mut metallic = snap_metallic(metallic_raw);
        if roughness >= 0.9 {
            if metallic > 0.0 {
                w.add(&ROUGH_METAL, &name);
            }
            metallic = 0.0;
        } else if roughness > 0.1 && metallic > 0.0 {
            w.add(&GLOSSY, &name);
        }
        if metallic > 0.0 && metallic < 1.0 {
            w.add(&PARTLY_METAL, &name);
        }
        let t = m.transmission().map_or(0.0, |t| t.transmission_factor()).clamp(0.0, 1.0);
        if t > 0.0 && roughness > 0.1 {
            w.add(&FROSTED, &name);
        }
        if t > 0.0 && base.min_element() < 1.0 {
            w.add(&TINTED_GLASS, &name);
        }
        let mut ior = m.ior().unwrap_or(1.5);
        if ior == 0.0 {
            w.add(&IOR_ZERO, &name);
            ior = 1.5;
        }
        let emissive = Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
        if emissive.max_element() > 0.0 && m.double_sided() {
            w.add(&TWO_SIDED_EMITTER, &name);
        }
        if m.alpha_mode() != gltf::material::AlphaMode::Opaque {
            w.add(&ALPHA, &name);
        }
        self.note_ignored(m, &name, w);

        let texture = match pbr.base_color_texture() {
            None => None,
            Some(info) => {
                if metallic > 0.0 {
                    w.add(&TEXTURED_MIRROR, &name);
                }
                Some((self.texture(src, &info, &whose, w)?, info.tex_coord()))
            }
        };
        self.list.push(Material {
            name,
            diffuse: base * (1.0 - metallic) * (1.0 - t),
            emission: emissive,
            mirror: base * metallic,
            transmission: Vec3::splat((1.0 - metallic) * t),
            ior,
            texture: texture.map(|(i, _)| i),
        });
        Ok(Converted { index: self.list.len() - 1, tex_coord: texture.map(|(_, set)| set), source })
    }

    /// Everything else the method cannot show, each listed once.
    fn note_ignored(&self, m: &gltf::Material, name: &str, w: &mut Warnings) {
        if m.normal_texture().is_some() {
            w.add(&IGNORED_TEXTURES, format!("{name}: normal"));
        }
        if m.occlusion_texture().is_some() {
            w.add(&IGNORED_TEXTURES, format!("{name}: occlusion"));
        }
        if m.pbr_metallic_roughness().metallic_roughness_texture().is_some() {
            w.add(&IGNORED_TEXTURES, format!("{name}: metallic-roughness"));
        }
        if m.transmission().and_then(|t| t.transmission_texture()).is_some() {
            w.add(&IGNORED_TEXTURES, format!("{name}: transmission"));
        }
        if m.emissive_texture().is_some() {
            w.add(&EMISSIVE_TEXTURE, name);
        }
        // KHR_materials_clearcoat, _sheen, _specular, _volume, _unlit, ...: the ones this
        // build of the gltf crate does not parse arrive here by name.
        for ext in m.extensions().into_iter().flat_map(|e| e.keys()) {
            w.add(&UNSUPPORTED, format!("{name}: {ext}"));
        }
    }

    /// The scene texture of a base colour texture, decoded once per image and sampler.
    fn texture(
        &mut self,
        src: &Source,
        info: &gltf::texture::Info,
        whose: &str,
        w: &mut Warnings,
    ) -> Result<usize, String> {
        let key = texture_key(&info.texture());
        if let Some(&i) = self.textures_by_key.get(&key) {
            return Ok(i);
        }
        let texture = load_texture(src, info, w).map_err(|e| format!("{whose}: base colour texture: {e}"))?;
        self.textures.push(texture);
        self.textures_by_key.insert(key, self.textures.len() - 1);
        Ok(self.textures.len() - 1)
    }
}
