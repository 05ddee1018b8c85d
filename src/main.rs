//! The radioray command line: parse, call the library, print. No rendering logic here.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use radioray::gpu::{self, DeviceRequest};
use radioray::radiosity::{IndirectMode, RadiositySettings, SourceLimit};
use radioray::render::frame;
use radioray::render::frame::{CachePolicy, FrameOptions, Method};
use radioray::resident::Renderer;
use radioray::scene::{self, FormFactorEstimator, Scene};
use radioray::{image_io, Error, Result};

#[derive(Parser)]
#[command(name = "radioray", version, about = "Hybrid radiosity + ray tracing renderer (RadioRay) on Vulkan compute")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (the built-in Cornell box when no scene is given).
    Render(RenderArgs),
    /// Open a window on a scene (the built-in Cornell box when none is given): orbit and fly
    /// the camera while the image refines; pass 1 runs once.
    #[command(after_help = radioray::view::KEYS_HELP)]
    View(ViewArgs),
    /// Pass 1 and the energy reduction only, into --cache FILE: the read-only input every
    /// render of the scene (every view, every tile of a farm's array job) then shares.
    Prepare(SceneArgs),
    /// Put the EXR tiles of `render --tile I/N` back together into one image.
    Merge(MergeArgs),
    /// List the Vulkan devices and the limits that matter to radioray.
    Info,
    /// Sweep scenes × configurations against path-traced references: CSV, charts, Pareto table.
    Bench(radioray::bench::BenchArgs),
    /// Write the scene (the built-in Cornell box when none is given) as a Mitsuba 3 scene:
    /// DIR/scene.xml and the meshes and textures it names.
    ExportMitsuba(ExportArgs),
}

#[derive(Args)]
struct ExportArgs {
    /// Output folder (created if missing): scene.xml, meshes/, textures/.
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// Mitsuba's path depth limit (its `max_depth`, 1 to 1024); default unbounded, as our
    /// path tracer. (`--max-depth` is the render's own pass-2 depth, exported as nothing.)
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    mitsuba_max_depth: Option<u32>,
    #[command(flatten)]
    input: SceneArgs,
}

#[derive(Args)]
struct RenderArgs {
    /// Output image: .png (sRGB, with --exposure) or .exr (linear radiance). A run of `#`
    /// becomes the view's number, zero-padded (`-o frame_####.exr`).
    #[arg(short, long)]
    output: PathBuf,
    /// Render tile I (0-based, as a Slurm array's task id) of N row tiles only, into an EXR
    /// holding those rows; `radioray merge` puts the tiles together.
    #[arg(long, value_name = "I/N")]
    tile: Option<String>,
    /// Choose --spp for a budget of GPU time (ms) on this device: a pilot (two 1-spp frames
    /// at a quarter of the pixels) measures pass 2's cost and noise; pass 1 counts unless
    /// the cache holds it. Prints what it chose and the predicted noise.
    #[arg(long, value_name = "MS", conflicts_with_all = ["spp", "tile"])]
    time_budget: Option<f64>,
    #[command(flatten)]
    scene: SceneArgs,
}

#[derive(Args)]
struct ViewArgs {
    /// Render this many progressive frames, then exit (scripted runs, benchmarks).
    #[arg(long, value_name = "N")]
    frames: Option<u32>,
    /// Save the last frame before exiting: .png (sRGB, with --exposure) or .exr (linear).
    #[arg(long, value_name = "FILE")]
    screenshot: Option<PathBuf>,
    /// Camera poses, each held for a number of frames (TOML [[poses]]: frames, eye, target,
    /// optional up, fov_y_deg, width and height); ends after the last unless --frames says.
    #[arg(long, value_name = "FILE")]
    script: Option<PathBuf>,
    #[command(flatten)]
    scene: SceneArgs,
}

#[derive(Args)]
struct MergeArgs {
    /// The merged image, .exr (linear radiance, as the tiles).
    #[arg(short, long)]
    output: PathBuf,
    /// Every tile of one render, in any order.
    #[arg(required = true)]
    tiles: Vec<PathBuf>,
}

