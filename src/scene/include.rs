//! `[[include]]` in the native format: a glTF file's objects, materials, textures and
//! point lights appended to the scene, placed by a uniform scale, then a rotation about
//! the vertical axis, then a translation: p' = translate + R_y(rotate_y_deg) · scale · p.
//! The included file's camera is not used. Its materials are renamed
//! `"<file stem>/<material name>"` so messages say where they came from.

use std::path::Path;

use glam::{Mat3, Vec3};

use super::gltf::{is_gltf_path, load_gltf_model};
use super::model::{Object, Scene, Shape};
use crate::error::{Error, Result};

/// One `[[include]]` entry.
#[derive(Clone, Debug)]
pub struct Include {
    /// Relative to the including scene file's folder.
    pub file: String,
    pub translate: Vec3,
    pub rotate_y_deg: f32,
    pub scale: f32,
}

/// The similarity transform of an include: uniform scale, rotation about y, translation.
#[derive(Clone, Copy)]
struct Place {
    rotation: Mat3,
    rotate_y_deg: f32,
    scale: f32,
    translate: Vec3,
}

impl Place {
    fn point(&self, p: Vec3) -> Vec3 {
        self.translate + self.rotation * (p * self.scale)
    }
    fn vector(&self, v: Vec3) -> Vec3 {
        self.rotation * (v * self.scale)
    }
}

/// Loads every include and appends it to `scene` (not validated here: the caller
/// validates the whole scene). Returns the included files' warnings.
pub fn append(scene: &mut Scene, includes: &[Include], origin: &str) -> Result<Vec<String>> {
    let dir = Path::new(origin).parent().unwrap_or(Path::new(""));
    let mut warnings = Vec::new();
    for (i, inc) in includes.iter().enumerate() {
        let what = format!("include #{} ('{}')", i + 1, inc.file);
        let fail = |m: String| Error::file(origin, format!("{what}: {m}"));
        let path = dir.join(&inc.file);
        if !is_gltf_path(&path) {
            return Err(fail("only glTF files (.gltf, .glb) can be included".into()));
        }
        for (key, v) in [
            ("translate", inc.translate.x),
            ("translate", inc.translate.y),
            ("translate", inc.translate.z),
            ("rotate_y_deg", inc.rotate_y_deg),
        ] {
            if !v.is_finite() {
                return Err(fail(format!("{key} is not a finite number")));
            }
        }
        if !(inc.scale.is_finite() && inc.scale > 0.0) {
            return Err(fail(format!("scale = {} must be a finite number > 0 (a uniform scale)", inc.scale)));
        }
        // The included file's own errors name that file; the prefix says who included it.
        let (part, w) = load_gltf_model(&path).map_err(|e| match e {
            Error::Input(m) => fail(m),
            other => other,
        })?;
        warnings.extend(w);
        let place = Place {
            rotation: Mat3::from_rotation_y(inc.rotate_y_deg.to_radians()),
            rotate_y_deg: inc.rotate_y_deg,
            scale: inc.scale,
            translate: inc.translate,
        };
        merge(scene, part, &place, &path);
    }
    Ok(warnings)
}

fn merge(scene: &mut Scene, part: Scene, place: &Place, path: &Path) {
    let stem = path.file_stem().map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned());
    let (material_base, texture_base) = (scene.materials.len(), scene.textures.len());
    scene.textures.extend(part.textures);
    scene.materials.extend(part.materials.into_iter().map(|mut m| {
        m.name = format!("{stem}/{}", m.name);
        m.texture = m.texture.map(|t| t + texture_base);
        m
    }));
    scene.objects.extend(part.objects.into_iter().map(|o| Object {
        material: o.material + material_base,
        shape: transform(o.shape, place),
        ..o
    }));
    scene.point_lights.extend(part.point_lights.into_iter().map(|mut l| {
        // Intensity is per steradian: a similarity transform leaves it as it is.
        l.position = place.point(l.position);
        l
    }));
}

/// Every shape under a similarity transform stays the same kind of shape (a rotation
/// about y keeps a y-rotated box a y-rotated box), so analytic primitives stay analytic.
fn transform(shape: Shape, p: &Place) -> Shape {
    match shape {
        Shape::Quad { origin, edge_u, edge_v } => {
            Shape::Quad { origin: p.point(origin), edge_u: p.vector(edge_u), edge_v: p.vector(edge_v) }
        }
        Shape::Polygon { vertices } => Shape::Polygon { vertices: vertices.into_iter().map(|v| p.point(v)).collect() },
        Shape::Mesh { vertices, triangles, uvs } => {
            Shape::Mesh { vertices: vertices.into_iter().map(|v| p.point(v)).collect(), triangles, uvs }
        }
        Shape::Sphere { center, radius } => Shape::Sphere { center: p.point(center), radius: radius * p.scale },
        Shape::ClippedSphere { center, radius, clip_normal, clip_offset } => Shape::ClippedSphere {
            center: p.point(center),
            radius: radius * p.scale,
            clip_normal: p.rotation * clip_normal,
            clip_offset: clip_offset * p.scale,
        },
        Shape::Cylinder { base, top, radius, caps } => {
            Shape::Cylinder { base: p.point(base), top: p.point(top), radius: radius * p.scale, caps }
        }
        // The box rotates about its own centre: move the centre, scale the half extents
        // and add the rotations.
        Shape::Box { min, max, rotate_y_deg } => {
            let center = p.point((min + max) * 0.5);
            let half = (max - min) * 0.5 * p.scale;
            Shape::Box { min: center - half, max: center + half, rotate_y_deg: rotate_y_deg + p.rotate_y_deg }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box's corners transformed one by one match the transformed box's corners.
    #[test]
    fn box_stays_a_box() {
        let place = Place {
            rotation: Mat3::from_rotation_y(0.5_f32),
            rotate_y_deg: 0.5_f32.to_degrees(),
            scale: 2.0,
            translate: Vec3::new(1.0, 2.0, 3.0),
        };
        let (min, max, rot) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 2.0, 3.0), 30.0_f32);
        let corner = |min: Vec3, max: Vec3, rot: f32| {
            let c = (min + max) * 0.5;
            c + Mat3::from_rotation_y(rot.to_radians()) * (max - c)
        };
        let Shape::Box { min: m2, max: x2, rotate_y_deg: r2 } =
            transform(Shape::Box { min, max, rotate_y_deg: rot }, &place)
        else {
            panic!("a box")
        };
        let expected = place.point(corner(min, max, rot));
        assert!((corner(m2, x2, r2) - expected).length() < 1e-4, "{:?} vs {expected:?}", corner(m2, x2, r2));
    }
}
