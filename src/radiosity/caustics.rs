//! The caustic map: the photons that reached a diffuse surface straight from a mirror or
//! glass in the light's own flight (L S+ D), kept as points instead of being spread over a
//! patch. A glass ball under a point light focuses its photons into a small ellipse; a
//! patch holds them as one value over a cell, a bright square. Here each photon gets a
//! kernel whose radius is the distance to its k-th neighbour on the same surface side
//! (small where the caustic is dense, so it stays sharp), and pass 2 sums the kernels that
//! cover a visible point (shaders/common/caustics.glsl). Each kernel integrates to the
//! photon's power, so the map moves no watt; k grows as √(caustic photons), so with more
//! photons the radius shrinks while the count under it grows: the estimate converges.
//!
//! A photon whose k-th neighbour is farther than the patch cell lit a broad region
//! (a mirror ball scatters its light over the whole room): the patches resolve that
//! already, and with less noise, so its power goes back to the patch it landed in.
//!
//! The grid: cells of twice the largest radius, each photon filed in every cell its
//! kernel's bounding cube touches (at most 8), so pass 2 reads one cell. Cells go in an
//! open-addressing hash table (at most half full) built in sorted order: deterministic.

use std::collections::HashMap;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::gpu::layout::{GpuCausticCell, GpuCausticGrid, GpuCausticPhoton, GpuCausticRecord};

/// The most caustic records pass 1 keeps (32 MiB): one slot per photon of the pass up
/// to here; photons past it keep their caustic in the patches.
pub const MAX_CAUSTIC_SLOTS: u32 = 1 << 20;
/// Photons count on the same surface side when their normals are this close (the
/// shader's CAUSTIC_NORMAL_COS).
pub const NORMAL_COS: f32 = 0.9;

/// The neighbours a kernel reaches to: √n of the n caustic photons, within [8, 128]
/// (k → ∞ and k / n → 0 as n grows: the density estimate is consistent).
pub fn neighbours(photons: usize) -> usize {
    ((photons as f64).sqrt().round() as usize).clamp(8, 128)
}

/// What `--stats` says of the map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CausticReport {
    /// Caustic photons that landed (records written), those in the map and those given
    /// back to the patches (too sparse for a kernel within the patch cell).
    pub landed: u32,
    pub mapped: u32,
    pub to_patches: u32,
    /// Record slots of the pass (0: no caustic map, the scene has no mirror or glass, or
    /// `--no-caustic-map`), and whether the pass had more photons than slots.
    pub slots: u32,
    pub slots_full: bool,
    /// The neighbours k, and the kernel radii of the mapped photons (scene units).
    pub neighbours: u32,
    pub radius_min: f64,
    pub radius_median: f64,
    pub radius_max: f64,
    /// Power in the map and given back to the patches, W (rgb).
    pub mapped_power: [f64; 3],
    pub patch_power: [f64; 3],
}

/// The map as pass 2 reads it (bindings CAUSTIC_CELLS: grid then cells; CAUSTIC_PHOTONS).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CausticMap {
    pub grid: GpuCausticGrid,
    pub cells: Vec<GpuCausticCell>,
    pub photons: Vec<GpuCausticPhoton>,
}

impl CausticMap {
    /// The cells buffer's bytes: the grid header, then the table (one empty entry if none).
    pub fn cell_bytes(&self) -> Vec<u8> {
        let mut bytes = bytemuck::bytes_of(&self.grid).to_vec();
        if self.cells.is_empty() {
            bytes.extend_from_slice(bytemuck::bytes_of(&GpuCausticCell::default()));
        } else {
            bytes.extend_from_slice(bytemuck::cast_slice(&self.cells));
        }
        bytes
    }

    /// The photons buffer's records (one zero record if none: a binding is never empty).
    pub fn photon_records(&self) -> Vec<GpuCausticPhoton> {
        if self.photons.is_empty() {
            vec![GpuCausticPhoton::default()]
        } else {
            self.photons.clone()
        }
    }
}

/// The built map, the power to add back per patch side (index 2·patch + side), and the report.
pub struct Built {
    pub map: CausticMap,
    pub to_patches: Vec<(u32, [f32; 3])>,
    pub report: CausticReport,
}

