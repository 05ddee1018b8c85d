//! The radioray command line: parse, call the library, print. No rendering logic here.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use radioray::gpu::{self, DeviceRequest};
use radioray::radiosity::{IndirectMode, RadiositySettings, SourceLimit};
use radioray::render::frame::{CachePolicy, FrameOptions, Method};
use radioray::render::{frame, Renderer};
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
    /// List the Vulkan devices and the limits that matter to radioray.
    Info,
    /// Sweep scenes × configurations against path-traced references: CSV, charts, Pareto table.
    Bench(radioray::bench::BenchArgs),
    /// Write the scene (the built-in Cornell box when none is given) as a Mitsuba 3 scene:
    /// DIR/scene.xml and the meshes and textures it names.
    ExportMitsuba(ExportArgs),
}

/// The scene and the overrides every command that reads one accepts.
#[derive(Args)]
struct SceneArgs {
    /// Scene file (.toml, .gltf or .glb); without it, the built-in Cornell box.
    scene: Option<PathBuf>,
    /// glTF scenes: the camera to view from, by its camera or node name (default: the first).
    #[arg(long, value_name = "NAME")]
    camera: Option<String>,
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
}

#[derive(Args)]
struct ExportArgs {
    #[command(flatten)]
    input: SceneArgs,
    /// Output folder (created if missing): scene.xml, meshes/, textures/.
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
}

#[derive(Args)]
struct RenderArgs {
    #[command(flatten)]
    input: SceneArgs,
    /// Output image: .png (sRGB, with --exposure) or .exr (linear radiance).
    #[arg(short, long)]
    output: PathBuf,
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
    /// The indirect term of pass 2: `face` (the paper's, constant per face), `vertex`
    /// (interpolated from pass 1's sample points), `gather` (one traced bounce) or `none`.
    #[arg(long, value_enum, default_value_t = IndirectMode::Face)]
    indirect: IndirectMode,
    /// Final-gathering rays per visible diffuse point, for --indirect gather.
    #[arg(long, default_value_t = 16)]
    gather_rays: u32,
    /// Pass-1 cache file (default: SCENE's stem + .rrcache beside the scene; none for the built-in box).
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
    /// Enable the Vulkan validation layers.
    #[arg(long)]
    validation: bool,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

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
            n => n.parse::<u32>().map(ShadowRays::Fixed).map_err(|_| format!("'{n}' is not a number of rays or `auto`")),
        }
    }
}

fn main() -> ExitCode {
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
        Command::Info => info(),
        Command::Bench(args) => radioray::bench::run(&args),
        Command::ExportMitsuba(args) => export_mitsuba(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("radioray: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

/// The scene with the size, spp and seed overrides applied (not yet validated again).
fn load_input(args: &SceneArgs) -> Result<Scene> {
    let mut scene = match (&args.scene, &args.camera) {
        (Some(path), camera) if scene::is_gltf_path(path) => {
            let (scene, warnings) = scene::load_gltf(path, &scene::GltfOptions { camera: camera.clone() })?;
            for w in warnings {
                eprintln!("radioray: warning: {w}");
            }
            scene
        }
        (_, Some(_)) => {
            return Err(Error::Input("--camera selects a camera of a glTF scene (.gltf, .glb); this scene is not one".into()))
        }
        (Some(path), None) => scene::load_scene(path)?,
        (None, None) => scene::cornell_box(),
    };
    let c = &mut scene.camera;
    c.width = args.width.unwrap_or(c.width);
    c.height = args.height.unwrap_or(c.height);
    let s = &mut scene.settings;
    s.spp = args.spp.unwrap_or(s.spp);
    s.seed = args.seed.unwrap_or(s.seed);
    Ok(scene)
}

/// The scene with the command line's overrides applied, validated again as a whole.
fn scene_for(args: &RenderArgs) -> Result<Scene> {
    let mut scene = load_input(&args.input)?;
    let s = &mut scene.settings;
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
    Ok(scene)
}

fn render(args: RenderArgs) -> Result<()> {
    image_io::output_format(&args.output)?;
    let scene = scene_for(&args)?;
    let mut renderer = Renderer::new(&DeviceRequest { device: args.device.clone(), validation: args.validation })?;
    if args.gather_rays == 0 || args.gather_rays > scene::limits::MAX_SHADOW_RAYS {
        return Err(Error::Input(format!(
            "--gather-rays {}: must be 1 to {}",
            args.gather_rays,
            scene::limits::MAX_SHADOW_RAYS
        )));
    }
    if !(args.unshot_target > 0.0 && args.unshot_target < 1.0) {
        return Err(Error::Input(format!("--unshot-target {}: must be a fraction in (0, 1)", args.unshot_target)));
    }
    let cache = match (&args.cache, args.no_cache, &args.input.scene) {
        (_, true, _) => CachePolicy::Off,
        (Some(path), _, _) => CachePolicy::File(path.clone()),
        (None, false, Some(scene)) => CachePolicy::BesideScene(scene.clone()),
        (None, false, None) => CachePolicy::Off,
    };
    let options = FrameOptions {
        method: args.method,
        progress: !args.quiet,
        radiosity: RadiositySettings {
            sources: args.sources,
            unshot_target: args.unshot_target,
            indirect: args.indirect,
            gather_rays: args.gather_rays,
            ..Default::default()
        },
        cache,
    };
    let out = frame::render(&mut renderer, &scene, &options)?;
    image_io::write_image(&args.output, out.width, out.height, &out.pixels, scene.settings.exposure)?;
    let messages = gpu::validation_message_count();
    if renderer.ctx.validation && messages > 0 {
        return Err(Error::Gpu(format!("the Vulkan validation layers reported {messages} messages (above)")));
    }
    let s = &out.stats;
    if args.stats {
        if let Some(report) = &s.energy {
            print!("{}", radioray::radiosity::report::format_report(report));
        }
    }
    let ms = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.1} ms"));
    let cache = if s.cache.is_empty() { String::new() } else { format!(" ({})", s.cache) };
    let pass2 = if args.method == Method::Path { "path tracer" } else { "pass 2" };
    println!(
        "{}: {}x{} spp {} on {} | {} primitives, {} faces, {} sample points, {} sources shot, {} BVH nodes \
         (build {:.1} ms) | upload {:.1} ms, pass 1 {} GPU, reduction {} GPU{cache}, {pass2} {} GPU ({:.1} ms wall), \
         pipelines {:.0} ms | {} {pass2} rays, {:.2} Mrays/s | total {:.0} ms",
        args.output.display(),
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

fn export_mitsuba(args: ExportArgs) -> Result<()> {
    let scene = load_input(&args.input)?;
    scene::validate(&scene)?;
    for w in radioray::peer::export_to_dir(&scene, &args.output)? {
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
        println!("  maxStorageBufferRange:  {} bytes ({} MiB)", d.max_storage_buffer_range, d.max_storage_buffer_range >> 20);
        println!("  workgroup count max:    {:?}", d.max_compute_work_group_count);
        println!(
            "  workgroup size max:     {:?}, {} invocations",
            d.max_compute_work_group_size, d.max_compute_work_group_invocations
        );
        println!("  subgroup size:          {}", d.subgroup_size);
        println!("  push constants:         {} bytes", d.max_push_constants_size);
        println!("  timestamp period:       {} ns ({} valid bits on the compute queue)", d.timestamp_period, d.timestamp_valid_bits);
        match d.compute_queue_family {
            Some(f) => println!("  compute queue family:   {f}"),
            None => println!("  compute queue family:   none (unusable)"),
        }
    }
    Ok(())
}
