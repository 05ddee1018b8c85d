//! Noise-aware smoothing of the patch term (`--indirect patch`): the photons measure their
//! own noise per cell, so each face side smooths its cells as far as that noise calls for
//! and no further (see [`smooth_faces`]). Runs on the host after pass 1's read-back, in a
//! few milliseconds; the result is what the pass-1 cache holds.

use crate::gpu::layout::{photon, GpuPatchIndirect};

use super::patches::PatchLayout;

/// Smooths each planar face side's cells by a local linear fit over their neighbours,
/// weighted down where a difference is more than their noise explains, over as wide a window
/// (radius 0 to [`SMOOTHING_MAX_RADIUS`] cells) as Stein's unbiased risk estimate says lowers
/// the error. Returns the fraction of the cut faces' area (both sides counted) smoothed.
///
/// Why: a cell holds fewer photons than its face, so where the light over a face is nearly
/// even (a closed room that reflects 98 %) the cells show their noise, and a constant per
/// face would be the better estimate; where the light varies (a shadow beside a box, the
/// darkening into a corner) the cells are. The photons measure their own noise, so each
/// face side can choose:
///
/// - the noise: per cell, the variance σ² of its irradiance E from the deposits' second
///   moment, the tail's share of the last flight's included, and at least one typical
///   deposit's (a cell no photon reached is not known to be dark). The second moment matches
///   the spread over seeds within 3 % (tests/indirect_faces.rs).
/// - the fit at radius r: for each cell i, E ≈ a + b·du + c·dv by least squares over the
///   cells j reached from i in at most r steps between 4-neighbours in sight of each other
///   ([`patch_links`](super::patches::patch_links): nothing crosses a wall standing on the
///   face), weighted A_j · (1 − d²/(r + 1)²)² · exp(−|E_j − E_i|² / (2 k² (σ_i² + σ_j²))),
///   k = [`SMOOTHING_K`]; the new E_i is a. A difference of a few σ (a shadow's edge, well
///   lit) weighs nothing, one within the noise counts in full. A linear fit, unlike a mean
///   or a diffusion, keeps a linear gradient exactly, at the face's edges too (where the
///   corner darkening is).
/// - the radius: the one that minimises SURE = Σ_i A_i (|Ê_i − E_i|² + (2 L_ii − 1) σ_i²),
///   L_ii the fit's weight of cell i's own value: an unbiased estimate of the error Σ_i A_i
///   |Ê_i − E_i^true|² (for the weights taken as fixed). Where the noise is small beside the
///   light's own variation, r = 0 and the cells stay as the photons left them.
///
/// Each face side then keeps its power exactly (the fit's values are scaled to it, after
/// any negative one is clamped to 0). Curved faces are left as they are: on their maps the
/// light follows the normal, not the map's coordinates. Sides and faces are never mixed.
/// `values` are as [`patch_indirect`](super::patches::patch_indirect) made them, before the
/// caustic map gives any power back (that power has no noise measure here).
pub fn smooth_faces(
    values: &mut [GpuPatchIndirect],
    words: &[u32],
    faces: u32,
    layout: &PatchLayout,
    unit: [f64; 3],
    tail: [f64; 3],
) -> f64 {
    let (mut smoothed, mut cut) = (0.0f64, 0.0f64);
    for grid in &layout.grids {
        let n = (grid.cells_u * grid.cells_v) as usize;
        // A curved face's map has zero axes.
        if n < 2 || grid.axis_u == [0.0; 3] {
            continue;
        }
        for side in 0..2 {
            let area: f64 =
                (0..n).map(|i| layout.areas[grid.first_patch as usize + i] as f64).filter(|a| *a > 0.0).sum();
            cut += area;
            let Some(cells) = Cells::read(values, words, faces, layout, grid, side, unit, tail) else { continue };
            let mut best = (0, cells.sure_unsmoothed(), Vec::new());
            for r in 1..=SMOOTHING_MAX_RADIUS {
                let fit = cells.fit(r);
                let sure = cells.sure(&fit);
                if sure < best.1 {
                    best = (r, sure, fit);
                }
            }
            if best.0 == 0 {
                continue;
            }
            smoothed += area;
            cells.write(values, grid, side, best.2.into_iter().map(|f| f.0).collect());
        }
    }
    if cut > 0.0 {
        smoothed / cut
    } else {
        0.0
    }
}

