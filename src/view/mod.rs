//! `radioray view`: an interactive window on a [`Session`]. The scene is prepared and pass
//! 1 runs once; every frame then traces pass 2 (or the path tracer) in compute for the
//! current camera, adds it to a running sum while the camera rests (progressive
//! refinement: each frame draws new random numbers) and copies the mean to the swapchain.
//! Moving the camera restarts the sum; it never reruns pass 1.
//!
//! Scripted runs (`--frames`, `--script`, `--screenshot`) make the tests and the frame-time
//! benchmark: the same loop, a fixed number of frames, a summary line on stdout.

pub mod camera;
mod input;
pub mod present;
pub mod script;
pub mod swapchain;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::ProgressBar;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::KeyCode;
use winit::raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::{Window, WindowId};

use self::camera::{CameraController, Mode};
use self::present::Images;
use self::script::Script;
use self::swapchain::{Presented, Swapchain};
use crate::error::{Error, Result};
use crate::gpu::context::WindowHandles;
use crate::gpu::layout::GpuViewPresent;
use crate::gpu::DeviceRequest;
use crate::radiosity::IndirectMode;
use crate::render::frame::{FrameOptions, Method};
use crate::render::Session;
use crate::resident::Renderer;
use crate::scene::{Camera, FormFactorEstimator, RenderSettings, Scene};

/// The controls, for `radioray view --help` and the window title.
pub const KEYS_HELP: &str = "Controls:
  left drag      orbit around the target (fly mode: turn the view)
  right drag     pan (middle drag too)
  wheel          move closer / farther
  W A S D Q E    move forward, left, back, right, down, up (hold)
  Tab            switch orbit / fly camera
  F              next form-factor estimator (area, disc, analytic; reruns pass 1 for it)
  I              next indirect mode (face, patch, adaptive, vertex, gather, paper, none)
  M              switch method (RadioRay / path tracer)
  P              save the frame as radioray-view-N.exr and .png
  R              back to the scene's camera
  Esc            quit
The image refines while the camera rests (--spp samples a frame, summed); moving restarts it.
Pass 1 runs once per scene (and estimator); the camera never reruns it.";

const TITLE_KEYS: &str = "drag orbit, right-drag pan, wheel zoom, WASDQE move, Tab fly, F estimator, I indirect, M method, P save, R reset, Esc quit";

/// Progressive frames summed before the viewer stops refining and waits for input.
const MAX_FRAMES_SUMMED: u32 = 4096;
/// Seconds of holding W to move by the distance to the target.
const TRAVEL_PER_SECOND: f32 = 0.5;

/// What `radioray view` was asked for.
pub struct ViewConfig {
    pub scene: Scene,
    pub options: FrameOptions,
    pub device: DeviceRequest,
    /// Render this many frames (the script's, when it has more), then exit.
    pub frames: Option<u32>,
    pub screenshot: Option<PathBuf>,
    pub script: Option<Script>,
}

/// What a run did, for the summary line and the tests.
#[derive(Clone, Debug, Default)]
pub struct ViewReport {
    pub frames: u32,
    pub width: u32,
    pub height: u32,
    pub device: String,
    pub pass1_runs: u32,
    pub pass1_gpu_ms: Option<f64>,
    /// Wall time of each frame (trace, accumulate, present).
    pub frame_ms: Vec<f64>,
    /// GPU time of each frame's pass 2 or path tracer.
    pub trace_gpu_ms: Vec<f64>,
    /// Samples per pixel in the last frame's sum.
    pub samples: u32,
    pub swapchains: u32,
    /// Times the accumulation started again (camera, size or settings changed).
    pub restarts: u32,
}

impl ViewReport {
    /// The mean frame time after the first frame (which prepares pipelines and pass 1).
    pub fn mean_frame_ms(&self) -> Option<f64> {
        mean(self.frame_ms.get(1..).unwrap_or(&[]))
    }

