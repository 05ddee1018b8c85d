//! Pass 1, the vertex-radiosity pass (shaders/pass1_vertex_radiosity.comp): one dispatch
//! per step, the energy bookkeeping of each step, and at the end the energy reduction that
//! turns the unshot radiosity into the indirect component.
//!
//! Energy per step k (shooter power Φ_k = B_k·A_k, or 4π·I for a point light):
//! the landing rays measure the fraction h_k of Φ_k that reaches a surface; the sample
//! points give how it is spread, H̄_i per face. Vertex sampling does not integrate to the
//! shot power exactly, so the step is scaled by c_k = h_k·Φ_k / Σ A_i H̄_i: the points give
//! the distribution, conservation of energy the total (the paper's principle). Then
//! absorbed_k = c_k Σ A_i (1 − ρ_i) H̄_i, reflected_k = c_k Σ A_i ρ_i H̄_i (the new unshot
//! power) and escaped_k = (1 − h_k)·Φ_k add up to Φ_k.

use glam::{DVec3, Vec3};
use serde::{Deserialize, Serialize};

use super::reduce::{self, ReductionPlan};
use super::sources::{next_shooter, source_set, Candidate, Shooter, LUMINANCE};
use super::{RadiositySettings, SourceLimit};
use crate::error::{Error, Result};
use crate::gpu::layout::{pass1_mode, reduce_mode, GpuEnergySums, GpuFace, GpuPass1Params, GpuSource};
use crate::gpu::pipeline::record_compute_barrier;
use crate::gpu::{shaders, Buffer, Timestamps};
use crate::render::frame::PreparedScene;
use crate::render::scene_arrays::SceneArrays;
use crate::render::upload::binding;
use crate::render::Renderer;
use crate::scene::Scene;

/// One step of pass 1, as `--stats` prints it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    pub shooter: String,
    /// Power shot (W, rgb).
    pub power: [f64; 3],
    /// Fraction of the landing rays that reached a surface.
    pub landed: f64,
    /// The step's normalisation c_k (1 when vertex sampling integrates exactly).
    pub scale: [f64; 3],
    pub absorbed: [f64; 3],
    pub escaped: [f64; 3],
    /// Unshot power after the step (W, rgb), from the energy reduction.
    pub unshot: [f64; 3],
    /// Luminance of the unshot power over that of the power emitted so far.
    pub unshot_fraction: f64,
    /// (emitted − absorbed − escaped − unshot) / emitted, luminance, so far.
    pub imbalance: f64,
}

/// The energy balance of pass 1 (per channel, W).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyReport {
    pub emitted: [f64; 3],
    pub absorbed: [f64; 3],
    pub escaped: [f64; 3],
    pub unshot: [f64; 3],
    /// Σ I_i A_i: the power the indirect component puts back.
    pub indirect: [f64; 3],
    pub rho_avg: [f64; 3],
    /// The energy factor R = 1 / (1 − ρ_avg).
    pub energy_factor: [f64; 3],
    /// Ambient radiosity R · Σ U_i A_i / Σ A_i.
    pub ambient: [f64; 3],
    /// The energy reduction's sums (GPU, f32 tree): Σ ρ_i A_i, Σ A_i, Σ U_i A_i.
    pub rho_area: [f64; 3],
    pub area: f64,
    pub unshot_area: [f64; 3],
    /// Σ ρ_i U_i A_i (the `vertex` variant's normalisation).
    pub rho_unshot_area: [f64; 3],
    pub steps: Vec<StepReport>,
}

impl EnergyReport {
    /// (emitted − absorbed − escaped − unshot) / emitted per channel: zero when pass 1
    /// conserves energy (closed scene or not: escaped power is counted).
    pub fn imbalance(&self) -> [f64; 3] {
        std::array::from_fn(|c| {
            let e = self.emitted[c];
            if e > 0.0 {
                (e - self.absorbed[c] - self.escaped[c] - self.unshot[c]) / e
            } else {
                0.0
            }
        })
    }
}

/// What pass 1 leaves for pass 2 (and for the cache).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pass1Result {
    /// The sources that shot, in order, each with the radiosity it shot.
    pub sources: Vec<GpuSource>,
    /// I_i per face (rgba).
    pub indirect: Vec<[f32; 4]>,
    /// Received radiosity per sample point (rgba).
    pub sample_radiosity: Vec<[f32; 4]>,
    /// Per face, the received radiosity it shot as a source (zero if it never shot).
    pub face_shot: Vec<[f32; 4]>,
    pub report: EnergyReport,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Pass1Timing {
    pub pass1_gpu_ms: Option<f64>,
    pub reduce_gpu_ms: Option<f64>,
    pub wall_ms: f64,
}