/// One face side's cells as the smoothing sees them.
struct Cells {
    nu: usize,
    area: Vec<f64>,
    /// Irradiance per channel (0 in a cell of no area).
    e: Vec<[f64; 3]>,
    /// Noise variance of the irradiance, Σ over the channels.
    sigma2: Vec<f64>,
    /// Per cell, the 4-neighbours it exchanges with: both with area, in sight both ways.
    adjacent: Vec<Vec<usize>>,
}

impl Cells {
    /// The cells of `grid`'s side `side`, or None where no light landed on it.
    #[allow(clippy::too_many_arguments)]
    fn read(
        values: &[GpuPatchIndirect],
        words: &[u32],
        faces: u32,
        layout: &PatchLayout,
        grid: &crate::gpu::layout::GpuFacePatches,
        side: usize,
        unit: [f64; 3],
        tail: [f64; 3],
    ) -> Option<Cells> {
        let (nu, nv) = (grid.cells_u as usize, grid.cells_v as usize);
        let n = nu * nv;
        let first = grid.first_patch as usize;
        let value = |i: usize| &values[2 * (first + i) + side];
        let area: Vec<f64> = (0..n).map(|i| (layout.areas[first + i] as f64).max(0.0)).collect();
        // Var(Σ_all v + t Σ_last v) = S_all + (2t + t²) S_last for independent deposits.
        let last_weight = tail.map(|t| 2.0 * t + t * t);
        let variance: Vec<f64> = (0..n)
            .map(|i| {
                let p = (first + i) as u32;
                let squares = photon::patch_bin_index(faces, p, side as u32, photon::PATCH_SQUARES);
                let last = photon::patch_bin_index(faces, p, side as u32, photon::PATCH_LAST_SQUARES);
                (0..3)
                    .map(|c| {
                        (photon::units(words, squares, c) + last_weight[c] * photon::units(words, last, c))
                            / photon::PATCH_SQUARE_SCALE
                            * unit[c]
                            * unit[c]
                    })
                    .sum()
            })
            .collect();
        let power: f64 = (0..n).map(|i| value(i).power_area[..3].iter().map(|&x| x as f64).sum::<f64>()).sum();
        if !(power > 0.0) {
            return None;
        }
        // One typical deposit (equal deposits v: S / V = v), the least a cell's noise is.
        let floor = (variance.iter().sum::<f64>() / power).powi(2);
        let lit = |i: usize| area[i] > 0.0;
        let sigma2 = (0..n).map(|i| if lit(i) { variance[i].max(floor) / (area[i] * area[i]) } else { 0.0 }).collect();
        let e = (0..n)
            .map(|i| std::array::from_fn(|c| if lit(i) { value(i).power_area[c] as f64 / area[i] } else { 0.0 }))
            .collect();
        let linked = |i: usize, di: i32, dj: i32| value(i).links & (1 << ((dj + 1) * 3 + (di + 1))) != 0;
        let mut adjacent = vec![Vec::new(); n];
        for j in 0..nv {
            for i in 0..nu {
                let a = j * nu + i;
                let mut pair = |b: usize, di: i32, dj: i32| {
                    if lit(a) && lit(b) && linked(a, di, dj) && linked(b, -di, -dj) {
                        adjacent[a].push(b);
                        adjacent[b].push(a);
                    }
                };
                if i + 1 < nu {
                    pair(a + 1, 1, 0);
                }
                if j + 1 < nv {
                    pair(a + nu, 0, 1);
                }
            }
        }
        Some(Cells { nu, area, e, sigma2, adjacent })
    }

    fn lit(&self, i: usize) -> bool {
        self.area[i] > 0.0
    }

    /// SURE of the cells as they are: Σ A_i σ_i².
    fn sure_unsmoothed(&self) -> f64 {
        (0..self.area.len()).map(|i| self.area[i] * self.sigma2[i]).sum()
    }

    /// SURE of a fit (per cell: the new irradiance and L_ii).
    fn sure(&self, fit: &[([f64; 3], f64)]) -> f64 {
        (0..self.area.len())
            .filter(|&i| self.lit(i))
            .map(|i| {
                let moved: f64 = (0..3).map(|c| (fit[i].0[c] - self.e[i][c]).powi(2)).sum();
                self.area[i] * (moved + (2.0 * fit[i].1 - 1.0) * self.sigma2[i])
            })
            .sum()
    }

