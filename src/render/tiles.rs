//! The tiled dispatch pass 2 and the path tracer share: one submission per dispatch, all
//! of a frame's submissions queued before the first wait, each dispatch between its own pair
//! of timestamps (their sum is the pass's GPU time).
//!
//! Why this shape: a desktop GPU's watchdog judges one submission, so each stays short
//! ([`RAYS_PER_DISPATCH`] rays, about); queued back to back they keep a large GPU busy with no
//! host round trip between them, and dispatches with no barrier between them may overlap.
//! The host waits for them in order only to move the progress bar.

use indicatif::ProgressBar;

use crate::error::Result;
use crate::gpu::pipeline::record_compute_barrier;
use crate::gpu::{ComputeKernel, GpuContext, Timestamps};

/// Rays one dispatch should trace, roughly: a fraction of a second on a desktop GPU (its
/// watchdog fires after about 2 s), about a second on lavapipe (the progress bar moves), and
/// over 10⁵ invocations for the usual settings, enough to fill a large GPU.
pub const RAYS_PER_DISPATCH: u64 = 1 << 22;

/// Wall and GPU time of a pass.
pub struct PassTiming {
    /// Sum of the dispatches' GPU time (timestamps), if the device has timestamps.
    pub gpu_ms: Option<f64>,
    pub wall_ms: f64,
}

/// One dispatch of a tiled pass.
pub struct Dispatch {
    pub groups: [u32; 3],
    pub push: Vec<u8>,
    /// What it advances the progress bar by.
    pub items: u64,
    /// A barrier after it: the next dispatches read what it wrote (the path tracer's next
    /// batch of samples accumulates into the same pixels). The last dispatch always has one.
    pub barrier_after: bool,
}

/// The tiles `(x0, y0, width, height)` of rows `rows` of an image `width` wide, `side`
/// square, row by row.
pub fn tiles(width: u32, rows: std::ops::Range<u32>, side: u32) -> Vec<(u32, u32, u32, u32)> {
    let side = side.max(1);
    let mut out = Vec::new();
    for y0 in rows.clone().step_by(side as usize) {
        for x0 in (0..width).step_by(side as usize) {
            out.push((x0, y0, side.min(width - x0), side.min(rows.end - y0)));
        }
    }
    out
}

/// Runs `dispatches` of `kernel` (its set bound) in order as described in the module docs.
pub fn run(
    ctx: &GpuContext,
    kernel: &ComputeKernel,
    name: &str,
    dispatches: &[Dispatch],
    progress: &ProgressBar,
) -> Result<PassTiming> {
    let started = std::time::Instant::now();
    let count = dispatches.len() as u32;
    let timestamps = Timestamps::new(ctx, &format!("{name} timestamps"), (2 * count).max(2))?;
    let mut pending = Vec::with_capacity(dispatches.len());
    for (k, d) in dispatches.iter().enumerate() {
        let k = k as u32;
        let last = k + 1 == count;
        pending.push(ctx.submit_nowait(name, |device, cmd| {
            timestamps.record(device, cmd, 2 * k);
            kernel.record_dispatch(device, cmd, d.groups, &d.push);
            timestamps.record(device, cmd, 2 * k + 1);
            if d.barrier_after || last {
                record_compute_barrier(device, cmd);
            }
        })?);
    }
    for (p, d) in pending.into_iter().zip(dispatches) {
        p.wait()?;
        progress.inc(d.items);
    }
    let mut gpu_ns = Some(0.0);
    for k in 0..count {
        gpu_ns = match (gpu_ns, timestamps.elapsed_ns(ctx, 2 * k, 2 * k + 1)?) {
            (Some(total), Some(t)) => Some(total + t),
            _ => None,
        };
    }
    Ok(PassTiming { gpu_ms: gpu_ns.map(|ns| ns * 1e-6), wall_ms: started.elapsed().as_secs_f64() * 1e3 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_the_image_once() {
        // Every pixel in exactly one tile, for sizes that do and do not divide the image.
        for (w, h, side) in [(256, 256, 64), (100, 37, 16), (5, 3, 8), (1, 1, 1)] {
            let mut seen = vec![0u32; (w * h) as usize];
            for (x0, y0, tw, th) in tiles(w, 0..h, side) {
                assert!(tw >= 1 && th >= 1 && tw <= side && th <= side);
                for y in y0..y0 + th {
                    for x in x0..x0 + tw {
                        seen[(y * w + x) as usize] += 1;
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "{w}x{h} by {side}");
        }
        // A band of rows: its pixels once, none outside it.
        let (w, h) = (100u32, 37u32);
        let mut seen = vec![0u32; (w * h) as usize];
        for (x0, y0, tw, th) in tiles(w, 10..23, 8) {
            for y in y0..y0 + th {
                for x in x0..x0 + tw {
                    seen[(y * w + x) as usize] += 1;
                }
            }
        }
        assert!((0..w * h).all(|i| seen[i as usize] == u32::from((10..23).contains(&(i / w)))));
    }
}