/// The shader's `pack_unit_normal` undone (octahedral, two 16-bit snorms).
pub fn unpack_unit_normal(bits: u32) -> Vec3 {
    let snorm = |v: u32| (v as u16 as i16 as f32 / 32767.0).max(-1.0);
    let (px, py) = (snorm(bits & 0xffff), snorm(bits >> 16));
    let mut n = Vec3::new(px, py, 1.0 - px.abs() - py.abs());
    let t = (-n.z).max(0.0);
    n.x += if n.x >= 0.0 { -t } else { t };
    n.y += if n.y >= 0.0 { -t } else { t };
    n.normalize_or_zero()
}

/// The shader's `caustic_hash`.
fn hash(c: [i32; 3]) -> u32 {
    (c[0] as u32).wrapping_mul(73_856_093)
        ^ (c[1] as u32).wrapping_mul(19_349_663)
        ^ (c[2] as u32).wrapping_mul(83_492_791)
}

fn cell_of(x: Vec3, cell: f32) -> [i32; 3] {
    let c = (x / cell).floor();
    [c.x as i32, c.y as i32, c.z as i32]
}

struct Landed {
    x: Vec3,
    n: Vec3,
    normal_bits: u32,
    power: [f32; 3],
    patch_side: u32,
}

/// The k-th nearest compatible neighbour's distance of every photon, where it is within
/// `max_radius`; None beyond. A grid of max_radius / 4 is searched shell by shell, so a
/// dense caustic stops at the first shells.
fn kernel_radii(photons: &[Landed], k: usize, max_radius: f32) -> Vec<Option<f32>> {
    const SHELLS: i32 = 4;
    let cell = max_radius / SHELLS as f32;
    let mut grid: HashMap<[i32; 3], Vec<u32>> = HashMap::new();
    for (i, p) in photons.iter().enumerate() {
        grid.entry(cell_of(p.x, cell)).or_default().push(i as u32);
    }
    let mut distances = Vec::new();
    photons
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let c = cell_of(p.x, cell);
            distances.clear();
            for r in 0..=SHELLS {
                for dz in -r..=r {
                    for dy in -r..=r {
                        for dx in -r..=r {
                            if dx.abs().max(dy.abs()).max(dz.abs()) != r {
                                continue;
                            }
                            let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else { continue };
                            for &j in list {
                                let q = &photons[j as usize];
                                if j as usize != i && q.n.dot(p.n) > NORMAL_COS {
                                    distances.push(q.x.distance(p.x));
                                }
                            }
                        }
                    }
                }
                // Every photon within r cells (r · cell) is in the list now.
                let reach = r as f32 * cell;
                if distances.len() >= k {
                    let (_, kth, _) = distances.select_nth_unstable_by(k - 1, f32::total_cmp);
                    if *kth <= reach {
                        return Some(kth.max(max_radius * 1e-3));
                    }
                }
            }
            None
        })
        .collect()
}

