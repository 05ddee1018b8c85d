//! The persistent renderer: a scene prepared once on a device (flattened, its BVH built,
//! everything uploaded), pass 1 and the energy reduction run once per pass-1 setting (or
//! loaded from the cache), then any number of frames, each with its own camera and
//! pass-2 settings. `radioray render` is one frame of a session; `radioray view` renders
//! many, and moving its camera never reruns pass 1 (DESIGN.md §2: pass 1 does not depend
//! on the viewpoint).
//!
//! What a frame needs on the device, and when it is redone:
//! - the pass-1 result (sources shot, indirect per face, sample radiosity): when its key
//!   (`cache::cache_key`: the estimator, shadow rays, seed, the source and photon settings)
//!   changes;
//! - the indirect component pass 2 reads (mode, the `vertex` gather): when the pass-1
//!   result, the indirect mode or the gather rays change;
//! - the lights of pass 2 (the sources that shot, or the path tracer's emitters): when the
//!   method changes;
//! - the frame constants (camera, spp, depth): every frame, one small upload.

use std::borrow::BorrowMut;

use glam::Vec3;
use indicatif::ProgressBar;

use super::frame::{self, FrameOptions, Method, RenderOutput, RenderStats};
use super::tiles::PassTiming;
use super::{pass2_whitted, path_reference};
use crate::error::Result;
use crate::gpu::layout::GpuFrame;
use crate::gpu::Buffer;
use crate::radiosity::pass1::Pass1Result;
use crate::radiosity::{cache, IndirectMode};
use crate::resident::features::Features;
use crate::resident::prepared::PreparedScene;
use crate::resident::Renderer;
use crate::scene::{Camera, RenderSettings, Scene};

/// Earlier pass-1 results kept (one per estimator, say) beside the current one.
const MAX_EARLIER: usize = 4;

/// Pass 1's result with what it cost, kept for every later frame.
struct Solved {
    key: u64,
    result: Pass1Result,
    /// The pass-1 fields of the stats (times, cache), copied into every frame's stats.
    stats: RenderStats,
}

/// What the pass-2 buffers (sources, indirect, sample unshot and gathered) hold now.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Bound {
    /// As uploaded: the scene's own sources, nothing indirect.
    Scene,
    /// The RadioRay method's: the pass-1 result `key`, read in this indirect mode.
    Radioray { key: u64, indirect: IndirectMode, gather_rays: u32, indirect_scale: u32 },
    /// The path tracer's: the emitters as its lights.
    PathLights,
}

/// A frame traced into a caller's buffer (see [`Session::trace`]).
pub struct Traced {
    pub timing: PassTiming,
    /// What the buffer's rgb is multiplied by to give radiance: 1 for RadioRay (each pixel
    /// holds its mean), 1 / spp for the path tracer (each pixel holds its sum).
    pub scale: f32,
    /// The frame constants it was traced with.
    pub frame: GpuFrame,
}

/// A device, its pipelines and one scene resident on it. `R` is the renderer, owned
/// (`Session<Renderer>`, the viewer) or borrowed (`Session<&mut Renderer>`, one CLI render
/// on a renderer that outlives it).
pub struct Session<R: BorrowMut<Renderer> = Renderer> {
    renderer: R,
    /// The scene as given (not moved to the origin).
    scene: Scene,
    /// How far the scene was moved to the origin (recentre.rs); cameras move with it.
    shift: Option<Vec3>,
    prepared: PreparedScene,
    /// Device, counts, BVH and upload times: the part of every frame's stats that the
    /// preparation measured once.
    base: RenderStats,
    solved: Option<Solved>,
    /// Earlier pass-1 results (another estimator, say): switching back to one puts it on the
    /// device again, as a cache hit does, instead of running pass 1.
    earlier: Vec<Solved>,
    bound: Bound,
    /// The frame constants in `prepared.buffers.frame` now.
    frame_on_device: GpuFrame,
    /// The output of [`Session::render`], kept while the image size stays.
    output: Option<Buffer>,
    /// Pass 2's weight cut at max_depth per pixel of the last RadioRay frame (sized as
    /// its camera's image).
    depth_cut: Option<Buffer>,
    pass1_runs: u32,
}

