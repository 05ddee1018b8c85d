//! The `vertex` indirect variant's first-bounce gather at every pass-1 sample point and side
//! (shaders/vertex_gather.comp), calibrated to the photons' face-side means.

use super::pass1::{self, Pass1Result};
use crate::error::Result;
use crate::resident::buffers::binding;
use crate::resident::prepared::PreparedScene;
use crate::resident::Renderer;

/// The kernel's bindings: the scene's, the sample points with their unshot radiosity and
/// faces, and the gathered irradiance it writes (at OUTPUT).
pub fn bindings() -> Vec<u32> {
    let mut b = binding::SCENE.to_vec();
    b.extend([binding::SAMPLES, binding::SAMPLE_RADIOSITY, binding::FACES, binding::OUTPUT]);
    b
}

/// The `vertex` variant's first-bounce gather at every sample point and side, into
/// `sample_gathered` (shaders/vertex_gather.comp).
pub fn vertex_gather(
    renderer: &mut Renderer,
    prepared: &PreparedScene,
    pass1: &Pass1Result,
    specialization: &[(u32, u32)],
) -> Result<()> {
    let ctx = &renderer.ctx;
    let kernel = renderer.kernels.get(
        ctx,
        "vertex_gather",
        crate::gpu::shaders::VERTEX_GATHER,
        &bindings(),
        0,
        specialization,
    )?;
    // Of pass 1's results, the ones this kernel declares (its OUTPUT is `sample_gathered`).
    let declared = bindings();
    let mut set = prepared.buffers.bindings();
    set.extend(prepared.buffers.pass1_result_bindings().into_iter().filter(|(b, _)| declared.contains(b)));
    set.push((binding::OUTPUT, &prepared.buffers.sample_gathered));
    kernel.bind(ctx, &set)?;
    let groups = (prepared.arrays.samples.len() as u32).div_ceil(64);
    ctx.submit("vertex gather", |device, cmd| {
        kernel.record_dispatch(device, cmd, [groups, 1, 1], &[]);
        crate::gpu::pipeline::record_compute_barrier(device, cmd);
    })?;
    // The corners give the shape of the first bounce over each face; its level is the
    // photons' exact face-side mean of the same light (what `face` adds for it).
    let mut gathered: Vec<[f32; 4]> = prepared.buffers.sample_gathered.read_as(ctx)?;
    for (face, (f, fi)) in prepared.arrays.faces.iter().zip(&pass1.indirect).enumerate() {
        let first: [[f32; 4]; 2] = std::array::from_fn(|side| {
            std::array::from_fn(|c| (fi.total[side][c] - fi.beyond_first[side][c]).max(0.0))
        });
        let range = 2 * f.first_sample as usize..2 * (f.first_sample + f.sample_count) as usize;
        pass1::calibrate_sides(&mut gathered[range], &first, &pass1::interpolant_weights(&prepared.arrays, face));
    }
    prepared.buffers.sample_gathered.upload(ctx, bytemuck::cast_slice(&gathered))
}