/// The scene, its view and the settings: what `render` and `prepare` share (`prepare` must
/// see the same pass-1 settings as the renders that read its cache).
#[derive(Args)]
struct SceneArgs {
    /// Scene file (.toml, .gltf or .glb); without it, the built-in Cornell box.
    scene: Option<PathBuf>,
    /// glTF scenes: the camera to view from, by its camera or node name (default: the first).
    #[arg(long, value_name = "NAME")]
    camera: Option<String>,
    /// The view to render: its index (0 = [camera], then [[cameras]] or the camera path's
    /// entries in order; a Slurm array's task id) or its name.
    #[arg(long, value_name = "I|NAME")]
    view: Option<String>,
    /// A camera-path file (TOML, [[cameras]] entries only) whose views replace the scene's.
    #[arg(long, value_name = "FILE")]
    camera_path: Option<PathBuf>,
    /// Image width in pixels (default: the scene's camera).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (default: the scene's camera).
    #[arg(long)]
    height: Option<u32>,
    /// Jittered primary rays per pixel.
    #[arg(long)]
    spp: Option<u32>,
    /// Seed of every random number.
    #[arg(long)]
    seed: Option<u32>,
    /// Depth limit of the Whitted tree (mirror and refraction bounces).
    #[arg(long)]
    max_depth: Option<u32>,
    /// Form-factor estimator for the area lights.
    #[arg(long, value_enum)]
    form_factor: Option<FormFactorEstimator>,
    /// Shadow rays per source per visible diffuse point, or `auto`: 4 first, and where they
    /// disagree (a penumbra) up to 64, fewer for a source of small solid angle.
    #[arg(long)]
    shadow_rays: Option<ShadowRays>,
    /// PNG exposure in stops (pixel = sRGB(radiance · 2^exposure)).
    #[arg(long, allow_negative_numbers = true)]
    exposure: Option<f32>,
    /// `radioray` (the method) or `path` (the reference path tracer, --spp paths a pixel).
    #[arg(long, value_enum, default_value_t = Method::Radioray)]
    method: Method,
    /// Pass-1 steps: `all` sources, the N most powerful, or `auto` (then planar faces with
    /// the most unshot power until --unshot-target).
    #[arg(long, default_value = "all")]
    sources: SourceLimit,
    /// With --sources auto: stop when the unshot power is below this fraction of the emitted.
    #[arg(long, default_value_t = 0.05)]
    unshot_target: f32,
    /// The indirect term of pass 2: `patch` (pass 1's photons per patch of a grid on each
    /// large face, blended; the default), `adaptive` (patch's photons as a model that
    /// --gather-rays paths per visible point correct: converges to the true image as --spp
    /// grows), `face` (constant per face and side), `paper` (the paper's global ambient),
    /// `vertex` (first bounce at pass 1's sample points, interpolated), `gather` (first
    /// bounce traced per pixel) or `none`.
    #[arg(long, value_enum, default_value_t = IndirectMode::Patch)]
    indirect: IndirectMode,
    /// Final-gathering rays (paths for --indirect adaptive) per visible diffuse point
    /// (--indirect gather and adaptive) or per pass-1 sample point and side (--indirect vertex).
    #[arg(long, default_value_t = 16)]
    gather_rays: u32,
    /// Pass-1 photons, shared among the sources by power (the energy of the indirect
    /// component; 2^16 gives face means within about 1 %).
    #[arg(long, default_value_t = RadiositySettings::default().photons)]
    photons: u32,
    /// About how many patches the scene's indirect term is binned on (--indirect patch):
    /// large diffuse faces are cut into cells of equal size to make up this many.
    #[arg(long, default_value_t = RadiositySettings::default().patches)]
    patches: u32,
    /// Keep caustic photons (those that reach a diffuse surface straight from a mirror or
    /// glass) in the patches instead of the caustic map (--indirect patch).
    #[arg(long)]
    no_caustic_map: bool,
    /// Keep the patches' cells as the photons binned them, without the smoothing that evens
    /// out their noise where it lowers the predicted error (--indirect patch).
    #[arg(long)]
    no_patch_smoothing: bool,
    /// Pass-1 cache file (default: pass1-KEY.rrcache in $RADIORAY_CACHE_DIR, $XDG_CACHE_HOME/radioray
    /// or ~/.cache/radioray, KEY a hash of the scene's content; none for the built-in box).
    /// An existing file that is not a radioray cache is never overwritten.
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Always run pass 1; read and write no cache.
    #[arg(long, conflicts_with = "cache")]
    no_cache: bool,
    /// Print pass 1's sources in shooting order and the energy balance.
    #[arg(long)]
    stats: bool,
    /// Vulkan device: an index or a name substring (see `radioray info`); also RADIORAY_DEVICE.
    #[arg(long)]
    device: Option<String>,
    /// Ray traversal: `bvh` (compute shaders, any device), `rayquery` (VK_KHR_ray_query,
    /// driver-built acceleration structures) or `auto` (rayquery where the device has it);
    /// also RADIORAY_ACCEL.
    #[arg(long, value_enum)]
    accel: Option<gpu::Accel>,
    /// Enable the Vulkan validation layers.
    #[arg(long)]
    validation: bool,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

/// `--photons` bounds: fewer than 64 photons cannot cover a source's directions; more
/// than 2^24 is far past where the bins' noise stops mattering.
const MIN_PHOTONS: u32 = 64;
const MAX_PHOTONS: u32 = 1 << 24;
/// `--patches` bound: past 2^20 the patches hold fewer photons than they have neighbours.
const MAX_PATCHES: u32 = 1 << 20;

/// The most shadow rays `--shadow-rays auto` spends on one source at one point.
const AUTO_MAX_SHADOW_RAYS: u32 = 64;

#[derive(Clone, Copy, Debug)]
enum ShadowRays {
    Fixed(u32),
    Auto,
}

impl std::str::FromStr for ShadowRays {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "auto" => Ok(ShadowRays::Auto),
            n => {
                n.parse::<u32>().map(ShadowRays::Fixed).map_err(|_| format!("'{n}' is not a number of rays or `auto`"))
            }
        }
    }
}