impl<R: BorrowMut<Renderer>> Session<R> {
    /// Flattens the scene, builds its BVH and uploads everything once. Pass 1 runs on the
    /// first RadioRay frame (or [`Session::solve`]).
    pub fn new(mut renderer: R, scene: &Scene) -> Result<Session<R>> {
        let r = renderer.borrow_mut();
        let mut base = RenderStats { device: r.ctx.info.name.clone(), ..Default::default() };
        let prepared = frame::prepare(r, scene, &mut base)?;
        let shift = crate::scene::recentre::far_shift(scene);
        Ok(Session {
            renderer,
            scene: scene.clone(),
            shift,
            frame_on_device: prepared.frame,
            prepared,
            base,
            solved: None,
            earlier: Vec::new(),
            bound: Bound::Scene,
            output: None,
            depth_cut: None,
            pass1_runs: 0,
        })
    }

    pub fn renderer(&self) -> &Renderer {
        self.renderer.borrow()
    }

    pub fn renderer_mut(&mut self) -> &mut Renderer {
        self.renderer.borrow_mut()
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// How many times pass 1 ran on the device (a result loaded from the cache is not a run).
    pub fn pass1_runs(&self) -> u32 {
        self.pass1_runs
    }

    /// The scene as flattened onto the device (faces, sample points, sources).
    pub fn arrays(&self) -> &crate::resident::arrays::SceneArrays {
        &self.prepared.arrays
    }

    /// The current pass-1 result, once a RadioRay frame or [`Session::solve`] made it.
    pub fn pass1(&self) -> Option<&Pass1Result> {
        self.solved.as_ref().map(|s| &s.result)
    }

    /// The stats of the preparation and of the current pass 1 (times, cache, energy).
    pub fn stats(&self) -> RenderStats {
        let mut stats = self.base.clone();
        if let Some(s) = &self.solved {
            copy_pass1_stats(&mut stats, &s.stats, &s.result);
        }
        stats
    }

    /// The camera as the device sees it: moved with the scene to the origin.
    fn device_camera(&self, camera: &Camera) -> Camera {
        let mut c = camera.clone();
        if let Some(by) = self.shift {
            c.eye -= by;
            c.target -= by;
        }
        c
    }

    /// The features (specialization constants) of the scene for these settings, with
    /// `area_lights` as the lights in the sources buffer and `indirect` the mode's id.
    fn features(&self, settings: &RenderSettings, area_lights: bool, indirect: u32) -> Features {
        let arrays = &self.prepared.arrays;
        Features {
            area_lights,
            point_lights: !arrays.point_lights.is_empty(),
            refraction: arrays.has_refraction(),
            mirrors: arrays.has_mirrors(),
            form_factor: settings.form_factor,
            indirect,
            adaptive_shadow_rays: settings.adaptive_shadow_rays,
            primitive_kinds: arrays.primitive_kinds(),
            textures: arrays.has_textures(),
        }
    }

    /// The frame constants of `camera` and `settings`, as `frame::prepare` computes them.
    fn frame_constants(&self, camera: &Camera, settings: &RenderSettings) -> GpuFrame {
        let arrays = &self.prepared.arrays;
        crate::resident::prepared::frame_constants(
            &self.device_camera(camera),
            settings,
            arrays.sources.len(),
            arrays.point_lights.len(),
        )
    }

    fn upload_frame(&mut self, frame: GpuFrame) -> Result<()> {
        if bytemuck::bytes_of(&frame) != bytemuck::bytes_of(&self.frame_on_device) {
            let r: &Renderer = self.renderer.borrow();
            self.prepared.buffers.frame.upload(&r.ctx, bytemuck::bytes_of(&frame))?;
            self.frame_on_device = frame;
        }
        Ok(())
    }

    /// Pass 1 and the energy reduction for these settings (or their cache), unless the
    /// current result already has their key.
    pub fn solve(&mut self, camera: &Camera, settings: &RenderSettings, options: &FrameOptions) -> Result<()> {
        let key = cache::cache_key(&self.prepared.arrays, settings, &options.radiosity, self.renderer().ctx.accel());
        if self.solved.as_ref().is_some_and(|s| s.key == key) {
            return Ok(());
        }
        if let Some(i) = self.earlier.iter().position(|s| s.key == key) {
            let solved = self.earlier.remove(i);
            let faces = frame::faces_with_shots(&self.prepared, &solved.result);
            let r: &Renderer = self.renderer.borrow();
            self.prepared.buffers.faces.upload(&r.ctx, bytemuck::cast_slice(&faces))?;
            self.earlier.extend(self.solved.replace(solved));
            self.bound = Bound::Scene;
            return Ok(());
        }
        let arrays = &self.prepared.arrays;
        let shooters = !arrays.sources.is_empty() || !arrays.point_lights.is_empty();
        // Pass 1 reads the frame constants of the scene's own sources (as after prepare).
        self.upload_frame(self.frame_constants(camera, settings))?;
        let features = self.features(settings, !self.prepared.arrays.sources.is_empty(), 0);
        let mut stats = RenderStats::default();
        let result = if shooters {
            let saved = std::mem::replace(&mut self.scene.settings, settings.clone());
            let r: &mut Renderer = self.renderer.borrow_mut();
            let solved =
                frame::radiosity(r, &self.prepared, &self.scene, options, &features.specialization(), &mut stats);
            self.scene.settings = saved;
            let result = solved?;
            if stats.cache.starts_with("loaded") {
                // The cache put the faces back as pass 1 left them; nothing ran.
            } else {
                self.pass1_runs += 1;
            }
            result
        } else {
            Pass1Result::default()
        };
        // The reduction wrote the indirect buffer: what pass 2 reads must be bound again.
        self.bound = Bound::Scene;
        self.earlier.extend(self.solved.replace(Solved { key, result, stats }));
        if self.earlier.len() > MAX_EARLIER {
            // The oldest goes: a result holds a few arrays per face and sample point.
            self.earlier.remove(0);
        }
        Ok(())
    }

    /// Binds what RadioRay's pass 2 reads for this indirect mode: the indirect component,
    /// the unshot radiosity at the sample points, the `vertex` gather, the shot sources.
    fn bind_radioray(&mut self, camera: &Camera, settings: &RenderSettings, options: &FrameOptions) -> Result<()> {
        let solved = self.solved.as_ref().expect("solve before bind_radioray");
        let indirect = options.radiosity.indirect;
        let scale = options.radiosity.inject_indirect_scale;
        let want = Bound::Radioray {
            key: solved.key,
            indirect,
            gather_rays: options.radiosity.gather_rays,
            indirect_scale: scale.to_bits(),
        };
        if self.bound == want {
            return Ok(());
        }
        let arrays = &self.prepared.arrays;
        let specular = arrays.has_mirrors() || arrays.has_refraction();
        if indirect == IndirectMode::Adaptive
            && !options.radiosity.caustic_map
            && specular
            && !arrays.point_lights.is_empty()
        {
            return Err(crate::Error::Input(format!(
                "{}: --indirect adaptive reads the point lights' light through mirrors and glass from the caustic map \
                 (no path finds a point light): drop --no-caustic-map",
                self.scene.origin
            )));
        }
        let faces = self.prepared.arrays.faces.len();
        let pass1 = &solved.result;
        let mut face_indirect = frame::indirect_for(indirect, pass1, faces, &self.scene)?;
        if scale != 1.0 {
            for f in &mut face_indirect {
                f.total.iter_mut().chain(&mut f.beyond_first).flatten().for_each(|c| *c *= scale);
            }
        }
        let r: &mut Renderer = self.renderer.borrow_mut();
        let ctx = &r.ctx;
        let buffers = &mut self.prepared.buffers;
        buffers.indirect.upload(ctx, bytemuck::cast_slice(&face_indirect))?;
        if matches!(indirect, IndirectMode::Vertex | IndirectMode::Gather) && !pass1.sample_radiosity.is_empty() {
            let mut unshot = pass1.sample_unshot(&self.prepared.arrays);
            if scale != 1.0 {
                unshot.iter_mut().for_each(|v| v[..3].iter_mut().for_each(|c| *c *= scale));
            }
            buffers.sample_unshot.upload(ctx, bytemuck::cast_slice(&unshot))?;
        }
        let patched = matches!(indirect, IndirectMode::Patch | IndirectMode::Adaptive);
        if patched && !pass1.patches.grids.is_empty() {
            let mut values = pass1.patch_indirect.clone();
            values.iter_mut().for_each(|v| v.power_area[..3].iter_mut().for_each(|c| *c *= scale));
            buffers.face_patches = Buffer::storage_with(ctx, "face patches", &pass1.patches.grids)?;
            buffers.patch_indirect = Buffer::storage_with(ctx, "patch indirect", &values)?;
            if indirect == IndirectMode::Adaptive {
                // The injected scale is a wrong model here: the estimate must not follow it.
                let mut model = pass1.patch_model.clone();
                model.iter_mut().for_each(|m| m.irradiance[..3].iter_mut().for_each(|c| *c *= scale));
                buffers.patch_model = Buffer::storage_with(ctx, "patch model", &model)?;
            }
            if self.prepared.arrays.node_count > 0 {
                let nodes = crate::radiosity::nodes::node_irradiance(&self.prepared.arrays, &pass1.patches, &values);
                buffers.set_node_indirect(ctx, &nodes)?;
            }
            let mut caustics = pass1.caustics.clone();
            caustics.photons.iter_mut().for_each(|p| p.power_normal[..3].iter_mut().for_each(|c| *c *= scale));
            buffers.caustic_cells = Buffer::storage_with(ctx, "caustic cells", &caustics.cell_bytes())?;
            buffers.caustic_photons = Buffer::storage_with(ctx, "caustic photons", &caustics.photon_records())?;
        }
        // Pass 2 lights the scene from the sources that shot, with the radiosity they
        // shot, and from the emitters that took no step, with their emission.
        // (With none shot, pass 2 reads no source: the buffer may hold anything.)
        if !pass1.sources.is_empty() {
            buffers.sources = Buffer::storage_with(ctx, "source surfaces", &pass1.sources)?;
        }
        self.bound = want;
        if indirect == IndirectMode::Vertex && !self.prepared.arrays.samples.is_empty() {
            // The gather reads the frame constants of pass 2 at the scene's seed.
            self.upload_frame(self.radioray_frame(camera, settings, options))?;
            let features = self.radioray_features(settings, options);
            let solved = self.solved.as_ref().expect("solved");
            let r: &mut Renderer = self.renderer.borrow_mut();
            crate::radiosity::vertex_gather::vertex_gather(
                r,
                &self.prepared,
                &solved.result,
                &features.specialization(),
            )?;
        }
        Ok(())
    }

    /// The probe kernel on the scene as pass 2 sees it for these settings: pass 1 solved,
    /// its indirect term, sources and frame constants bound (tests evaluate pass 2's own
    /// radiosity at chosen points through it).
    pub fn probe(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        options: &FrameOptions,
        request: &super::probe::ProbeRequest,
    ) -> Result<Vec<[f32; 4]>> {
        self.solve(camera, settings, options)?;
        self.bind_radioray(camera, settings, options)?;
        self.upload_frame(self.radioray_frame(camera, settings, options))?;
        let r: &mut Renderer = self.renderer.borrow_mut();
        super::probe::run_probe_on(r, &self.prepared.buffers, request)
    }

    fn radioray_frame(&self, camera: &Camera, settings: &RenderSettings, options: &FrameOptions) -> GpuFrame {
        let mut frame = self.frame_constants(camera, settings);
        frame.gather_rays = options.radiosity.gather_rays;
        frame.source_count = self.solved.as_ref().map_or(0, |s| s.result.sources.len()) as u32;
        frame
    }

    fn radioray_features(&self, settings: &RenderSettings, options: &FrameOptions) -> Features {
        let shot = self.solved.as_ref().is_some_and(|s| !s.result.sources.is_empty());
        self.features(settings, shot, options.radiosity.indirect.shader_id())
    }

    /// The path tracer's lights: the emitters of the scene.
    fn path_lights(&self) -> Vec<crate::gpu::layout::GpuSource> {
        self.prepared.arrays.sources.iter().filter(|s| s.radiosity[..3].iter().any(|&b| b > 0.0)).copied().collect()
    }

    fn bind_path(&mut self) -> Result<()> {
        if self.bound == Bound::PathLights {
            return Ok(());
        }
        let lights = self.path_lights();
        if !lights.is_empty() {
            let r: &Renderer = self.renderer.borrow();
            self.prepared.buffers.sources = Buffer::storage_with(&r.ctx, "path lights", &lights)?;
        }
        self.bound = Bound::PathLights;
        Ok(())
    }

    /// Traces frame `pass` of a progressive series into `output` (one vec4 per pixel of
    /// `camera`, rows `options.rows`): RadioRay's pass 2 (pass 1 first if its settings
    /// changed), or the path tracer's samples `pass · spp ..  (pass + 1) · spp`. Pass 0 is
    /// the frame `radioray render` makes; later passes draw new random numbers (pass 2's
    /// seed, the path tracer's sample indices) and never touch pass 1.
    pub fn trace(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        options: &FrameOptions,
        pass: u32,
        output: &Buffer,
        progress: &ProgressBar,
    ) -> Result<Traced> {
        match options.method {
            Method::Radioray => {
                self.solve(camera, settings, options)?;
                self.bind_radioray(camera, settings, options)?;
                let mut frame = self.radioray_frame(camera, settings, options);
                frame.seed = progressive_seed(settings.seed, pass);
                self.upload_frame(frame)?;
                let features = self.radioray_features(settings, options);
                let rows = options.rows_of(&frame);
                let r: &mut Renderer = self.renderer.borrow_mut();
                let bytes = (camera.width as u64 * camera.height as u64 * 4).max(16);
                let depth_cut = match self.depth_cut.take() {
                    Some(b) if b.size == bytes => b,
                    _ => Buffer::storage(&r.ctx, "pass2 depth cut", bytes)?,
                };
                let depth_cut = self.depth_cut.insert(depth_cut);
                let timing = pass2_whitted::run(
                    r,
                    &self.prepared.buffers,
                    output,
                    depth_cut,
                    &frame,
                    rows,
                    &features.specialization(),
                    progress,
                )?;
                Ok(Traced { timing, scale: 1.0, frame })
            }
            Method::Path => {
                self.bind_path()?;
                let lights = self.path_lights().len();
                let mut frame = self.frame_constants(camera, settings);
                frame.source_count = lights as u32;
                self.upload_frame(frame)?;
                let features = self.features(settings, lights > 0, 0);
                let rows = options.rows_of(&frame);
                let r: &mut Renderer = self.renderer.borrow_mut();
                // The path tracer adds its samples to what the buffer holds.
                let raw = output.raw;
                r.ctx.submit("clear path accumulation", |device, cmd| unsafe {
                    device.cmd_fill_buffer(cmd, raw, 0, ash::vk::WHOLE_SIZE, 0);
                })?;
                let first = pass.saturating_mul(frame.spp);
                let samples = first..first.saturating_add(frame.spp);
                let timing = path_reference::run(
                    r,
                    &self.prepared.buffers,
                    output,
                    &frame,
                    rows,
                    samples,
                    &features.specialization(),
                    progress,
                )?;
                Ok(Traced { timing, scale: 1.0 / frame.spp as f32, frame })
            }
        }
    }

    /// One frame read back: what `radioray render` writes for this camera and settings.
    pub fn render(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        options: &FrameOptions,
    ) -> Result<RenderOutput> {
        let started = std::time::Instant::now();
        let bytes = camera.width as u64 * camera.height as u64 * 16;
        let output = match self.output.take() {
            Some(b) if b.size == bytes.max(16) => b,
            _ => {
                let r: &Renderer = self.renderer.borrow();
                let name = if options.method == Method::Path { "path accumulation" } else { "pass2 radiance" };
                Buffer::storage(&r.ctx, name, bytes)?
            }
        };
        let progress = frame::progress_bar(options.progress);
        if options.method == Method::Path {
            progress.set_prefix("path");
        }
        let traced = self.trace(camera, settings, options, 0, &output, &progress);
        progress.finish_and_clear();
        let traced = match traced {
            Ok(t) => t,
            Err(e) => {
                self.output = Some(output);
                return Err(e);
            }
        };
        let mut stats = self.base.clone();
        match (&self.solved, options.method) {
            (Some(s), Method::Radioray) => copy_pass1_stats(&mut stats, &s.stats, &s.result),
            _ => stats.sources = self.path_lights().len(),
        }
        stats.pass2_gpu_ms = traced.timing.gpu_ms;
        stats.pass2_wall_ms = traced.timing.wall_ms;
        let r: &mut Renderer = self.renderer.borrow_mut();
        stats.pipeline_ms = r.kernels.take_pipeline_seconds() * 1e3;
        let rows = options.rows_of(&traced.frame);
        if options.method == Method::Radioray {
            if let Some(cut) = &self.depth_cut {
                let (weight, pixels) = frame::depth_cut(r, cut, &traced.frame, rows.clone())?;
                (stats.depth_cut, stats.depth_cut_pixels) = (weight, pixels);
            }
        }
        let out = frame::finish(r, &output, traced.frame, rows, traced.scale, stats, started);
        self.output = Some(output);
        out
    }
}

/// The pass-2 seed of progressive frame `pass`: the scene's seed for the first (the bits
/// `radioray render` gives), a new stream for each later one.
pub fn progressive_seed(seed: u32, pass: u32) -> u32 {
    seed.wrapping_add(pass.wrapping_mul(0x9e37_79b9))
}

fn copy_pass1_stats(stats: &mut RenderStats, from: &RenderStats, result: &Pass1Result) {
    stats.pass1_gpu_ms = from.pass1_gpu_ms;
    stats.reduce_gpu_ms = from.reduce_gpu_ms;
    stats.pass1_wall_ms = from.pass1_wall_ms;
    stats.cache = from.cache.clone();
    stats.pass1_key = from.pass1_key;
    stats.sources = result.sources.len();
    stats.energy = Some(result.report.clone());
}
