//! `--time-budget MS`: the spp of a render chosen for a budget of GPU time on this device.
//!
//! A pilot first: an 8 × 8 warm-up frame (the driver compiles the kernel there, not in a
//! timed frame), then two progressive frames of PILOT_SPP samples per pixel at full size, on
//! one pass 1 (the second draws new pass-2 random numbers, as the viewer's frames do).
//! Their GPU time gives pass 2's cost per sample, their difference its noise (either
//! frame's variance is half their mean squared difference). Pass 1 runs in the pilot (or
//! comes from the cache, and then costs nothing). The render takes the most spp that fit
//! what is left of the budget after pass 1 and the pilot. The predicted error is the
//! noise's relMSE at that spp, mean over pixels and channels of σ²/(m² + 0.01) scaled by
//! PILOT_SPP / spp: what more samples remove, at most (the pixel jitter and the shadow
//! rays are stratified across the samples, so the noise of many falls faster than 1/spp).
//! An error floor (the photons' noise in `patch` and `face`) is not in it; `adaptive` has
//! none to add.

use super::frame::FrameOptions;
use super::session::Session;
use crate::error::Result;
use crate::gpu::Buffer;
use crate::resident::Renderer;
use crate::scene::{Camera, RenderSettings, Scene};

/// The most spp a budget may choose (as `--spp`'s bound).
pub const MAX_BUDGET_SPP: u32 = crate::scene::limits::MAX_SPP;

/// Samples per pixel of each of the pilot's two frames.
pub const PILOT_SPP: u32 = 2;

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
    /// The noise's relMSE of a frame of PILOT_SPP samples, as the pilot's two show it.
    pub pilot_relmse: f64,
}

impl BudgetPlan {
    /// The noise's relMSE the pilot predicts at `spp` (at most: see the module's note).
    pub fn predicted_at(&self, spp: u32) -> f64 {
        self.pilot_relmse * PILOT_SPP as f64 / spp.max(1) as f64
    }

    /// The GPU time the plan expects: pass 1, the pilot and the render.
    pub fn expected_ms(&self) -> f64 {
        self.pass1_ms.unwrap_or(0.0) + self.pilot_ms + self.spp as f64 * self.per_spp_ms
    }

    /// One line for the user: what was measured, what was chosen, what is predicted.
    pub fn describe(&self) -> String {
        let pass1 = match self.pass1_ms {
            Some(ms) => format!("pass 1 {ms:.0} ms"),
            None => "pass 1 from the cache (not counted)".to_string(),
        };
        format!(
            "time budget {:.0} ms: {pass1}, pilot {:.0} ms (2 frames of {PILOT_SPP} spp), pass 2 {:.1} ms per spp: \
             --spp {} (expected {:.0} ms GPU); predicted noise relMSE {:.2e}",
            self.budget_ms,
            self.pilot_ms,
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
    // A warm-up frame of 8 x 8 pixels first (pass 1 runs in it): a driver that compiles a
    // kernel at its first dispatch (lavapipe does, with LLVM) would put the compile in the
    // first pilot frame's time, and the budget would buy one sample.
    let warm = Camera { width: 8, height: 8, ..scene.camera.clone() };
    let warm_up = pilot_frame(session, &warm, &scene.settings, &quiet, 1, 0)?;
    let stats = session.stats();
    let pass1_ms = match (stats.pass1_gpu_ms, stats.reduce_gpu_ms) {
        (Some(p), r) if !stats.cache.starts_with("loaded") => Some(p + r.unwrap_or(0.0)),
        _ => None,
    };
    // Progressive frames 0 and 1: new pass-2 (or path) samples on the one pass 1, which is
    // what more spp average over.
    let a = pilot_frame(session, &scene.camera, &scene.settings, &quiet, PILOT_SPP, 0)?;
    let b = pilot_frame(session, &scene.camera, &scene.settings, &quiet, PILOT_SPP, 1)?;
    let pilot_ms = warm_up.1 + a.1 + b.1;
    let per_spp_ms = 0.5 * (a.1 + b.1) / PILOT_SPP as f64;
    let left = budget_ms - pass1_ms.unwrap_or(0.0) - pilot_ms;
    let spp = if per_spp_ms > 0.0 { (left / per_spp_ms).floor().clamp(1.0, MAX_BUDGET_SPP as f64) as u32 } else { 1 };
    let pilot_noise = noise_relmse(&a.0, &b.0);
    Ok(BudgetPlan { budget_ms, pass1_ms, pilot_ms, per_spp_ms, spp, pilot_relmse: pilot_noise })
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
    let mut sum = 0.0;
    for (p, q) in a.iter().zip(b) {
        for c in 0..3 {
            let (x, y) = (p[c] as f64, q[c] as f64);
            let m = 0.5 * (x + y);
            sum += 0.5 * (x - y) * (x - y) / (m * m + 0.01);
        }
    }
    if a.is_empty() {
        0.0
    } else {
        sum / (3 * a.len()) as f64
    }
}
