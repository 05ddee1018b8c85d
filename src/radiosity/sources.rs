//! Source surfaces and their shooting order: the user's sources (emitters by default),
//! point lights, and with `--sources auto` every other planar face as a candidate.

use glam::Vec3;

use crate::gpu::layout::GpuSource;
use crate::resident::arrays::{source_record, SceneArrays};
use crate::scene::Scene;

/// Rec. 709 luminance weights: the order of shooting is by luminance-weighted power.
pub const LUMINANCE: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

#[derive(Clone, Debug, PartialEq)]
pub enum Shooter {
    /// Index into the candidate source records.
    Surface(usize),
    PointLight(usize),
}

/// Something that may shoot in pass 1.
#[derive(Clone, Debug)]
pub struct Candidate {
    pub shooter: Shooter,
    pub name: String,
    /// The user's (or an emitter); auto candidates shoot only after all of these.
    pub user: bool,
    /// Face of a surface source.
    pub face: Option<u32>,
    /// Emitted radiosity π·L_e (surface) or intensity I (point light).
    pub emission: Vec3,
    pub area: f32,
}

pub struct SourceSet {
    /// GPU records of every surface candidate, user sources first in declaration order.
    pub records: Vec<GpuSource>,
    pub candidates: Vec<Candidate>,
}

/// Names faces for messages: the object's name, plus "face k" for objects of several faces.
struct FaceNames {
    first_face: Vec<u32>,
    face_count: Vec<u32>,
}

impl FaceNames {
    fn new(scene: &Scene, arrays: &SceneArrays) -> FaceNames {
        let mut first_face = vec![u32::MAX; scene.objects.len()];
        let mut face_count = vec![0; scene.objects.len()];
        for (i, f) in arrays.faces.iter().enumerate() {
            let o = f.object as usize;
            first_face[o] = first_face[o].min(i as u32);
            face_count[o] += 1;
        }
        FaceNames { first_face, face_count }
    }

    fn name(&self, scene: &Scene, arrays: &SceneArrays, face: u32) -> String {
        let o = arrays.faces[face as usize].object as usize;
        if self.face_count[o] == 1 {
            scene.objects[o].name.clone()
        } else {
            format!("{} face {}", scene.objects[o].name, face - self.first_face[o])
        }
    }
}

/// The candidates in declaration order: the user's surface sources, then the point lights,
/// then (auto) every other planar face.
pub fn source_set(scene: &Scene, arrays: &SceneArrays, auto: bool) -> SourceSet {
    let names = FaceNames::new(scene, arrays);
    let mut records = arrays.sources.clone();
    let mut candidates: Vec<Candidate> = arrays
        .sources
        .iter()
        .enumerate()
        .map(|(i, r)| Candidate {
            shooter: Shooter::Surface(i),
            name: names.name(scene, arrays, r.face),
            user: true,
            face: Some(r.face),
            emission: Vec3::new(r.radiosity[0], r.radiosity[1], r.radiosity[2]),
            area: r.normal_area[3],
        })
        .collect();
    for (i, light) in scene.point_lights.iter().enumerate() {
        candidates.push(Candidate {
            shooter: Shooter::PointLight(i),
            name: light.name.clone(),
            user: true,
            face: None,
            emission: light.intensity,
            area: 0.0,
        });
    }
    if auto {
        let taken: std::collections::HashSet<u32> = arrays.sources.iter().map(|s| s.face).collect();
        for (index, face) in arrays.faces.iter().enumerate() {
            let object = &scene.objects[face.object as usize];
            // An emitter that opted out (source = false) stays out.
            if taken.contains(&(index as u32)) || object.source == Some(false) {
                continue;
            }
            let emission = scene.materials[face.material as usize].emission;
            if let Some(record) = source_record(face, index as u32, emission) {
                candidates.push(Candidate {
                    shooter: Shooter::Surface(records.len()),
                    name: names.name(scene, arrays, index as u32),
                    user: false,
                    face: Some(index as u32),
                    emission: emission * std::f32::consts::PI,
                    area: record.normal_area[3],
                });
                records.push(record);
            }
        }
    }
    SourceSet { records, candidates }
}

/// Luminance-weighted power of a candidate that would shoot now: (E + received)·A for a
/// surface, 4π·I for a point light (an isotropic point emits 4π·I watts).
pub fn power(candidate: &Candidate, received: Vec3) -> Vec3 {
    match candidate.shooter {
        Shooter::Surface(_) => (candidate.emission + received) * candidate.area,
        Shooter::PointLight(_) => candidate.emission * 4.0 * std::f32::consts::PI,
    }
}

/// The next shooter: the most powerful unshot candidate, the user's before auto ones,
/// ties to the earlier declared. Deterministic: no hash or thread order involved.
pub fn next_shooter(
    candidates: &[Candidate],
    shot: &[bool],
    received: &dyn Fn(&Candidate) -> Vec3,
    user_only: bool,
) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    let any_user_left = candidates.iter().zip(shot).any(|(c, s)| c.user && !s);
    for (i, c) in candidates.iter().enumerate() {
        if shot[i] || (any_user_left && !c.user) || (user_only && !c.user) {
            continue;
        }
        let p = power(c, received(c)).dot(LUMINANCE);
        if best.is_none_or(|(_, bp)| p > bp) {
            best = Some((i, p));
        }
    }
    best.map(|(i, _)| i)
}