fn main() -> ExitCode {
    // Output piped into a reader that stops early (`radioray info | head -1`) ends the
    // process quietly, as other command-line tools do, instead of println! panicking on
    // EPIPE (Rust ignores SIGPIPE by default). Images are written before anything is printed.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of one signal, before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // Bad options are bad input (exit 1), like a bad scene; exit 2 means no Vulkan device.
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 1 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Render(args) => render(args),
        Command::View(args) => view(args),
        Command::Prepare(args) => prepare(args),
        Command::Merge(args) => merge(args),
        Command::Info => info(),
        Command::Bench(args) => radioray::bench::run(&args),
        Command::ExportMitsuba(args) => export_mitsuba(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("radioray: {e}");
            if radioray::gpu::any_device_abandoned() {
                exit_now(e.exit_code());
            }
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

/// Ends the process at once, without the C library's exit handlers: a device was abandoned
/// with a submission still running on the driver's threads, and those handlers (Mesa's,
/// LLVM's) tear down state the threads use; a returning `main` crashed that way (SIGSEGV)
/// in about 1 of 15 timed-out renders on lavapipe.
fn exit_now(code: i32) -> ! {
    use std::io::Write;
    let _ = std::io::stderr().flush();
    let _ = std::io::stdout().flush();
    #[cfg(unix)]
    // SAFETY: _exit only ends the process; nothing after it runs.
    unsafe {
        libc::_exit(code)
    }
    #[cfg(not(unix))]
    std::process::exit(code)
}

/// The scene with its view chosen and the command line's overrides applied, validated
/// again as a whole; and the view's index (its frame number).
fn scene_for(args: &SceneArgs) -> Result<(Scene, usize)> {
    let mut scene = match (&args.scene, &args.camera) {
        (Some(path), camera) if scene::is_gltf_path(path) => {
            let (scene, warnings) = scene::load_gltf(path, &scene::GltfOptions { camera: camera.clone() })?;
            for w in warnings {
                eprintln!("radioray: warning: {w}");
            }
            scene
        }
        (_, Some(_)) => {
            return Err(Error::Input(
                "--camera selects a camera of a glTF scene (.gltf, .glb); this scene is not one".into(),
            ))
        }
        (Some(path), None) => scene::load_scene(path)?,
        (None, None) => scene::cornell_box(),
    };
    if let Some(path) = &args.camera_path {
        scene.views = scene::views::load_camera_path(path)?;
        scene.camera = scene.views[0].camera.clone();
    }
    let mut frame = 0;
    if let Some(spec) = &args.view {
        let (index, view) = scene::views::select(&scene, spec)?;
        scene.camera = view.camera;
        frame = index;
    }
    let c = &mut scene.camera;
    c.width = args.width.unwrap_or(c.width);
    c.height = args.height.unwrap_or(c.height);
    let s = &mut scene.settings;
    s.spp = args.spp.unwrap_or(s.spp);
    s.seed = args.seed.unwrap_or(s.seed);
    s.max_depth = args.max_depth.unwrap_or(s.max_depth);
    s.form_factor = args.form_factor.unwrap_or(s.form_factor);
    match args.shadow_rays {
        Some(ShadowRays::Fixed(n)) => {
            s.shadow_rays = n;
            s.adaptive_shadow_rays = false;
        }
        Some(ShadowRays::Auto) => {
            s.shadow_rays = AUTO_MAX_SHADOW_RAYS;
            s.adaptive_shadow_rays = true;
        }
        None => {}
    }
    s.exposure = args.exposure.unwrap_or(s.exposure);
    scene::validate(&scene)?;
    Ok((scene, frame))
}

/// The frame options of the command line, checked.
fn frame_options(args: &SceneArgs) -> Result<FrameOptions> {
    if args.gather_rays == 0 || args.gather_rays > scene::limits::MAX_SHADOW_RAYS {
        return Err(Error::Input(format!(
            "--gather-rays {}: must be 1 to {}",
            args.gather_rays,
            scene::limits::MAX_SHADOW_RAYS
        )));
    }
    if !(MIN_PHOTONS..=MAX_PHOTONS).contains(&args.photons) {
        return Err(Error::Input(format!("--photons {}: must be {MIN_PHOTONS} to {MAX_PHOTONS}", args.photons)));
    }
    if !(1..=MAX_PATCHES).contains(&args.patches) {
        return Err(Error::Input(format!("--patches {}: must be 1 to {MAX_PATCHES}", args.patches)));
    }
    if !(args.unshot_target > 0.0 && args.unshot_target < 1.0) {
        return Err(Error::Input(format!("--unshot-target {}: must be a fraction in (0, 1)", args.unshot_target)));
    }
    let cache = match (&args.cache, args.no_cache, &args.scene) {
        (_, true, _) => CachePolicy::Off,
        (Some(path), _, _) => {
            // Before the device starts: `--cache scene.toml` must cost nothing.
            radioray::radiosity::cache::check_overwritable(path).map_err(Error::Input)?;
            CachePolicy::File(path.clone())
        }
        (None, false, Some(_)) => CachePolicy::UserCache,
        (None, false, None) => CachePolicy::Off,
    };
    Ok(FrameOptions {
        method: args.method,
        progress: !args.quiet,
        radiosity: RadiositySettings {
            sources: args.sources,
            unshot_target: args.unshot_target,
            indirect: args.indirect,
            gather_rays: args.gather_rays,
            photons: args.photons,
            patches: args.patches,
            caustic_map: !args.no_caustic_map,
            smooth_patches: !args.no_patch_smoothing,
            ..Default::default()
        },
        cache,
        rows: None,
    })
}

fn check_validation(renderer: &Renderer) -> Result<()> {
    let messages = renderer.ctx.validation_messages();
    if renderer.ctx.validation && messages > 0 {
        return Err(Error::Gpu(format!("the Vulkan validation layers reported {messages} messages (above)")));
    }
    Ok(())
}

fn render(args: RenderArgs) -> Result<()> {
    if let Some(budget) = args.time_budget {
        if !(budget.is_finite() && budget > 0.0) {
            return Err(Error::Input(format!("--time-budget {budget}: must be a positive number of milliseconds")));
        }
    }
    let (mut scene, frame_number) = scene_for(&args.scene)?;
    let output = scene::views::output_name(&args.output, frame_number);
    let format = image_io::output_format(&output)?;
    let mut options = frame_options(&args.scene)?;
    let tile = match &args.tile {
        Some(text) => {
            if format != image_io::OutputFormat::Exr {
                return Err(Error::Input(format!(
                    "{}: a tile is written as OpenEXR (its rows and header); give a .exr name",
                    output.display()
                )));
            }
            let (i, n) = radioray::farm::parse_tile(text, scene.camera.height)?;
            options.rows = Some(radioray::farm::tile_rows(i, n, scene.camera.height));
            Some((i, n))
        }
        None => None,
    };
    let mut renderer = Renderer::new(&DeviceRequest {
        device: args.scene.device.clone(),
        validation: args.scene.validation,
        accel: args.scene.accel,
        ..Default::default()
    })?;
    let out = match args.time_budget {
        None => frame::render(&mut renderer, &scene, &options)?,
        Some(budget) => {
            let started = std::time::Instant::now();
            let mut session = radioray::render::session::Session::new(&mut renderer, &scene)?;
            let plan = radioray::render::budget::plan(&mut session, &scene, &options, budget)?;
            let done = radioray::render::budget::render_within(&mut session, &scene, &options, &plan)?;
            let mut out = done.out;
            scene.settings.spp = done.spp[0] + done.spp[1];
            out.stats.total_ms = started.elapsed().as_secs_f64() * 1e3;
            println!(
                "{}; rendered {} + {} spp; spent {:.0} ms GPU ({:.2} x the budget)",
                plan.describe(),
                done.spp[0],
                done.spp[1],
                done.spent_ms,
                done.spent_ms / budget
            );
            out
        }
    };
    match tile {
        Some((index, count)) => {
            let meta = radioray::farm::TileMeta {
                index,
                count,
                scene: format!("{:016x}", frame::scene_hash(&scene)),
                // The traversal too: `bvh` and `rayquery` may differ in a rare edge pixel, so
                // tiles traced by both must not merge into one image.
                settings: format!("{:016x}/{}", frame::settings_hash(&scene, &options), out.stats.accel),
                pass1: format!("{:016x}", out.stats.pass1_key),
                view: format!("{frame_number}"),
                version: env!("CARGO_PKG_VERSION").to_string(),
                width: out.width,
                height: out.full_height,
            };
            radioray::farm::write_tile(&output, &meta, out.y0, &out.pixels)?;
        }
        None => image_io::write_image(&output, out.width, out.height, &out.pixels, scene.settings.exposure)?,
    }
    check_validation(&renderer)?;
    let s = &out.stats;
    if args.scene.stats {
        if let Some(report) = &s.energy {
            print!("{}", radioray::radiosity::report::format_report(report));
        }
        if args.scene.method == Method::Radioray {
            println!("{}", depth_cut_line(scene.settings.max_depth, s.depth_cut, s.depth_cut_pixels));
        }
    }
    // A cut that shows in the image is said even without --stats.
    if args.scene.method == Method::Radioray && s.depth_cut >= DEPTH_CUT_NOTE && !args.scene.quiet {
        let limit = radioray::scene::limits::MAX_DEPTH;
        let advice = if scene.settings.max_depth < limit {
            format!("--max-depth {} traces them further", (scene.settings.max_depth * 2).clamp(1, limit))
        } else {
            format!("{limit} is the deepest pass 2 traces")
        };
        eprintln!(
            "radioray: note: {} ({advice})",
            depth_cut_line(scene.settings.max_depth, s.depth_cut, s.depth_cut_pixels).trim_start()
        );
    }
    let ms = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.1} ms"));
    let cache = if s.cache.is_empty() { String::new() } else { format!(" ({})", s.cache) };
    let pass2 = if args.scene.method == Method::Path { "path tracer" } else { "pass 2" };
    let mut accel = match (s.accel_build_ms, s.accel_bytes) {
        (Some(ms), Some((bytes, built))) => {
            let mib = |b: u64| b as f64 / (1 << 20) as f64;
            format!(", {} (built {ms:.1} ms, {:.2} MiB compacted from {:.2})", s.accel, mib(bytes), mib(built))
        }
        (Some(ms), None) => format!(", {} (built {ms:.1} ms)", s.accel),
        _ => format!(", {}", s.accel),
    };
    if s.scene_addresses {
        accel.push_str(", device addresses");
    }
    println!(
        "{}: {}x{} spp {} on {} | {} primitives, {} faces, {} sample points, {} sources shot, {} BVH nodes \
         (build {:.1} ms){accel} | upload {:.1} ms, pass 1 {} GPU, reduction {} GPU{cache}, {pass2} {} GPU ({:.1} ms wall), \
         pipelines {:.0} ms | {} {pass2} rays, {:.2} Mrays/s | total {:.0} ms",
        output.display(),
        out.width,
        out.height,
        scene.settings.spp,
        s.device,
        s.primitives,
        s.faces,
        s.sample_points,
        s.sources,
        s.bvh_nodes,
        s.bvh_build_ms,
        s.upload_ms,
        ms(s.pass1_gpu_ms),
        ms(s.reduce_gpu_ms),
        ms(s.pass2_gpu_ms),
        s.pass2_wall_ms,
        s.pipeline_ms,
        s.rays,
        s.mrays_per_second(),
        s.total_ms
    );
    Ok(())
}

/// Past this mean weight cut by max_depth (1 % of the camera paths), `radioray render`
/// says so without --stats.
const DEPTH_CUT_NOTE: f64 = 0.01;

/// What pass 2's max_depth left untraced, for --stats and the note.
fn depth_cut_line(max_depth: u32, weight: f64, pixels: u64) -> String {
    if pixels == 0 {
        format!("  pass 2: max_depth {max_depth} cut no mirror or glass path")
    } else {
        format!(
            "  pass 2: max_depth {max_depth} left {:.3} % of the camera paths' weight untraced at mirrors and glass, in {pixels} pixels",
            100.0 * weight
        )
    }
}

fn view(args: ViewArgs) -> Result<()> {
    let (scene, _) = scene_for(&args.scene)?;
    let options = frame_options(&args.scene)?;
    if let Some(path) = &args.screenshot {
        image_io::output_format(path)?;
    }
    if args.frames == Some(0) {
        return Err(Error::Input("--frames 0: give at least one frame".into()));
    }
    let script = args.script.as_deref().map(radioray::view::script::Script::load).transpose()?;
    let report = radioray::view::run(radioray::view::ViewConfig {
        scene,
        options,
        device: DeviceRequest {
            device: args.scene.device.clone(),
            validation: args.scene.validation,
            ..Default::default()
        },
        frames: args.frames,
        screenshot: args.screenshot.clone(),
        script,
    })?;
    println!("{}", report.summary());
    if let Some(path) = &args.screenshot {
        println!("{}: frame {} ({} spp summed)", path.display(), report.frames, report.samples);
    }
    Ok(())
}

fn prepare(args: SceneArgs) -> Result<()> {
    let Some(cache) = args.cache.clone() else {
        return Err(Error::Input(
            "prepare writes the pass-1 cache: give --cache FILE (the file every render then reads)".into(),
        ));
    };
    let (scene, _) = scene_for(&args)?;
    let options = frame_options(&args)?;
    let mut renderer = Renderer::new(&DeviceRequest {
        device: args.device.clone(),
        validation: args.validation,
        accel: args.accel,
        ..Default::default()
    })?;
    // The session render and view use: pass 1 and the reduction only, written to the cache.
    let mut session = radioray::render::Session::new(&mut renderer, &scene)?;
    session.solve(&scene.camera, &scene.settings, &options)?;
    let stats = session.stats();
    let report = session.pass1().map(|p| p.report.clone()).unwrap_or_default();
    drop(session);
    check_validation(&renderer)?;
    // A render only warns when its cache cannot be written; for prepare the cache is the product.
    if !(stats.cache.starts_with("saved") || stats.cache.starts_with("loaded")) {
        return Err(Error::Input(format!(
            "{}: prepare could not write the pass-1 cache (see the warning above)",
            cache.display()
        )));
    }
    if args.stats {
        print!("{}", radioray::radiosity::report::format_report(&report));
    }
    let ms = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.1} ms"));
    println!(
        "{}: pass 1 of {} on {} | {} faces, {} sample points, {} sources | BVH {:.1} ms, pass 1 {} GPU, reduction {} GPU, {:.0} ms wall ({})",
        cache.display(),
        scene.origin,
        stats.device,
        stats.faces,
        stats.sample_points,
        stats.sources,
        stats.bvh_build_ms,
        ms(stats.pass1_gpu_ms),
        ms(stats.reduce_gpu_ms),
        stats.pass1_wall_ms,
        if stats.cache.is_empty() { "no cache".to_string() } else { stats.cache.clone() }
    );
    Ok(())
}