    /// The local linear fit of every cell at radius `r`: (irradiance, L_ii); a cell of no
    /// area keeps 0.
    fn fit(&self, r: usize) -> Vec<([f64; 3], f64)> {
        let n = self.area.len();
        let (mut depth, mut window) = (vec![usize::MAX; n], Vec::new());
        (0..n)
            .map(|i| {
                if !self.lit(i) {
                    return ([0.0; 3], 1.0);
                }
                // The cells within r linked steps (breadth first).
                window.clear();
                window.push(i);
                depth[i] = 0;
                let mut k = 0;
                while k < window.len() {
                    let a = window[k];
                    k += 1;
                    if depth[a] == r {
                        continue;
                    }
                    for &b in &self.adjacent[a] {
                        if depth[b] == usize::MAX {
                            depth[b] = depth[a] + 1;
                            window.push(b);
                        }
                    }
                }
                let fit = self.fit_at(i, &window, r);
                window.iter().for_each(|&a| depth[a] = usize::MAX);
                fit
            })
            .collect()
    }

    /// Cell i's weighted least-squares plane over `window` (i first) at radius `r`.
    fn fit_at(&self, i: usize, window: &[usize], r: usize) -> ([f64; 3], f64) {
        let (ui, vi) = ((i % self.nu) as f64, (i / self.nu) as f64);
        let h2 = ((r + 1) * (r + 1)) as f64;
        let (mut m, mut b) = ([[0.0f64; 3]; 3], [[0.0f64; 3]; 3]);
        let mut total = 0.0;
        for &j in window {
            let (du, dv) = ((j % self.nu) as f64 - ui, (j / self.nu) as f64 - vi);
            let spatial = (1.0 - (du * du + dv * dv) / h2).max(0.0).powi(2);
            let d2: f64 = (0..3).map(|c| (self.e[j][c] - self.e[i][c]).powi(2)).sum();
            let s2 = self.sigma2[i] + self.sigma2[j];
            let range = if j == i {
                1.0
            } else if s2 > 0.0 {
                (-d2 / (2.0 * SMOOTHING_K * SMOOTHING_K * s2)).exp()
            } else {
                0.0
            };
            let w = self.area[j] * spatial * range;
            let x = [1.0, du, dv];
            for p in 0..3 {
                for q in 0..3 {
                    m[p][q] += w * x[p] * x[q];
                }
                for c in 0..3 {
                    b[c][p] += w * x[p] * self.e[j][c];
                }
            }
            total += w;
        }
        let own = self.area[i];
        match invert3(&m) {
            // a = row 0 of M⁻¹ · b; L_ii = (M⁻¹)_00 · w_ii.
            Some(inv) => {
                let a = std::array::from_fn(|c| (0..3).map(|q| inv[0][q] * b[c][q]).sum());
                (a, inv[0][0] * own)
            }
            // Too few or collinear cells for a plane (a strip one cell wide): the weighted mean.
            None => (std::array::from_fn(|c| b[c][0] / total), own / total),
        }
    }

    /// Writes the fit back as powers, clamped at 0 and scaled to the face side's power.
    fn write(
        &self,
        values: &mut [GpuPatchIndirect],
        grid: &crate::gpu::layout::GpuFacePatches,
        side: usize,
        e: Vec<[f64; 3]>,
    ) {
        let first = grid.first_patch as usize;
        for c in 0..3 {
            let before: f64 = (0..e.len()).map(|i| self.area[i] * self.e[i][c]).sum();
            let after: f64 = (0..e.len()).map(|i| self.area[i] * e[i][c].max(0.0)).sum();
            let scale = if after > 0.0 { before / after } else { 0.0 };
            for (i, x) in e.iter().enumerate().filter(|&(i, _)| self.lit(i)) {
                values[2 * (first + i) + side].power_area[c] = (self.area[i] * x[c].max(0.0) * scale) as f32;
            }
        }
    }
}

/// The inverse of a symmetric 3 × 3 matrix, or None where it is singular to rounding.
fn invert3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |a: usize, b: usize, p: usize, q: usize| m[a][p] * m[b][q] - m[a][q] * m[b][p];
    let cof = [
        [c(1, 2, 1, 2), -c(0, 2, 1, 2), c(0, 1, 1, 2)],
        [-c(1, 2, 0, 2), c(0, 2, 0, 2), -c(0, 1, 0, 2)],
        [c(1, 2, 0, 1), -c(0, 2, 0, 1), c(0, 1, 0, 1)],
    ];
    let det = m[0][0] * cof[0][0] + m[0][1] * cof[1][0] + m[0][2] * cof[2][0];
    let scale = (m[0][0] + m[1][1] + m[2][2]).powi(3);
    if !(det.abs() > 1e-9 * scale) {
        return None;
    }
    Some(std::array::from_fn(|i| std::array::from_fn(|j| cof[i][j] / det)))
}

