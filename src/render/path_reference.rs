//! The reference path tracer (shaders/path_reference.comp), dispatched in tiles and
//! batches of samples accumulated in f32 (tiles.rs).

use indicatif::ProgressBar;

use super::tiles::{tiles, Dispatch, PassTiming, RAYS_PER_DISPATCH};
use crate::error::Result;
use crate::gpu::layout::{GpuFrame, GpuPathParams};
use crate::gpu::{shaders, Buffer};
use crate::resident::buffers::{binding, SceneBuffers};
use crate::resident::Renderer;

/// A guess of the rays a path traces (bounces and shadow rays), to size the batches.
const RAYS_PER_PATH: u64 = 12;
const TILE: u32 = 128;

/// The kernel's bindings: the scene's and the radiance sums it writes.
pub fn bindings() -> Vec<u32> {
    let mut b = binding::SCENE.to_vec();
    b.push(binding::OUTPUT);
    b
}

/// Adds samples `samples` (indices; `0..frame.spp` for one render) of each pixel of rows
/// `rows` to `output` (rgb sums, w = ray bits): every
/// tile's first batch of samples, then every tile's second, and so on, a barrier between
/// batches (a pixel's batches add up in order, so the sum's bits do not depend on the tiling).
pub fn run(
    renderer: &mut Renderer,
    buffers: &SceneBuffers,
    output: &Buffer,
    frame: &GpuFrame,
    rows: std::ops::Range<u32>,
    samples: std::ops::Range<u32>,
    specialization: &[(u32, u32)],
    progress: &ProgressBar,
) -> Result<PassTiming> {
    let push = std::mem::size_of::<GpuPathParams>() as u32;
    let ctx = &renderer.ctx;
    let kernel =
        renderer.kernels.get(ctx, "path_reference", shaders::PATH_REFERENCE, &bindings(), push, specialization)?;
    let mut set = buffers.bindings();
    set.push((binding::OUTPUT, output));
    kernel.bind(ctx, &set)?;
    let count = samples.len() as u32;
    let batch = (RAYS_PER_DISPATCH / (TILE as u64 * TILE as u64 * RAYS_PER_PATH)).clamp(1, count.max(1) as u64) as u32;
    progress.set_length(frame.width as u64 * rows.len() as u64 * count as u64);
    let tiles = tiles(frame.width, rows, TILE);
    let mut dispatches = Vec::new();
    for first_sample in samples.clone().step_by(batch as usize) {
        let sample_count = batch.min(samples.end - first_sample);
        for (k, &(x0, y0, width, height)) in tiles.iter().enumerate() {
            let params = GpuPathParams { x0, y0, width, height, first_sample, sample_count, _pad: [0; 2] };
            dispatches.push(Dispatch {
                groups: [width.div_ceil(8), height.div_ceil(8), 1],
                push: bytemuck::bytes_of(&params).to_vec(),
                items: width as u64 * height as u64 * sample_count as u64,
                barrier_after: k + 1 == tiles.len(),
            });
        }
    }
    super::tiles::run(ctx, kernel, "path tracer batch", &dispatches, progress)
}