fn export_mitsuba(args: ExportArgs) -> Result<()> {
    let (scene, _) = scene_for(&args.input)?;
    let options = radioray::peer::ExportOptions { max_depth: args.mitsuba_max_depth };
    for w in radioray::peer::export_to_dir_with(&scene, &args.output, &options)? {
        eprintln!("radioray: warning: {w}");
    }
    println!(
        "{}: Mitsuba 3 scene of {} ({}x{}, {} spp); render it with ci/mitsuba/render_reference.py {} --spp N",
        args.output.join(radioray::peer::mitsuba::SCENE_FILE).display(),
        scene.origin,
        scene.camera.width,
        scene.camera.height,
        scene.settings.spp,
        args.output.display()
    );
    Ok(())
}

fn merge(args: MergeArgs) -> Result<()> {
    let format = image_io::output_format(&args.output)?;
    let (width, height, pixels, meta) = radioray::farm::merge(&args.tiles)?;
    match format {
        image_io::OutputFormat::Exr => image_io::write_image(&args.output, width, height, &pixels, 0.0)?,
        image_io::OutputFormat::Png => {
            return Err(Error::Input(format!(
                "{}: merge writes the tiles' linear radiance as .exr (a PNG would need the scene's exposure; render the PNG from the EXR)",
                args.output.display()
            )))
        }
    }
    println!(
        "{}: {width}x{height} from {} tiles (view {}, pass-1 result {})",
        args.output.display(),
        meta.count,
        meta.view,
        meta.pass1
    );
    Ok(())
}

