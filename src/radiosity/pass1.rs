//! Pass 1: the vertex-radiosity steps (shaders/pass1_vertex_radiosity.comp), the photons
//! (pass1_photons.rs) and the energy reduction that turns them into the indirect component.
//!
//! 1. Vertex radiosity, the paper's "progressive solution with a fixed number of steps":
//!    the sources shoot in order of power to the sample points (each side separately).
//!    This fixes the shooting order, the radiosity a non-emitting source shoots (its
//!    emission plus what it received on its shooting side) and the unshot radiosity that
//!    `gather` and `vertex` trace their first bounce into.
//! 2. Photons: every shooter's power, followed for a few flights and binned per face and
//!    side (the energy of the indirect term, with no closed-room assumption). Emitters past
//!    `--sources N` shoot photons too: no light is lost because a step was not taken.
//! 3. The reduction: bins → indirect irradiance per face and side, closed with the
//!    power-iteration tail; and the paper's literal ambient R · Σ U A / Σ A for `paper`.

use glam::DVec3;

use super::caustics::{self, CausticMap};
use super::energy::{EnergyReport, PaperAmbient, PhotonBalance, StepReport};
use super::pass1_photons::{self, PhotonPass};
use super::pass1_vertex_radiosity::{self, add_ms, lum};
use super::patches::{self, PatchLayout};
use super::reduce_energy::{self, ReductionPlan};
use super::sources::{source_set, Shooter};
use super::{RadiositySettings, SourceLimit};
use crate::error::{Error, Result};
use crate::gpu::layout::{
    pass1_mode, photon, GpuEnergySums, GpuFace, GpuFaceIndirect, GpuPass1Params, GpuPatchIndirect, GpuPatchModel,
    GpuSource,
};
use crate::gpu::{shaders, Buffer, Timestamps};
use crate::resident::arrays::SceneArrays;
use crate::resident::buffers::binding;
use crate::resident::prepared::PreparedScene;
use crate::resident::Renderer;
use crate::scene::Scene;

/// A q above this (a closed scene that absorbs almost nothing) is refused: its indirect
/// light has no finite value to converge to, or none the 32 flights' tail could stand for
/// (q / (1 − q) = 199 times the last flight). Below it the tail is the exact q / (1 − q).
const DIVERGENT_Q: f64 = 0.995;

/// What pass 1 leaves for pass 2 (and for the cache).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pass1Result {
    /// What pass 2 lights the scene with: the sources that shot, in order, each with the
    /// radiosity it shot; then the emitters past `--sources N` with their emission.
    pub sources: Vec<GpuSource>,
    /// The indirect component per face and side, from the photons.
    pub indirect: Vec<GpuFaceIndirect>,
    /// Received radiosity per sample point and side (index 2·point + side).
    pub sample_radiosity: Vec<[f32; 4]>,
    /// Per face, the radiosity it shot as a source (zero if it never shot); w = 1 when it
    /// shot from its back side.
    pub face_shot: Vec<[f32; 4]>,
    /// Per face and side, the unshot radiosity of the light that came straight from the
    /// vertex steps' shooters, as the photons measure it (the face's exact mean, where the
    /// sample points see only its corners).
    pub face_unshot: Vec<[[f32; 4]; 2]>,
    /// The patch grids the photons were binned on, and per patch and side (index
    /// 2·patch + side) the indirect power that landed and the area (`--indirect patch`).
    pub patches: PatchLayout,
    pub patch_indirect: Vec<GpuPatchIndirect>,
    /// Per patch and side, the model `--indirect adaptive` corrects (model.rs).
    pub patch_model: Vec<GpuPatchModel>,
    /// The photons that reached a diffuse surface straight from a mirror or glass, as
    /// points (caustics.rs; `--indirect patch` reads them beside the patches).
    pub caustics: CausticMap,
    pub report: EnergyReport,
}

