//! Runs the probe kernel (shaders/probe.comp): the shaders' own traversal, form-factor,
//! point-light and Fresnel functions evaluated at host-chosen queries, for tests.

use crate::bvh;
use crate::error::Result;
use crate::gpu::layout::{GpuProbeParams, GpuProbeQuery};
use crate::gpu::{shaders, Buffer};
use crate::resident::arrays::SceneArrays;
use crate::resident::buffers::{binding, SceneBuffers};
use crate::resident::features::Features;
use crate::resident::prepared::frame_constants;
use crate::resident::Renderer;
use crate::scene::{Camera, FormFactorEstimator, RenderSettings};

pub struct ProbeRequest<'a> {
    pub mode: u32,
    /// Source index for the form-factor mode.
    pub source: u32,
    pub seed: u32,
    pub shadow_rays: u32,
    pub form_factor: FormFactorEstimator,
    /// `--shadow-rays auto` in the form-factor mode.
    pub adaptive_shadow_rays: bool,
    pub queries: &'a [GpuProbeQuery],
}

/// The kernel's bindings: the scene's, the queries and the results.
pub fn bindings() -> Vec<u32> {
    let mut b = binding::SCENE.to_vec();
    b.extend([binding::OUTPUT, binding::PROBE]);
    b
}

/// Uploads `arrays` (BVH built here) and evaluates every query; one vec4 per query.
/// The kernel is specialized to the arrays' primitive kinds, as a render's kernels are.
pub fn run_probe(renderer: &mut Renderer, arrays: &SceneArrays, request: &ProbeRequest) -> Result<Vec<[f32; 4]>> {
    let buffers = upload_arrays(renderer, arrays, request)?;
    probe(renderer, &buffers, request, arrays.primitive_kinds(), 0)
}

fn upload_arrays(renderer: &Renderer, arrays: &SceneArrays, request: &ProbeRequest) -> Result<SceneBuffers> {
    let bvh = bvh::build_from(&arrays.primitives);
    let camera = Camera {
        eye: glam::Vec3::ZERO,
        target: glam::Vec3::Z,
        up: glam::Vec3::Y,
        fov_y_deg: 60.0,
        width: 1,
        height: 1,
    };
    let settings =
        RenderSettings { shadow_rays: request.shadow_rays, form_factor: request.form_factor, ..Default::default() };
    let frame = frame_constants(&camera, &settings, arrays.sources.len(), arrays.point_lights.len());
    let ctx = &renderer.ctx;
    let buffers = SceneBuffers::upload(ctx, &bvh, arrays, &frame)?;
    Ok(buffers)
}

/// Evaluates the queries on scene buffers already uploaded (a solved scene's, say), with
/// the leaf test of every primitive kind.
pub fn run_probe_on(renderer: &mut Renderer, buffers: &SceneBuffers, request: &ProbeRequest) -> Result<Vec<[f32; 4]>> {
    probe(renderer, buffers, request, crate::resident::features::ALL_PRIMITIVE_KINDS, 0)
}

/// A deliberate defect for the GPU-assisted validation canary (tests/validation_guard.rs)
/// and nothing else: the probe told of `past_the_end` queries more than its buffers hold,
/// so its shader reads and writes past their ends. GPU-assisted validation must report it;
/// without that layer feature the layers see nothing wrong.
#[doc(hidden)]
pub fn run_probe_past_the_end(
    renderer: &mut Renderer,
    arrays: &SceneArrays,
    request: &ProbeRequest,
    past_the_end: u32,
) -> Result<Vec<[f32; 4]>> {
    let buffers = upload_arrays(renderer, arrays, request)?;
    probe(renderer, &buffers, request, arrays.primitive_kinds(), past_the_end)
}

fn probe(
    renderer: &mut Renderer,
    buffers: &SceneBuffers,
    request: &ProbeRequest,
    primitive_kinds: u32,
    past_the_end: u32,
) -> Result<Vec<[f32; 4]>> {
    let ctx = &renderer.ctx;
    let queries = Buffer::storage_with(ctx, "probe queries", request.queries)?;
    let results = Buffer::storage(ctx, "probe results", request.queries.len() as u64 * 16)?;

    let features = Features {
        adaptive_shadow_rays: request.adaptive_shadow_rays,
        primitive_kinds,
        ..Features::all(request.form_factor)
    };
    let spec = features.specialization();
    let push_size = std::mem::size_of::<GpuProbeParams>() as u32;
    let kernel = renderer.kernels.get(ctx, "probe", shaders::PROBE, &bindings(), push_size, &spec)?;
    let mut set = buffers.bindings();
    set.extend([(binding::OUTPUT, &results), (binding::PROBE, &queries)]);
    kernel.bind(ctx, &set)?;
    let params = GpuProbeParams {
        mode: request.mode,
        count: request.queries.len() as u32 + past_the_end,
        source: request.source,
        seed: request.seed,
    };
    // Chunks keep each submission short even for 10^5 queries with many shadow rays.
    let groups = params.count.div_ceil(64).max(1);
    ctx.submit("probe", |device, cmd| {
        kernel.record_dispatch(device, cmd, [groups, 1, 1], bytemuck::bytes_of(&params));
        crate::gpu::pipeline::record_compute_barrier(device, cmd);
    })?;
    let mut out: Vec<[f32; 4]> = results.read_as(ctx)?;
    out.truncate(request.queries.len());
    Ok(out)
}