    pub fn summary(&self) -> String {
        let ms = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.1} ms"));
        format!(
            "radioray view: {} frames of {}x{} on {} | pass 1 ran {} time{} ({} GPU) | frame {} mean after the first \
             (first {}), trace {} GPU mean | {} spp accumulated | {} swapchain{}, {} restart{}",
            self.frames,
            self.width,
            self.height,
            self.device,
            self.pass1_runs,
            if self.pass1_runs == 1 { "" } else { "s" },
            ms(self.pass1_gpu_ms),
            ms(self.mean_frame_ms()),
            ms(self.frame_ms.first().copied()),
            ms(mean(self.trace_gpu_ms.get(1..).unwrap_or(&[]))),
            self.samples,
            self.swapchains,
            if self.swapchains == 1 { "" } else { "s" },
            self.restarts,
            if self.restarts == 1 { "" } else { "s" },
        )
    }
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Opens the window and runs until it is closed or the scripted frames are done.
pub fn run(config: ViewConfig) -> Result<ViewReport> {
    let event_loop = EventLoop::new().map_err(|e| {
        Error::NoDevice(format!(
            "radioray view needs a display and found none ({e}); set DISPLAY, or render to a file with `radioray render`"
        ))
    })?;
    let mut app = App { config, viewer: None, error: None, report: ViewReport::default(), validation: false };
    event_loop.run_app(&mut app).map_err(|e| Error::Gpu(format!("the window's event loop failed: {e}")))?;
    // Everything on the device is gone here (the viewer dropped before the window).
    app.viewer = None;
    if let Some(e) = app.error {
        return Err(e);
    }
    let messages = crate::gpu::validation_message_count();
    if app.validation && messages > 0 {
        return Err(Error::Gpu(format!("the Vulkan validation layers reported {messages} messages (above)")));
    }
    Ok(app.report)
}

struct App {
    config: ViewConfig,
    viewer: Option<Viewer>,
    error: Option<Error>,
    report: ViewReport,
    validation: bool,
}

/// What the frames are made of now; a change restarts the sum.
#[derive(Clone, Debug, PartialEq)]
struct FrameKey {
    camera: String,
    method: Method,
    indirect: IndirectMode,
    form_factor: FormFactorEstimator,
}