/// [`smooth_faces`]' edge scale k, in noise standard deviations, and its widest window.
/// Measured on the shipped and stress scenes (mean FLIP, `ci/accuracy.sh`): a diffusion
/// instead of the fit pulled gradients flat at the faces' edges (a ramp's end cells 8 %
/// toward the middle), a fixed 8 diffusion steps at k = 2 smoothed real variation away
/// (`far_from_origin` +28 %, `nested_glass` +22 %), and one James–Stein factor per face
/// side toward its mean doubled `slivers'` (0.030 → 0.058).
pub const SMOOTHING_K: f64 = 1.5;
pub const SMOOTHING_MAX_RADIUS: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::constants::patch_link;
    use crate::gpu::layout::GpuFacePatches;

    /// One unit deposit: 2^32 fixed-point units; with `UNIT` W per unit, 1 W.
    const DEPOSIT: u64 = 1 << 32;
    const UNIT: f64 = 1.0 / DEPOSIT as f64;

    /// A planar face of nu × nv cells of area 1 whose cell i holds `counts[i]` unit deposits
    /// on side 0 (power n W, noise variance n W² per channel, as Poisson arrivals give), the
    /// second moment scaled by `noise`; links all set. Returns what `smooth_faces` reads.
    fn face(nu: u32, nv: u32, counts: &[u64], noise: f64) -> (PatchLayout, Vec<u32>, Vec<GpuPatchIndirect>) {
        let n = (nu * nv) as usize;
        assert_eq!(counts.len(), n);
        let grid = GpuFacePatches {
            origin: [0.0; 3],
            first_patch: 0,
            axis_u: [1.0 / nu as f32, 0.0, 0.0],
            cells_u: nu,
            axis_v: [0.0, 1.0 / nv as f32, 0.0],
            cells_v: nv,
        };
        let layout = PatchLayout { grids: vec![grid], areas: vec![1.0; n] };
        let mut words = vec![0u32; photon::all_bin_words(1, n as u32) as usize];
        let mut put = |w: usize, v: u64| {
            for c in 0..3 {
                words[w + 2 * c] = v as u32;
                words[w + 2 * c + 1] = (v >> 32) as u32;
            }
        };
        let mut values = Vec::new();
        for (p, &k) in counts.iter().enumerate() {
            put(photon::patch_bin_index(1, p as u32, 0, photon::PATCH_INDIRECT), k * DEPOSIT);
            // Σ v² · 2^-48 for k deposits of 2^32: k · 2^16.
            put(photon::patch_bin_index(1, p as u32, 0, photon::PATCH_SQUARES), (k as f64 * noise * 65536.0) as u64);
            for side in 0..2 {
                let power = if side == 0 { k as f32 } else { 0.0 };
                values.push(GpuPatchIndirect {
                    power_area: [power, power, power, 1.0],
                    centre: [0.0; 3],
                    links: patch_link::ALL,
                });
            }
        }
        (layout, words, values)
    }

    fn smooth(layout: &PatchLayout, words: &[u32], values: &mut [GpuPatchIndirect]) -> f64 {
        smooth_faces(values, words, 1, layout, [UNIT; 3], [0.0; 3])
    }

    /// Poisson-like counts around `mean(i)`: mean + √mean · z, z standard normal from a fixed seed.
    fn counts(n: usize, mean: impl Fn(usize) -> f64) -> Vec<u64> {
        let mut state = 0x5eed_u64;
        let mut unit = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|i| {
                let z = (-2.0 * unit().ln()).sqrt() * (std::f64::consts::TAU * unit()).cos();
                (mean(i) + mean(i).sqrt() * z).round().max(0.0) as u64
            })
            .collect()
    }

    fn side0(values: &[GpuPatchIndirect]) -> Vec<f64> {
        values.iter().step_by(2).map(|v| v.power_area[1] as f64).collect()
    }

    fn error(values: &[f64], truth: impl Fn(usize) -> f64) -> f64 {
        values.iter().enumerate().map(|(i, v)| (v - truth(i)).powi(2)).sum::<f64>() / values.len() as f64
    }

    /// A linear ramp under Poisson noise: the smoothing at least halves the error (measured:
    /// 570 → 82), leaves the ramp (its end columns within 3 %) and keeps the face's power.
    /// Planted: told the noise is 100 times smaller, it keeps the cells nearly as they are.
    #[test]
    fn noise_is_evened_out_and_a_gradient_kept() {
        let ramp = |i: usize| 200.0 + 40.0 * (i % 16) as f64;
        let k = counts(256, ramp);
        let (layout, words, mut values) = face(16, 16, &k, 1.0);
        let before = side0(&values);
        let smoothed = smooth(&layout, &words, &mut values);
        let after = side0(&values);
        let (e0, e1) = (error(&before, ramp), error(&after, ramp));
        eprintln!("mean squared error {e0:.1} -> {e1:.1}, smoothed {smoothed:.2}");
        assert!(e1 < 0.5 * e0, "the noise was not evened out: {e0:.1} -> {e1:.1}");
        assert_eq!(smoothed, 0.5, "side 0 of the face smoothed, side 1 (dark) not");
        let (p0, p1) = (before.iter().sum::<f64>(), after.iter().sum::<f64>());
        assert!((p1 - p0).abs() <= 1e-5 * p0, "power {p0} -> {p1}");
        for col in [0, 15] {
            let mean = (0..16).map(|j| after[j * 16 + col]).sum::<f64>() / 16.0;
            assert!((mean - ramp(col)).abs() < 0.03 * ramp(col), "column {col}: {mean:.1} against {:.1}", ramp(col));
        }
        let (layout, words, mut quiet) = face(16, 16, &k, 0.01);
        smooth(&layout, &words, &mut quiet);
        let e = error(&side0(&quiet), ramp);
        assert!(e > 0.7 * e0, "with the noise claimed 100 times smaller it still smoothed: {e0:.1} -> {e:.1}");
    }

    /// A lit half and a dark half: the edge is many σ, so no light crosses it (a leak of the
    /// lit half's tenfold light would add tens of percent to the dark half; the face side's
    /// power is kept as a whole, so each half may move by the fits' rounding of its curvature).
    #[test]
    fn an_edge_of_many_sigma_is_kept() {
        let half = |i: usize| if i % 16 < 8 { 1000.0 } else { 100.0 };
        let (layout, words, mut values) = face(16, 16, &counts(256, half), 1.0);
        let before = side0(&values);
        smooth(&layout, &words, &mut values);
        let after = side0(&values);
        let sum = |v: &[f64], lit: bool| (0..256).filter(|i| (i % 16 < 8) == lit).map(|i| v[i]).sum::<f64>();
        for lit in [true, false] {
            let (b, a) = (sum(&before, lit), sum(&after, lit));
            assert!((a - b).abs() <= 0.01 * b, "{} half: power {b} -> {a}", if lit { "lit" } else { "dark" });
        }
        assert!(error(&after, half) < 0.5 * error(&before, half), "each half still smooths");
    }

    /// Cells that do not see each other (a wall standing on the face) exchange nothing, even
    /// where their difference is within the noise: with the links across the middle cut, the
    /// left half comes out the same (up to the face side's one power scale) whatever the
    /// right half holds. Planted: with the links kept, it does not.
    #[test]
    fn a_cut_link_stops_the_flow() {
        let left_shape = |right: f64, cut: bool| {
            let mean = move |i: usize| if i % 16 < 8 { 400.0 } else { right };
            let (layout, words, mut values) = face(16, 16, &counts(256, mean), 1.0);
            if cut {
                for j in 0..16 {
                    values[2 * (j * 16 + 7)].links &= !(1 << 5); // toward (di, dj) = (+1, 0)
                    values[2 * (j * 16 + 8)].links &= !(1 << 3); // toward (−1, 0)
                }
            }
            smooth(&layout, &words, &mut values);
            let left: Vec<f64> =
                side0(&values).into_iter().enumerate().filter(|(i, _)| i % 16 < 8).map(|(_, v)| v).collect();
            let total: f64 = left.iter().sum();
            left.into_iter().map(|v| v / total).collect::<Vec<f64>>()
        };
        let differs = |cut: bool| {
            let (a, b) = (left_shape(420.0, cut), left_shape(380.0, cut));
            a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
        };
        assert!(differs(true) < 1e-6, "light crossed the cut: {}", differs(true));
        assert!(differs(false) > 1e-4, "planted: without the cut the halves should mix: {}", differs(false));
    }

    /// Without noise (no second moment, so no deposit size either) nothing moves, bit for bit.
    #[test]
    fn noiseless_cells_stay_as_they_are() {
        let (layout, words, mut values) = face(8, 8, &counts(64, |i| 100.0 + i as f64), 0.0);
        let before = values.clone();
        assert_eq!(smooth(&layout, &words, &mut values), 0.0);
        assert_eq!(values, before);
    }
}
