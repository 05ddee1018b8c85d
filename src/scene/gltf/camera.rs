//! The view: a perspective glTF camera (the first one placed in the scene, or the one
//! `--camera NAME` names by its camera or node name), else a view framing the scene.
//!
//! A glTF camera looks down its node's −Z with +Y up and +X to the right, which is
//! radioray's convention too (image right = view direction × up), so nothing is mirrored.

use glam::Vec3;
use gltf::json::camera::Type;
use gltf::json::validation::Checked;

use super::nodes::{self, Placed};
use super::warnings::{Kind, Warnings};
use crate::scene::model::{Camera, Object, Shape};

/// The image height a glTF camera gets (glTF has no image size); the width follows from
/// its aspectRatio, 4:3 when it has none.
pub const HEIGHT: u32 = 480;
const DEFAULT_ASPECT: f32 = 4.0 / 3.0;
/// Full vertical field of view of the framing camera used when the file has none.
pub const FRAMING_FOV_DEG: f32 = 45.0;

static ORTHOGRAPHIC: Kind = Kind { what: "orthographic cameras", then: "skipped (radioray has a pinhole camera only)" };
static NO_CAMERA: Kind = Kind {
    what: "no perspective camera",
    then: "the view frames the scene's bounding sphere from +Z, looking towards −Z, with a 45° vertical field of view",
};

/// A perspective camera placed in the scene.
struct Candidate<'a> {
    camera: gltf::Camera<'a>,
    placed: &'a Placed<'a>,
    yfov: f32,
    aspect: Option<f32>,
}

fn names(c: &Candidate) -> String {
    let camera = c.camera.name().map_or(format!("camera {}", c.camera.index()), |n| format!("'{n}'"));
    match c.placed.node.name() {
        Some(node) => format!("{camera} (node '{node}')"),
        None => camera,
    }
}

/// The scene camera (`doc` is the file the placed nodes are from). `wanted` is `--camera NAME`; `objects` (world space) are framed
/// when there is no camera.
pub fn choose(
    doc: &gltf::Document,
    placed: &[Placed],
    wanted: Option<&str>,
    objects: &[Object],
    w: &mut Warnings,
) -> Result<Camera, String> {
    let mut candidates = Vec::new();
    let mut orthographic = Vec::new();
    for p in placed {
        let Some(camera) = p.node.camera() else { continue };
        // Through the JSON, not `Camera::projection()`: that unwraps the object its type
        // names, which validation does not require (a "perspective" camera with only an
        // "orthographic" object would panic).
        let json = &doc.as_json().cameras[camera.index()];
        let label = camera.name().map_or(format!("camera {}", camera.index()), |n| format!("camera '{n}'"));
        match (&json.type_, &json.perspective) {
            (Checked::Valid(Type::Perspective), Some(q)) => {
                candidates.push(Candidate { yfov: q.yfov, aspect: q.aspect_ratio, camera, placed: p })
            }
            (Checked::Valid(Type::Perspective), None) => {
                return Err(format!(
                    "{label} on {}: its type is perspective but it has no 'perspective' object",
                    nodes::label(&p.node)
                ))
            }
            _ => {
                w.add(&ORTHOGRAPHIC, camera.name().map_or(nodes::label(&p.node), str::to_string));
                orthographic.push((camera.name(), p.node.name()));
            }
        }
    }
    let chosen = match wanted {
        None => candidates.first(),
        Some(name) => {
            let found = candidates.iter().find(|c| c.camera.name() == Some(name) || c.placed.node.name() == Some(name));
            if found.is_none() && orthographic.iter().any(|(c, n)| *c == Some(name) || *n == Some(name)) {
                return Err(format!("camera '{name}' is orthographic; radioray renders perspective cameras only"));
            }
            if found.is_none() {
                let list: Vec<String> = candidates.iter().map(names).collect();
                let known = if list.is_empty() {
                    "the file has no perspective cameras".to_string()
                } else {
                    format!("its perspective cameras are {}", list.join(", "))
                };
                return Err(format!("no camera or camera node named '{name}'; {known}"));
            }
            found
        }
    };
    match chosen {
        Some(c) => perspective(c),
        None => {
            w.note(&NO_CAMERA);
            framing(objects)
        }
    }
}

fn perspective(c: &Candidate) -> Result<Camera, String> {
    let world = c.placed.world;
    let eye = world.transform_point3(Vec3::ZERO);
    let forward = world.transform_vector3(Vec3::NEG_Z);
    let up = world.transform_vector3(Vec3::Y);
    if !(eye.is_finite() && forward.length() > 0.0 && up.length() > 0.0) {
        return Err(format!("camera {}: its node's transform is degenerate (a zero scale?)", names(c)));
    }
    let aspect = c.aspect.unwrap_or(DEFAULT_ASPECT);
    if !(aspect.is_finite() && aspect > 0.0) {
        return Err(format!("camera {}: aspectRatio {aspect} must be > 0", names(c)));
    }
    // Validation measures eye − target against the coordinates' size: one unit away is
    // too close for an eye at 10⁷, so step as far as the eye is from the origin.
    let step = eye.abs().max_element().max(1.0);
    Ok(Camera {
        eye,
        target: eye + forward.normalize() * step,
        up: up.normalize(),
        fov_y_deg: c.yfov.to_degrees(),
        width: (HEIGHT as f32 * aspect).round().clamp(1.0, 16_384.0) as u32,
        height: HEIGHT,
    })
}

/// From +Z looking towards −Z, 45° vertical fov, at the distance where the bounding
/// sphere of the bounding box just fits the vertical (and so the 4:3 horizontal) view.
fn framing(objects: &[Object]) -> Result<Camera, String> {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for o in objects {
        if let Shape::Mesh { vertices, .. } = &o.shape {
            for v in vertices {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return Err("the file has no triangles to frame (and no camera)".into());
    }
    let center = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let distance = radius / (FRAMING_FOV_DEG.to_radians() * 0.5).sin();
    let eye = center + Vec3::Z * distance;
    Ok(Camera {
        eye,
        target: center,
        up: Vec3::Y,
        fov_y_deg: FRAMING_FOV_DEG,
        width: (HEIGHT as f32 * DEFAULT_ASPECT).round() as u32,
        height: HEIGHT,
    })
}
