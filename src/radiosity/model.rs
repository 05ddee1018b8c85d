//! The model `--indirect adaptive` corrects (shaders/common/adaptive.glsl): per patch and
//! side, the irradiance pass 1's photons predict there (direct and indirect arrivals over
//! the area; the caustic map apart), the probability p with which a gather hit on it goes
//! on to the unbiased estimate, and the radiosity pass 2's form factors already count from
//! it where it is the lit side of a source.
//!
//! The estimate at a gather hit y is M + 1{u < p}·(F − M)/p: unbiased for any model and
//! any p > 0. Per ray its variance is A + (E η² + E δ²)/p − E δ² and its cost c_M + p·c_F
//! (A the spread of the light over what the gather rays hit, δ the model's error, η the
//! noise of F), so the efficient p is √(c_M (E η² + E δ²) / (c_F A)) (../shared/DESIGN.md
//! §6). Per patch side: η² ≈ ρ² A (F's own gather one level down sees about the same
//! spread, times the reflectance), δ² from the photons (their noise, √Σφ² / area, and the
//! step to the neighbouring cells that a cell-constant model cannot follow), and the costs
//! in rays: c_M one ray (the gather ray that found y), c_F one shadow ray per source and
//! point light plus the next gather ray. Hence p = √(c_M / c_F) · √(ρ² + δ² / A),
//! clamped to [P_MIN, 1].

use crate::gpu::layout::{photon, GpuPatchIndirect, GpuPatchModel, GpuSource};
use crate::resident::arrays::SceneArrays;

use super::patches::PatchLayout;

/// The floor of p: however good the model looks, one gather hit in 20 is corrected, so the
/// estimate converges to the true image (and a wrong prediction costs noise, not bias).
pub const P_MIN: f32 = 0.05;

/// The shadow rays per source of the estimate F at a gather hit (a path tracer's one).
pub const F_SHADOW_RAYS: u32 = 1;

