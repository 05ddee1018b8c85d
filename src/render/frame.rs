//! One frame: the passes of the method in the order of DESIGN.md §2.

use std::path::PathBuf;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::error::Result;
use crate::gpu::layout::{GpuFaceIndirect, GpuFrame};
use crate::gpu::Buffer;
use crate::radiosity::energy::EnergyReport;
use crate::radiosity::pass1::{self, Pass1Result};
use crate::radiosity::{cache, IndirectMode, RadiositySettings};
use crate::resident::prepared::PreparedScene;
use crate::resident::Renderer;
use crate::scene::Scene;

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
    /// `rayquery`: bytes of the acceleration structures, BLASes compacted, and before.
    pub accel_bytes: Option<(u64, u64)>,
    /// The kernels read the scene's growing arrays through device addresses (a scene past
    /// maxStorageBufferRange, or `--accel rayquery`), not bound.
    pub scene_addresses: bool,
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
    /// Pass 2's max_depth: the camera paths' weight it left untraced at mirrors and glass,
    /// mean over the pixels (0.01: 1 % of the image's paths end there unlit), and the
    /// pixels that lost any.
    pub depth_cut: f64,
    pub depth_cut_pixels: u64,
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

/// The scene made resident (resident::prepared), its counts and times recorded.
pub fn prepare(renderer: &Renderer, scene: &Scene, stats: &mut RenderStats) -> Result<PreparedScene> {
    let prepared = crate::resident::prepared::prepare(renderer, scene)?;
    stats.primitives = prepared.arrays.primitives.len();
    stats.faces = prepared.arrays.faces.len();
    stats.sample_points = prepared.arrays.samples.len();
    stats.bvh_nodes = prepared.bvh.nodes.len();
    stats.bvh_build_ms = prepared.bvh.stats.build_seconds * 1e3;
    stats.upload_ms = prepared.upload_ms;
    stats.accel = renderer.ctx.accel().name();
    stats.scene_addresses = renderer.ctx.scene_addresses();
    stats.accel_build_ms = prepared.buffers.accel.as_ref().map(|a| a.build_ms);
    stats.accel_bytes = prepared.buffers.accel.as_ref().map(|a| (a.bytes, a.uncompacted_bytes));
    Ok(prepared)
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
    let key = cache::cache_key(&prepared.arrays, &scene.settings, &options.radiosity, renderer.ctx.accel());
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
    let mut faces = crate::resident::arrays::gpu_faces(&prepared.arrays);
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
        IndirectMode::Face
        | IndirectMode::Vertex
        | IndirectMode::Gather
        | IndirectMode::Patch
        | IndirectMode::Adaptive => {
            let mut out = pass1.indirect.clone();
            out.resize(faces, GpuFaceIndirect::default());
            Ok(out)
        }
    }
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

/// The weight pass 2 cut at max_depth over rows `rows` (mean per pixel, summed in pixel
/// order so the figure repeats bit for bit) and the pixels that lost any.
pub(crate) fn depth_cut(
    renderer: &Renderer,
    cut: &Buffer,
    frame: &GpuFrame,
    rows: std::ops::Range<u32>,
) -> Result<(f64, u64)> {
    if rows.is_empty() {
        return Ok((0.0, 0));
    }
    let row_bytes = frame.width as u64 * 4;
    let values: Vec<f32> = bytemuck::pod_collect_to_vec(&cut.read_range(
        &renderer.ctx,
        rows.start as u64 * row_bytes,
        rows.len() as u64 * row_bytes,
    )?);
    let sum: f64 = values.iter().map(|&v| v as f64).sum();
    Ok((sum / values.len() as f64, values.iter().filter(|&&v| v > 0.0).count() as u64))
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
