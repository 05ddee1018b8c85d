//! One frame: the passes of the method in the order of DESIGN.md §2.

use std::path::PathBuf;

use glam::Vec3;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::features::Features;
use super::scene_arrays::{scene_arrays, SceneArrays};
use super::upload::SceneBuffers;
use super::Renderer;
use crate::bvh;
use crate::error::Result;
use crate::gpu::layout::{GpuBvhNode, GpuFaceIndirect, GpuFrame, GpuPrimitive, GpuSource};
use crate::gpu::Buffer;
use crate::radiosity::energy::EnergyReport;
use crate::radiosity::pass1::{self, Pass1Result};
use crate::radiosity::{cache, IndirectMode, RadiositySettings};
use crate::scene::{Camera, RenderSettings, Scene};

/// Per-pass timing and counts of a frame, for the summary line and the benchmarks.
#[derive(Clone, Debug, Default)]
pub struct RenderStats {
    pub device: String,
    pub primitives: usize,
    pub faces: usize,
    pub sources: usize,
    pub sample_points: usize,
    pub bvh_nodes: usize,
    pub bvh_build_ms: f64,
    /// The traversal that traced the frame (`bvh` or `rayquery`, AccelKind::name).
    pub accel: &'static str,
    /// `rayquery`: wall time of the driver's acceleration-structure build (part of the upload).
    pub accel_build_ms: Option<f64>,
    /// Wall time of the one upload of the scene and BVH.
    pub upload_ms: f64,
    /// GPU time of pass 1's dispatches and of the energy reduction, None without
    /// timestamps or when the cache was used.
    pub pass1_gpu_ms: Option<f64>,
    pub reduce_gpu_ms: Option<f64>,
    pub pass1_wall_ms: f64,
    /// What happened with the pass-1 cache, for the summary.
    pub cache: String,
    /// The pass-1 result's key (what its cache file is keyed by): renders that share it
    /// share pass 1.
    pub pass1_key: u64,
    pub energy: Option<EnergyReport>,
    /// GPU time of pass 2 (sum of its tiles), None without timestamps.
    pub pass2_gpu_ms: Option<f64>,
    pub pass2_wall_ms: f64,
    pub pipeline_ms: f64,
    pub total_ms: f64,
    pub rays: u64,
}

impl RenderStats {
    pub fn mrays_per_second(&self) -> f64 {
        let ms = self.pass2_gpu_ms.unwrap_or(self.pass2_wall_ms);
        if ms > 0.0 {
            self.rays as f64 / (ms * 1e3)
        } else {
            0.0
        }
    }
}

pub struct RenderOutput {
    pub width: u32,
    /// Rows rendered (the image's height, or a band's with `FrameOptions::rows`).
    pub height: u32,
    /// The band's first row in the full image (0 for a full render).
    pub y0: u32,
    /// The full image's height.
    pub full_height: u32,
    /// Linear radiance, row-major from the band's top-left pixel.
    pub pixels: Vec<[f32; 3]>,
    pub stats: RenderStats,
}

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

pub(crate) fn progress_bar(show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template("{prefix} [{bar:40}] {percent:>3}% {elapsed} (eta {eta})") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix("pass 2");
    bar
}

