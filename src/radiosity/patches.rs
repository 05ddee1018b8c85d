//! The indirect term on patches (`--indirect patch`): pass 1's photons are binned per
//! patch and side as well as per face, so the term follows the light over a large face
//! (a Cornell wall is one quad) instead of being one constant there.
//!
//! Every diffuse planar face is cut into a grid of cells about `h` on a side in its own
//! plane, `h` chosen so the scene holds about the budget's number of patches (`--patches`);
//! a face smaller than a cell, a curved face or one that reflects nothing diffusely is one
//! patch. A cell's area is the exact area of the face polygon inside it, so a cell the
//! polygon only grazes has the area it really has.
//!
//! Pass 2 (shaders/common/indirect.glsl) reads the bilinear blend of the 2 × 2 cells
//! around the shaded point, powers over areas: E(x) = Σ w_i Φ_i / Σ w_i A_i. Inside a face
//! it is the bilinear interpolation of the cells' irradiance (no visible cell edges); a
//! cell with little area weighs little; the two sides are never mixed, and faces are never
//! blended with each other (a wall's term does not reach through to the next room).

use glam::{DVec2, DVec3, Vec3};

use crate::gpu::layout::{photon, GpuFacePatches, GpuPatchIndirect};
use crate::resident::arrays::SceneArrays;

/// Patches of the whole scene `--patches` asks for by default: as many as the cells mesh
/// clustering cuts the scene into (src/resident/clusters.rs), so both resolve alike.
pub const DEFAULT_PATCHES: u32 = crate::resident::clusters::CLUSTER_CELLS;
/// Most cells along either axis of one face (a long thin face is not cut into slivers
/// finer than the rest of the scene either).
pub const MAX_CELLS_PER_AXIS: u32 = 64;

/// Every face's patch grid and every patch's area.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PatchLayout {
    /// Per face, as pass 1's photons and pass 2 read it.
    pub grids: Vec<GpuFacePatches>,
    /// Per patch, m².
    pub areas: Vec<f32>,
}

/// What `--stats` says of a layout: its patches, the faces cut, the cell side asked for,
/// the mesh clusters, and from the photon bins `words` (`faces` faces) the photons per
/// patch and the predicted error of the term ([`patch_statistics`]).
pub fn report(
    layout: &PatchLayout,
    arrays: &SceneArrays,
    budget: u32,
    words: &[u32],
    faces: u32,
) -> super::energy::PatchReport {
    let (photons_per_patch, predicted_error) = patch_statistics(words, faces, layout);
    super::energy::PatchReport {
        photons_per_patch,
        predicted_error,
        count: layout.count(),
        faces_split: layout.grids.iter().filter(|g| g.cells_u * g.cells_v > 1).count() as u32,
        cell_size: cell_size(arrays, budget),
        clusters: arrays.clusters.clusters,
        clustered_faces: arrays.clusters.faces_in - arrays.clusters.faces_out + arrays.clusters.clusters,
        cluster_cell: arrays.clusters.cell_size as f64,
    }
}

/// The faces a grid may cut: planar, with a diffuse reflectance, of some area.
fn splittable(arrays: &SceneArrays, f: &crate::resident::arrays::Face) -> bool {
    f.polygon.len() >= 3 && f.area > 0.0 && arrays.materials[f.material as usize].albedo[..3].iter().any(|&a| a > 0.0)
}

/// The cell side that cuts the splittable area into `budget` squares (infinite: no cut).
fn cell_size(arrays: &SceneArrays, budget: u32) -> f64 {
    let area: f64 = arrays.faces.iter().filter(|f| splittable(arrays, f)).map(|f| f.area as f64).sum();
    if area > 0.0 && budget > 0 {
        (area / budget as f64).sqrt()
    } else {
        f64::INFINITY
    }
}

impl PatchLayout {
    pub fn count(&self) -> u32 {
        self.areas.len() as u32
    }

    /// The cell of face `face` that holds point x, as the photons' shader computes it.
    pub fn patch_at(&self, face: usize, x: Vec3) -> u32 {
        let g = &self.grids[face];
        let o = Vec3::from(g.origin);
        let cell = |axis: [f32; 3], n: u32| {
            let t = (x - o).dot(Vec3::from(axis)) * n as f32;
            (t.floor().max(0.0) as u32).min(n - 1)
        };
        g.first_patch + cell(g.axis_v, g.cells_v) * g.cells_u + cell(g.axis_u, g.cells_u)
    }
}

