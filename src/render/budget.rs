//! `--time-budget MS`: the spp of a render chosen for a budget of GPU time on this device.
//!
//! A pilot first: every kernel once, untimed, on a pass 1 of few photons (a driver that
//! compiles a kernel at its first dispatch, as lavapipe does, compiles it there), an 8 × 8
//! frame where pass 1 runs, then two progressive frames at full size of PILOT_SPP = 3 and 1 samples
//! per pixel, on one pass 1 (the second draws new pass-2 random numbers, as the viewer's
//! frames do). Their GPU time gives pass 2's cost per sample, their difference the noise
//! per sample (E (a − b)² = σ² (1/3 + 1/1)). Pass 1 runs in the pilot (or comes from the
//! cache, and then costs nothing). The plan takes the most spp that fit what is left of the
//! budget after pass 1 and the pilot.
//!
//! The render then comes in two frames ([`render_within`]): half the planned spp, then as
//! many more as the first frame's own cost per sample says still fit, averaged by their
//! samples. A small pilot frame costs more per sample than a long render (a 96 × 72 image:
//! 4.0 ms per sample at 2 spp, 2.2 ms at 948), so the plan alone spent half a 4-second
//! budget; a pilot that read too little would overrun it, and the first frame's half keeps
//! that to what half the plan costs.
//!
//! The predicted error is the noise's relMSE at the planned spp, mean over pixels and
//! channels of σ²/(m² + 0.01) over spp: what more samples remove, at most (the pixel jitter
//! and the shadow rays are stratified across the samples, so the noise of many falls faster
//! than 1/spp).
//! An error floor (the photons' noise in `patch` and `face`) is not in it; `adaptive` has
//! none to add.

use super::frame::{CachePolicy, FrameOptions, RenderOutput};
use super::session::Session;
use crate::error::Result;
use crate::gpu::Buffer;
use crate::radiosity::{RadiositySettings, SourceLimit};
use crate::resident::Renderer;
use crate::scene::{Camera, RenderSettings, Scene};

/// The most spp a budget may choose (as `--spp`'s bound).
pub const MAX_BUDGET_SPP: u32 = crate::scene::limits::MAX_SPP;

/// Photons of the untimed pass 1 that compiles the kernels (the least a shooter sends).
const COMPILE_PHOTONS: u32 = crate::radiosity::pass1_photons::MIN_PHOTONS_PER_SHOOTER;

/// Samples per pixel of the pilot's two frames, the larger first: what a first full-size
/// frame may cost once (allocations, the driver's first dispatch of that size) lands on the
/// larger, where it weighs less.
pub const PILOT_SPP: [u32; 2] = [3, 1];

/// What the pilot measured and the budget chose.
#[derive(Clone, Debug, PartialEq)]
pub struct BudgetPlan {
    pub budget_ms: f64,
    /// Pass 1 and the reduction, GPU ms; None where the cache held pass 1.
    pub pass1_ms: Option<f64>,
    /// The pilot's two frames and its warm-up, GPU ms.
    pub pilot_ms: f64,
    /// Pass 2 per sample per pixel, GPU ms.
    pub per_spp_ms: f64,
    pub spp: u32,
    /// The noise's relMSE of a frame of one sample per pixel, as the pilot's two show it.
    pub per_sample_relmse: f64,
}

impl BudgetPlan {
    /// The noise's relMSE the pilot predicts at `spp` (at most: see the module's note).
    pub fn predicted_at(&self, spp: u32) -> f64 {
        self.per_sample_relmse / spp.max(1) as f64
    }

    /// The GPU time the plan expects with a render of `spp`: pass 1, the pilot and the render.
    pub fn expected_at(&self, spp: u32) -> f64 {
        self.pass1_ms.unwrap_or(0.0) + self.pilot_ms + spp as f64 * self.per_spp_ms
    }

    /// The GPU time the plan expects: pass 1, the pilot and the render of the chosen spp.
    pub fn expected_ms(&self) -> f64 {
        self.expected_at(self.spp)
    }