/// Builds the map from pass 1's records; photons whose kernel would pass `max_radius`
/// (the patch cell) go back to their patches.
pub fn build(records: &[GpuCausticRecord], slots: u32, slots_full: bool, max_radius: f32) -> Built {
    let landed: Vec<Landed> = records
        .iter()
        .filter(|r| r.power_patch[..3].iter().any(|&c| c > 0.0))
        .map(|r| Landed {
            x: Vec3::from_slice(&r.position_normal[..3]),
            n: unpack_unit_normal(r.position_normal[3].to_bits()),
            normal_bits: r.position_normal[3].to_bits(),
            power: [r.power_patch[0], r.power_patch[1], r.power_patch[2]],
            patch_side: r.power_patch[3].to_bits(),
        })
        .collect();
    let k = neighbours(landed.len());
    let radii = if max_radius.is_finite() && max_radius > 0.0 {
        kernel_radii(&landed, k, max_radius)
    } else {
        vec![None; landed.len()]
    };
    let mut report =
        CausticReport { landed: landed.len() as u32, slots, slots_full, neighbours: k as u32, ..Default::default() };
    let mut to_patches = Vec::new();
    let mut mapped: Vec<(Vec3, f32, &Landed)> = Vec::new();
    for (p, r) in landed.iter().zip(&radii) {
        match r {
            Some(r) => {
                mapped.push((p.x, *r, p));
                (0..3).for_each(|c| report.mapped_power[c] += p.power[c] as f64);
            }
            None => {
                to_patches.push((p.patch_side, p.power));
                (0..3).for_each(|c| report.patch_power[c] += p.power[c] as f64);
            }
        }
    }
    report.mapped = mapped.len() as u32;
    report.to_patches = to_patches.len() as u32;
    if mapped.is_empty() {
        return Built { map: CausticMap::default(), to_patches, report };
    }
    let mut sorted: Vec<f32> = mapped.iter().map(|m| m.1).collect();
    sorted.sort_by(f32::total_cmp);
    report.radius_min = sorted[0] as f64;
    report.radius_median = sorted[sorted.len() / 2] as f64;
    report.radius_max = sorted[sorted.len() - 1] as f64;

    // Every (cell, photon) pair a kernel's cube reaches, a hair wider than the kernel so a
    // point the shader rounds into the next cell still finds it.
    let cell = 2.0 * max_radius;
    let mut filed: Vec<([i32; 3], u32)> = Vec::new();
    for (i, (x, r, _)) in mapped.iter().enumerate() {
        let pad = r * 1.001 + cell * 1e-4;
        let (lo, hi) = (cell_of(*x - Vec3::splat(pad), cell), cell_of(*x + Vec3::splat(pad), cell));
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for xk in lo[0]..=hi[0] {
                    filed.push(([xk, y, z], i as u32));
                }
            }
        }
    }
    filed.sort_unstable();
    let mut photons = Vec::with_capacity(filed.len());
    let mut ranges: Vec<([i32; 3], u32, u32)> = Vec::new();
    for (key, i) in &filed {
        match ranges.last_mut() {
            Some(r) if r.0 == *key => r.2 += 1,
            _ => ranges.push((*key, photons.len() as u32, 1)),
        }
        let (x, r, p) = &mapped[*i as usize];
        photons.push(GpuCausticPhoton {
            position_radius: [x.x, x.y, x.z, *r],
            power_normal: [p.power[0], p.power[1], p.power[2], f32::from_bits(p.normal_bits)],
        });
    }
    let size = (2 * ranges.len()).next_power_of_two().max(2);
    let mut cells = vec![GpuCausticCell::default(); size];
    for (key, first, count) in ranges {
        let mut slot = hash(key) as usize & (size - 1);
        while cells[slot].count != 0 {
            slot = (slot + 1) & (size - 1);
        }
        cells[slot] = GpuCausticCell { key: [key[0], key[1], key[2], 0], first, count, _pad: [0; 2] };
    }
    let grid = GpuCausticGrid { cell, mask: (size - 1) as u32, photons: photons.len() as u32, _pad: 0 };
    Built { map: CausticMap { grid, cells, photons }, to_patches, report }
}

/// The shader's `pack_unit_normal` (the map keeps the bits pass 1 packed; this is for
/// tests).
pub fn pack_unit_normal(n: Vec3) -> u32 {
    let l1 = n.x.abs() + n.y.abs() + n.z.abs();
    let (mut px, mut py) = (n.x / l1, n.y / l1);
    if n.z < 0.0 {
        let sx = if px >= 0.0 { 1.0 } else { -1.0 };
        let sy = if py >= 0.0 { 1.0 } else { -1.0 };
        (px, py) = ((1.0 - py.abs()) * sx, (1.0 - px.abs()) * sy);
    }
    let snorm = |v: f32| ((v.clamp(-1.0, 1.0) * 32767.0).round() as i16 as u16) as u32;
    snorm(px) | snorm(py) << 16
}