/// Fails before the (possibly long) BVH build if a buffer would exceed the device's
/// maxStorageBufferRange; the error names the buffer and the limit.
fn check_buffer_limits(ctx: &crate::gpu::GpuContext, arrays: &SceneArrays, camera: &Camera) -> Result<()> {
    use std::mem::size_of;
    let n = arrays.primitives.len() as u64;
    let sizes = [
        ("primitives", n * size_of::<GpuPrimitive>() as u64),
        // A node holds both children: at most n − 1 of them over n primitives (one for a lone leaf).
        ("bvh nodes", n.max(1) * size_of::<GpuBvhNode>() as u64),
        ("source surfaces", (arrays.sources.len() * size_of::<GpuSource>()) as u64),
        ("indirect component", (arrays.faces.len() * size_of::<GpuFaceIndirect>()) as u64),
        ("photon bins", crate::gpu::layout::photon::bin_words(arrays.faces.len() as u32) * 4),
        ("pass2 radiance", camera.width as u64 * camera.height as u64 * 16),
        ("texels", arrays.texels.len() as u64 * 4),
    ];
    for (name, size) in sizes {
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

/// A hash of the scene's content (geometry, materials, lights, textures): what a render
/// farm's tiles must share. Debug formatting of f32 is exact, so equal scenes hash alike.
pub fn scene_hash(scene: &Scene) -> u64 {
    let mut h = cache::Fnv1a::default();
    h.write(format!("{:?}|{:?}|{:?}", scene.materials, scene.objects, scene.point_lights).as_bytes());
    for t in &scene.textures {
        h.write(format!("{}|{}x{}", t.name, t.width, t.height).as_bytes());
        h.write(bytemuck::cast_slice(&t.texels));
    }
    h.finish()
}

/// A hash of everything else a frame depends on: the camera, the render settings and the
/// frame options that change pixels (not the cache policy, the progress bar or the rows).
pub fn settings_hash(scene: &Scene, options: &FrameOptions) -> u64 {
    let mut h = cache::Fnv1a::default();
    h.write(format!("{:?}|{:?}|{:?}|{:?}", scene.camera, scene.settings, options.method, options.radiosity).as_bytes());
    h.finish()
}

/// Where pass 1's result is cached.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum CachePolicy {
    /// Always run pass 1.
    #[default]
    Off,
    /// Load from / save to this file (refused if it exists and is not a radioray cache).
    File(PathBuf),
    /// `pass1-KEY.rrcache` in the user's cache folder (`cache::default_path`), keyed by
    /// the scene's content and the pass-1 settings; never beside the scene.
    UserCache,
}

impl CachePolicy {
    /// The file for a result of this key (None: no cache, or no cache folder known).
    pub fn path(&self, key: u64) -> Option<PathBuf> {
        match self {
            CachePolicy::Off => None,
            CachePolicy::File(p) => Some(p.clone()),
            CachePolicy::UserCache => cache::default_path(key),
        }
    }
}

/// Which renderer makes the image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// The RadioRay method: pass 1, the energy reduction, pass 2.
    #[default]
    Radioray,
    /// The reference path tracer (`--spp` paths per pixel).
    Path,
}

#[derive(Clone, Debug, Default)]
pub struct FrameOptions {
    pub method: Method,
    pub progress: bool,
    pub radiosity: RadiositySettings,
    pub cache: CachePolicy,
    /// Render only these rows (a render farm's tile); every pixel has its own seeds, so
    /// they are the same bits as in a full render. None: the whole image.
    pub rows: Option<(u32, u32)>,
}

impl FrameOptions {
    pub(crate) fn rows_of(&self, frame: &GpuFrame) -> std::ops::Range<u32> {
        self.rows.map_or(0..frame.height, |(a, b)| a.min(frame.height)..b.min(frame.height))
    }
}

/// The scene flattened, its BVH built and everything uploaded once.
pub struct PreparedScene {
    pub arrays: SceneArrays,
    pub bvh: bvh::Bvh,
    pub buffers: SceneBuffers,
    pub frame: GpuFrame,
}

/// Flattens the scene, builds the BVH on the CPU and uploads it with the scene buffers.
pub fn prepare(renderer: &Renderer, scene: &Scene, stats: &mut RenderStats) -> Result<PreparedScene> {
    // A scene far from the origin is moved to it, exactly, before anything is flattened.
    let moved = crate::scene::recentre::far_shift(scene).map(|by| crate::scene::recentre::shifted(scene, by));
    let scene = moved.as_ref().unwrap_or(scene);
    let arrays = scene_arrays(scene);
    check_buffer_limits(&renderer.ctx, &arrays, &scene.camera)?;
    let bvh = bvh::build(arrays.primitives.clone());
    stats.primitives = arrays.primitives.len();
    stats.faces = arrays.faces.len();
    stats.sample_points = arrays.samples.len();
    stats.bvh_nodes = bvh.nodes.len();
    stats.bvh_build_ms = bvh.stats.build_seconds * 1e3;

    let upload_started = std::time::Instant::now();
    let frame = frame_constants(&scene.camera, &scene.settings, arrays.sources.len(), arrays.point_lights.len());
    let buffers = SceneBuffers::upload(&renderer.ctx, &bvh, &arrays, &frame)?;
    stats.upload_ms = upload_started.elapsed().as_secs_f64() * 1e3;
    stats.accel = renderer.ctx.accel().name();
    stats.accel_build_ms = buffers.accel.as_ref().map(|a| a.build_ms);
    Ok(PreparedScene { arrays, bvh, buffers, frame })
}