/// Fields drop in order: the device's objects first, the window they present to last.
struct Viewer {
    swapchain: Option<Swapchain>,
    images: Option<Images>,
    session: Session<Renderer>,
    controller: CameraController,
    settings: RenderSettings,
    options: FrameOptions,
    script: Option<Script>,
    /// Frames rendered (the script's clock).
    frame: u32,
    /// Frames in the current sum.
    summed: u32,
    key: Option<FrameKey>,
    recreate: bool,
    /// The window has no area (minimised): nothing is traced until it is resized.
    minimised: bool,
    held: HashSet<KeyCode>,
    buttons: HashSet<MouseButton>,
    cursor: Option<(f64, f64)>,
    last_tick: Instant,
    saves: u32,
    window: Window,
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: Error) {
        if self.error.is_none() {
            self.error = Some(e);
        }
        event_loop.exit();
    }

    fn target_frames(&self) -> Option<u32> {
        match (self.config.frames, &self.config.script) {
            (Some(n), _) => Some(n),
            (None, Some(s)) => Some(s.frames()),
            (None, None) => None,
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.viewer.is_some() {
            return;
        }
        match Viewer::new(event_loop, &self.config) {
            Ok(v) => {
                self.validation = v.session.renderer().ctx.validation;
                self.report.device = v.session.renderer().ctx.info.name.clone();
                self.viewer = Some(v);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(v) = self.viewer.as_mut() else {
            return;
        };
        let result = match event {
            WindowEvent::CloseRequested => {
                event_loop.exit();
                Ok(())
            }
            WindowEvent::Resized(_) => {
                v.recreate = true;
                v.minimised = false;
                Ok(())
            }
            WindowEvent::RedrawRequested => v.show(),
            WindowEvent::KeyboardInput { event, .. } => match v.keyboard(&event) {
                Ok(input::Key::Quit) => {
                    event_loop.exit();
                    return;
                }
                Ok(input::Key::Handled) => Ok(()),
                Err(e) => Err(e),
            },
            WindowEvent::MouseInput { state, button, .. } => {
                v.mouse_button(state, button);
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                v.cursor_moved(position.x, position.y);
                Ok(())
            }
            WindowEvent::MouseWheel { delta, .. } => {
                v.mouse_wheel(delta);
                Ok(())
            }
            _ => Ok(()),
        };
        if let Err(e) = result {
            self.fail(event_loop, e);
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let target = self.target_frames();
        let Some(v) = self.viewer.as_mut() else {
            return;
        };
        if target.is_some_and(|n| v.frame >= n) {
            let shot = self.config.screenshot.clone();
            if let Some(path) = shot {
                if let Err(e) = v.save(&path) {
                    self.fail(event_loop, e);
                    return;
                }
            }
            event_loop.exit();
            return;
        }
        v.tick();
        let refining = v.summed < MAX_FRAMES_SUMMED || v.key.as_ref() != Some(&v.frame_key()) || v.recreate;
        // Minimised: wait for the Resized event that brings the window back.
        if (target.is_some() || refining) && !v.minimised {
            event_loop.set_control_flow(ControlFlow::Poll);
            match v.render_frame(&mut self.report) {
                Ok(()) => {}
                Err(e) => self.fail(event_loop, e),
            }
        } else {
            event_loop.set_control_flow(ControlFlow::Wait);
        }
    }
}

fn window_handles(window: &Window) -> Result<WindowHandles> {
    let bad = |e: winit::raw_window_handle::HandleError| {
        Error::NoDevice(format!("the window has no native handle ({e}); render to a file with `radioray render`"))
    };
    Ok(WindowHandles {
        display: window.display_handle().map_err(bad)?.as_raw(),
        window: window.window_handle().map_err(bad)?.as_raw(),
    })
}

impl Viewer {
    fn new(event_loop: &ActiveEventLoop, config: &ViewConfig) -> Result<Viewer> {
        let camera = &config.scene.camera;
        let attributes = Window::default_attributes()
            .with_title("radioray view")
            .with_inner_size(PhysicalSize::new(camera.width, camera.height));
        let window = event_loop.create_window(attributes).map_err(|e| {
            Error::NoDevice(format!("cannot open a window ({e}); render to a file with `radioray render`"))
        })?;
        let request = DeviceRequest { window: Some(window_handles(&window)?), ..config.device.clone() };
        let renderer = Renderer::new(&request)?;
        let session = Session::new(renderer, &config.scene)?;
        Ok(Viewer {
            swapchain: None,
            images: None,
            session,
            controller: CameraController::new(camera),
            settings: config.scene.settings.clone(),
            options: FrameOptions { progress: false, rows: None, ..config.options.clone() },
            script: config.script.clone(),
            frame: 0,
            summed: 0,
            key: None,
            recreate: true,
            minimised: false,
            held: HashSet::new(),
            buttons: HashSet::new(),
            cursor: None,
            last_tick: Instant::now(),
            saves: 0,
            window,
        })
    }

    fn frame_key(&self) -> FrameKey {
        let (w, h) = self.images.as_ref().map_or((0, 0), |i| (i.width, i.height));
        FrameKey {
            camera: format!("{:?}", self.camera(w, h)),
            method: self.options.method,
            indirect: self.options.radiosity.indirect,
            form_factor: self.settings.form_factor,
        }
    }

    /// The camera of this frame: the script's pose, else the controller's.
    fn camera(&self, width: u32, height: u32) -> Camera {
        let mut c = self.controller.camera(width, height);
        if let Some(pose) = self.script.as_ref().map(|s| s.pose(self.frame)) {
            c.eye = pose.eye.into();
            c.target = pose.target.into();
            if let Some(up) = pose.up {
                c.up = up.into();
            }
            if let Some(f) = pose.fov_y_deg {
                c.fov_y_deg = f;
            }
        }
        c
    }

    /// Held movement keys move the camera by the time since the last tick.
    /// (Re)creates the swapchain for the window's size; false while it is minimised.
    fn ensure_swapchain(&mut self, report: &mut ViewReport) -> Result<bool> {
        if !self.recreate && self.swapchain.is_some() {
            return Ok(true);
        }
        let size = self.window.inner_size();
        // The old one goes first: one swapchain per surface at a time.
        self.swapchain = None;
        let chain = Swapchain::new(&self.session.renderer().ctx, size.width, size.height)?;
        self.recreate = false;
        let Some(chain) = chain else {
            self.recreate = true;
            self.minimised = true;
            return Ok(false);
        };
        report.swapchains += 1;
        let (w, h) = (chain.extent.width, chain.extent.height);
        if self.images.as_ref().is_none_or(|i| (i.width, i.height) != (w, h)) {
            self.images = None;
            self.images = Some(Images::new(&self.session.renderer().ctx, w, h)?);
        }
        self.swapchain = Some(chain);
        Ok(true)
    }

    /// One progressive frame: trace, add to the sum, present.
    fn render_frame(&mut self, report: &mut ViewReport) -> Result<()> {
        let started = Instant::now();
        if let Some(pose) = self.script.as_ref().map(|s| s.pose(self.frame).clone()) {
            if let (Some(w), Some(h)) = (pose.width, pose.height) {
                let size = self.window.inner_size();
                if (size.width, size.height) != (w, h) {
                    let _ = self.window.request_inner_size(PhysicalSize::new(w, h));
                }
            }
        }
        if let Some(chain) = &self.swapchain {
            // The last copy must have read the display buffer before it is written again.
            chain.wait()?;
        }
        if !self.ensure_swapchain(report)? {
            return Ok(());
        }
        if let Some(pose) = self.script.as_ref().map(|s| s.pose(self.frame).clone()) {
            // What the M, I and F keys switch, from this pose on.
            self.options.method = pose.method().unwrap_or(self.options.method);
            self.options.radiosity.indirect = pose.indirect().unwrap_or(self.options.radiosity.indirect);
            self.settings.form_factor = pose.form_factor.unwrap_or(self.settings.form_factor);
        }
        let key = self.frame_key();
        if self.key.as_ref() != Some(&key) {
            if self.key.is_some() {
                report.restarts += 1;
            }
            self.key = Some(key);
            self.summed = 0;
        }
        let images = self.images.as_ref().expect("images with the swapchain");
        let (w, h) = (images.width, images.height);
        let camera = self.camera(w, h);
        let runs_before = self.session.pass1_runs();
        let traced = self.session.trace(
            &camera,
            &self.settings,
            &self.options,
            self.summed,
            &images.frame,
            &ProgressBar::hidden(),
        )?;
        if self.session.pass1_runs() > runs_before {
            let s = self.session.stats();
            let ms = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.1} ms"));
            println!(
                "radioray view: pass 1 ({:?} form factors): {} GPU, reduction {} GPU, {:.0} ms wall",
                self.settings.form_factor,
                ms(s.pass1_gpu_ms),
                ms(s.reduce_gpu_ms),
                s.pass1_wall_ms
            );
            report.pass1_gpu_ms = s.pass1_gpu_ms;
        }
        let restart = self.summed == 0;
        self.summed += 1;
        let chain = self.swapchain.as_ref().expect("swapchain");
        let params = GpuViewPresent {
            width: w,
            height: h,
            restart: restart as u32,
            bgra: chain.bgra as u32,
            frame_scale: traced.scale,
            display_scale: self.settings.exposure.exp2() / self.summed as f32,
            _pad: [0; 2],
        };
        present::accumulate(self.session.renderer_mut(), images, &params)?;
        self.show()?;
        self.frame += 1;
        let ms = started.elapsed().as_secs_f64() * 1e3;
        report.frames = self.frame;
        report.width = w;
        report.height = h;
        report.frame_ms.push(ms);
        if let Some(g) = traced.timing.gpu_ms {
            report.trace_gpu_ms.push(g);
        }
        report.samples = self.summed * self.settings.spp;
        report.pass1_runs = self.session.pass1_runs();
        self.set_title(ms, traced.timing.gpu_ms, report);
        Ok(())
    }

    /// Presents the display buffer as it is (after a frame, or when the window is exposed).
    fn show(&mut self) -> Result<()> {
        let (Some(chain), Some(images)) = (self.swapchain.as_mut(), self.images.as_ref()) else {
            return Ok(());
        };
        if (chain.extent.width, chain.extent.height) != (images.width, images.height) {
            self.recreate = true;
            return Ok(());
        }
        if chain.present(&images.display)? == Presented::Recreate {
            self.recreate = true;
        }
        Ok(())
    }

    fn set_title(&self, frame_ms: f64, trace_gpu_ms: Option<f64>, report: &ViewReport) {
        let method = match self.options.method {
            Method::Radioray => format!(
                "RadioRay {:?} indirect, {:?} form factors",
                self.options.radiosity.indirect, self.settings.form_factor
            )
            .to_lowercase(),
            Method::Path => "path tracer".to_string(),
        };
        let pass = if self.options.method == Method::Path { "path" } else { "pass 2" };
        let gpu = trace_gpu_ms.map_or(String::new(), |g| format!(", {pass} {g:.1} ms GPU"));
        let pass1 = report.pass1_gpu_ms.map_or(String::new(), |g| format!(" | pass 1 {g:.1} ms GPU (once)"));
        let mode = match self.controller.mode {
            Mode::Orbit => "orbit",
            Mode::Fly => "fly",
        };
        self.window.set_title(&format!(
            "radioray view — {method} | frame {frame_ms:.0} ms{gpu} | {} spp{pass1} | {mode}: {TITLE_KEYS}",
            report.samples
        ));
    }

    /// Writes the current mean (linear radiance) as .exr, or .png with the scene's exposure.
    fn save(&self, path: &Path) -> Result<()> {
        let Some(images) = self.images.as_ref().filter(|_| self.summed > 0) else {
            return Err(Error::Input(format!("{}: no frame was rendered to save", path.display())));
        };
        crate::image_io::output_format(path)?;
        let ctx = &self.session.renderer().ctx;
        let sum: Vec<[f32; 4]> = images.sum.read_as(ctx)?;
        let scale = 1.0 / self.summed as f32;
        let n = images.width as usize * images.height as usize;
        let pixels: Vec<[f32; 3]> = sum[..n].iter().map(|p| [p[0] * scale, p[1] * scale, p[2] * scale]).collect();
        crate::image_io::write_image(path, images.width, images.height, &pixels, self.settings.exposure)
    }
}