impl Pass1Result {
    /// The unshot radiosity per sample point and side that `gather` and `vertex` trace
    /// into: what the point received, less what its face shot on the side it shot from,
    /// scaled so each face side's points average the photons' mean for it. The points give
    /// the shape over the face, the photons its level (corners see less than the middle);
    /// where the points saw almost nothing of what the photons found, the photons' mean.
    pub fn sample_unshot(&self, arrays: &SceneArrays) -> Vec<[f32; 4]> {
        let mut out = self.sample_radiosity.clone();
        for (i, s) in arrays.samples.iter().enumerate() {
            let shot = self.face_shot.get(s.face as usize).copied().unwrap_or_default();
            let side = if shot[3] > 0.5 { 1 } else { 0 };
            if let Some(v) = out.get_mut(2 * i + side) {
                for c in 0..3 {
                    v[c] = (v[c] - shot[c]).max(0.0);
                }
            }
        }
        for (face, f) in arrays.faces.iter().enumerate() {
            let Some(target) = self.face_unshot.get(face) else { continue };
            let range = 2 * f.first_sample as usize..2 * (f.first_sample + f.sample_count) as usize;
            calibrate_sides(&mut out[range], target, &interpolant_weights(arrays, face));
        }
        out
    }
}

/// Each of a face's sample points' share of the area mean of the interpolant pass 2 reads
/// over the face (Shepard's, `interpolate_samples` in shaders/common/indirect.glsl):
/// ∫ φ_p dA / A, by the midpoint rule on 64 sub-triangles of each triangle of the polygon.
/// Curved faces (their points spread evenly over the surface) weigh their points equally.
/// (A 1 × 2 quad's four corners weigh 24 % together, not the 44 % of a plain mean of its
/// nine points: a corner's value reaches little of the face.)
pub fn interpolant_weights(arrays: &SceneArrays, face: usize) -> Vec<f64> {
    let f = &arrays.faces[face];
    let samples = &arrays.samples[f.first_sample as usize..(f.first_sample + f.sample_count) as usize];
    let n = samples.len();
    if f.polygon.len() < 3 || n == 0 {
        return vec![1.0 / n.max(1) as f64; n];
    }
    let points: Vec<DVec3> =
        samples.iter().map(|s| DVec3::new(s.position[0] as f64, s.position[1] as f64, s.position[2] as f64)).collect();
    let mut weights = vec![0.0; n];
    let mut phi = vec![0.0; n];
    let mut add = |x: DVec3, area: f64, weights: &mut [f64]| {
        let mut total = 0.0;
        for (p, w) in points.iter().zip(phi.iter_mut()) {
            let d2 = (*p - x).length_squared();
            *w = if d2 > 0.0 { 1.0 / d2 } else { f64::MAX };
            total += *w;
        }
        for (w, p) in weights.iter_mut().zip(&phi) {
            *w += area * p / total;
        }
    };
    const N: usize = 8;
    let v: Vec<DVec3> = f.polygon.iter().map(|p| p.as_dvec3()).collect();
    for k in 1..v.len() - 1 {
        let (a, e1, e2) = (v[0], v[k] - v[0], v[k + 1] - v[0]);
        let area = 0.5 * e1.cross(e2).length() / (N * N) as f64;
        let at = |s: f64, t: f64| a + e1 * (s / N as f64) + e2 * (t / N as f64);
        for i in 0..N {
            for j in 0..N - i {
                add(at(i as f64 + 1.0 / 3.0, j as f64 + 1.0 / 3.0), area, &mut weights);
                if i + j + 1 < N {
                    add(at(i as f64 + 2.0 / 3.0, j as f64 + 2.0 / 3.0), area, &mut weights);
                }
            }
        }
    }
    let sum: f64 = weights.iter().sum();
    if sum > 0.0 {
        weights.iter_mut().for_each(|w| *w /= sum);
    }
    weights
}

