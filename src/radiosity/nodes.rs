//! The term on mesh clusters (src/resident/clusters.rs) as pass 2 reads it in `patch`: a
//! value per mesh vertex (node) and side, blended barycentrically over each cluster
//! triangle (shaders/common/indirect.glsl, `node_irradiance`), so the term is continuous
//! across the clusters of one mesh. Computed on the host from pass 1's patch results each
//! time they are bound (cheap: a fraction of a second at 10⁶ triangles, in parallel over
//! the nodes), never cached.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::patches::PatchLayout;
use crate::gpu::layout::GpuPatchIndirect;
use crate::resident::arrays::SceneArrays;

/// Per node and side (index 2·node + side), the irradiance pass 2 blends over a cluster's
/// triangles (w: the weight it had). A node's value is a smooth kernel mean of the
/// clusters of its own mesh around it: each cluster c within the kernel's reach weighs
/// A_c · (1 − d²/r²)² · max(n · n_c, 0), d its centroid's distance, n and n_c the node's
/// and the cluster's normals, r = NODE_REACH cluster cells. So the term varies smoothly
/// over a mesh at the scale of its clusters (no cluster edges show), facing-away parts of
/// a thin mesh do not mix, and no light crosses to another object. A node with no cluster
/// in reach takes the area-weighted mean of its own triangles' clusters.
pub fn node_irradiance(arrays: &SceneArrays, layout: &PatchLayout, patches: &[GpuPatchIndirect]) -> Vec<[f32; 4]> {
    let nodes_of = |p: &crate::gpu::layout::GpuPrimitive| {
        p.p1[3].to_bits().checked_sub(1).and_then(|i| arrays.triangle_nodes.get(i as usize))
    };
    let irradiance = |f: usize, side: usize| {
        let v = patches[2 * layout.grids[f].first_patch as usize + side].power_area;
        if v[3] > 0.0 {
            DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64) / v[3] as f64
        } else {
            DVec3::ZERO
        }
    };
    // The clusters (faces) and the nodes: area-weighted centroids and normals.
    let faces = arrays.faces.len();
    let mut cluster_sum = vec![(DVec3::ZERO, DVec3::ZERO, 0.0f64, 0u32); faces];
    let nodes = arrays.node_count as usize;
    let mut node_at = vec![(DVec3::ZERO, DVec3::ZERO); nodes];
    // Per node and side, the area-weighted mean of its own triangles' clusters: where no
    // cluster lies within the kernel's reach (a node at the corner of a long cluster).
    let mut adjacent = vec![(DVec3::ZERO, 0.0f64); 2 * nodes];
    for p in &arrays.primitives {
        let Some(n) = nodes_of(p) else { continue };
        let o = Vec3::from_slice(&p.p0[..3]).as_dvec3();
        let (e1, e2) = (Vec3::from_slice(&p.p1[..3]).as_dvec3(), Vec3::from_slice(&p.p2[..3]).as_dvec3());
        let cross = e1.cross(e2);
        let area = 0.5 * cross.length();
        let c = &mut cluster_sum[p.face as usize];
        c.0 += area * (o + (e1 + e2) / 3.0);
        c.1 += 0.5 * cross;
        c.2 += area;
        c.3 = p.object;
        for (k, at) in [o, o + e1, o + e2].into_iter().enumerate() {
            node_at[n[k] as usize] = (at, node_at[n[k] as usize].1 + 0.5 * cross);
        }
    }
    for p in &arrays.primitives {
        let Some(n) = nodes_of(p) else { continue };
        let area = 0.5 * Vec3::from_slice(&p.p1[..3]).cross(Vec3::from_slice(&p.p2[..3])).length() as f64;
        for side in 0..2 {
            let e = irradiance(p.face as usize, side);
            for &k in &n[..3] {
                let a = &mut adjacent[2 * k as usize + side];
                *a = (a.0 + area * e, a.1 + area);
            }
        }
    }
    let h = arrays.clusters.cell_size as f64;
    let reach = NODE_REACH * h;
    let cell = |x: DVec3| (x / h).floor().as_ivec3();
    let mut grid: std::collections::HashMap<(u32, glam::IVec3), Vec<usize>> = std::collections::HashMap::new();
    for (f, c) in cluster_sum.iter().enumerate() {
        if c.2 > 0.0 {
            grid.entry((c.3, cell(c.0 / c.2))).or_default().push(f);
        }
    }
    // A node's object: that of a triangle using it.
    let mut node_object = vec![u32::MAX; nodes];
    for p in &arrays.primitives {
        if let Some(n) = nodes_of(p) {
            n[..3].iter().for_each(|&k| node_object[k as usize] = p.object);
        }
    }
    let span = NODE_REACH.ceil() as i32;
    // Per cluster: centroid, unit normal, area, irradiance per side.
    let clusters: Vec<(DVec3, DVec3, f64, [DVec3; 2])> = cluster_sum
        .iter()
        .enumerate()
        .map(|(f, c)| {
            let centroid = if c.2 > 0.0 { c.0 / c.2 } else { DVec3::ZERO };
            (centroid, c.1.normalize_or_zero(), c.2, [irradiance(f, 0), irradiance(f, 1)])
        })
        .collect();
    // The clusters near each cell with nodes, gathered once per cell (nodes of one cell
    // share them): those whose centroid lies within the kernel's reach of the cell's box,
    // the only ones that can weigh for a node inside it (a third of the 5³ cells around).
    // Then every node on its own: in parallel, each node's sum in the same order whatever
    // the thread count, so the same bits.
    let home_of = |k: usize| (node_object[k] != u32::MAX).then(|| (node_object[k], cell(node_at[k].0)));
    let mut near: std::collections::HashMap<(u32, glam::IVec3), Vec<usize>> = std::collections::HashMap::new();
    for home in (0..nodes).filter_map(home_of) {
        near.entry(home).or_insert_with(|| {
            let (lo, hi) = (home.1.as_dvec3() * h, (home.1 + 1).as_dvec3() * h);
            let mut list = Vec::new();
            for dz in -span..=span {
                for dy in -span..=span {
                    for dx in -span..=span {
                        let Some(l) = grid.get(&(home.0, home.1 + glam::IVec3::new(dx, dy, dz))) else { continue };
                        list.extend(l.iter().filter(|&&f| {
                            let c = clusters[f].0;
                            (c - c.clamp(lo, hi)).length_squared() < reach * reach
                        }));
                    }
                }
            }
            list
        });
    }
    let mut out = vec![[0.0f32; 4]; 2 * nodes];
    out.par_chunks_mut(2).enumerate().for_each(|(k, pair)| {
        let Some(home) = home_of(k) else { return };
        let (x, normal_sum) = node_at[k];
        let n = normal_sum.normalize_or_zero();
        let mut sum = [DVec3::ZERO; 2];
        let mut weight = 0.0;
        for &f in &near[&home] {
            let (centroid, normal, area, e) = &clusters[f];
            let d2 = (*centroid - x).length_squared() / (reach * reach);
            let facing = (n.dot(*normal) - NODE_COS) / (1.0 - NODE_COS);
            if d2 >= 1.0 || facing <= 0.0 {
                continue;
            }
            let w = area * (1.0 - d2) * (1.0 - d2) * facing * facing;
            sum[0] += w * e[0];
            sum[1] += w * e[1];
            weight += w;
        }
        for (side, value) in pair.iter_mut().enumerate() {
            let (v, w) = if weight > 0.0 {
                (sum[side] / weight, weight)
            } else {
                let (s, a) = adjacent[2 * k + side];
                (s / a.max(f64::MIN_POSITIVE), a)
            };
            *value = [v.x as f32, v.y as f32, v.z as f32, w as f32];
        }
    });
    out
}

/// The reach of a node's kernel in cluster cells (clusters are about one cell across, so
/// a node sees those around it and not the far side of a small object's curve). Measured
/// on the bumpy ball (see clusters.rs): reach 0.75 / 1.25 cells put the ball's mean +2.4 /
/// +3.3 % off Mitsuba's, but 0.75 nearly doubles the noise (relMSE 0.0042 / 0.0023).
const NODE_REACH: f64 = 1.25;
/// The cosine past which a cluster's normal no longer counts for a node's (45°; 30° and
/// 60° measured within 0.2 % of it).
const NODE_COS: f64 = std::f64::consts::FRAC_1_SQRT_2;
