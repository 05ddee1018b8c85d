//! The scene made GPU-resident: flattened into arrays, its BVH built on the CPU, the frame
//! constants computed, and everything uploaded once, with the device limits checked first.

use glam::Vec3;

use super::arrays::{scene_arrays, SceneArrays};
use super::buffers::SceneBuffers;
use super::Renderer;
use crate::bvh;
use crate::error::Result;
use crate::gpu::layout::{GpuBvhNode, GpuFaceIndirect, GpuFrame, GpuPrimitive, GpuSource};
use crate::gpu::Buffer;
use crate::scene::{Camera, RenderSettings, Scene};

/// The largest m ≤ √n dividing n: an m × (n / m) stratification grid for n samples.
pub fn stratification_grid(n: u32) -> (u32, u32) {
    let mut m = (n as f64).sqrt() as u32;
    while m > 1 && !n.is_multiple_of(m) {
        m -= 1;
    }
    let m = m.max(1);
    (m, n / m)
}

/// The frame constants: camera basis and the sample counts.
pub fn frame_constants(camera: &Camera, settings: &RenderSettings, sources: usize, point_lights: usize) -> GpuFrame {
    let forward = (camera.target - camera.eye).normalize();
    let right = forward.cross(camera.up).normalize();
    let up = right.cross(forward);
    let tan_half = (camera.fov_y_deg.to_radians() * 0.5).tan();
    let aspect = camera.width as f32 / camera.height as f32;
    let v4 = |v: Vec3| [v.x, v.y, v.z, 0.0];
    let (shadow_m, shadow_n) = stratification_grid(settings.shadow_rays);
    let (pixel_m, pixel_n) = stratification_grid(settings.spp);
    GpuFrame {
        eye: v4(camera.eye),
        forward: v4(forward),
        right: v4(right * tan_half * aspect),
        up: v4(up * tan_half),
        width: camera.width,
        height: camera.height,
        spp: settings.spp,
        max_depth: settings.max_depth,
        seed: settings.seed,
        shadow_rays: settings.shadow_rays,
        shadow_grid_m: shadow_m,
        shadow_grid_n: shadow_n,
        pixel_grid_m: pixel_m,
        pixel_grid_n: pixel_n,
        source_count: sources as u32,
        point_light_count: point_lights as u32,
        gather_rays: 0,
        _pad: [0; 3],
    }
}

/// Fails before the (possibly long) BVH build if a buffer would exceed what the device
/// allows: maxStorageBufferRange for a bound buffer, maxBufferSize and device memory for the
/// arrays that grow with the scene where the kernels read them through device addresses.
/// The error names the buffer and the limit.
fn check_buffer_limits(ctx: &crate::gpu::GpuContext, arrays: &SceneArrays, camera: &Camera) -> Result<()> {
    use std::mem::size_of;
    let n = arrays.primitives.len() as u64;
    let scene_arrays = [
        ("primitives", n * size_of::<GpuPrimitive>() as u64),
        // A node holds both children: at most n − 1 of them over n primitives (one for a lone leaf).
        ("bvh nodes", n.max(1) * size_of::<GpuBvhNode>() as u64),
        ("texels", arrays.texels.len() as u64 * 4),
        ("triangle texture coordinates", arrays.uvs.len() as u64 * 32),
        ("triangle nodes", arrays.triangle_nodes.len() as u64 * 16),
        ("node indirect", 2 * arrays.node_count as u64 * 16),
    ];
    ctx.choose_scene_addresses(scene_arrays.iter().map(|&(_, size)| size).max().unwrap_or(0))?;
    for (name, size) in scene_arrays {
        Buffer::check_scene_array_size(ctx, name, size)?;
    }
    let bound = [
        ("source surfaces", (arrays.sources.len() * size_of::<GpuSource>()) as u64),
        ("indirect component", (arrays.faces.len() * size_of::<GpuFaceIndirect>()) as u64),
        ("photon bins", crate::gpu::layout::photon::bin_words(arrays.faces.len() as u32) * 4),
        ("pass2 radiance", camera.width as u64 * camera.height as u64 * 16),
        ("sample points", (arrays.samples.len() * size_of::<crate::gpu::layout::GpuSamplePoint>()) as u64),
    ];
    for (name, size) in bound {
        Buffer::check_storage_size(ctx, name, size)?;
    }
    // One-dimensional dispatches over sample points (pass 1's vertex steps, 64 a group) and
    // faces (the reduction, reduce_mode::WORKGROUP a group) must fit the device's
    // maxComputeWorkGroupCount[0] (65535 on many devices: 4.19 M sample points).
    let max_groups = ctx.info.max_compute_work_group_count[0] as u64;
    let dispatches = [
        ("sample points", arrays.samples.len() as u64, 64u64),
        ("faces", arrays.faces.len() as u64, crate::gpu::layout::reduce_mode::WORKGROUP as u64),
    ];
    for (what, count, per_group) in dispatches {
        if count.div_ceil(per_group) > max_groups {
            return Err(crate::Error::Input(format!(
                "the scene is too large for this device: {count} {what} need {} workgroups of {per_group} in one \
                 dispatch, above maxComputeWorkGroupCount[0] = {max_groups} of {} (at most {} {what}); use a smaller scene",
                count.div_ceil(per_group),
                ctx.info.name,
                max_groups * per_group
            )));
        }
    }
    Ok(())
}

/// The scene flattened, its BVH built and everything uploaded once.
pub struct PreparedScene {
    pub arrays: SceneArrays,
    pub bvh: bvh::Bvh,
    pub buffers: SceneBuffers,
    pub frame: GpuFrame,
    /// Wall time of the upload (ms).
    pub upload_ms: f64,
}

/// Flattens the scene, builds the BVH on the CPU and uploads it with the scene buffers.
pub fn prepare(renderer: &Renderer, scene: &Scene) -> Result<PreparedScene> {
    // A scene far from the origin is moved to it, exactly, before anything is flattened.
    let moved = crate::scene::recentre::far_shift(scene).map(|by| crate::scene::recentre::shifted(scene, by));
    let scene = moved.as_ref().unwrap_or(scene);
    let arrays = scene_arrays(scene);
    check_buffer_limits(&renderer.ctx, &arrays, &scene.camera)?;
    let bvh = bvh::build_from(&arrays.primitives);

    let upload_started = std::time::Instant::now();
    let frame = frame_constants(&scene.camera, &scene.settings, arrays.sources.len(), arrays.point_lights.len());
    let buffers = SceneBuffers::upload(&renderer.ctx, &bvh, &arrays, &frame)?;
    let upload_ms = upload_started.elapsed().as_secs_f64() * 1e3;
    Ok(PreparedScene { arrays, bvh, buffers, frame, upload_ms })
}
