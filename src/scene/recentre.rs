//! Moving a scene that lies far from the origin back to it, exactly. Ray origins are
//! offset off their surfaces by a fixed number of float ulps (ray.glsl), which grows with
//! the distance from the origin: 10⁵ units out it is 2 units, enough to skip a small
//! blocker. A shift by a whole number, for coordinates that are all far from zero compared
//! to the scene's size, subtracts exactly in f32 (Sterbenz), so the shifted scene is the
//! same scene, camera and lights included, at the origin.

use glam::Vec3;

use super::model::{Scene, Shape};

/// How far (in scene sizes) the scene's centre must be from the origin to be moved.
const FAR: f32 = 16.0;

fn points(shape: &Shape) -> Vec<Vec3> {
    match shape {
        Shape::Quad { origin, edge_u, edge_v } => vec![*origin, *origin + *edge_u + *edge_v],
        Shape::Polygon { vertices } | Shape::Mesh { vertices, .. } => vertices.clone(),
        Shape::Sphere { center, radius } | Shape::ClippedSphere { center, radius, .. } => {
            vec![*center - Vec3::splat(*radius), *center + Vec3::splat(*radius)]
        }
        Shape::Cylinder { base, top, radius, .. } => {
            vec![
                *base - Vec3::splat(*radius),
                *top + Vec3::splat(*radius),
                *base + Vec3::splat(*radius),
                *top - Vec3::splat(*radius),
            ]
        }
        Shape::Box { min, max, .. } => vec![*min, *max],
    }
}

fn shift_shape(shape: &mut Shape, by: Vec3) {
    match shape {
        Shape::Quad { origin, .. } => *origin -= by,
        Shape::Polygon { vertices } | Shape::Mesh { vertices, .. } => vertices.iter_mut().for_each(|v| *v -= by),
        Shape::Sphere { center, .. } | Shape::ClippedSphere { center, .. } => *center -= by,
        Shape::Cylinder { base, top, .. } => {
            *base -= by;
            *top -= by;
        }
        Shape::Box { min, max, .. } => {
            *min -= by;
            *max -= by;
        }
    }
}

/// The whole-number shift that brings the scene to the origin, if it is far from it.
pub fn far_shift(scene: &Scene) -> Option<Vec3> {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in scene.objects.iter().flat_map(|o| points(&o.shape)) {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    if !(lo.cmple(hi).all()) {
        return None;
    }
    let centre = (lo + hi) * 0.5;
    let size = (hi - lo).max_element().max(f32::MIN_POSITIVE);
    // Per axis: only an axis whose coordinates are all far from zero subtracts exactly.
    let shift = Vec3::select(centre.abs().cmpgt(Vec3::splat(FAR * size)), centre.round(), Vec3::ZERO);
    (shift != Vec3::ZERO).then_some(shift)
}

/// The scene moved by `-by`: geometry, camera and point lights.
pub fn shifted(scene: &Scene, by: Vec3) -> Scene {
    let mut s = scene.clone();
    for o in &mut s.objects {
        shift_shape(&mut o.shape, by);
    }
    s.camera.eye -= by;
    s.camera.target -= by;
    for v in &mut s.views {
        v.camera.eye -= by;
        v.camera.target -= by;
    }
    for l in &mut s.point_lights {
        l.position -= by;
    }
    s
}
