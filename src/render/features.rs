//! Which shader features a scene uses: the specialization constants of features.glsl.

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

    /// (constant_id, value) pairs, ids as in features.glsl.
    pub fn specialization(&self) -> Vec<(u32, u32)> {
        vec![
            (0, self.area_lights as u32),
            (1, self.point_lights as u32),
            (2, self.refraction as u32),
            (3, self.mirrors as u32),
            (4, self.form_factor.shader_id()),
            (5, self.indirect),
            (6, self.adaptive_shadow_rays as u32),
            (7, self.primitive_kinds),
            (8, self.textures as u32),
        ]
    }
}
