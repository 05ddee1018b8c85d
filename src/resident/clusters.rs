//! Mesh triangles clustered into faces: the indirect term follows the scene, not its
//! tessellation.
//!
//! A face is the unit pass 1 bins its photons on and samples with its points. A finely
//! tessellated mesh (a scanned ball of 4·10⁵ triangles) would otherwise be 4·10⁵ faces:
//! most receive no photon and a few one heavy photon (dark and speckled), pass 1 traces
//! seven sample points for each, and the per-face arrays pass the device's buffer limits
//! near 10⁶ triangles. So the small faces of one mesh object that lie in one cell of a
//! grid about `h` on a side and face about the same way become one curved face: one patch,
//! a few sample points spread over it, the area of its members.
//!
//! `h` is half the side of `CLUSTER_CELLS` squares over the scene's diffuse area (the
//! default patch budget, `--patches`): a mesh is resolved somewhat more finely than a large
//! wall's cells, since on a curved surface the light changes with the normal too.
//! Only faces well under a cell are clustered: a mesh of large faces (the Cornell box's
//! walls and blocks) is left as it is. Faces of source surfaces are never clustered
//! (sources are sampled face by face). A mirror or glass mesh is clustered like any other:
//! pass 2 reads no indirect term there, and its per-face arrays would otherwise limit the
//! scene as a diffuse mesh's did.

use std::collections::HashMap;

use glam::Vec3;

use super::arrays::{planar_samples, Face, SceneArrays};
use crate::gpu::layout::GpuSamplePoint;

/// Squares the scene's diffuse area is cut into for the cluster cell side; also the
/// default `--patches` (radiosity::patches::DEFAULT_PATCHES is this).
pub const CLUSTER_CELLS: u32 = 1024;
/// A face below this fraction of a cell's area (h²) may join a cluster.
const SMALL_FACE: f32 = 0.25;
/// Most sample points a cluster gets (its members' centroids, spread apart).
const CLUSTER_SAMPLES: usize = 7;

/// A face a cluster may take: its mesh object, centroid and front normal.
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    pub face: u32,
    pub centroid: Vec3,
    pub normal: Vec3,
}

/// What clustering did, for `--stats` and the tests.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClusterReport {
    /// Faces before and after.
    pub faces_in: u32,
    pub faces_out: u32,
    /// Clusters made (a small face alone in its cell is a cluster of one: curved, blended
    /// at its nodes like the others).
    pub clusters: u32,
    /// The cell side clustered on, h (scene units; infinite when nothing could be).
    pub cell_size: f32,
}

/// The cell side of the default patch budget over every diffuse face's area.
fn cell_size(arrays: &SceneArrays, budget: u32) -> f32 {
    let diffuse = |f: &Face| arrays.materials[f.material as usize].albedo[..3].iter().any(|&a| a > 0.0);
    let area: f64 = arrays.faces.iter().filter(|f| diffuse(f)).map(|f| f.area as f64).sum();
    if area > 0.0 {
        (area / budget.max(1) as f64).sqrt() as f32
    } else {
        f32::INFINITY
    }
}

/// Which way a normal faces: its cell in an octahedral map of the sphere of directions,
/// NORMAL_CELLS × NORMAL_CELLS cells of about 4π / NORMAL_CELLS² sr each (a cone about
/// 30° across), so the members of a cluster face alike: on a curved mesh the indirect
/// light follows the normal, and a cluster mixing normals would blur it.
fn normal_class(n: Vec3) -> u8 {
    let n = n / (n.x.abs() + n.y.abs() + n.z.abs()).max(f32::MIN_POSITIVE);
    let (mut u, mut v) = (n.x, n.y);
    if n.z < 0.0 {
        (u, v) = ((1.0 - n.y.abs()) * u.signum(), (1.0 - n.x.abs()) * v.signum());
    }
    let cell = |t: f32| (((t + 1.0) * 0.5 * NORMAL_CELLS as f32) as u32).min(NORMAL_CELLS - 1);
    (cell(v) * NORMAL_CELLS + cell(u)) as u8
}

/// Cells along each axis of the octahedral map of normals (NORMAL_CELLS² ≤ 256 classes).
/// Measured on a bumpy ball of 4·10⁵ triangles in the Cornell box against Mitsuba 3 (mean
/// of the ball's pixels, node reach 0.75): 8 cells +5.6 %, 12 +4.8 %, 15 +4.1 % at a full patch cell; the
/// cones must be narrow, since a cluster's mean over its normals lifts the dim side.
const NORMAL_CELLS: u32 = 12;
/// A cluster cell's side in patch cells: a curved mesh needs finer cells than a flat face
/// (the same ball, 12 cells: +4.8 % at 1, +2.4 % at 0.5, with twice the relMSE of 1).
const CLUSTER_CELL: f32 = 0.5;