/// Scales one face's per-point, per-side values (index 2·point + side) so each side's
/// mean, each point weighing `weights` (its share of the interpolant's area mean), is
/// `target`'s, per channel; a side whose points are near zero where the target is not
/// takes the target everywhere.
pub fn calibrate_sides(values: &mut [[f32; 4]], target: &[[f32; 4]; 2], weights: &[f64]) {
    let points = values.len() / 2;
    if points == 0 {
        return;
    }
    let weight = |p: usize| weights.get(p).copied().unwrap_or(1.0 / points as f64);
    for side in 0..2 {
        for c in 0..3 {
            let mean = (0..points).map(|p| weight(p) * values[2 * p + side][c] as f64).sum::<f64>();
            let want = target[side][c] as f64;
            for p in 0..points {
                let v = &mut values[2 * p + side][c];
                *v = if mean > 0.1 * want && mean > 0.0 { (*v as f64 * want / mean) as f32 } else { want as f32 };
            }
        }
    }
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Pass1Timing {
    pub pass1_gpu_ms: Option<f64>,
    pub reduce_gpu_ms: Option<f64>,
    pub wall_ms: f64,
}

fn arr(v: DVec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Per face and side, ρ · (direct photon arrivals − what the face shot of them) / A.
fn unshot_of_photons(bins: &[[[[f64; 3]; 4]; 2]], faces: &[GpuFace], shot_direct: &[[DVec3; 2]]) -> Vec<[[f32; 4]; 2]> {
    faces
        .iter()
        .zip(bins)
        .zip(shot_direct)
        .map(|((f, b), shot)| {
            let area = f.rho_area[3] as f64;
            std::array::from_fn(|side| {
                let direct = DVec3::from_array(b[side][photon::DIRECT as usize]) - shot[side];
                let u = if area > 0.0 { direct.max(DVec3::ZERO) / area } else { DVec3::ZERO };
                [
                    (u.x * f.rho_area[0] as f64) as f32,
                    (u.y * f.rho_area[1] as f64) as f32,
                    (u.z * f.rho_area[2] as f64) as f32,
                    0.0,
                ]
            })
        })
        .collect()
}

/// Runs pass 1 and the energy reduction on a prepared scene. Fills the scene's indirect
/// buffer (from the photons) and returns the sources for pass 2.
pub fn run(
    renderer: &mut Renderer,
    prepared: &PreparedScene,
    scene: &Scene,
    settings: &RadiositySettings,
    specialization: &[(u32, u32)],
) -> Result<(Pass1Result, Pass1Timing)> {
    let started = std::time::Instant::now();
    let auto = settings.sources == SourceLimit::Auto;
    let set = source_set(scene, &prepared.arrays, auto);
    let mut faces = crate::resident::arrays::gpu_faces(&prepared.arrays);
    let sample_count = prepared.arrays.samples.len() as u32;
    let seed = scene.settings.seed;

    let ctx = &renderer.ctx;
    let sources_buf = Buffer::storage_with(ctx, "pass1 source candidates", &set.records)?;
    let radiosity_buf = Buffer::storage(ctx, "sample radiosity", sample_count as u64 * 32)?;
    let push = std::mem::size_of::<GpuPass1Params>() as u32;
    renderer.kernels.get(
        ctx,
        "pass1_vertex_radiosity",
        shaders::PASS1_VERTEX_RADIOSITY,
        &pass1_vertex_radiosity::bindings(),
        push,
        specialization,
    )?;
    // Pass 1 reads the candidate sources in place of the scene's source buffer.
    let mut scene_set: Vec<(u32, &Buffer)> =
        prepared.buffers.bindings().into_iter().filter(|(b, _)| *b != binding::SOURCES).collect();
    scene_set.push((binding::SOURCES, &sources_buf));
    let mut vertex_set = scene_set.clone();
    vertex_set.extend([(binding::SAMPLES, &prepared.buffers.samples), (binding::SAMPLE_RADIOSITY, &radiosity_buf)]);

    // 1. The vertex-radiosity steps.
    let steps = pass1_vertex_radiosity::steps(
        renderer,
        &vertex_set,
        &set,
        &sources_buf,
        &radiosity_buf,
        &mut faces,
        settings,
        seed,
        specialization,
    )?;
    let (candidates, shot) = (&set.candidates, &steps.shot);
    let (mut shots, radiosity) = (steps.shots, steps.radiosity);
    let mut pass1_ms = steps.gpu_ms;
    let ctx = &renderer.ctx;

    // 2. The photons: every shooter, then the emitters and point lights that took no step
    // (`--sources N`): they light pass 2 directly and their light bounces all the same.
    for (c, _) in candidates.iter().zip(shot).filter(|(c, s)| !**s && c.emission.max_element() > 0.0) {
        let (shooter, power, surface) = match c.shooter {
            Shooter::Surface(i) => {
                (i as u32, c.emission.as_dvec3() * c.area as f64, Some((set.records[i], c.face.unwrap_or(0), 0)))
            }
            Shooter::PointLight(i) => {
                (i as u32 | pass1_mode::POINT_LIGHT_BIT, c.emission.as_dvec3() * 4.0 * std::f64::consts::PI, None)
            }
        };
        let step = shots.len() as u32;
        shots.push(pass1_vertex_radiosity::Shot {
            name: format!("{} (photons only)", c.name),
            photon: pass1_photons::PhotonShooter { shooter, step, vertex_step: false, photons: 0, caustic_first: 0 },
            surface,
            power,
            own_emission: power,
            unshot_fraction: shots.last().map_or(0.0, |s| s.unshot_fraction),
        });
    }
    prepared.buffers.faces.upload(ctx, bytemuck::cast_slice(&faces))?;
    drop(vertex_set);
    let patch_layout = patches::layout(&prepared.arrays, settings.patches);
    let face_patches = Buffer::storage_with(ctx, "face patches", &patch_layout.grids)?;
    let mut photon_set = scene_set.clone();
    photon_set.extend([(binding::FACES, &prepared.buffers.faces), (binding::FACE_PATCHES, &face_patches)]);
    let face_count = faces.len() as u32;
    // The fixed-point scale only needs a bound of the order of the total.
    let bound: DVec3 = shots.iter().map(|s| s.power).sum::<DVec3>() * 2.0;
    let powers: Vec<f64> = shots.iter().map(|s| lum(s.power)).collect();
    let mut total_photons = 0u64;
    for (shot, n) in shots.iter_mut().zip(pass1_photons::share(settings.photons, &powers)) {
        shot.photon.photons = n;
        shot.photon.caustic_first = total_photons.min(u32::MAX as u64) as u32;
        total_photons += n as u64;
    }
    // Caustics need a mirror or glass; without the map they stay in the patches.
    let specular = prepared.arrays.has_mirrors() || prepared.arrays.has_refraction();
    let caustic_slots =
        if settings.caustic_map && specular { total_photons.min(caustics::MAX_CAUSTIC_SLOTS as u64) as u32 } else { 0 };
    let mut pass = PhotonPass::new(
        renderer,
        face_count,
        patch_layout.count(),
        caustic_slots,
        bound,
        seed,
        settings.inject_photon_loss,
    )?;
    let mut pass2_sources = Vec::new();
    let mut balances = Vec::with_capacity(shots.len());
    let mut face_unshot = Vec::new();
    // Per face and side, the direct light it had received when it shot (the kill rule
    // stopped it; the face shot it on), which is not unshot.
    let mut shot_direct = vec![[DVec3::ZERO; 2]; faces.len()];
    for shot in &mut shots {
        if !shot.photon.vertex_step && face_unshot.is_empty() {
            face_unshot = unshot_of_photons(&pass.read_bins(renderer)?, &faces, &shot_direct);
        }
        if let Some((mut record, face, side)) = shot.surface {
            // A surface shoots its emission plus what it reflects of the photons that landed
            // straight on its shooting side before its step: exactly the light the kill rule
            // stopped there, so no watt is lost or counted twice (the vertex radiosity's
            // estimate from a few corners can be far off on a large face).
            // (Photon-only shooters took no step: nothing was stopped for them.)
            let direct = if shot.photon.vertex_step {
                pass.bin(renderer, face, side as u32, photon::DIRECT)?
            } else {
                DVec3::ZERO
            };
            let f = &faces[face as usize];
            let area = f.rho_area[3] as f64;
            let albedo = DVec3::new(f.rho_area[0] as f64, f.rho_area[1] as f64, f.rho_area[2] as f64);
            let b = shot.own_emission / area + albedo * direct / area;
            record.radiosity = [b.x as f32, b.y as f32, b.z as f32, 0.0];
            let index = shot.photon.shooter as usize;
            sources_buf.upload_at(
                &renderer.ctx,
                (index * std::mem::size_of::<GpuSource>()) as u64,
                bytemuck::bytes_of(&record),
            )?;
            shot.power = b * area;
            shot_direct[face as usize][side] = direct;
            pass2_sources.push(record);
        }
        balances.push(pass.shoot(renderer, &photon_set, &shot.photon, specialization)?);
    }
    if face_unshot.is_empty() {
        face_unshot = unshot_of_photons(&pass.read_bins(renderer)?, &faces, &shot_direct);
    }
    add_ms(&mut pass1_ms, pass.gpu_ms.map(|ms| ms * 1e6));
    let ctx = &renderer.ctx;

    // 3. The energy reduction.
    let mut balance = PhotonBalance::default();
    balances.iter().for_each(|s| balance.add(s));
    let measured_q: [f64; 3] = std::array::from_fn(|c| {
        if balance.flight_before_last[c] > 0.0 {
            balance.flight_last[c] / balance.flight_before_last[c]
        } else {
            0.0
        }
    });
    if let Some(q) = measured_q.iter().copied().find(|&q| q > DIVERGENT_Q) {
        return Err(Error::Input(format!(
            "{}: the scene reflects all light: each bounce keeps {q:.4} of the power (pass 1's photons), so the \
             indirect light does not converge; give some surface a reflectance below 1",
            scene.origin
        )));
    }
    let q = measured_q.map(|q| q.clamp(0.0, DIVERGENT_Q));
    let tail: [f64; 3] = std::array::from_fn(|c| q[c] / (1.0 - q[c]));
    let plan = ReductionPlan::new(face_count);
    let partials_buf = Buffer::storage(
        ctx,
        "energy partial sums",
        plan.partial_count as u64 * std::mem::size_of::<GpuEnergySums>() as u64,
    )?;
    let reducer = reduce_energy::kernel(&mut renderer.kernels, ctx)?;
    reducer.bind(
        ctx,
        &[
            (binding::INDIRECT, &prepared.buffers.indirect),
            (binding::SAMPLE_RADIOSITY, &radiosity_buf),
            (binding::FACES, &prepared.buffers.faces),
            (binding::PARTIALS, &partials_buf),
            (binding::PHOTON_BINS, &pass.bins),
        ],
    )?;
    let tail32 = tail.map(|t| t as f32);
    let unit32 = pass.unit.map(|u| u as f32);
    let reducer = renderer.kernels.lookup(ctx, "reduce_energy", &[])?;
    let timestamps = Timestamps::new(ctx, "reduction timestamps", 2)?;
    ctx.submit("energy reduction", |device, cmd| {
        timestamps.record_reset(device, cmd);
        timestamps.record(device, cmd, 0);
        plan.record_photon_indirect(reducer, device, cmd, tail32, unit32);
        plan.record(reducer, device, cmd);
        timestamps.record(device, cmd, 1);
    })?;
    let mut reduce_ms = Some(0.0);
    add_ms(&mut reduce_ms, timestamps.elapsed_ns(ctx, 0, 1)?);
    let sums = reduce_energy::read_result(ctx, &partials_buf, &plan)?;
    let mut indirect: Vec<GpuFaceIndirect> = prepared.buffers.indirect.read_as(ctx)?;
    indirect.truncate(faces.len());
    let words = pass.read_words(renderer)?;
    let links = patches::patch_links(&prepared.arrays, &patch_layout, &prepared.bvh);
    let mut patch_indirect = patches::patch_indirect(&words, face_count, &patch_layout, pass.unit, tail, &links);
    let smoothed = if settings.smooth_patches {
        super::patch_smoothing::smooth_faces(&mut patch_indirect, &words, face_count, &patch_layout, pass.unit, tail)
    } else {
        0.0
    };
    let caustic = caustics::build(
        &pass.read_caustic_records(renderer)?,
        caustic_slots,
        total_photons > caustic_slots as u64 && caustic_slots > 0,
        patches::cell_size(&prepared.arrays, settings.patches) as f32,
    );
    for (patch_side, power) in &caustic.to_patches {
        let value = &mut patch_indirect[*patch_side as usize].power_area;
        (0..3).for_each(|c| value[c] += power[c]);
    }
    let patch_model = super::model::patch_model(
        &prepared.arrays,
        &patch_layout,
        &words,
        pass.unit,
        &patch_indirect,
        &pass2_sources,
        prepared.arrays.point_lights.len(),
    );

    let d3 = |v: [f32; 4]| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
    let area = sums.rho_area[3] as f64;
    let rho_avg = if area > 0.0 { d3(sums.rho_area) / area } else { DVec3::ZERO };
    // The paper's R = 1 / (1 − ρ_avg) exists only below ρ_avg = 1.
    let paper = (rho_avg.max_element() < 1.0).then(|| {
        let r = DVec3::ONE / (DVec3::ONE - rho_avg);
        let ambient = if area > 0.0 { r * d3(sums.value_area) / area } else { DVec3::ZERO };
        PaperAmbient { energy_factor: arr(r), ambient: arr(ambient) }
    });
    let landed: DVec3 =
        indirect.iter().zip(&faces).map(|(fi, f)| (d3(fi.total[0]) + d3(fi.total[1])) * f.rho_area[3] as f64).sum();
    let emitted: DVec3 = shots.iter().map(|s| s.own_emission).sum();
    let shot_power: DVec3 = shots.iter().map(|s| s.power).sum();
    let report = EnergyReport {
        emitted: arr(emitted),
        photons: balance,
        reshot: arr(shot_power - emitted),
        tail_q: q,
        tail_factor: tail,
        indirect_landed: arr(landed),
        rho_avg: arr(rho_avg),
        paper,
        area,
        unshot_area: arr(d3(sums.value_area)),
        steps: shots
            .iter()
            .zip(&balances)
            .map(|(s, p)| StepReport {
                shooter: s.name.clone(),
                power: arr(s.power),
                vertex_step: s.photon.vertex_step,
                photons: *p,
                unshot_fraction: s.unshot_fraction,
            })
            .collect(),
        patches: patches::report(&patch_layout, &prepared.arrays, settings.patches, &words, face_count),
        caustics: caustic.report,
    };
    let mut report = report;
    report.patches.correction = super::model::correction_summary(&patch_layout, &patch_model);
    report.patches.smoothed = smoothed;
    let result = Pass1Result {
        sources: pass2_sources,
        indirect,
        sample_radiosity: radiosity,
        face_shot: faces.iter().map(|f| f.shot).collect(),
        face_unshot,
        patches: patch_layout,
        patch_indirect,
        patch_model,
        caustics: caustic.map,
        report,
    };
    let timing = Pass1Timing {
        pass1_gpu_ms: pass1_ms,
        reduce_gpu_ms: reduce_ms,
        wall_ms: started.elapsed().as_secs_f64() * 1e3,
    };
    Ok((result, timing))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// The Shepard interpolant of a face's points at x (indirect.glsl's rule, in f64).
    fn shepard(points: &[DVec3], values: &[f64], x: DVec3) -> f64 {
        let (mut sum, mut weight) = (0.0, 0.0);
        for (p, v) in points.iter().zip(values) {
            let d2 = (*p - x).length_squared();
            sum += v / d2;
            weight += 1.0 / d2;
        }
        sum / weight
    }

    #[test]
    fn calibration_holds_the_area_mean_of_the_interpolant_not_the_points_mean() {
        // A 1 × 2 quad with its nine points (four corners, the centre, four half-way):
        // corners 1, half-way 2, centre 4, calibrated to a target of 3. The interpolant's
        // mean over the face, by a fine grid, must then be 3; a plain mean of the points
        // (the corners 44 % of it) leaves it well off.
        let mut scene = crate::scene::cornell_box();
        scene.objects.truncate(1);
        scene.objects[0].shape = crate::scene::Shape::Quad {
            origin: Vec3::ZERO,
            edge_u: Vec3::new(1.0, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 2.0),
        };
        let arrays = crate::resident::arrays::scene_arrays(&scene);
        let f = &arrays.faces[0];
        assert_eq!(f.sample_count, 9);
        let points: Vec<DVec3> = arrays.samples.iter().map(|s| Vec3::from_slice(&s.position[..3]).as_dvec3()).collect();
        let start: Vec<f64> = (0..9)
            .map(|p| {
                if p < 4 {
                    1.0
                } else if p == 4 {
                    4.0
                } else {
                    2.0
                }
            })
            .collect();
        let weights = interpolant_weights(&arrays, 0);
        let corners: f64 = weights[..4].iter().sum();
        // Measured 0.239 for this 1 × 2 quad (a plain mean gives them 4/9).
        assert!((0.1..0.3).contains(&corners), "the corners weigh {corners}");
        let area_mean = |values: &[f64]| {
            let n = 400;
            let mut sum = 0.0;
            for i in 0..n {
                for j in 0..2 * n {
                    let x = DVec3::new((i as f64 + 0.5) / n as f64, 0.0, (j as f64 + 0.5) / n as f64);
                    sum += shepard(&points, values, x);
                }
            }
            sum / (2 * n * n) as f64
        };
        let target = [[3.0f32, 3.0, 3.0, 0.0]; 2];
        for (w, off) in [(weights.clone(), 2e-3), (vec![1.0 / 9.0; 9], -1.0)] {
            let mut values: Vec<[f32; 4]> = start.iter().flat_map(|&v| [[v as f32; 4]; 2]).collect();
            calibrate_sides(&mut values, &target, &w);
            let calibrated: Vec<f64> = (0..9).map(|p| values[2 * p][1] as f64).collect();
            let mean = area_mean(&calibrated);
            if off > 0.0 {
                assert!((mean / 3.0 - 1.0).abs() < off, "the interpolant's mean {mean}, target 3");
            } else {
                // The planted defect: the points' plain mean.
                assert!(
                    (mean / 3.0 - 1.0).abs() > 0.05,
                    "a plain mean of the points gave {mean}: the test shows nothing"
                );
            }
        }
    }
}
