//! Pass 2: per-pixel Whitted tracing with ray-traced area-light form factors
//! (shaders/pass2_whitted.comp), dispatched in tiles (tiles.rs).

use indicatif::ProgressBar;

use super::tiles::{tiles, Dispatch, RAYS_PER_DISPATCH};
use crate::error::Result;
use crate::gpu::layout::{GpuFrame, GpuTile};
use crate::gpu::{shaders, Buffer};
use crate::resident::buffers::{binding, SceneBuffers};
use crate::resident::Renderer;

pub use super::tiles::PassTiming;

/// The kernel's bindings: the scene's, pass 1's results (the `vertex` and `gather`
/// indirect terms read them) and the radiance it writes (tests/kernel_bindings.rs checks
/// them against the SPIR-V).
pub fn bindings() -> Vec<u32> {
    let mut b = binding::SCENE.to_vec();
    b.extend([
        binding::SAMPLES,
        binding::SAMPLE_RADIOSITY,
        binding::SAMPLE_GATHERED,
        binding::FACES,
        binding::FACE_PATCHES,
        binding::PATCH_INDIRECT,
        binding::PATCH_MODEL,
        binding::TRIANGLE_NODES,
        binding::NODE_INDIRECT,
        binding::CAUSTIC_CELLS,
        binding::CAUSTIC_PHOTONS,
        binding::OUTPUT,
        binding::DEPTH_CUT,
    ]);
    b
}

/// Square tiles whose side is a multiple of the 8 × 8 workgroup, of about
/// [`RAYS_PER_DISPATCH`] rays each.
pub fn tile_side(frame: &GpuFrame) -> u32 {
    let rays_per_pixel = frame.spp as u64
        * (1 + frame.max_depth.min(2) as u64)
        * (1 + frame.source_count as u64 * frame.shadow_rays as u64 + frame.point_light_count as u64);
    let pixels = (RAYS_PER_DISPATCH / rays_per_pixel.max(1)).max(64);
    ((pixels as f64).sqrt() as u32 / 8 * 8).clamp(8, 1024)
}

/// Runs pass 2 over rows `rows` of the image into `output` (one vec4 per pixel) and
/// `depth_cut` (one f32 per pixel).
#[allow(clippy::too_many_arguments)]
pub fn run(
    renderer: &mut Renderer,
    buffers: &SceneBuffers,
    output: &Buffer,
    depth_cut: &Buffer,
    frame: &GpuFrame,
    rows: std::ops::Range<u32>,
    specialization: &[(u32, u32)],
    progress: &ProgressBar,
) -> Result<PassTiming> {
    let push_size = std::mem::size_of::<GpuTile>() as u32;
    let ctx = &renderer.ctx;
    let kernel =
        renderer.kernels.get(ctx, "pass2_whitted", shaders::PASS2_WHITTED, &bindings(), push_size, specialization)?;
    let mut set = buffers.bindings();
    set.extend(buffers.pass1_result_bindings());
    set.push((binding::OUTPUT, output));
    set.push((binding::DEPTH_CUT, depth_cut));
    kernel.bind(ctx, &set)?;

    progress.set_length(frame.width as u64 * rows.len() as u64);
    let dispatches: Vec<Dispatch> = tiles(frame.width, rows, tile_side(frame))
        .into_iter()
        .map(|(x0, y0, width, height)| {
            let tile = GpuTile { x0, y0, width, height };
            Dispatch {
                groups: [width.div_ceil(8), height.div_ceil(8), 1],
                push: bytemuck::bytes_of(&tile).to_vec(),
                items: width as u64 * height as u64,
                barrier_after: false,
            }
        })
        .collect();
    super::tiles::run(ctx, kernel, "pass2 tile", &dispatches, progress)
}