/// Pass 1 and the reduction, or their cached result.
pub(crate) fn radiosity(
    renderer: &mut Renderer,
    prepared: &PreparedScene,
    scene: &Scene,
    options: &FrameOptions,
    specialization: &[(u32, u32)],
    stats: &mut RenderStats,
) -> Result<Pass1Result> {
    let key = cache::cache_key(&prepared.arrays, &scene.settings, &options.radiosity);
    stats.pass1_key = key;
    let cache_path = options.cache.path(key);
    if let Some(path) = &cache_path {
        // A scene, an image or a folder given as --cache is the user's: refuse it before
        // pass 1 runs (the default files live in the cache folder and are ours).
        cache::check_overwritable(path).map_err(crate::Error::Input)?;
        match cache::load(path, key) {
            cache::Loaded::Hit(result)
                if result.indirect.len() == prepared.arrays.faces.len()
                    && result.sample_radiosity.len() == 2 * prepared.arrays.samples.len() =>
            {
                prepared
                    .buffers
                    .faces
                    .upload(&renderer.ctx, bytemuck::cast_slice(&faces_with_shots(prepared, &result)))?;
                stats.cache = format!("loaded {}", path.display());
                return Ok(*result);
            }
            cache::Loaded::Hit(_) => {
                eprintln!("radioray: warning: {}: cache does not fit this scene; recomputing pass 1", path.display())
            }
            cache::Loaded::Stale(why) => eprintln!("radioray: warning: {}: {why}; recomputing pass 1", path.display()),
            cache::Loaded::Missing => {}
        }
    }
    let (result, timing) = pass1::run(renderer, prepared, scene, &options.radiosity, specialization)?;
    stats.pass1_gpu_ms = timing.pass1_gpu_ms;
    stats.reduce_gpu_ms = timing.reduce_gpu_ms;
    stats.pass1_wall_ms = timing.wall_ms;
    if let Some(path) = &cache_path {
        // The cache only saves time: a read-only or full disk costs the next render its
        // pass 1, not this render its image (`prepare`, whose product it is, checks).
        if options.cache == CachePolicy::UserCache {
            if let Some(dir) = path.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
        }
        match cache::save(path, key, &result) {
            Ok(()) => stats.cache = format!("saved {}", path.display()),
            Err(e) => eprintln!(
                "radioray: warning: {}: cannot write the pass-1 cache ({e}); rendering without it",
                path.display()
            ),
        }
    }
    Ok(result)
}

/// The faces as pass 1 left them (what each shot, and from which side), for a result
/// loaded from the cache.
pub(crate) fn faces_with_shots(prepared: &PreparedScene, result: &Pass1Result) -> Vec<crate::gpu::layout::GpuFace> {
    let mut faces = pass1::gpu_faces(&prepared.arrays);
    for (f, shot) in faces.iter_mut().zip(&result.face_shot) {
        f.shot = *shot;
        f.shoot_side = u32::from(shot[3] > 0.5);
    }
    faces
}