/// Clusters `candidates` (faces of mesh objects that are not sources, in face order) and
/// rewrites faces, sample points, primitives' and sources' face indices to match.
///
/// The candidates' faces come without sample points (arrays.rs, `clusterable_face`): a face
/// that joins no cluster gets its planar ones here, in its place, so the points are those
/// of a face that was never a candidate.
pub fn cluster_mesh_faces(arrays: &mut SceneArrays, candidates: &[Candidate], budget: u32) -> ClusterReport {
    let faces_in = arrays.faces.len() as u32;
    let h = CLUSTER_CELL * cell_size(arrays, budget);
    let mut report = ClusterReport { faces_in, faces_out: faces_in, clusters: 0, cell_size: h };
    // Per old face, the cluster key it joins (None: it stays itself; nothing joins one where
    // the scene has no diffuse area to size the cells by).
    let mut key_of: Vec<Option<(u32, [i32; 3], u8)>> = vec![None; arrays.faces.len()];
    let mut members: HashMap<(u32, [i32; 3], u8), Vec<Candidate>> = HashMap::new();
    let mut candidate = vec![false; arrays.faces.len()];
    candidates.iter().for_each(|c| candidate[c.face as usize] = true);
    for c in candidates.iter().filter(|_| h.is_finite()) {
        let f = &arrays.faces[c.face as usize];
        if f.area >= SMALL_FACE * h * h {
            continue;
        }
        let cell = (c.centroid / h).floor().as_ivec3().to_array();
        let key = (f.object, cell, normal_class(c.normal));
        key_of[c.face as usize] = Some(key);
        members.entry(key).or_default().push(*c);
    }
    // New faces in the order of their first old face: deterministic for any hash order.
    let old_faces = std::mem::take(&mut arrays.faces);
    let old_samples = std::mem::take(&mut arrays.samples);
    let mut new_index = vec![u32::MAX; old_faces.len()];
    let mut cluster_index: HashMap<(u32, [i32; 3], u8), u32> = HashMap::new();
    for (i, f) in old_faces.iter().enumerate() {
        let index = arrays.faces.len() as u32;
        match key_of[i] {
            None => {
                let first = arrays.samples.len() as u32;
                if candidate[i] {
                    arrays.samples.extend(planar_samples(&f.polygon).into_iter().map(|(p, n)| GpuSamplePoint {
                        position: [p.x, p.y, p.z, 1.0],
                        normal: [n.x, n.y, n.z, 0.0],
                        face: index,
                        material: f.material,
                        _pad: [0; 2],
                    }));
                } else {
                    let own = &old_samples[f.first_sample as usize..(f.first_sample + f.sample_count) as usize];
                    arrays.samples.extend(own.iter().map(|s| GpuSamplePoint { face: index, ..*s }));
                }
                let sample_count = arrays.samples.len() as u32 - first;
                arrays.faces.push(Face { first_sample: first, sample_count, ..f.clone() });
                new_index[i] = index;
            }
            Some(key) => {
                if let Some(&c) = cluster_index.get(&key) {
                    new_index[i] = c;
                    continue;
                }
                let group = &members[&key];
                let area: f32 = group.iter().map(|c| old_faces[c.face as usize].area).sum();
                let first = arrays.samples.len() as u32;
                for m in spread(group, CLUSTER_SAMPLES) {
                    arrays.samples.push(GpuSamplePoint {
                        position: [m.centroid.x, m.centroid.y, m.centroid.z, 1.0],
                        normal: [m.normal.x, m.normal.y, m.normal.z, 0.0],
                        face: index,
                        material: f.material,
                        _pad: [0; 2],
                    });
                }
                let sample_count = arrays.samples.len() as u32 - first;
                arrays.faces.push(Face {
                    area,
                    material: f.material,
                    object: f.object,
                    polygon: Vec::new(),
                    first_sample: first,
                    sample_count,
                });
                cluster_index.insert(key, index);
                new_index[i] = index;
                report.clusters += 1;
            }
        }
    }
    let is_cluster: Vec<bool> = arrays.faces.iter().map(|f| f.polygon.is_empty()).collect();
    // Only a cluster's triangles blend at nodes (a face left as it is keeps its grid): their
    // node records and nodes are kept, renumbered in order of first use, the rest dropped.
    let old_records = std::mem::take(&mut arrays.triangle_nodes);
    let mut node_index = vec![u32::MAX; arrays.node_count as usize];
    let mut nodes = 0u32;
    for p in &mut arrays.primitives {
        p.face = new_index[p.face as usize];
        if p.kind != crate::gpu::layout::kind::TRIANGLE {
            continue;
        }
        let record = p.p1[3].to_bits().checked_sub(1).map(|i| old_records[i as usize]);
        p.p1[3] = 0.0;
        if let (Some(record), true) = (record, is_cluster[p.face as usize]) {
            let mut renumbered = [0u32; 4];
            for k in 0..3 {
                let n = &mut node_index[record[k] as usize];
                if *n == u32::MAX {
                    *n = nodes;
                    nodes += 1;
                }
                renumbered[k] = *n;
            }
            arrays.triangle_nodes.push(renumbered);
            p.p1[3] = f32::from_bits(arrays.triangle_nodes.len() as u32);
        }
    }
    arrays.node_count = nodes;
    for s in &mut arrays.sources {
        s.face = new_index[s.face as usize];
    }
    report.faces_out = arrays.faces.len() as u32;
    report
}

