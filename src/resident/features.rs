//! Which shader features a scene uses: the specialization constants of features.glsl.

use crate::gpu::constants::spec_id;
use crate::scene::FormFactorEstimator;

/// Every primitive kind's bit (kinds 0 to 5).
pub const ALL_PRIMITIVE_KINDS: u32 = 0x3f;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Features {
    pub area_lights: bool,
    pub point_lights: bool,
    pub refraction: bool,
    pub mirrors: bool,
    pub form_factor: FormFactorEstimator,
    /// The INDIRECT_MODE constant (see IndirectMode::shader_id).
    pub indirect: u32,
    /// `--shadow-rays auto`.
    pub adaptive_shadow_rays: bool,
    /// The primitive kinds the scene has, bit `1 << kind` (SceneArrays::primitive_kinds):
    /// the BVH's leaf test is compiled for these only.
    pub primitive_kinds: u32,
    /// Whether any material has a texture (else texture sampling is compiled out).
    pub textures: bool,
}

impl Features {
    /// Every feature on: for kernels (the probe) that must exercise all the code.
    pub fn all(form_factor: FormFactorEstimator) -> Features {
        Features {
            area_lights: true,
            point_lights: true,
            refraction: true,
            mirrors: true,
            form_factor,
            indirect: 0,
            adaptive_shadow_rays: false,
            primitive_kinds: ALL_PRIMITIVE_KINDS,
            textures: true,
        }
    }

    /// (constant_id, value) pairs, ids from src/gpu/constants.rs (as features.glsl reads them).
    pub fn specialization(&self) -> Vec<(u32, u32)> {
        vec![
            (spec_id::AREA_LIGHTS, self.area_lights as u32),
            (spec_id::POINT_LIGHTS, self.point_lights as u32),
            (spec_id::REFRACTION, self.refraction as u32),
            (spec_id::MIRRORS, self.mirrors as u32),
            (spec_id::FORM_FACTOR, self.form_factor.shader_id()),
            (spec_id::INDIRECT_MODE, self.indirect),
            (spec_id::ADAPTIVE_SHADOW_RAYS, self.adaptive_shadow_rays as u32),
            (spec_id::PRIMITIVE_KINDS, self.primitive_kinds),
            (spec_id::TEXTURES, self.textures as u32),
        ]
    }
}