/// The indirect component pass 2 reads, per face and side, for the chosen mode.
pub(crate) fn indirect_for(
    mode: IndirectMode,
    pass1: &Pass1Result,
    faces: usize,
    scene: &Scene,
) -> Result<Vec<GpuFaceIndirect>> {
    match mode {
        IndirectMode::None => Ok(vec![GpuFaceIndirect::default(); faces]),
        IndirectMode::Paper => {
            if pass1.report.steps.is_empty() {
                return Ok(vec![GpuFaceIndirect::default(); faces]);
            }
            let Some(paper) = pass1.report.paper else {
                let rho = pass1.report.rho_avg.iter().copied().fold(0.0, f64::max);
                return Err(crate::Error::Input(format!(
                    "{}: the scene reflects all light (area-weighted mean reflectance {rho:.4} ≥ 1 in a channel); \
                     the paper's energy factor 1/(1 − ρ_avg) is undefined: use --indirect face",
                    scene.origin
                )));
            };
            let a = paper.ambient;
            let v = [a[0] as f32, a[1] as f32, a[2] as f32, 0.0];
            Ok(vec![GpuFaceIndirect { total: [v; 2], beyond_first: [v; 2] }; faces])
        }
        IndirectMode::Face | IndirectMode::Vertex | IndirectMode::Gather => {
            let mut out = pass1.indirect.clone();
            out.resize(faces, GpuFaceIndirect::default());
            Ok(out)
        }
    }
}

/// The `vertex` variant's first-bounce gather at every sample point and side, into
/// `sample_gathered` (shaders/vertex_gather.comp).
pub(crate) fn vertex_gather(
    renderer: &mut Renderer,
    prepared: &PreparedScene,
    pass1: &Pass1Result,
    specialization: &[(u32, u32)],
) -> Result<()> {
    let mut bindings: Vec<u32> = super::upload::binding::SCENE.to_vec();
    use super::upload::binding;
    bindings.extend([binding::SAMPLES, binding::SAMPLE_RADIOSITY, binding::FACES, binding::OUTPUT]);
    let ctx = &renderer.ctx;
    let kernel =
        renderer.kernels.get(ctx, "vertex_gather", crate::gpu::shaders::VERTEX_GATHER, &bindings, 0, specialization)?;
    let mut set = prepared.buffers.bindings();
    set.extend(prepared.buffers.pass1_result_bindings().into_iter().filter(|(b, _)| *b != binding::SAMPLE_GATHERED));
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
    for (f, fi) in prepared.arrays.faces.iter().zip(&pass1.indirect) {
        let first: [[f32; 4]; 2] = std::array::from_fn(|side| {
            std::array::from_fn(|c| (fi.total[side][c] - fi.beyond_first[side][c]).max(0.0))
        });
        let range = 2 * f.first_sample as usize..2 * (f.first_sample + f.sample_count) as usize;
        pass1::calibrate_sides(&mut gathered[range], &first);
    }
    prepared.buffers.sample_gathered.upload(ctx, bytemuck::cast_slice(&gathered))
}

/// Everything before pass 2: BVH build and upload, pass 1 and the energy reduction (or
/// the cache), and the pass-2 sources and frame constants uploaded.
pub struct SolvedScene {
    pub prepared: PreparedScene,
    pub pass1: Pass1Result,
    pub frame: GpuFrame,
    pub features: Features,
}