/// The patch grids of a scene for a budget of about `budget` patches.
pub fn layout(arrays: &SceneArrays, budget: u32) -> PatchLayout {
    let h = cell_size(arrays, budget);
    let mut out = PatchLayout::default();
    for f in &arrays.faces {
        let first_patch = out.areas.len() as u32;
        let grid = if splittable(arrays, f) { planar_grid(&f.polygon, h) } else { None };
        match grid {
            Some((g, areas)) => {
                out.grids.push(GpuFacePatches { first_patch, ..g });
                out.areas.extend(areas);
            }
            None => {
                out.grids.push(GpuFacePatches { first_patch, cells_u: 1, cells_v: 1, ..Default::default() });
                out.areas.push(f.area);
            }
        }
    }
    out
}

/// A planar polygon's grid of cells about `h` on a side (its frame along its longest
/// edge), with the polygon's area in each cell; None where one cell holds it all.
fn planar_grid(polygon: &[Vec3], h: f64) -> Option<(GpuFacePatches, Vec<f32>)> {
    let p: Vec<DVec3> = polygon.iter().map(|v| v.as_dvec3()).collect();
    let mut newell = DVec3::ZERO;
    for i in 1..p.len() - 1 {
        newell += (p[i] - p[0]).cross(p[i + 1] - p[0]);
    }
    let n = newell.try_normalize()?;
    let longest = (0..p.len()).map(|i| p[(i + 1) % p.len()] - p[i]).max_by(|a, b| a.length().total_cmp(&b.length()))?;
    let e_u = longest.try_normalize()?;
    let e_v = n.cross(e_u);
    let flat: Vec<DVec2> = p.iter().map(|v| DVec2::new((*v - p[0]).dot(e_u), (*v - p[0]).dot(e_v))).collect();
    let (lo, hi) = flat
        .iter()
        .fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    let size = hi - lo;
    let cells = |l: f64| ((l / h).round().max(1.0) as u32).min(MAX_CELLS_PER_AXIS);
    let (nu, nv) = (cells(size.x), cells(size.y));
    if nu * nv <= 1 || size.min_element() <= 0.0 {
        return None;
    }
    let origin = p[0] + lo.x * e_u + lo.y * e_v;
    let mut areas = Vec::with_capacity((nu * nv) as usize);
    for j in 0..nv {
        for i in 0..nu {
            let a = lo + size * DVec2::new(i as f64 / nu as f64, j as f64 / nv as f64);
            let b = lo + size * DVec2::new((i + 1) as f64 / nu as f64, (j + 1) as f64 / nv as f64);
            areas.push(polygon_area(&clip_to_rect(&flat, a, b)) as f32);
        }
    }
    let axis = |e: DVec3, l: f64| (e / l).as_vec3().to_array();
    let grid = GpuFacePatches {
        origin: origin.as_vec3().to_array(),
        first_patch: 0,
        axis_u: axis(e_u, size.x),
        cells_u: nu,
        axis_v: axis(e_v, size.y),
        cells_v: nv,
    };
    Some((grid, areas))
}

/// A convex polygon clipped to the rectangle [a, b] (Sutherland–Hodgman, one edge at a time).
fn clip_to_rect(polygon: &[DVec2], a: DVec2, b: DVec2) -> Vec<DVec2> {
    let mut out = polygon.to_vec();
    // Each half-plane as (axis, bound, keep below): x ≥ a.x, x ≤ b.x, y ≥ a.y, y ≤ b.y.
    for (axis, bound, below) in [(0, a.x, false), (0, b.x, true), (1, a.y, false), (1, b.y, true)] {
        let inside = |v: DVec2| if below { v[axis] <= bound } else { v[axis] >= bound };
        let input = std::mem::take(&mut out);
        for k in 0..input.len() {
            let (s, e) = (input[k], input[(k + 1) % input.len()]);
            let cross = |s: DVec2, e: DVec2| s + (e - s) * ((bound - s[axis]) / (e[axis] - s[axis]));
            match (inside(s), inside(e)) {
                (true, true) => out.push(e),
                (true, false) => out.push(cross(s, e)),
                (false, true) => {
                    out.push(cross(s, e));
                    out.push(e);
                }
                (false, false) => {}
            }
        }
    }
    out
}