    /// One line for the user: what was measured, what was chosen, what is predicted.
    pub fn describe(&self) -> String {
        let pass1 = match self.pass1_ms {
            Some(ms) => format!("pass 1 {ms:.0} ms"),
            None => "pass 1 from the cache (not counted)".to_string(),
        };
        let before = self.pass1_ms.unwrap_or(0.0) + self.pilot_ms;
        let over = if before + self.per_spp_ms > self.budget_ms {
            format!(" (pass 1 and the pilot took {before:.0} ms: the budget buys 1 spp)")
        } else {
            String::new()
        };
        format!(
            "time budget {:.0} ms: {pass1}, pilot {:.0} ms (frames of {} and {} spp), pass 2 {:.2} ms per spp: \
             --spp {}{over} (expected {:.0} ms GPU); predicted noise relMSE {:.2e}",
            self.budget_ms,
            self.pilot_ms,
            PILOT_SPP[0],
            PILOT_SPP[1],
            self.per_spp_ms,
            self.spp,
            self.expected_ms(),
            self.predicted_at(self.spp)
        )
    }
}

/// Runs the pilot on `session` (pass 1 too, unless cached) and chooses the spp.
pub fn plan<R: std::borrow::BorrowMut<Renderer>>(
    session: &mut Session<R>,
    scene: &Scene,
    options: &FrameOptions,
    budget_ms: f64,
) -> Result<BudgetPlan> {
    let quiet = FrameOptions { progress: false, rows: None, ..options.clone() };
    let warm = Camera { width: 8, height: 8, ..scene.camera.clone() };
    // Every kernel once first, untimed: lavapipe compiles a kernel at its first dispatch,
    // inside the GPU timestamps, wherever Mesa's shader cache does not hold it yet. On a
    // fresh machine `soft_shadow`'s first `adaptive` render at 1000 ms spent 28 s: 10 s in
    // pass 1's kernels, 7 s in the reduction's, 10 s in the pilot's first frame. So pass 1
    // runs once with the fewest photons and one source, and pass 2 at 8 × 8, and the result
    // is dropped (never cached). On a warm cache this costs a small pass 1 of wall time,
    // outside the budget.
    let compile = FrameOptions {
        radiosity: RadiositySettings { photons: COMPILE_PHOTONS, sources: SourceLimit::Count(1), ..quiet.radiosity },
        cache: CachePolicy::Off,
        ..quiet.clone()
    };
    pilot_frame(session, &warm, &scene.settings, &compile, 1, 0)?;
    // Then an 8 x 8 frame with the real settings, where pass 1 runs (its time is the
    // budget's) and pass 2's first dispatch at this pass 1 happens.
    let warm_up = pilot_frame(session, &warm, &scene.settings, &quiet, 1, 0)?;
    let stats = session.stats();
    let pass1_ms = match (stats.pass1_gpu_ms, stats.reduce_gpu_ms) {
        (Some(p), r) if !stats.cache.starts_with("loaded") => Some(p + r.unwrap_or(0.0)),
        _ => None,
    };
    // Progressive frames 0 and 1: new pass-2 (or path) samples on the one pass 1, which is
    // what more spp average over.
    let a = pilot_frame(session, &scene.camera, &scene.settings, &quiet, PILOT_SPP[0], 0)?;
    let b = pilot_frame(session, &scene.camera, &scene.settings, &quiet, PILOT_SPP[1], 1)?;
    let pilot_ms = warm_up.1 + a.1 + b.1;
    let per_spp_ms = (a.1 + b.1) / (PILOT_SPP[0] + PILOT_SPP[1]) as f64;
    let left = budget_ms - pass1_ms.unwrap_or(0.0) - pilot_ms;
    let spp = if per_spp_ms > 0.0 { (left / per_spp_ms).floor().clamp(1.0, MAX_BUDGET_SPP as f64) as u32 } else { 1 };
    let per_sample_relmse = per_sample_noise(&a.0, PILOT_SPP[0], &b.0, PILOT_SPP[1]);
    Ok(BudgetPlan { budget_ms, pass1_ms, pilot_ms, per_spp_ms, spp, per_sample_relmse })
}

/// What [`render_within`] rendered: the image and the samples of its two frames.
pub struct Budgeted {
    pub out: RenderOutput,
    /// Samples per pixel of the first frame (the render's own bits at that spp) and of the
    /// second (0 where none fit).
    pub spp: [u32; 2],
    /// GPU ms of pass 1, the pilot and both frames.
    pub spent_ms: f64,
}

