//! Pass 1's vertex-radiosity steps (shaders/pass1_vertex_radiosity.comp): the paper's
//! "progressive solution with a fixed number of steps". The sources shoot in order of
//! power to the sample points, each side separately; this fixes the shooting order, the
//! side each source shoots from, and the unshot radiosity `gather` and `vertex` trace into.

use glam::{DVec3, Vec3};

use super::pass1_photons::PhotonShooter;
use super::sources::{next_shooter, Candidate, Shooter, SourceSet, LUMINANCE};
use super::{RadiositySettings, SourceLimit};
use crate::error::Result;
use crate::gpu::layout::{pass1_mode, GpuFace, GpuPass1Params, GpuSource};
use crate::gpu::pipeline::record_compute_barrier;
use crate::gpu::{Buffer, Timestamps};
use crate::resident::Renderer;

/// The kernel's bindings: the scene's (with the shooters' records at SOURCES), the sample
/// points and the radiosity they receive.
pub fn bindings() -> Vec<u32> {
    let mut b = crate::resident::buffers::binding::SCENE.to_vec();
    b.extend([crate::resident::buffers::binding::SAMPLES, crate::resident::buffers::binding::SAMPLE_RADIOSITY]);
    b
}

/// One shooter of pass 1.
pub struct Shot {
    pub name: String,
    pub photon: PhotonShooter,
    /// A surface: its source record (oriented to its shooting side), its face and side.
    pub surface: Option<(GpuSource, u32, usize)>,
    /// Power the vertex radiosity gave it (W, rgb); replaced by the photons' own figure
    /// before its photons leave.
    pub power: DVec3,
    pub own_emission: DVec3,
    pub unshot_fraction: f64,
}

/// What the vertex steps leave.
pub struct VertexSteps {
    pub shots: Vec<Shot>,
    /// Per candidate, whether it took a step.
    pub shot: Vec<bool>,
    /// Received radiosity per sample point and side (index 2·point + side).
    pub radiosity: Vec<[f32; 4]>,
    pub gpu_ms: Option<f64>,
}

pub fn lum(v: DVec3) -> f64 {
    v.dot(LUMINANCE.as_dvec3())
}

pub fn add_ms(total: &mut Option<f64>, t: Option<f64>) {
    *total = match (*total, t) {
        (Some(a), Some(b)) => Some(a + b * 1e-6),
        _ => None,
    };
}

/// Mean received radiosity of one side of a face's sample points.
pub fn face_received(faces: &[GpuFace], radiosity: &[[f32; 4]], face: u32, side: usize) -> Vec3 {
    let f = &faces[face as usize];
    if f.sample_count == 0 {
        return Vec3::ZERO;
    }
    let mut sum = Vec3::ZERO;
    for k in f.first_sample..f.first_sample + f.sample_count {
        let v = radiosity[2 * k as usize + side];
        sum += Vec3::new(v[0], v[1], v[2]);
    }
    sum / f.sample_count as f32
}

/// The side a candidate shoots from: a user's source (or an emitter) from its front, as
/// declared; an automatic one from the side that received more.
fn shooting_side(c: &Candidate, faces: &[GpuFace], radiosity: &[[f32; 4]]) -> usize {
    match c.face {
        Some(face) if !c.user => {
            let front = face_received(faces, radiosity, face, 0);
            let back = face_received(faces, radiosity, face, 1);
            usize::from(back.dot(LUMINANCE) > front.dot(LUMINANCE))
        }
        _ => 0,
    }
}

/// The record turned to face the other way: vertices reversed, normal negated.
fn flipped(mut record: GpuSource) -> GpuSource {
    let n = record.vertex_count as usize;
    record.vertices[..n].reverse();
    for c in 0..3 {
        record.normal_area[c] = -record.normal_area[c];
    }
    record
}

/// Σ A_i U_i over every face (U of both sides, less what the face shot), f64.
pub fn unshot_power(faces: &[GpuFace], radiosity: &[[f32; 4]]) -> DVec3 {
    faces
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let u = face_received(faces, radiosity, i as u32, 0) + face_received(faces, radiosity, i as u32, 1)
                - Vec3::new(f.shot[0], f.shot[1], f.shot[2]);
            u.as_dvec3() * f.rho_area[3] as f64
        })
        .sum()
}