fn polygon_area(p: &[DVec2]) -> f64 {
    if p.len() < 3 {
        return 0.0;
    }
    0.5 * (0..p.len()).map(|i| p[i].perp_dot(p[(i + 1) % p.len()])).sum::<f64>().abs()
}

/// Per patch and side (index 2·patch + side), what pass 2 reads: the power that landed
/// after the direct light plus the tail's `tail[c]` times the last flight's, and the area.
/// `words` are the photon bins (faces first, then the patches), `unit` W per fixed-point unit.
pub fn patch_indirect(
    words: &[u32],
    faces: u32,
    layout: &PatchLayout,
    unit: [f64; 3],
    tail: [f64; 3],
) -> Vec<GpuPatchIndirect> {
    let watts = |w: usize, c: usize| (words[w + 2 * c] as u64 | (words[w + 2 * c + 1] as u64) << 32) as f64 * unit[c];
    let mut out = Vec::with_capacity(2 * layout.areas.len());
    for (patch, &area) in layout.areas.iter().enumerate() {
        for side in 0..2 {
            let landed = photon::patch_bin_index(faces, patch as u32, side, photon::PATCH_INDIRECT);
            let last = photon::patch_bin_index(faces, patch as u32, side, photon::PATCH_LAST_FLIGHT);
            let power: [f64; 3] = std::array::from_fn(|c| watts(landed, c) + tail[c] * watts(last, c));
            out.push(GpuPatchIndirect { power_area: [power[0] as f32, power[1] as f32, power[2] as f32, area] });
        }
    }
    out
}

