//! The indirect term on patches (`--indirect patch`): pass 1's photons are binned per
//! patch and side as well as per face, so the term follows the light over a large face
//! (a Cornell wall is one quad) instead of being one constant there.
//!
//! Every diffuse planar face is cut into a grid of cells about `h` on a side in its own
//! plane, `h` chosen so the scene holds about the budget's number of patches (`--patches`);
//! a face smaller than a cell, a mesh cluster or one that reflects nothing diffusely is one
//! patch. A cell's area is the exact area of the face polygon inside it, so a cell the
//! polygon only grazes has the area it really has. A sphere, a cylinder's side and a disc
//! are cut on their own equal-area maps (longitude × height on the sphere's y axis or the
//! cylinder's, angle × squared radius on the disc; shaders/common/patches.glsl), so their
//! cells all have one area and the term follows the light around a ball too.
//!
//! Pass 2 (shaders/common/indirect.glsl) reads the bilinear blend of the 2 × 2 cells
//! around the shaded point, powers over areas: E(x) = Σ w_i Φ_i / Σ w_i A_i. Inside a face
//! it is the bilinear interpolation of the cells' irradiance (no visible cell edges); a
//! cell with little area weighs little; the two sides are never mixed, and faces are never
//! blended with each other (a wall's term does not reach through to the next room).
//!
//! Nor does it reach through what stands on the face: a partition on a continuous floor
//! would otherwise pass half of the lit cell's light to the dark cell beside it. So the
//! host tests once, camera-independent, which neighbouring cells of each cell a point can
//! see just above the surface on each side ([`patch_links`]), and pass 2 blends only those.

use glam::{DVec2, DVec3, Vec3};

use crate::bvh::Bvh;
use crate::gpu::constants::patch_link;
use crate::gpu::layout::{kind, photon, GpuFacePatches, GpuPatchIndirect, GpuPrimitive};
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
        correction: [0.0; 3],
        smoothed: 0.0,
    }
}

/// The faces a grid may cut: planar or one analytic primitive a map covers (`analytic`,
/// from [`analytic_faces`]), with a diffuse reflectance, of some area.
fn splittable(arrays: &SceneArrays, f: &crate::resident::arrays::Face, analytic: Option<&GpuPrimitive>) -> bool {
    (f.polygon.len() >= 3 || analytic.is_some())
        && f.area > 0.0
        && arrays.materials[f.material as usize].albedo[..3].iter().any(|&a| a > 0.0)
}

/// Per face, the sphere, cylinder side or disc it is (a face of one such primitive), if any.
fn analytic_faces(arrays: &SceneArrays) -> Vec<Option<GpuPrimitive>> {
    let mut out = vec![None; arrays.faces.len()];
    for p in &arrays.primitives {
        if matches!(p.kind, kind::SPHERE | kind::CYLINDER | kind::DISC) {
            out[p.face as usize] = Some(*p);
        }
    }
    out
}