pub fn solve(
    renderer: &mut Renderer,
    scene: &Scene,
    options: &FrameOptions,
    stats: &mut RenderStats,
) -> Result<SolvedScene> {
    let mut prepared = prepare(renderer, scene, stats)?;
    let arrays = &prepared.arrays;
    let mut features = Features {
        area_lights: !arrays.sources.is_empty(),
        point_lights: !arrays.point_lights.is_empty(),
        refraction: arrays.has_refraction(),
        mirrors: arrays.has_mirrors(),
        form_factor: scene.settings.form_factor,
        indirect: 0,
        adaptive_shadow_rays: scene.settings.adaptive_shadow_rays,
        primitive_kinds: arrays.primitive_kinds(),
        textures: arrays.has_textures(),
    };

    // Pass 1 (vertex radiosity) and the energy reduction: the shot sources and I_i.
    let shooters = !arrays.sources.is_empty() || !arrays.point_lights.is_empty();
    let pass1 = if shooters {
        radiosity(renderer, &prepared, scene, options, &features.specialization(), stats)?
    } else {
        Pass1Result::default()
    };
    let indirect = options.radiosity.indirect;
    let face_indirect = indirect_for(indirect, &pass1, prepared.arrays.faces.len(), scene)?;
    prepared.buffers.indirect.upload(&renderer.ctx, bytemuck::cast_slice(&face_indirect))?;
    // The smoother variants read pass 1's unshot radiosity per sample point and side.
    let mut frame = prepared.frame;
    features.indirect = indirect.shader_id();
    frame.gather_rays = options.radiosity.gather_rays;
    if matches!(indirect, IndirectMode::Vertex | IndirectMode::Gather) && !pass1.sample_radiosity.is_empty() {
        let unshot = pass1.sample_unshot(&prepared.arrays);
        prepared.buffers.sample_unshot.upload(&renderer.ctx, bytemuck::cast_slice(&unshot))?;
    }
    // Pass 2 lights the scene from the sources that shot, with the radiosity they shot,
    // and from the emitters that took no step, with their emission.
    frame.source_count = pass1.sources.len() as u32;
    features.area_lights = !pass1.sources.is_empty();
    if !pass1.sources.is_empty() {
        // `--sources auto` may have made more sources than the scene declared.
        prepared.buffers.sources = Buffer::storage_with(&renderer.ctx, "source surfaces", &pass1.sources)?;
    }
    prepared.buffers.frame.upload(&renderer.ctx, bytemuck::bytes_of(&frame))?;
    if indirect == IndirectMode::Vertex && !prepared.arrays.samples.is_empty() {
        vertex_gather(renderer, &prepared, &pass1, &features.specialization())?;
    }
    stats.sources = pass1.sources.len();
    stats.energy = Some(pass1.report.clone());
    Ok(SolvedScene { prepared, pass1, frame, features })
}

/// Renders a validated scene, the passes in order: BVH build and upload, pass 1 and the
/// energy reduction (or the cache), pass 2 (or the path tracer), read back: one frame of a
/// [`Session`](super::session::Session) on this renderer.
pub fn render(renderer: &mut Renderer, scene: &Scene, options: &FrameOptions) -> Result<RenderOutput> {
    let started = std::time::Instant::now();
    let mut session = super::session::Session::new(renderer, scene)?;
    let mut out = session.render(&scene.camera, &scene.settings, options)?;
    out.stats.total_ms = started.elapsed().as_secs_f64() * 1e3;
    Ok(out)
}

/// Reads the rendered rows back (scaled), counts the rays, refuses non-finite pixels.
pub(crate) fn finish(
    renderer: &Renderer,
    output: &Buffer,
    frame: GpuFrame,
    rows: std::ops::Range<u32>,
    scale: f32,
    mut stats: RenderStats,
    started: std::time::Instant,
) -> Result<RenderOutput> {
    let row_bytes = frame.width as u64 * 16;
    let raw: Vec<[f32; 4]> = if rows.is_empty() {
        Vec::new()
    } else {
        bytemuck::pod_collect_to_vec(&output.read_range(
            &renderer.ctx,
            rows.start as u64 * row_bytes,
            rows.len() as u64 * row_bytes,
        )?)
    };
    stats.rays = raw.iter().map(|p| p[3].to_bits() as u64).sum();
    let pixels: Vec<[f32; 3]> = raw.iter().map(|p| [p[0] * scale, p[1] * scale, p[2] * scale]).collect();
    let bad = pixels.iter().filter(|p| p.iter().any(|c| !c.is_finite())).count();
    if bad > 0 {
        // Never write NaN or infinite pixels: this is a bug in radioray, not in the scene.
        return Err(crate::Error::Gpu(format!(
            "{bad} pixels came out NaN or infinite; this is a radioray bug, please report it with the scene"
        )));
    }
    stats.total_ms = started.elapsed().as_secs_f64() * 1e3;
    Ok(RenderOutput {
        width: frame.width,
        height: rows.len() as u32,
        y0: rows.start,
        full_height: frame.height,
        pixels,
        stats,
    })
}