/// The caustic irradiance at x (normal n) from the map, as the shader computes it: the
/// host's twin for tests.
pub fn irradiance(map: &CausticMap, x: Vec3, n: Vec3) -> [f64; 3] {
    let mut sum = [0.0f64; 3];
    if map.grid.photons == 0 {
        return sum;
    }
    let c = cell_of(x, map.grid.cell);
    let mask = map.grid.mask as usize;
    let mut slot = hash(c) as usize & mask;
    loop {
        let cell = &map.cells[slot];
        if cell.count == 0 {
            return sum;
        }
        if cell.key[..3] == c {
            for p in &map.photons[cell.first as usize..(cell.first + cell.count) as usize] {
                let r = p.position_radius[3];
                let t2 = x.distance_squared(Vec3::from_slice(&p.position_radius[..3])) / (r * r);
                if t2 < 1.0 && unpack_unit_normal(p.power_normal[3].to_bits()).dot(n) > NORMAL_COS {
                    let w = (2.0 / std::f64::consts::PI) * (1.0 - t2 as f64) / (r as f64 * r as f64);
                    (0..3).for_each(|k| sum[k] += p.power_normal[k] as f64 * w);
                }
            }
            return sum;
        }
        slot = (slot + 1) & mask;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(x: Vec3, n: Vec3, power: f32, patch_side: u32) -> GpuCausticRecord {
        GpuCausticRecord {
            position_normal: [x.x, x.y, x.z, f32::from_bits(pack_unit_normal(n))],
            power_patch: [power, power, power, f32::from_bits(patch_side)],
        }
    }

    #[test]
    fn normals_survive_the_packing() {
        for n in [Vec3::X, -Vec3::Y, Vec3::new(0.3, -0.5, -0.8).normalize(), Vec3::new(-0.6, 0.1, 0.79).normalize()] {
            let back = unpack_unit_normal(pack_unit_normal(n));
            assert!(back.dot(n) > 0.99999, "{n} -> {back}");
        }
    }

    /// A dense spot of photons on a floor: the map keeps them, and the irradiance it
    /// gives integrates over the floor to the photons' power (no watt moved), with none
    /// on a wall beside it or under the floor.
    #[test]
    fn a_dense_spot_is_kept_and_conserves_its_power() {
        let mut records = Vec::new();
        let mut state = 12345u32;
        let mut rand = || {
            state = state.wrapping_mul(747796405).wrapping_add(2891336453);
            (state >> 8) as f32 / (1u32 << 24) as f32
        };
        for _ in 0..2000 {
            let (a, b) = (rand(), rand());
            let (r, phi) = (0.1 * a.sqrt(), std::f32::consts::TAU * b);
            records.push(record(Vec3::new(r * phi.cos(), 0.0, r * phi.sin()), Vec3::Y, 0.001, 7));
        }
        records.push(GpuCausticRecord::default()); // an empty slot
        let built = build(&records, 2001, false, 0.5);
        assert_eq!((built.report.landed, built.report.mapped, built.report.to_patches), (2000, 2000, 0));
        assert_eq!(built.report.neighbours, 45);
        assert!(built.report.radius_max < 0.05, "{:?}", built.report);
        // ∫ E dA over the floor, on a grid of 2 mm.
        let step = 0.002f32;
        let mut total = 0.0;
        for i in -100..100 {
            for j in -100..100 {
                let x = Vec3::new((i as f32 + 0.5) * step, 0.0, (j as f32 + 0.5) * step);
                total += irradiance(&built.map, x, Vec3::Y)[1] * (step * step) as f64;
            }
        }
        assert!((total - 2.0).abs() < 0.02, "the map integrates to {total} W, the photons carry 2 W");
        assert_eq!(irradiance(&built.map, Vec3::new(0.0, 0.0, 0.0), -Vec3::Y), [0.0; 3], "the floor's other side");
        assert_eq!(irradiance(&built.map, Vec3::new(0.0, 0.01, 0.0), Vec3::X), [0.0; 3], "a wall");
    }

    /// Photons spread thinly over a room reach no k neighbours within the patch cell:
    /// they go back to the patches they landed in, with their power.
    #[test]
    fn sparse_photons_go_back_to_their_patches() {
        let records: Vec<_> =
            (0..100).map(|i| record(Vec3::new(i as f32 * 0.7, 0.0, 0.0), Vec3::Y, 0.5, 2 * i + 1)).collect();
        let built = build(&records, 100, false, 0.3);
        assert_eq!((built.report.mapped, built.report.to_patches), (0, 100));
        assert_eq!(built.map.grid.photons, 0);
        assert_eq!(built.to_patches[3], (7, [0.5; 3]));
        assert!((built.report.patch_power[0] - 50.0).abs() < 1e-9);
    }

    #[test]
    fn the_map_is_the_same_for_the_same_records() {
        let records: Vec<_> = (0..500)
            .map(|i| record(Vec3::new((i % 23) as f32 * 0.003, 0.0, (i / 23) as f32 * 0.004), Vec3::Y, 0.01, 0))
            .collect();
        let a = build(&records, 500, false, 0.2);
        let b = build(&records, 500, false, 0.2);
        // Bytes, not floats: the normals' bits may read as NaN.
        let bytes = |m: &CausticMap| (m.cell_bytes(), bytemuck::cast_slice::<_, u8>(&m.photons).to_vec());
        assert!(bytes(&a.map) == bytes(&b.map), "two builds of the same records differ");
        assert!(
            a.map.grid.photons >= 500
                && a.map.grid.mask as usize + 1 >= 2 * a.map.cells.iter().filter(|c| c.count > 0).count()
        );
    }
}
