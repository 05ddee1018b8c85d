//! KHR_lights_punctual to point lights.
//!
//! glTF gives point and spot intensity in candela (lm/sr), photometric; radioray wants
//! radiant intensity in W/sr. The conversion uses the maximum luminous efficacy, 683 lm/W
//! (monochromatic light at 555 nm): I [W/sr] = I [cd] / 683, and the light's colour
//! multiplies each channel. It is exact only for 555 nm light; for any other spectrum a
//! watt gives fewer lumens, so this is the smallest radiant intensity the candela could
//! mean; it is the same factor for every punctual light.

use glam::Vec3;

use super::nodes::{self, Placed};
use super::warnings::{Kind, Warnings};
use crate::scene::model::PointLight;

/// Lumens per watt at 555 nm, the peak of the photopic luminosity function.
pub const LUMENS_PER_WATT: f32 = 683.0;

static SPOT: Kind = Kind { what: "spot lights", then: "rendered as point lights (the cone is ignored)" };
static DIRECTIONAL: Kind =
    Kind { what: "directional lights", then: "skipped (radioray has point lights and emissive surfaces only)" };
static RANGE: Kind =
    Kind { what: "lights with a range", then: "the range is ignored (inverse-square falloff everywhere)" };

/// The point lights of the placed nodes.
pub fn point_lights(placed: &[Placed], w: &mut Warnings) -> Result<Vec<PointLight>, String> {
    let mut out = Vec::new();
    for p in placed {
        let Some(light) = p.node.light() else { continue };
        let name = light.name().or(p.node.name()).map_or(format!("light {}", light.index()), str::to_string);
        match light.kind() {
            gltf::khr_lights_punctual::Kind::Directional => {
                w.add(&DIRECTIONAL, name);
                continue;
            }
            gltf::khr_lights_punctual::Kind::Spot { .. } => w.add(&SPOT, &name),
            gltf::khr_lights_punctual::Kind::Point => {}
        }
        if light.range().is_some() {
            w.add(&RANGE, &name);
        }
        let position = p.world.transform_point3(Vec3::ZERO);
        if !position.is_finite() {
            return Err(format!("light '{name}' on {}: its position is not finite", nodes::label(&p.node)));
        }
        let intensity = Vec3::from(light.color()) * (light.intensity() / LUMENS_PER_WATT);
        out.push(PointLight { name, position, intensity });
    }
    Ok(out)
}
