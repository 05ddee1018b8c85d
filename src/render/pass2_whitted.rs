//! Pass 2: per-pixel Whitted tracing with ray-traced area-light form factors
//! (shaders/pass2_whitted.comp), dispatched in tiles.

use indicatif::ProgressBar;

use super::upload::{binding, SceneBuffers};
use super::Renderer;
use crate::error::Result;
use crate::gpu::layout::{GpuFrame, GpuTile};
use crate::gpu::pipeline::record_compute_barrier;
use crate::gpu::{shaders, Buffer, Timestamps};

/// Rays one tile dispatch should trace, roughly: small enough that a desktop GPU's
/// watchdog never fires and the progress bar moves on lavapipe, large enough to fill a GPU.
const RAYS_PER_TILE: u64 = 1 << 22;

/// Square tiles whose side is a multiple of the 8 × 8 workgroup.
pub fn tile_side(frame: &GpuFrame) -> u32 {
    let rays_per_pixel = frame.spp as u64
        * (1 + frame.max_depth.min(2) as u64)
        * (1 + frame.source_count as u64 * frame.shadow_rays as u64 + frame.point_light_count as u64);
    let pixels = (RAYS_PER_TILE / rays_per_pixel.max(1)).max(64);
    let side = ((pixels as f64).sqrt() as u32 / 8 * 8).clamp(8, 1024);
    side
}

pub struct PassTiming {
    /// Sum of the tiles' GPU time (timestamps), if the device has timestamps.
    pub gpu_ms: Option<f64>,
    pub wall_ms: f64,
}

/// Runs pass 2 over the whole image into `output` (one vec4 per pixel).
pub fn run(
    renderer: &mut Renderer,
    buffers: &SceneBuffers,
    output: &Buffer,
    frame: &GpuFrame,
    specialization: &[(u32, u32)],
    progress: &ProgressBar,
) -> Result<PassTiming> {
    let started = std::time::Instant::now();
    let mut bindings: Vec<u32> = binding::SCENE.to_vec();
    bindings.extend([binding::SAMPLES, binding::SAMPLE_RADIOSITY, binding::SAMPLE_GATHERED, binding::FACES, binding::OUTPUT]);
    let push_size = std::mem::size_of::<GpuTile>() as u32;
    let ctx = &renderer.ctx;
    let kernel = renderer.kernels.get(ctx, "pass2_whitted", shaders::PASS2_WHITTED, &bindings, push_size, specialization)?;
    let mut set = buffers.bindings();
    set.extend(buffers.pass1_result_bindings());
    set.push((binding::OUTPUT, output));
    kernel.bind(ctx, &set)?;

    let timestamps = Timestamps::new(ctx, "pass2 timestamps", 2)?;
    let side = tile_side(frame);
    let mut gpu_ns: Option<f64> = Some(0.0);
    progress.set_length(frame.width as u64 * frame.height as u64);
    for y0 in (0..frame.height).step_by(side as usize) {
        for x0 in (0..frame.width).step_by(side as usize) {
            let tile = GpuTile { x0, y0, width: side.min(frame.width - x0), height: side.min(frame.height - y0) };
            let groups = [tile.width.div_ceil(8), tile.height.div_ceil(8), 1];
            ctx.submit("pass2 tile", |device, cmd| {
                timestamps.record_reset(device, cmd);
                timestamps.record(device, cmd, 0);
                kernel.record_dispatch(device, cmd, groups, bytemuck::bytes_of(&tile));
                timestamps.record(device, cmd, 1);
                record_compute_barrier(device, cmd);
            })?;
            gpu_ns = match (gpu_ns, timestamps.elapsed_ns(ctx, 0, 1)?) {
                (Some(total), Some(t)) => Some(total + t),
                _ => None,
            };
            progress.inc(tile.width as u64 * tile.height as u64);
        }
    }
    Ok(PassTiming { gpu_ms: gpu_ns.map(|ns| ns * 1e-6), wall_ms: started.elapsed().as_secs_f64() * 1e3 })
}