/// The cell side that cuts the splittable area into `budget` squares (infinite: no cut).
pub fn cell_size(arrays: &SceneArrays, budget: u32) -> f64 {
    let analytic = analytic_faces(arrays);
    let area: f64 = arrays
        .faces
        .iter()
        .zip(&analytic)
        .filter(|(f, a)| splittable(arrays, f, a.as_ref()))
        .map(|(f, _)| f.area as f64)
        .sum();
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

    /// The cell of planar face `face` that holds point x, as the photons' shader computes it.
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
    let analytic = analytic_faces(arrays);
    let mut out = PatchLayout::default();
    for (f, a) in arrays.faces.iter().zip(&analytic) {
        let first_patch = out.areas.len() as u32;
        let grid = match a {
            _ if !splittable(arrays, f, a.as_ref()) => None,
            Some(p) => curved_grid(p, f.area, h),
            None => planar_grid(&f.polygon, h),
        };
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

/// A sphere's, cylinder side's or disc's grid of cells about `h` on a side on its
/// equal-area map (u around the axis, v along it or over the squared radius), every cell
/// area / cells; None where one cell holds it all. Its axes stay zero: the shader maps the
/// point through the primitive (patches.glsl, `curved_coordinates`).
fn curved_grid(p: &GpuPrimitive, area: f32, h: f64) -> Option<(GpuFacePatches, Vec<f32>)> {
    let cells = |l: f64| ((l / h).round().max(1.0) as u32).min(MAX_CELLS_PER_AXIS);
    let r = p.p0[3] as f64;
    let (nu, nv) = match p.kind {
        // Rows of equal height in y have equal area; at the equator a cell is square when
        // the rows are 2r / nv and the columns 2πr / nu apart.
        kind::SPHERE => (cells(2.0 * std::f64::consts::PI * r), cells(2.0 * r)),
        kind::CYLINDER => (cells(2.0 * std::f64::consts::PI * r), cells(Vec3::from_slice(&p.p1[..3]).length() as f64)),
        // Rings of equal area: the outermost is about r / (2 nv) wide.
        kind::DISC => (cells(2.0 * std::f64::consts::PI * r), cells(0.5 * r)),
        _ => return None,
    };
    if nu * nv <= 1 {
        return None;
    }
    let grid = GpuFacePatches { cells_u: nu, cells_v: nv, ..Default::default() };
    Some((grid, vec![area / (nu * nv) as f32; (nu * nv) as usize]))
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

/// The centroid of a simple polygon (None when it has no area).
fn polygon_centroid(p: &[DVec2]) -> Option<DVec2> {
    if p.len() < 3 {
        return None;
    }
    let (mut sum, mut twice_area) = (DVec2::ZERO, 0.0);
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        let cross = a.perp_dot(b);
        sum += (a + b) * cross;
        twice_area += cross;
    }
    (twice_area.abs() > 0.0).then(|| sum / (3.0 * twice_area))
}

fn polygon_area(p: &[DVec2]) -> f64 {
    if p.len() < 3 {
        return 0.0;
    }
    0.5 * (0..p.len()).map(|i| p[i].perp_dot(p[(i + 1) % p.len()])).sum::<f64>().abs()
}

/// How far above the surface the link segments run, in cell sides: low enough that a wall
/// standing on the face cuts them, high enough to clear the face itself.
const LINK_LIFT: f64 = 0.05;

/// What pass 2 needs of a patch side to blend only what x can see (GpuPatchIndirect's
/// `centre` and `links`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchLink {
    /// The centroid of the face's part in the cell, lifted LINK_LIFT cells to the side.
    pub centroid: [f32; 3],
    pub links: u32,
}

/// Per patch side (index 2·patch + side), which of the 3 × 3 cells around it are in
/// sight: bit (dj + 1)·3 + (di + 1) for the cell (i + di, j + dj). A neighbour is linked
/// where the segment between the two cells' lifted centroids meets nothing in the scene:
/// a partition, a block or a leg standing on a floor cuts the links across it. Pass 2
/// blends a fully linked cell's neighbours as they are, and in a cell with a cut link
/// (something stands in it or beside it) only those whose lifted centroid x sees, so the
/// lit side's light does not spread to the dark side. A face of one cell, and a cell the
/// face hardly covers, link everything and have no centroid (they blend as before).
pub fn patch_links(arrays: &SceneArrays, layout: &PatchLayout, bvh: &Bvh) -> Vec<PatchLink> {
    let mut out = vec![
        PatchLink { centroid: [0.0; 3], links: patch_link::ALL | patch_link::NO_CENTROID };
        2 * layout.areas.len()
    ];
    for (face, g) in layout.grids.iter().enumerate() {
        let (nu, nv) = (g.cells_u as i32, g.cells_v as i32);
        // One cell, or a curved face's map (zero axes): nothing to cut there.
        if nu * nv <= 1 || g.axis_u == [0.0; 3] {
            continue;
        }
        let (au, av) = (Vec3::from(g.axis_u).as_dvec3(), Vec3::from(g.axis_v).as_dvec3());
        // Grid coordinates (u, v in [0, 1]) back to space: x = origin + u·U + v·V.
        let (u_vec, v_vec) = (au / au.length_squared(), av / av.length_squared());
        let normal = u_vec.cross(v_vec).normalize_or_zero();
        let origin = Vec3::from(g.origin).as_dvec3();
        let side_len = (u_vec.length() / nu as f64).min(v_vec.length() / nv as f64);
        // One height for the whole face (each link's two ends alike), above the rounding
        // of the ray offsets at the face's coordinates.
        let step = |x: DVec3| crate::bvh::reference::offset_ray_step(x.as_vec3()) as f64;
        let lift = (LINK_LIFT * side_len).max(64.0 * step(origin).max(step(origin + u_vec + v_vec)));
        let index = |i: i32, j: i32| (g.first_patch + (j * nu + i) as u32) as usize;
        // The face in grid coordinates, and each cell's centroid of the part it holds.
        let flat: Vec<DVec2> = arrays.faces[face]
            .polygon
            .iter()
            .map(|x| {
                let d = x.as_dvec3() - origin;
                DVec2::new(d.dot(au), d.dot(av))
            })
            .collect();
        let centres: Vec<Option<DVec3>> = (0..nv)
            .flat_map(|j| (0..nu).map(move |i| (i, j)))
            .map(|(i, j)| {
                let lo = DVec2::new(i as f64 / nu as f64, j as f64 / nv as f64);
                let hi = DVec2::new((i + 1) as f64 / nu as f64, (j + 1) as f64 / nv as f64);
                let part = clip_to_rect(&flat, lo, hi);
                let c = polygon_centroid(&part)?;
                // A cell the face only grazes blends as before.
                (polygon_area(&part) > 1e-3 * (hi - lo).x * (hi - lo).y).then(|| origin + c.x * u_vec + c.y * v_vec)
            })
            .collect();
        for j in 0..nv {
            for i in 0..nu {
                let Some(a) = centres[(j * nu + i) as usize] else { continue };
                for side in 0..2 {
                    let up = if side == 0 { normal } else { -normal } * lift;
                    let mut links = 1 << 4;
                    let centroid = (a + up).as_vec3().to_array();
                    for dj in -1..=1 {
                        for di in -1..=1 {
                            let (ni, nj) = (i + di, j + dj);
                            // Off the grid there is nothing to block (pass 2 never reads it).
                            let inside = (di, dj) != (0, 0) && ni >= 0 && nj >= 0 && ni < nu && nj < nv;
                            let linked = match inside.then(|| centres[(nj * nu + ni) as usize]).flatten() {
                                Some(b) => {
                                    !crate::bvh::reference::any_hit_bvh(bvh, (a + up).as_vec3(), (b + up).as_vec3())
                                }
                                None => true,
                            };
                            if linked {
                                links |= 1 << ((dj + 1) * 3 + (di + 1));
                            }
                        }
                    }
                    out[2 * index(i, j) + side] = PatchLink { centroid, links };
                }
            }
        }
    }
    out
}

/// Per patch and side (index 2·patch + side), what pass 2 reads: the power that landed
/// after the direct light plus the tail's `tail[c]` times the last flight's, and the area.
/// `words` are the photon bins (faces first, then the patches), `unit` W per fixed-point unit,
/// `links` per patch side from [`patch_links`].
pub fn patch_indirect(
    words: &[u32],
    faces: u32,
    layout: &PatchLayout,
    unit: [f64; 3],
    tail: [f64; 3],
    links: &[PatchLink],
) -> Vec<GpuPatchIndirect> {
    let watts = |w: usize, c: usize| photon::units(words, w, c) * unit[c];
    let mut out = Vec::with_capacity(2 * layout.areas.len());
    for (patch, &area) in layout.areas.iter().enumerate() {
        for side in 0..2 {
            let landed = photon::patch_bin_index(faces, patch as u32, side, photon::PATCH_INDIRECT);
            let last = photon::patch_bin_index(faces, patch as u32, side, photon::PATCH_LAST_FLIGHT);
            let power: [f64; 3] = std::array::from_fn(|c| watts(landed, c) + tail[c] * watts(last, c));
            out.push(GpuPatchIndirect {
                power_area: [power[0] as f32, power[1] as f32, power[2] as f32, area],
                centre: links[2 * patch + side as usize].centroid,
                links: links[2 * patch + side as usize].links,
            });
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
    let value = |w: usize, c: usize| photon::units(words, w, c);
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

    #[test]
    fn a_wall_standing_on_a_floor_cuts_the_links_across_it_on_its_side_only() {
        // A 2 × 2 floor facing up, a slab 0.1 thick across it at x = 0.3 (not on a cell
        // boundary), from the floor up: the cells either side of the slab see each other
        // only underneath, where nothing stands; cells away from it link everything.
        let floor = vec![
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, -1.0),
        ];
        let mut arrays_scene = crate::scene::cornell_box();
        arrays_scene.objects.clear();
        arrays_scene.objects.push(crate::scene::Object {
            name: "floor".into(),
            material: 0,
            shape: crate::scene::Shape::Polygon { vertices: floor },
            source: None,
        });
        arrays_scene.objects.push(crate::scene::Object {
            name: "slab".into(),
            material: 0,
            shape: crate::scene::Shape::Box {
                min: Vec3::new(0.25, 0.0, -1.0),
                max: Vec3::new(0.35, 0.5, 1.0),
                rotate_y_deg: 0.0,
            },
            source: None,
        });
        let arrays = crate::resident::arrays::scene_arrays(&arrays_scene);
        let bvh = crate::bvh::build(arrays.primitives.clone());
        let layout = layout(&arrays, 64);
        let links = patch_links(&arrays, &layout, &bvh);
        let g = layout.grids[0];
        assert!(g.cells_u * g.cells_v >= 16, "{g:?}");
        let (mut cut, mut whole) = (0, 0);
        for j in 0..g.cells_v {
            for i in 0..g.cells_u {
                let p = (g.first_patch + j * g.cells_u + i) as usize;
                let x = Vec3::from(links[2 * p].centroid).x;
                assert_eq!(links[2 * p + 1].links, patch_link::ALL, "under the floor nothing stands");
                assert_eq!(links[2 * p].links & patch_link::NO_CENTROID, 0);
                // A cell whose centroid is more than a cell and a half from the slab.
                let side = 2.0 / g.cells_u.max(g.cells_v) as f32;
                if (x - 0.3).abs() > 0.05 + 1.5 * side {
                    assert_eq!(links[2 * p].links, patch_link::ALL, "cell ({i}, {j}) at x = {x}");
                    whole += 1;
                } else if links[2 * p].links != patch_link::ALL {
                    cut += 1;
                }
            }
        }
        // Every cell along the slab has a cut link (the slab spans the floor's depth).
        assert!(cut >= 2 * g.cells_v.min(g.cells_u), "{cut} cut cells");
        assert!(whole > 0);
    }

    #[test]
    fn spheres_cylinders_and_discs_are_cut_into_cells_of_one_area() {
        let mut scene = crate::scene::cornell_box();
        scene.objects.clear();
        for (k, shape) in [
            crate::scene::Shape::Sphere { center: Vec3::ZERO, radius: 1.0 },
            crate::scene::Shape::Cylinder {
                base: Vec3::new(3.0, 0.0, 0.0),
                top: Vec3::new(3.5, 2.0, 0.2),
                radius: 0.5,
                caps: true,
            },
        ]
        .into_iter()
        .enumerate()
        {
            scene.objects.push(crate::scene::Object { name: format!("shape {k}"), material: 0, shape, source: None });
        }
        let arrays = crate::resident::arrays::scene_arrays(&scene);
        let analytic = analytic_faces(&arrays);
        let budget = 400;
        let layout = layout(&arrays, budget);
        let h = cell_size(&arrays, budget);
        let mut kinds = Vec::new();
        for (face, f) in arrays.faces.iter().enumerate() {
            let g = layout.grids[face];
            let cells = (g.cells_u * g.cells_v) as usize;
            let areas = &layout.areas[g.first_patch as usize..g.first_patch as usize + cells];
            let sum: f64 = areas.iter().map(|&a| a as f64).sum();
            assert!((sum / f.area as f64 - 1.0).abs() < 1e-5, "face {face}: cells {sum}, face {}", f.area);
            assert!(areas.iter().all(|&a| (a - areas[0]).abs() <= 1e-6 * a), "face {face}: unequal cells");
            // About one cell per h², each map a grid of its own.
            let want = f.area as f64 / (h * h);
            assert!(
                (cells as f64) > 0.6 * want && (cells as f64) < 1.6 * want + 2.0,
                "face {face}: {cells} cells for {want:.1}"
            );
            assert_eq!(g.axis_u, [0.0; 3], "a curved grid keeps zero axes (patches.glsl tells it so)");
            kinds.push(analytic[face].expect("every face here is one analytic primitive").kind);
        }
        kinds.sort();
        assert_eq!(kinds, vec![kind::SPHERE, kind::CYLINDER, kind::DISC, kind::DISC]);
    }
}