fn d3(v: [f32; 4]) -> DVec3 {
    DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

fn arr(v: DVec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn lum(v: DVec3) -> f64 {
    v.dot(LUMINANCE.as_dvec3())
}

fn add_ms(total: &mut Option<f64>, t: Option<f64>) {
    *total = match (*total, t) {
        (Some(a), Some(b)) => Some(a + b * 1e-6),
        _ => None,
    };
}

/// The GPU faces of the reduction (ρ, area, sample range, nothing shot yet).
pub fn gpu_faces(arrays: &SceneArrays) -> Vec<GpuFace> {
    arrays
        .faces
        .iter()
        .map(|f| {
            let m = &arrays.materials[f.material as usize];
            GpuFace {
                rho_area: [m.albedo[0], m.albedo[1], m.albedo[2], f.area],
                shot: [0.0; 4],
                first_sample: f.first_sample,
                sample_count: f.sample_count,
                _pad: [0; 2],
            }
        })
        .collect()
}

/// Mean received radiosity of a face's sample points.
fn face_received(faces: &[GpuFace], radiosity: &[[f32; 4]], face: u32) -> Vec3 {
    let f = &faces[face as usize];
    if f.sample_count == 0 {
        return Vec3::ZERO;
    }
    let mut sum = Vec3::ZERO;
    for k in f.first_sample..f.first_sample + f.sample_count {
        let v = radiosity[k as usize];
        sum += Vec3::new(v[0], v[1], v[2]);
    }
    sum / f.sample_count as f32
}

/// Runs pass 1 and the energy reduction on a prepared scene. Fills the scene's indirect
/// buffer and returns the shot sources for pass 2.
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
    let mut faces = gpu_faces(&prepared.arrays);
    let sample_count = prepared.arrays.samples.len() as u32;
    let landing_rays = settings.landing_rays;
    let plan = ReductionPlan::new(faces.len() as u32);

    let ctx = &renderer.ctx;
    let sources_buf = Buffer::storage_with(ctx, "pass1 source candidates", &set.records)?;
    let samples_buf = Buffer::storage_with(ctx, "sample points", &prepared.arrays.samples)?;
    let radiosity_buf = Buffer::storage(ctx, "sample radiosity", sample_count as u64 * 16)?;
    let step_buf = Buffer::storage(ctx, "step irradiance", sample_count as u64 * 16)?;
    let landing_buf = Buffer::storage(ctx, "landing rays", landing_rays as u64 * 16)?;
    let faces_buf = Buffer::storage_with(ctx, "faces", &faces)?;
    let partials_buf = Buffer::storage(
        ctx,
        "energy partial sums",
        plan.partial_count as u64 * std::mem::size_of::<GpuEnergySums>() as u64,
    )?;
    let timestamps = Timestamps::new(ctx, "pass1 timestamps", 4)?;

    // Create both kernels once (cached across frames), then only look them up.
    let mut pass1_bindings = binding::SCENE.to_vec();
    pass1_bindings.extend([binding::SAMPLES, binding::SAMPLE_RADIOSITY, binding::STEP_IRRADIANCE, binding::ESCAPE]);
    let push = std::mem::size_of::<GpuPass1Params>() as u32;
    renderer.kernels.get(ctx, "pass1_vertex_radiosity", shaders::PASS1_VERTEX_RADIOSITY, &pass1_bindings, push, specialization)?;
    reduce::kernel(&mut renderer.kernels, ctx)?;
    // Pass 1 reads the candidate sources in place of the scene's source buffer.
    let mut pass1_set: Vec<(u32, &Buffer)> =
        prepared.buffers.bindings().into_iter().filter(|(b, _)| *b != binding::SOURCES).collect();
    pass1_set.extend([
        (binding::SOURCES, &sources_buf),
        (binding::SAMPLES, &samples_buf),
        (binding::SAMPLE_RADIOSITY, &radiosity_buf),
        (binding::STEP_IRRADIANCE, &step_buf),
        (binding::ESCAPE, &landing_buf),
    ]);
    renderer.kernels.lookup("pass1_vertex_radiosity", specialization)?.bind(ctx, &pass1_set)?;
    renderer.kernels.lookup("reduce_energy", &[])?.bind(
        ctx,
        &[
            (binding::INDIRECT, &prepared.buffers.indirect),
            (binding::SAMPLE_RADIOSITY, &radiosity_buf),
            (binding::STEP_IRRADIANCE, &step_buf),
            (binding::FACES, &faces_buf),
            (binding::PARTIALS, &partials_buf),
        ],
    )?;

    let candidates: &[Candidate] = &set.candidates;
    let mut shot = vec![false; candidates.len()];
    let mut radiosity: Vec<[f32; 4]> = vec![[0.0; 4]; sample_count as usize];
    let mut report = EnergyReport::default();
    let (mut emitted, mut absorbed, mut escaped) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    let mut shot_sources = Vec::new();
    let (mut pass1_ms, mut reduce_ms) = (Some(0.0), Some(0.0));
    let mut unshot_total = DVec3::ZERO;

    loop {
        let step = report.steps.len() as u32;
        if let SourceLimit::Count(n) = settings.sources {
            if step >= n {
                break;
            }
        }
        let user_left = candidates.iter().zip(&shot).any(|(c, s)| c.user && !s);
        if auto && !user_left {
            let fraction = if lum(emitted) > 0.0 { lum(unshot_total) / lum(emitted) } else { 0.0 };
            if fraction < settings.unshot_target as f64 || step >= settings.max_auto_steps {
                break;
            }
        }
        let received_of = |c: &Candidate| c.face.map_or(Vec3::ZERO, |f| face_received(&faces, &radiosity, f));
        let Some(next) = next_shooter(candidates, &shot, &received_of, !auto) else { break };
        shot[next] = true;
        let candidate = &candidates[next];
        let received = received_of(candidate);

        // What this step shoots.
        let (shooter_id, power, own_emission) = match candidate.shooter {
            Shooter::Surface(i) => {
                let b = candidate.emission + received;
                let mut record = set.records[i];
                record.radiosity = [b.x, b.y, b.z, 0.0];
                let offset = (i * std::mem::size_of::<GpuSource>()) as u64;
                sources_buf.upload_at(ctx, offset, bytemuck::bytes_of(&record))?;
                shot_sources.push(record);
                let area = candidate.area as f64;
                (i as u32, b.as_dvec3() * area, candidate.emission.as_dvec3() * area)
            }
            Shooter::PointLight(i) => {
                let p = candidate.emission.as_dvec3() * 4.0 * std::f64::consts::PI;
                (i as u32 | pass1_mode::POINT_LIGHT_BIT, p, p)
            }
        };
        emitted += own_emission;

        let kernels = &renderer.kernels;
        let pass1 = kernels.lookup("pass1_vertex_radiosity", specialization)?;
        let reducer = kernels.lookup("reduce_energy", &[])?;
        let mut params = GpuPass1Params {
            mode: pass1_mode::SHOOT,
            shooter: shooter_id,
            sample_count,
            escape_rays: landing_rays,
            step,
            seed: scene.settings.seed,
            ..Default::default()
        };
        ctx.submit("pass1 shoot", |device, cmd| {
            timestamps.record_reset(device, cmd);
            timestamps.record(device, cmd, 0);
            pass1.record_dispatch(device, cmd, [(sample_count + landing_rays).div_ceil(64), 1, 1], bytemuck::bytes_of(&params));
            record_compute_barrier(device, cmd);
            timestamps.record(device, cmd, 1);
            plan.record(reducer, device, cmd, reduce_mode::FIELD_STEP);
            timestamps.record(device, cmd, 2);
        })?;
        add_ms(&mut pass1_ms, timestamps.elapsed_ns(ctx, 0, 1)?);
        add_ms(&mut reduce_ms, timestamps.elapsed_ns(ctx, 1, 2)?);
        let step_sums = reduce::read_result(ctx, &partials_buf, &plan)?;
        let landing: Vec<[f32; 4]> = landing_buf.read_as(ctx)?;
        let hits = landing.iter().take(landing_rays as usize).filter(|l| l[0] > 0.5).count();
        let h = hits as f64 / landing_rays.max(1) as f64;

        // Normalise the step so the power landing equals h·Φ (see the module comment).
        let raw = d3(step_sums.value_area);
        let scale = DVec3::new(
            if raw.x > 0.0 { h * power.x / raw.x } else { 0.0 },
            if raw.y > 0.0 { h * power.y / raw.y } else { 0.0 },
            if raw.z > 0.0 { h * power.z / raw.z } else { 0.0 },
        );
        let step_absorbed = scale * (raw - d3(step_sums.rho_value_area));
        let step_escaped = power * (1.0 - h);
        absorbed += step_absorbed;
        escaped += step_escaped;

        params.mode = pass1_mode::ACCUMULATE;
        params.scale = [scale.x as f32, scale.y as f32, scale.z as f32, 0.0];
        // What a surface source shot of its received radiosity no longer counts as unshot.
        if let Some(face) = candidate.face {
            faces[face as usize].shot = [received.x, received.y, received.z, 0.0];
            let offset = (face as usize * std::mem::size_of::<GpuFace>()) as u64;
            faces_buf.upload_at(ctx, offset, bytemuck::bytes_of(&faces[face as usize]))?;
        }
        ctx.submit("pass1 accumulate", |device, cmd| {
            timestamps.record_reset(device, cmd);
            timestamps.record(device, cmd, 0);
            pass1.record_dispatch(device, cmd, [sample_count.div_ceil(64).max(1), 1, 1], bytemuck::bytes_of(&params));
            record_compute_barrier(device, cmd);
            timestamps.record(device, cmd, 1);
            plan.record(reducer, device, cmd, reduce_mode::FIELD_UNSHOT);
            timestamps.record(device, cmd, 2);
        })?;
        add_ms(&mut pass1_ms, timestamps.elapsed_ns(ctx, 0, 1)?);
        add_ms(&mut reduce_ms, timestamps.elapsed_ns(ctx, 1, 2)?);
        let sums = reduce::read_result(ctx, &partials_buf, &plan)?;
        unshot_total = d3(sums.value_area);
        radiosity = radiosity_buf.read_as(ctx)?;
        radiosity.truncate(sample_count as usize);

        let balance = emitted - absorbed - escaped - unshot_total;
        report.steps.push(StepReport {
            shooter: candidate.name.clone(),
            power: arr(power),
            landed: h,
            scale: arr(scale),
            absorbed: arr(step_absorbed),
            escaped: arr(step_escaped),
            unshot: arr(unshot_total),
            unshot_fraction: if lum(emitted) > 0.0 { lum(unshot_total) / lum(emitted) } else { 0.0 },
            imbalance: if lum(emitted) > 0.0 { lum(balance) / lum(emitted) } else { 0.0 },
        });
    }

    // The energy reduction proper: ρ_avg, R and the indirect component of every face.
    let reducer = renderer.kernels.lookup("reduce_energy", &[])?;
    ctx.submit("energy reduction", |device, cmd| {
        timestamps.record_reset(device, cmd);
        timestamps.record(device, cmd, 0);
        plan.record(reducer, device, cmd, reduce_mode::FIELD_UNSHOT);
        timestamps.record(device, cmd, 1);
    })?;
    add_ms(&mut reduce_ms, timestamps.elapsed_ns(ctx, 0, 1)?);
    let sums = reduce::read_result(ctx, &partials_buf, &plan)?;
    let area = sums.rho_area[3] as f64;
    let rho_avg = if area > 0.0 { d3(sums.rho_area) / area } else { DVec3::ZERO };
    if rho_avg.max_element() >= 1.0 {
        return Err(Error::Input(format!(
            "{}: the scene reflects all light (area-weighted mean reflectance {:.4} ≥ 1 in a channel); \
             the indirect term's energy factor 1/(1 − ρ_avg) is undefined",
            scene.origin,
            rho_avg.max_element()
        )));
    }
    let energy_factor = DVec3::ONE / (DVec3::ONE - rho_avg);
    let ambient = if area > 0.0 { energy_factor * d3(sums.value_area) / area } else { DVec3::ZERO };
    let ambient_f32 = [ambient.x as f32, ambient.y as f32, ambient.z as f32];
    ctx.submit("indirect component", |device, cmd| {
        timestamps.record_reset(device, cmd);
        timestamps.record(device, cmd, 0);
        plan.record_indirect(reducer, device, cmd, ambient_f32);
        timestamps.record(device, cmd, 1);
    })?;
    add_ms(&mut reduce_ms, timestamps.elapsed_ns(ctx, 0, 1)?);
    let indirect: Vec<[f32; 4]> = prepared.buffers.indirect.read_as(ctx)?;

    report.emitted = arr(emitted);
    report.absorbed = arr(absorbed);
    report.escaped = arr(escaped);
    report.unshot = arr(unshot_total);
    report.rho_avg = arr(rho_avg);
    report.energy_factor = arr(energy_factor);
    report.ambient = arr(ambient);
    report.indirect = arr(d3(sums.rho_area) * ambient);
    report.rho_area = arr(d3(sums.rho_area));
    report.area = area;
    report.unshot_area = arr(d3(sums.value_area));
    report.rho_unshot_area = arr(d3(sums.rho_value_area));
    let result = Pass1Result {
        sources: shot_sources,
        indirect: indirect[..faces.len()].to_vec(),
        sample_radiosity: radiosity,
        face_shot: faces.iter().map(|f| f.shot).collect(),
        report,
    };
    let timing = Pass1Timing { pass1_gpu_ms: pass1_ms, reduce_gpu_ms: reduce_ms, wall_ms: started.elapsed().as_secs_f64() * 1e3 };
    Ok((result, timing))
}