/// The render of a plan: a first frame of half its spp (what `--spp` of that many gives),
/// then a second of as many samples as the first frame's cost per sample says fit the rest of
/// the budget, on new random numbers (a later progressive frame), the two averaged by their
/// samples.
pub fn render_within<R: std::borrow::BorrowMut<Renderer>>(
    session: &mut Session<R>,
    scene: &Scene,
    options: &FrameOptions,
    plan: &BudgetPlan,
) -> Result<Budgeted> {
    let first = plan.spp.div_ceil(2).max(1);
    let settings = RenderSettings { spp: first, ..scene.settings.clone() };
    let mut out = session.render(&scene.camera, &settings, options)?;
    let first_ms = out.stats.pass2_gpu_ms.unwrap_or(out.stats.pass2_wall_ms);
    let spent = plan.pass1_ms.unwrap_or(0.0) + plan.pilot_ms + first_ms;
    let per_spp = first_ms / first as f64;
    let second = if per_spp > 0.0 {
        ((plan.budget_ms - spent) / per_spp).floor().clamp(0.0, (MAX_BUDGET_SPP - first) as f64) as u32
    } else {
        0
    };
    if second == 0 {
        return Ok(Budgeted { out, spp: [first, 0], spent_ms: spent });
    }
    // A progressive frame whose samples none of the first frame's share: the path tracer's
    // frame `pass` takes samples pass · spp .. (pass + 1) · spp.
    let pass = first.div_ceil(second).max(1);
    let quiet = FrameOptions { progress: false, ..options.clone() };
    let (more, more_ms) = pilot_frame(session, &scene.camera, &scene.settings, &quiet, second, pass)?;
    let (wa, wb) = (first as f32, second as f32);
    for (p, q) in out.pixels.iter_mut().zip(&more) {
        for c in 0..3 {
            p[c] = (wa * p[c] + wb * q[c]) / (wa + wb);
        }
    }
    out.stats.pass2_gpu_ms = out.stats.pass2_gpu_ms.map(|ms| ms + more_ms);
    Ok(Budgeted { out, spp: [first, second], spent_ms: spent + more_ms })
}

/// Progressive frame `pass` of `camera` at `spp`: its radiance and its GPU ms (wall where
/// the device has no timestamps).
pub fn pilot_frame<R: std::borrow::BorrowMut<Renderer>>(
    session: &mut Session<R>,
    camera: &Camera,
    settings: &RenderSettings,
    options: &FrameOptions,
    spp: u32,
    pass: u32,
) -> Result<(Vec<[f32; 3]>, f64)> {
    let buffer = Buffer::storage(
        &session.renderer().ctx,
        "pilot frame",
        (camera.width as u64 * camera.height as u64 * 16).max(16),
    )?;
    let settings = RenderSettings { spp, ..settings.clone() };
    let traced = session.trace(camera, &settings, options, pass, &buffer, &indicatif::ProgressBar::hidden())?;
    let raw: Vec<[f32; 4]> = buffer.read_as(&session.renderer().ctx)?;
    let s = traced.scale;
    let pixels =
        raw.iter().take((camera.width * camera.height) as usize).map(|p| [p[0] * s, p[1] * s, p[2] * s]).collect();
    Ok((pixels, traced.timing.gpu_ms.unwrap_or(traced.timing.wall_ms)))
}

/// The noise's relMSE of either of two independent frames a, b of one distribution: per
/// pixel and channel σ² = (a − b)² / 2 over m² + 0.01, m = (a + b) / 2 (the metric's ε),
/// averaged.
pub fn noise_relmse(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    per_sample_noise(a, 1, b, 1)
}

/// The noise's relMSE of one sample per pixel, from independent frames a of `spp_a` and b
/// of `spp_b` samples of one distribution: per pixel and channel σ² = (a − b)² / (1/spp_a +
/// 1/spp_b) over m² + 0.01, m = (a + b) / 2, averaged.
pub fn per_sample_noise(a: &[[f32; 3]], spp_a: u32, b: &[[f32; 3]], spp_b: u32) -> f64 {
    let weight = 1.0 / (1.0 / spp_a.max(1) as f64 + 1.0 / spp_b.max(1) as f64);
    let mut sum = 0.0;
    for (p, q) in a.iter().zip(b) {
        for c in 0..3 {
            let (x, y) = (p[c] as f64, q[c] as f64);
            let m = 0.5 * (x + y);
            sum += weight * (x - y) * (x - y) / (m * m + 0.01);
        }
    }
    if a.is_empty() {
        0.0
    } else {
        sum / (3 * a.len()) as f64
    }
}