/// Runs the steps: `vertex_set` is the kernel's bindings (the candidates' records at
/// SOURCES, `radiosity_buf` at SAMPLE_RADIOSITY); `faces` get what each shot and when.
#[allow(clippy::too_many_arguments)]
pub fn steps(
    renderer: &Renderer,
    vertex_set: &[(u32, &Buffer)],
    set: &SourceSet,
    sources_buf: &Buffer,
    radiosity_buf: &Buffer,
    faces: &mut [GpuFace],
    settings: &RadiositySettings,
    seed: u32,
    specialization: &[(u32, u32)],
) -> Result<VertexSteps> {
    let ctx = &renderer.ctx;
    let candidates: &[Candidate] = &set.candidates;
    let sample_count = (radiosity_buf.size / 32) as u32;
    let auto = settings.sources == SourceLimit::Auto;
    let timestamps = Timestamps::new(ctx, "pass1 timestamps", 2)?;
    let kernel = renderer.kernels.lookup(ctx, "pass1_vertex_radiosity", specialization)?;
    kernel.bind(ctx, vertex_set)?;
    let mut shot = vec![false; candidates.len()];
    let mut radiosity: Vec<[f32; 4]> = vec![[0.0; 4]; 2 * sample_count as usize];
    let mut shots: Vec<Shot> = Vec::new();
    let mut emitted_so_far = DVec3::ZERO;
    let mut unshot_total = DVec3::ZERO;
    let mut pass1_ms = Some(0.0);
    loop {
        let step = shots.len() as u32;
        if let SourceLimit::Count(n) = settings.sources {
            if step >= n {
                break;
            }
        }
        let user_left = candidates.iter().zip(&shot).any(|(c, s)| c.user && !s);
        if auto && !user_left {
            let fraction = if lum(emitted_so_far) > 0.0 { lum(unshot_total) / lum(emitted_so_far) } else { 0.0 };
            if fraction < settings.unshot_target as f64 || step >= settings.max_auto_steps {
                break;
            }
        }
        let received_of = |c: &Candidate| {
            c.face.map_or(Vec3::ZERO, |f| face_received(faces, &radiosity, f, shooting_side(c, faces, &radiosity)))
        };
        let Some(next) = next_shooter(candidates, &shot, &received_of, !auto) else { break };
        shot[next] = true;
        let candidate = &candidates[next];
        let (shooter, power, own_emission, surface) = match candidate.shooter {
            Shooter::Surface(i) => {
                let side = shooting_side(candidate, faces, &radiosity);
                let face = candidate.face.unwrap_or(0);
                let received = face_received(faces, &radiosity, face, side);
                let b = candidate.emission + received;
                let mut record = if side == 1 { flipped(set.records[i]) } else { set.records[i] };
                record.radiosity = [b.x, b.y, b.z, 0.0];
                sources_buf.upload_at(
                    ctx,
                    (i * std::mem::size_of::<GpuSource>()) as u64,
                    bytemuck::bytes_of(&record),
                )?;
                let f = &mut faces[face as usize];
                f.shot = [received.x, received.y, received.z, side as f32];
                f.shoot_step = step;
                f.shoot_side = side as u32;
                let area = candidate.area as f64;
                (i as u32, b.as_dvec3() * area, candidate.emission.as_dvec3() * area, Some((record, face, side)))
            }
            Shooter::PointLight(i) => {
                let p = candidate.emission.as_dvec3() * 4.0 * std::f64::consts::PI;
                (i as u32 | pass1_mode::POINT_LIGHT_BIT, p, p, None)
            }
        };
        emitted_so_far += own_emission;
        let params = GpuPass1Params { shooter, sample_count, step, seed };
        ctx.submit("pass1 vertex radiosity", |device, cmd| {
            timestamps.record_reset(device, cmd);
            timestamps.record(device, cmd, 0);
            kernel.record_dispatch(device, cmd, [sample_count.div_ceil(64).max(1), 1, 1], bytemuck::bytes_of(&params));
            record_compute_barrier(device, cmd);
            timestamps.record(device, cmd, 1);
        })?;
        add_ms(&mut pass1_ms, timestamps.elapsed_ns(ctx, 0, 1)?);
        radiosity = radiosity_buf.read_as(ctx)?;
        radiosity.truncate(2 * sample_count as usize);
        unshot_total = unshot_power(faces, &radiosity);
        shots.push(Shot {
            name: candidate.name.clone(),
            photon: PhotonShooter { shooter, step, vertex_step: true, photons: 0, caustic_first: 0 },
            surface,
            power,
            own_emission,
            unshot_fraction: if lum(emitted_so_far) > 0.0 { lum(unshot_total) / lum(emitted_so_far) } else { 0.0 },
        });
    }
    Ok(VertexSteps { shots, shot, radiosity, gpu_ms: pass1_ms })
}
