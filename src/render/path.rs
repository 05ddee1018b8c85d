//! The reference path tracer (shaders/path_reference.comp), dispatched in tiles and
//! batches of samples accumulated in f32.

use indicatif::ProgressBar;

use super::pass2_whitted::PassTiming;
use super::upload::{binding, SceneBuffers};
use super::Renderer;
use crate::error::Result;
use crate::gpu::layout::{GpuFrame, GpuPathParams};
use crate::gpu::pipeline::record_compute_barrier;
use crate::gpu::{shaders, Buffer, Timestamps};

/// Rays one dispatch should trace, roughly (see pass2_whitted::RAYS_PER_TILE).
const RAYS_PER_DISPATCH: u64 = 1 << 22;
/// A guess of the rays a path traces (bounces and shadow rays), to size the batches.
const RAYS_PER_PATH: u64 = 12;
const TILE: u32 = 128;

/// Accumulates `frame.spp` samples per pixel into `output` (rgb sums, w = ray bits).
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
    bindings.push(binding::OUTPUT);
    let push = std::mem::size_of::<GpuPathParams>() as u32;
    let ctx = &renderer.ctx;
    let kernel = renderer.kernels.get(ctx, "path_reference", shaders::PATH_REFERENCE, &bindings, push, specialization)?;
    let mut set = buffers.bindings();
    set.push((binding::OUTPUT, output));
    kernel.bind(ctx, &set)?;
    let timestamps = Timestamps::new(ctx, "path timestamps", 2)?;
    let batch = (RAYS_PER_DISPATCH / (TILE as u64 * TILE as u64 * RAYS_PER_PATH)).clamp(1, frame.spp as u64) as u32;
    progress.set_length(frame.width as u64 * frame.height as u64 * frame.spp as u64);
    let mut gpu_ns = Some(0.0);
    for y0 in (0..frame.height).step_by(TILE as usize) {
        for x0 in (0..frame.width).step_by(TILE as usize) {
            let (width, height) = (TILE.min(frame.width - x0), TILE.min(frame.height - y0));
            for first_sample in (0..frame.spp).step_by(batch as usize) {
                let params = GpuPathParams {
                    x0,
                    y0,
                    width,
                    height,
                    first_sample,
                    sample_count: batch.min(frame.spp - first_sample),
                    _pad: [0; 2],
                };
                ctx.submit("path tracer batch", |device, cmd| {
                    timestamps.record_reset(device, cmd);
                    timestamps.record(device, cmd, 0);
                    kernel.record_dispatch(device, cmd, [width.div_ceil(8), height.div_ceil(8), 1], bytemuck::bytes_of(&params));
                    timestamps.record(device, cmd, 1);
                    record_compute_barrier(device, cmd);
                })?;
                gpu_ns = match (gpu_ns, timestamps.elapsed_ns(ctx, 0, 1)?) {
                    (Some(total), Some(t)) => Some(total + t),
                    _ => None,
                };
                progress.inc(width as u64 * height as u64 * params.sample_count as u64);
            }
        }
    }
    Ok(PassTiming { gpu_ms: gpu_ns.map(|ns| ns * 1e-6), wall_ms: started.elapsed().as_secs_f64() * 1e3 })
}