/// Luminance weights of the scalar measures (relative errors, the spread A).
const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Per patch side (index 2·patch + side), the model for `sources` (pass 2's, after pass 1)
/// and `point_lights` point lights. `words` are the photon bins (faces first, `faces` of
/// them), `unit` W per fixed-point unit, `patch_indirect` what `--indirect patch` reads
/// (its power holds the tail and the caustic photons the map had no slot for).
pub fn patch_model(
    arrays: &SceneArrays,
    layout: &PatchLayout,
    words: &[u32],
    unit: [f64; 3],
    patch_indirect: &[GpuPatchIndirect],
    sources: &[GpuSource],
    point_lights: usize,
) -> Vec<GpuPatchModel> {
    let faces = arrays.faces.len() as u32;
    let value = |w: usize, c: usize| photon::units(words, w, c);
    let patches = layout.areas.len();
    // The irradiance E (W/m², rgb) and the variance of its photon estimate, per patch side.
    let mut irradiance = vec![[0.0f64; 3]; 2 * patches];
    let mut noise = vec![0.0f64; 2 * patches];
    for (patch, &area) in layout.areas.iter().enumerate() {
        if !(area > 0.0) {
            continue;
        }
        let area = area as f64;
        for side in 0..2u32 {
            let k = 2 * patch + side as usize;
            let direct = photon::patch_bin_index(faces, patch as u32, side, photon::PATCH_DIRECT);
            let squares = [photon::PATCH_SQUARES, photon::PATCH_DIRECT_SQUARES]
                .map(|class| photon::patch_bin_index(faces, patch as u32, side, class));
            for c in 0..3 {
                let indirect = patch_indirect[k].power_area[c] as f64;
                irradiance[k][c] = (indirect + value(direct, c) * unit[c]) / area;
                let q: f64 = squares.iter().map(|&w| value(w, c)).sum::<f64>() / photon::PATCH_SQUARE_SCALE;
                noise[k] += LUMINANCE[c] * LUMINANCE[c] * q * unit[c] * unit[c] / (area * area);
            }
        }
    }
    let luminance = |e: [f64; 3]| (0..3).map(|c| LUMINANCE[c] * e[c]).sum::<f64>();

    // Per face, its reflectance (luminance) and the side a source of pass 2 lights from.
    let rho: Vec<f64> = arrays
        .faces
        .iter()
        .map(|f| {
            let albedo = arrays.materials[f.material as usize].albedo;
            luminance([albedo[0] as f64, albedo[1] as f64, albedo[2] as f64])
        })
        .collect();
    let mut shot = vec![[0.0f32; 4]; 2 * faces as usize];
    for s in sources {
        let face = &arrays.faces[s.face as usize];
        let side = match face_normal(&face.polygon) {
            Some(n) if n.dot(glam::Vec3::from_slice(&s.normal_area[..3])) < 0.0 => 1,
            _ => 0,
        };
        shot[2 * s.face as usize + side] = [s.radiosity[0], s.radiosity[1], s.radiosity[2], 0.0];
    }

    // A: the area-weighted variance of the radiosity ρE a gather ray finds, less the source
    // radiosity the form factors count already (what the estimate gathers).
    let mut patch_face = vec![0u32; patches];
    for (f, g) in layout.grids.iter().enumerate() {
        let first = g.first_patch as usize;
        patch_face[first..first + (g.cells_u * g.cells_v) as usize].iter_mut().for_each(|p| *p = f as u32);
    }
    let gathered = |k: usize| {
        let f = patch_face[k / 2] as usize;
        let b = shot[2 * f + k % 2];
        rho[f] * luminance(irradiance[k]) - luminance([b[0] as f64, b[1] as f64, b[2] as f64])
    };
    let (mut sum_a, mut sum_v, mut sum_v2) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..2 * patches {
        let a = layout.areas[k / 2] as f64;
        if a > 0.0 {
            let v = gathered(k);
            sum_a += a;
            sum_v += a * v;
            sum_v2 += a * v * v;
        }
    }
    let spread = if sum_a > 0.0 { (sum_v2 / sum_a - (sum_v / sum_a).powi(2)).max(0.0) } else { 0.0 };

    let cost_ratio = 1.0 / (1.0 + (sources.len() as f64) * F_SHADOW_RAYS as f64 + point_lights as f64);
    let mut out = vec![GpuPatchModel::default(); 2 * patches];
    for (f, g) in layout.grids.iter().enumerate() {
        let (nu, nv) = (g.cells_u as i64, g.cells_v as i64);
        let curved = g.axis_u == [0.0; 3] && nu * nv > 1;
        for j in 0..nv {
            for i in 0..nu {
                let patch = g.first_patch as usize + (j * nu + i) as usize;
                for side in 0..2 {
                    let k = 2 * patch + side;
                    let e = luminance(irradiance[k]);
                    // The step to each neighbour: a gradient g across a cell of side h puts
                    // the constant off by g·h/√12 (RMS), and the neighbour differs by g·h.
                    let mut step2 = 0.0;
                    let mut neighbours = 0;
                    for (di, dj) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                        let (mut ni, nj) = (i + di, j + dj);
                        if curved {
                            ni = ni.rem_euclid(nu);
                        }
                        if ni < 0 || ni >= nu || nj < 0 || nj >= nv {
                            continue;
                        }
                        let other = 2 * (g.first_patch as usize + (nj * nu + ni) as usize) + side;
                        if layout.areas[other / 2] > 0.0 {
                            step2 += (luminance(irradiance[other]) - e).powi(2);
                            neighbours += 1;
                        }
                    }
                    let discretisation = if neighbours > 0 { step2 / (12.0 * neighbours as f64) } else { 0.0 };
                    let delta2 = rho[f] * rho[f] * (noise[k] + discretisation);
                    let relative = if spread > 0.0 {
                        delta2 / spread
                    } else if delta2 > 0.0 {
                        f64::INFINITY
                    } else {
                        0.0
                    };
                    let p = (cost_ratio * (rho[f] * rho[f] + relative)).sqrt();
                    let p = if p.is_nan() { 1.0 } else { p.clamp(P_MIN as f64, 1.0) } as f32;
                    let e = irradiance[k];
                    out[k] = GpuPatchModel {
                        irradiance: [e[0] as f32, e[1] as f32, e[2] as f32, p],
                        shot: shot[2 * f + side],
                    };
                }
            }
        }
    }
    out
}

/// The front normal of a planar face's polygon (ccw from the front), as the shaders'
/// primitive normal points; none for a curved face.
fn face_normal(polygon: &[glam::Vec3]) -> Option<glam::Vec3> {
    if polygon.len() < 3 {
        return None;
    }
    let mut n = glam::Vec3::ZERO;
    for i in 1..polygon.len() - 1 {
        n += (polygon[i] - polygon[0]).cross(polygon[i + 1] - polygon[0]);
    }
    n.try_normalize()
}

/// The correction probabilities of the patch sides that have area: min, median, max.
pub fn correction_summary(layout: &PatchLayout, model: &[GpuPatchModel]) -> [f64; 3] {
    let mut p: Vec<f64> = model
        .iter()
        .enumerate()
        .filter(|(k, _)| layout.areas[k / 2] > 0.0)
        .map(|(_, m)| m.irradiance[3] as f64)
        .collect();
    if p.is_empty() {
        return [0.0; 3];
    }
    p.sort_by(f64::total_cmp);
    [p[0], p[p.len() / 2], p[p.len() - 1]]
}