/// The photons' own measure of their noise per patch side, from the deposits' sum V and
/// second moment S (PATCH_SQUARES) of every lit patch side: V² / S is the number of
/// deposits of equal weight that would give the same noise (returned: its median over the
/// lit patch sides, green), and √S the standard error of the patch's power if the
/// deposits were independent. Returned per channel: the term's relative RMS error over the
/// scene, ‖σ_E‖ / ‖E‖ with E = V / A and σ_E = √S / A per patch side and ‖f‖² = Σ A f²
/// (a patch side lit by one stray photon, nearly black, weighs as little as its light).
/// The photons' stratification makes the true error lower; a test measures by how much.
pub fn patch_statistics(words: &[u32], faces: u32, layout: &PatchLayout) -> (f64, [f64; 3]) {
    let value = |w: usize, c: usize| (words[w + 2 * c] as u64 | (words[w + 2 * c + 1] as u64) << 32) as f64;
    let (mut counts, mut noise, mut signal) = (Vec::new(), [0.0f64; 3], [0.0f64; 3]);
    for (patch, &area) in layout.areas.iter().enumerate() {
        for side in 0..2 {
            let landed = photon::patch_bin_index(faces, patch as u32, side, photon::PATCH_INDIRECT);
            let squares = photon::patch_bin_index(faces, patch as u32, side, photon::PATCH_SQUARES);
            if value(landed, 1) <= 0.0 {
                continue;
            }
            for c in 0..3 {
                let (v, q) = (value(landed, c), value(squares, c) / photon::PATCH_SQUARE_SCALE);
                // Σ A (√S / A)² and Σ A (V / A)².
                noise[c] += q / area.max(f32::MIN_POSITIVE) as f64;
                signal[c] += v * v / area.max(f32::MIN_POSITIVE) as f64;
            }
            let (v, q) = (value(landed, 1), value(squares, 1) / photon::PATCH_SQUARE_SCALE);
            counts.push(if q > 0.0 { v * v / q } else { 0.0 });
        }
    }
    counts.sort_by(f64::total_cmp);
    let median = counts.get(counts.len() / 2).copied().unwrap_or(0.0);
    let error = std::array::from_fn(|c| if signal[c] > 0.0 { (noise[c] / signal[c]).sqrt() } else { 0.0 });
    (median, error)
}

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
    // share them): 10⁶ triangles take a fraction of a second, not one grid walk per node.
    let mut near: std::collections::HashMap<(u32, glam::IVec3), Vec<usize>> = std::collections::HashMap::new();
    let mut out = vec![[0.0f32; 4]; 2 * nodes];
    for (k, &(x, normal_sum)) in node_at.iter().enumerate() {
        if node_object[k] == u32::MAX {
            continue;
        }
        let n = normal_sum.normalize_or_zero();
        let mut sum = [DVec3::ZERO; 2];
        let mut weight = 0.0;
        let home = (node_object[k], cell(x));
        let candidates = near.entry(home).or_insert_with(|| {
            let mut list = Vec::new();
            for dz in -span..=span {
                for dy in -span..=span {
                    for dx in -span..=span {
                        if let Some(l) = grid.get(&(home.0, home.1 + glam::IVec3::new(dx, dy, dz))) {
                            list.extend_from_slice(l);
                        }
                    }
                }
            }
            list
        });
        for &f in candidates.iter() {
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
        for side in 0..2 {
            let (v, w) = if weight > 0.0 {
                (sum[side] / weight, weight)
            } else {
                let (s, a) = adjacent[2 * k + side];
                (s / a.max(f64::MIN_POSITIVE), a)
            };
            out[2 * k + side] = [v.x as f32, v.y as f32, v.z as f32, w as f32];
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_arrays(polygons: &[Vec<Vec3>]) -> SceneArrays {
        let mut scene = crate::scene::cornell_box();
        scene.objects.clear();
        for (k, p) in polygons.iter().enumerate() {
            scene.objects.push(crate::scene::Object {
                name: format!("polygon {k}"),
                material: 0,
                shape: crate::scene::Shape::Polygon { vertices: p.clone() },
                source: None,
            });
        }
        crate::resident::arrays::scene_arrays(&scene)
    }

    #[test]
    fn cells_hold_the_whole_face_and_the_budget_is_kept() {
        // A 2 × 1 rectangle, a right triangle and a pentagon, none aligned with the axes.
        let r = glam::Mat3::from_rotation_y(0.3) * glam::Mat3::from_rotation_x(0.7);
        let polygons: Vec<Vec<Vec3>> = [
            vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(2.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            vec![Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 1.0), Vec3::new(0.0, 1.5, 1.0)],
            vec![
                Vec3::new(0.0, 0.0, 2.0),
                Vec3::new(1.0, -0.2, 2.0),
                Vec3::new(1.4, 0.7, 2.0),
                Vec3::new(0.5, 1.3, 2.0),
                Vec3::new(-0.3, 0.8, 2.0),
            ],
        ]
        .into_iter()
        .map(|p| p.into_iter().map(|v| r * v).collect())
        .collect();
        let arrays = quad_arrays(&polygons);
        for budget in [1, 16, 256, 4096] {
            let layout = layout(&arrays, budget);
            for (face, f) in arrays.faces.iter().enumerate() {
                let g = layout.grids[face];
                let cells =
                    (g.first_patch..g.first_patch + g.cells_u * g.cells_v).map(|p| layout.areas[p as usize] as f64);
                let sum: f64 = cells.sum();
                assert!(
                    (sum / f.area as f64 - 1.0).abs() < 1e-5,
                    "budget {budget}, face {face}: cells {sum}, face {}",
                    f.area
                );
            }
            let count = layout.count() as f64;
            assert!(count <= 1.6 * budget as f64 + 3.0, "budget {budget}: {count} patches");
            if budget >= 256 {
                assert!(count >= 0.6 * budget as f64, "budget {budget}: {count} patches");
            }
        }
    }

    #[test]
    fn a_point_falls_in_the_cell_whose_area_holds_it() {
        // Points of the rectangle land in cells of non-zero area, each cell in turn, and a
        // point on the border (or just off it by rounding) still finds a cell of the face.
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 1.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        let arrays = quad_arrays(&[p]);
        let layout = layout(&arrays, 32);
        let g = layout.grids[0];
        assert_eq!((g.cells_u, g.cells_v), (8, 4));
        let mut seen = vec![0u32; 32];
        for j in 0..40 {
            for i in 0..80 {
                let x = Vec3::new((i as f32 + 0.5) / 40.0, 0.0, (j as f32 + 0.5) / 40.0);
                seen[layout.patch_at(0, x) as usize] += 1;
            }
        }
        assert!(seen.iter().all(|&n| n == 100), "{seen:?}");
        for x in [Vec3::new(-1e-6, 0.0, -1e-6), Vec3::new(2.0 + 1e-6, 0.0, 1.0 + 1e-6)] {
            assert!(layout.patch_at(0, x) < 32);
        }
    }
}