/// Up to `n` members spread over the cluster: the one nearest its mean first, then each
/// time the one farthest from those already taken (ties to the earlier face).
fn spread(group: &[Candidate], n: usize) -> Vec<Candidate> {
    let mean = group.iter().map(|c| c.centroid).sum::<Vec3>() / group.len() as f32;
    let nearest = (0..group.len())
        .min_by(|&a, &b| group[a].centroid.distance_squared(mean).total_cmp(&group[b].centroid.distance_squared(mean)))
        .unwrap_or(0);
    let mut taken = vec![nearest];
    let mut gap: Vec<f32> = group.iter().map(|c| c.centroid.distance_squared(group[nearest].centroid)).collect();
    while taken.len() < n.min(group.len()) {
        let far = (0..group.len()).max_by(|&a, &b| gap[a].total_cmp(&gap[b]).then(b.cmp(&a))).unwrap_or(0);
        if gap[far] <= 0.0 {
            break; // the rest coincide with points already taken
        }
        taken.push(far);
        for (g, c) in gap.iter_mut().zip(group) {
            *g = g.min(c.centroid.distance_squared(group[far].centroid));
        }
    }
    taken.into_iter().map(|i| group[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_classes_part_the_sphere_into_narrow_cones() {
        let axes = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
        let classes: std::collections::HashSet<u8> = axes.iter().map(|&n| normal_class(n)).collect();
        assert_eq!(classes.len(), 6, "the six axes fall in six classes");
        // Over a fine set of directions: every class is used, and two directions of one class
        // are never more than about 40° apart.
        let mut members: HashMap<u8, Vec<Vec3>> = HashMap::new();
        for i in 0..64 {
            for j in 0..128 {
                let (theta, phi) =
                    (std::f32::consts::PI * (i as f32 + 0.5) / 64.0, std::f32::consts::TAU * j as f32 / 128.0);
                let n = Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
                members.entry(normal_class(n)).or_default().push(n);
            }
        }
        assert_eq!(members.len(), (NORMAL_CELLS * NORMAL_CELLS) as usize);
        let widest = members
            .values()
            .map(|m| m.iter().flat_map(|a| m.iter().map(move |b| a.dot(*b))).fold(1.0f32, f32::min))
            .fold(1.0f32, f32::min);
        assert!(widest > 40f32.to_radians().cos() - 0.2, "a class spans {:.0}°", widest.acos().to_degrees());
    }

    #[test]
    fn spread_takes_far_apart_members_and_no_duplicates() {
        let at = |x: f32, face: u32| Candidate { face, centroid: Vec3::new(x, 0.0, 0.0), normal: Vec3::Y };
        let group: Vec<Candidate> = (0..11).map(|i| at(i as f32, i)).collect();
        let faces: Vec<u32> = spread(&group, 3).iter().map(|c| c.face).collect();
        assert_eq!(faces, vec![5, 0, 10]);
        let same = vec![at(1.0, 0), at(1.0, 1), at(1.0, 2)];
        assert_eq!(spread(&same, 7).len(), 1, "coincident members give one point");
    }
}