fn info() -> Result<()> {
    let devices = gpu::enumerate_devices()?;
    if devices.is_empty() {
        return Err(Error::NoDevice(
            "no Vulkan device found: install Mesa's lavapipe (`ci/setup.sh`) or a GPU driver".into(),
        ));
    }
    for d in &devices {
        println!("device {}: {} ({}, Vulkan {})", d.index, d.name, d.type_name(), d.api_version_string());
        println!("  driver:                 {} {}", d.driver_name, d.driver_info);
        println!(
            "  maxStorageBufferRange:  {} bytes ({} MiB)",
            d.max_storage_buffer_range,
            d.max_storage_buffer_range >> 20
        );
        let max_buffer =
            d.max_buffer_size.map_or("not reported (Vulkan 1.2)".to_string(), |b| format!("{} MiB", b >> 20));
        println!("  device-local memory:    {} MiB; maxBufferSize {max_buffer}", d.device_local_bytes >> 20);
        if d.buffer_device_address {
            println!("  bufferDeviceAddress:    yes (a scene's arrays past maxStorageBufferRange are read through it)");
        } else {
            println!("  bufferDeviceAddress:    no (every buffer must fit maxStorageBufferRange)");
        }
        println!("  workgroup count max:    {:?}", d.max_compute_work_group_count);
        println!(
            "  workgroup size max:     {:?}, {} invocations",
            d.max_compute_work_group_size, d.max_compute_work_group_invocations
        );
        println!("  subgroup size:          {}", d.subgroup_size);
        println!("  push constants:         {} bytes", d.max_push_constants_size);
        println!(
            "  timestamp period:       {} ns ({} valid bits on the compute queue)",
            d.timestamp_period, d.timestamp_valid_bits
        );
        match d.compute_queue_family {
            Some(f) => println!("  compute queue family:   {f}"),
            None => println!("  compute queue family:   none (unusable)"),
        }
        match &d.ray_query_missing {
            None if d.device_type == ash::vk::PhysicalDeviceType::CPU => {
                println!("  ray queries:            yes, emulated on the CPU (--accel auto uses bvh, faster here; --accel rayquery works)")
            }
            None => println!("  ray queries:            yes (--accel auto uses them)"),
            Some(missing) => println!("  ray queries:            no, lacks {missing} (--accel auto uses bvh)"),
        }
    }
    Ok(())
}
