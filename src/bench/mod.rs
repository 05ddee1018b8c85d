//! `radioray bench`: scenes × configurations against a converged reference: Mitsuba 3's
//! where the cache has it ([`peer`]), else our path tracer's.
//! Each configuration is rendered `runs` times (median timings; the images must be
//! bit-identical), one CSV row each in `DIR/bench.csv`; error-against-time charts with the
//! Pareto front per scene and metric, `DIR/pareto.md`; then the throughput figures.
//!
//! - [`presets`]: what `quick` and `full` sweep,
//! - [`metrics`]: relMSE, SMAPE, FLIP, the median and the Pareto front,
//! - [`reference`](mod@reference): the cached path-traced references,
//! - [`peer`]: Mitsuba's references and the check of our path tracer against them,
//! - [`chart`]: the PNG charts,
//! - [`throughput`]: Mrays/s, BVH growth, pass-1 scaling,
//! - [`build`]: BVH build rates per size and thread count (`build.csv`).
//! - [`rays`]: the traversal alone in rays/s (`--part rays`), against Mitsuba where installed.

pub mod build;
pub mod chart;
pub mod metrics;
pub mod peer;
pub mod presets;
pub mod rays;
pub mod reference;
pub mod throughput;

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::ValueEnum;

use crate::error::{Error, Result};
use crate::gpu::DeviceRequest;
use crate::radiosity::RadiositySettings;
use crate::render::frame::{self, CachePolicy, FrameOptions, RenderStats};
use crate::resident::Renderer;
use crate::scene::{self, Scene};
use metrics::median;
pub use presets::{shadow_rays_name, Config, Preset, PresetName, SceneSpec};

/// What to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Part {
    /// The error sweep, the throughput figures, then the rays bench.
    All,
    /// The error sweep only (bench.csv, the charts, pareto.md).
    Sweep,
    /// The throughput figures only (throughput.csv and its charts; they include build.csv).
    Throughput,
    /// The BVH build rates only (build.csv): CPU only, no Vulkan device needed.
    Build,
    /// The traversal alone: random closest-hit and any-hit rays per second (rays.csv), with
    /// Mitsuba's on the same rays where it is installed.
    Rays,
    /// Render the Mitsuba references of the preset's scenes that the cache lacks (no GPU).
    Mitsuba,
    /// Our path tracer's reference against Mitsuba's (rendered where missing): peer.csv, peer.md.
    Peer,
}

/// `radioray bench`'s options.
#[derive(Clone, Debug, clap::Args)]
pub struct BenchArgs {
    /// `quick` (minutes on lavapipe: 64-pixel images, 1024-spp references) or `full`
    /// (256², every scene in scenes/, 4096-spp references; meant for a GPU).
    #[arg(long, value_enum, default_value_t = PresetName::Quick)]
    pub preset: PresetName,
    /// Output folder: bench.csv, the charts, pareto.md, throughput.csv, references/.
    #[arg(long, default_value = "target/bench")]
    pub out: PathBuf,
    /// Scenes to bench instead of the preset's (`builtin` is the built-in Cornell box).
    #[arg(long = "scene", value_name = "FILE", num_args = 1..)]
    pub scenes: Vec<PathBuf>,
    /// Renders per configuration (median timings), at least 3.
    #[arg(long, value_parser = clap::value_parser!(u32).range(3..))]
    pub runs: Option<u32>,
    /// Which part to run.
    #[arg(long, value_enum, default_value_t = Part::All)]
    pub part: Part,
    /// Image width instead of the preset's (the height follows each scene's aspect).
    #[arg(long)]
    pub width: Option<u32>,
    /// Our path tracer's reference spp instead of the preset's.
    #[arg(long)]
    pub reference_spp: Option<u32>,
    /// Mitsuba's reference spp instead of the preset's.
    #[arg(long)]
    pub mitsuba_spp: Option<u32>,
    /// The cache of Mitsuba references (ci/mitsuba_references.sh fills it).
    #[arg(long, value_name = "DIR", default_value = peer::DEFAULT_CACHE)]
    pub mitsuba_cache: PathBuf,
    /// Judge against our path tracer even where a Mitsuba reference exists (and draw no
    /// Mitsuba curve in the charts).
    #[arg(long)]
    pub no_mitsuba: bool,
    /// Vulkan device: an index or a name substring (see `radioray info`); also RADIORAY_DEVICE.
    #[arg(long)]
    pub device: Option<String>,
    /// Ray traversal of the renders (`--part rays` casts with `bvh` and, where the device has
    /// ray queries and this is not `bvh`, with `rayquery` too).
    #[arg(long, value_enum)]
    pub accel: Option<crate::gpu::Accel>,
    /// `--part rays`: rays per scene and query kind. The protocol is 4194304 (2^22); fewer
    /// only to profile (under callgrind, say).
    #[arg(long, default_value_t = rays::RAYS as u32, value_parser = clap::value_parser!(u32).range(1..=(1 << 24)))]
    pub rays: u32,
    /// No progress bar while a reference renders.
    #[arg(short, long)]
    pub quiet: bool,
}

/// The columns of `bench.csv`, in order.
pub const CSV_COLUMNS: &[&str] = &[
    "scene",
    "method",
    "form_factor",
    "shadow_rays",
    "sources_used",
    "indirect",
    "spp",
    "width",
    "height",
    "bvh_upload_ms",
    "pass1_ms",
    "reduction_ms",
    "pass2_ms",
    "wall_ms",
    "pipeline_ms",
    "rays",
    "mrays_per_s",
    "relmse",
    "smape",
    "flip_mean",
    "reference",
];

pub fn csv_header() -> String {
    CSV_COLUMNS.join(",")
}

/// A name made safe for an unquoted CSV field.
pub fn csv_name(s: &str) -> String {
    s.chars().map(|c| if matches!(c, ',' | '"' | '\n' | '\r') { '_' } else { c }).collect()
}

/// The error metrics of the charts and the Pareto tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    RelMse,
    Smape,
    Flip,
}

impl Metric {
    pub const ALL: [Metric; 3] = [Metric::RelMse, Metric::Smape, Metric::Flip];
    /// Used in file names.
    pub fn name(self) -> &'static str {
        match self {
            Metric::RelMse => "relmse",
            Metric::Smape => "smape",
            Metric::Flip => "flip",
        }
    }
    pub fn title(self) -> &'static str {
        match self {
            Metric::RelMse => "relMSE",
            Metric::Smape => "SMAPE",
            Metric::Flip => "mean FLIP",
        }
    }
}

/// One configuration's medians and errors: one line of `bench.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub scene: String,
    pub config: Config,
    pub sources_used: usize,
    pub width: u32,
    pub height: u32,
    /// BVH build + upload.
    pub bvh_upload_ms: f64,
    /// GPU times; None where the pass did not run (the path tracer has no pass 1) or the
    /// device has no timestamps.
    pub pass1_ms: Option<f64>,
    pub reduction_ms: Option<f64>,
    pub pass2_ms: Option<f64>,
    /// Wall time of the whole render call.
    pub wall_ms: f64,
    /// Pipeline creation, the most of any run (the first creates them, later runs reuse them).
    pub pipeline_ms: f64,
    pub rays: u64,
    pub mrays_per_s: f64,
    pub relmse: f64,
    pub smape: f64,
    pub flip_mean: f64,
    /// What the errors are against: `mitsuba-<version>-<variant>-<spp>spp` or `path-<spp>spp`.
    pub reference: String,
}

impl Row {
    /// The time the charts plot: pass 1 + reduction + pass 2 GPU time, or the wall time
    /// where the device gave no pass-2 timestamps.
    pub fn time_ms(&self) -> f64 {
        match self.pass2_ms {
            Some(p2) => self.pass1_ms.unwrap_or(0.0) + self.reduction_ms.unwrap_or(0.0) + p2,
            None => self.wall_ms,
        }
    }

    pub fn metric(&self, m: Metric) -> f64 {
        match m {
            Metric::RelMse => self.relmse,
            Metric::Smape => self.smape,
            Metric::Flip => self.flip_mean,
        }
    }

    /// The CSV fields: `-` for a setting that does not apply, empty for a time not measured.
    pub fn csv_line(&self) -> String {
        let c = &self.config;
        let ms = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.3}"));
        [
            csv_name(&self.scene),
            presets::value_name(&c.method),
            c.form_factor.as_ref().map_or("-".into(), presets::value_name),
            presets::shadow_rays_name(c.shadow_rays),
            self.sources_used.to_string(),
            c.indirect.as_ref().map_or("-".into(), presets::value_name),
            c.spp.to_string(),
            self.width.to_string(),
            self.height.to_string(),
            format!("{:.3}", self.bvh_upload_ms),
            ms(self.pass1_ms),
            ms(self.reduction_ms),
            ms(self.pass2_ms),
            format!("{:.3}", self.wall_ms),
            format!("{:.3}", self.pipeline_ms),
            self.rays.to_string(),
            format!("{:.4}", self.mrays_per_s),
            format!("{:.6e}", self.relmse),
            format!("{:.6e}", self.smape),
            format!("{:.6e}", self.flip_mean),
            csv_name(&self.reference),
        ]
        .join(",")
    }
}

/// The error for two runs of one configuration that gave different images.
pub fn nondeterministic(what: &str, run: u32, pixels: usize) -> Error {
    Error::Gpu(format!(
        "bench: {what}: run {} gave another image than run 1 ({pixels} pixels differ); renders must be bit-identical",
        run + 1
    ))
}

/// The median of the values present; None if any run had none.
fn median_opt(values: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let v: Option<Vec<f64>> = values.collect();
    v.filter(|v| !v.is_empty()).map(|v| median(&v))
}

/// A scene to bench: its name, the scene sized for the preset, and the bytes its reference key hashes.
struct BenchScene {
    name: String,
    scene: Scene,
    bytes: Vec<u8>,
}

fn load(spec: &SceneSpec, width: u32, taken: &[String]) -> Result<BenchScene> {
    let (mut name, mut scene, bytes) = match spec {
        SceneSpec::Cornell => {
            ("cornell".to_string(), scene::cornell_box(), reference::CORNELL_TEXT.as_bytes().to_vec())
        }
        SceneSpec::File(path) => {
            let bytes = std::fs::read(path)
                .map_err(|e| Error::Input(format!("{}: cannot read the scene: {e}", path.display())))?;
            let stem = path.file_stem().map_or("scene".into(), |s| s.to_string_lossy().into_owned());
            let name: String =
                stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
            (name, scene::load_scene(path)?, bytes)
        }
    };
    let base = name.clone();
    let mut k = 2;
    while taken.contains(&name) {
        name = format!("{base}-{k}");
        k += 1;
    }
    let c = &mut scene.camera;
    let height = ((width as f64 * c.height as f64 / c.width as f64).round() as u32).max(1);
    (c.width, c.height) = (width, height);
    Ok(BenchScene { name, scene, bytes })
}

/// Renders one configuration `runs` times and measures its errors against the reference.
fn measure(renderer: &mut Renderer, s: &BenchScene, config: &Config, runs: u32, reference: &Axis) -> Result<Row> {
    let mut scene = s.scene.clone();
    scene.settings.spp = config.spp;
    if let Some(f) = config.form_factor {
        scene.settings.form_factor = f;
    }
    match config.shadow_rays {
        Some(presets::AUTO_SHADOW_RAYS) => {
            scene.settings.shadow_rays = presets::AUTO_MAX_SHADOW_RAYS;
            scene.settings.adaptive_shadow_rays = true;
        }
        Some(n) => scene.settings.shadow_rays = n,
        None => {}
    }
    scene::validate(&scene)?;
    let mut radiosity = RadiositySettings::default();
    if let Some(i) = config.indirect {
        radiosity.indirect = i;
    }
    let options =
        FrameOptions { method: config.method, progress: false, radiosity, cache: CachePolicy::Off, rows: None };
    let what = format!("{} {}", s.name, config.label());
    let mut image: Option<Vec<[f32; 3]>> = None;
    let mut stats: Vec<RenderStats> = Vec::new();
    for run in 0..runs {
        let out = frame::render(renderer, &scene, &options)?;
        match &image {
            None => image = Some(out.pixels),
            Some(first) if !metrics::identical(first, &out.pixels) => {
                return Err(nondeterministic(&what, run, metrics::differing_pixels(first, &out.pixels)))
            }
            Some(_) => {}
        }
        stats.push(out.stats);
    }
    let image = image.unwrap_or_default();
    let (w, h) = (scene.camera.width, scene.camera.height);
    let of = |f: &dyn Fn(&RenderStats) -> f64| median(&stats.iter().map(f).collect::<Vec<_>>());
    Ok(Row {
        scene: s.name.clone(),
        config: *config,
        sources_used: stats[0].sources,
        width: w,
        height: h,
        bvh_upload_ms: of(&|s| s.bvh_build_ms + s.upload_ms),
        pass1_ms: median_opt(stats.iter().map(|s| s.pass1_gpu_ms)),
        reduction_ms: median_opt(stats.iter().map(|s| s.reduce_gpu_ms)),
        pass2_ms: median_opt(stats.iter().map(|s| s.pass2_gpu_ms)),
        wall_ms: of(&|s| s.total_ms),
        pipeline_ms: stats.iter().map(|s| s.pipeline_ms).fold(0.0, f64::max),
        rays: stats[0].rays,
        mrays_per_s: of(&|s| s.mrays_per_second()),
        relmse: metrics::relmse(&image, reference.pixels),
        smape: metrics::smape(&image, reference.pixels),
        flip_mean: metrics::flip_mean(&image, reference.pixels, w, h),
        reference: reference.label.clone(),
    })
}

/// The reference a scene's rows are judged against.
pub struct Axis<'a> {
    pub pixels: &'a [[f32; 3]],
    pub label: String,
}

/// The curves of one scene's grouped chart, their legend, and how many points could not be
/// drawn on log axes (a time or error that is not finite and positive).
#[derive(Clone, Debug, PartialEq)]
pub struct ChartGroups {
    pub curves: Vec<chart::Curve>,
    pub legend: chart::Legend,
    pub dropped: usize,
}

/// The colour entry of our path tracer and of Mitsuba's in a grouped chart.
pub const PATH_FAMILY: &str = "path tracer (ours)";
pub const MITSUBA_FAMILY: &str = "Mitsuba 3 path (CPU)";

/// The dashes of the form-factor estimators, in their command-line order.
const DASHES: [chart::Dash; 3] = [chart::Dash::Solid, chart::Dash::Dashed, chart::Dash::Dotted];

/// Groups one scene's rows (and Mitsuba's curve) for [`chart::grouped_chart`]: a colour per
/// method × indirect mode (RadioRay's modes, our path tracer, Mitsuba), a dash per
/// form-factor estimator, a marker per spp. RadioRay's curves join the shadow-ray counts
/// of one estimator × mode × spp; the path tracers' join their spp. Points that cannot be
/// drawn on log axes are left out and counted (with a note saying so).
pub fn chart_groups(rows: &[Row], mitsuba: &[peer::MitsubaPoint], metric: Metric) -> ChartGroups {
    use crate::radiosity::IndirectMode;
    use crate::scene::FormFactorEstimator;
    let mut legend = chart::Legend::default();
    for mode in IndirectMode::value_variants() {
        if rows.iter().any(|r| r.config.method == frame::Method::Radioray && r.config.indirect == Some(*mode)) {
            legend.colours.push(format!("RadioRay {}", presets::value_name(mode)));
        }
    }
    if rows.iter().any(|r| r.config.method == frame::Method::Path) {
        legend.colours.push(PATH_FAMILY.into());
    }
    if !mitsuba.is_empty() {
        legend.colours.push(MITSUBA_FAMILY.into());
    }
    let estimators: Vec<FormFactorEstimator> = FormFactorEstimator::value_variants()
        .iter()
        .copied()
        .filter(|f| rows.iter().any(|r| r.config.form_factor == Some(*f)))
        .collect();
    let dash_of = |f: Option<FormFactorEstimator>| {
        let i = FormFactorEstimator::value_variants().iter().position(|v| Some(*v) == f);
        i.map_or(chart::Dash::Solid, |i| DASHES[i % DASHES.len()])
    };
    if estimators.len() > 1 {
        legend.dashes = estimators.iter().map(|f| (dash_of(Some(*f)), presets::value_name(f))).collect();
    }
    let mut spps: Vec<u32> = rows.iter().map(|r| r.config.spp).chain(mitsuba.iter().map(|m| m.spp)).collect();
    spps.sort_unstable();
    spps.dedup();
    legend.markers = spps.iter().map(|s| format!("{s} spp")).collect();
    let marker_of = |spp: u32| spps.iter().position(|&s| s == spp).unwrap_or(0);
    let colour_of = |name: &str| legend.colours.iter().position(|c| c == name).unwrap_or(0);

    let mut dropped = 0;
    // (colour, dash, the curve's key, its points as (position along it, mark)).
    let mut curves: Vec<(usize, chart::Dash, String, Vec<(u32, chart::Mark)>)> = Vec::new();
    let mut add = |colour: usize, dash: chart::Dash, key: String, position: u32, x: f64, y: f64, spp: u32| {
        if !chart::drawable((x, y)) {
            dropped += 1;
            return;
        }
        let mark = chart::Mark { x, y, marker: marker_of(spp) };
        match curves.iter_mut().find(|c| c.2 == key) {
            Some(c) => c.3.push((position, mark)),
            None => curves.push((colour, dash, key, vec![(position, mark)])),
        }
    };
    for r in rows {
        let c = &r.config;
        let colour = match c.method {
            frame::Method::Path => colour_of(PATH_FAMILY),
            frame::Method::Radioray => {
                colour_of(&format!("RadioRay {}", c.indirect.as_ref().map_or("-".into(), presets::value_name)))
            }
        };
        add(colour, dash_of(c.form_factor), c.family(), c.position(), r.time_ms(), r.metric(metric), c.spp);
    }
    for m in mitsuba {
        add(colour_of(MITSUBA_FAMILY), chart::Dash::Solid, "mitsuba".into(), m.spp, m.wall_ms, m.metric(metric), m.spp);
    }
    if dropped > 0 {
        legend.notes.push(format!(
            "{dropped} point{} not drawn: a time or {} that is not finite and positive cannot go on log axes.",
            if dropped == 1 { "" } else { "s" },
            metric.title()
        ));
    }
    let curves = curves
        .into_iter()
        .map(|(colour, dash, _, mut points)| {
            points.sort_by_key(|p| p.0);
            chart::Curve { colour, dash, points: points.into_iter().map(|p| p.1).collect() }
        })
        .collect();
    ChartGroups { curves, legend, dropped }
}

/// The Markdown table of one scene's Pareto front in one metric.
pub fn pareto_table(rows: &[Row], metric: Metric) -> String {
    let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.time_ms(), r.metric(metric))).collect();
    let mut md = String::from("| configuration | time ms | relMSE | SMAPE | mean FLIP |\n|---|---:|---:|---:|---:|\n");
    for i in metrics::pareto_front(&points) {
        let r = &rows[i];
        md += &format!(
            "| {} | {:.2} | {:.4e} | {:.4} | {:.4} |\n",
            r.config.label(),
            r.time_ms(),
            r.relmse,
            r.smape,
            r.flip_mean
        );
    }
    md
}

/// The Markdown table of Mitsuba's curve (CPU wall ms, not comparable to our GPU ms as a
/// speed of the same hardware, but measured on the same machine).
pub fn mitsuba_table(points: &[peer::MitsubaPoint]) -> String {
    let mut md =
        String::from("| Mitsuba | spp | CPU wall ms | relMSE | SMAPE | mean FLIP |\n|---|---:|---:|---:|---:|---:|\n");
    for p in points {
        md += &format!(
            "| {} | {} | {:.2} | {:.4e} | {:.4} | {:.4} |\n",
            p.mitsuba, p.spp, p.wall_ms, p.relmse, p.smape, p.flip_mean
        );
    }
    md
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| Error::Input(format!("{}: cannot write: {e}", path.display())))
}

/// Where the Mitsuba references come from, for the sweep and the peer table.
struct PeerSettings<'a> {
    cache: &'a Path,
    spp: u32,
    /// Render a missing reference (else only look it up).
    render: bool,
    /// Never judge against Mitsuba.
    off: bool,
}

/// Our path tracer's reference of every scene against Mitsuba's (rendered where missing):
/// peer.csv and peer.md. Returns the rows.
fn peer_check(
    renderer: &mut Renderer,
    preset: &Preset,
    scenes: &[SceneSpec],
    out: &Path,
    peer_settings: &PeerSettings,
    quiet: bool,
) -> Result<Vec<peer::PeerRow>> {
    let mut rows = Vec::new();
    let mut names: Vec<String> = Vec::new();
    for spec in scenes {
        let s = load(spec, preset.width, &names)?;
        names.push(s.name.clone());
        let Some(mitsuba) =
            peer::mitsuba_reference(&s.name, &s.scene, peer_settings.spp, out, peer_settings.cache, true)?
        else {
            continue;
        };
        let ours =
            reference::reference(renderer, &s.scene, &s.bytes, preset.reference_spp, &out.join("references"), !quiet)?;
        let row = peer::PeerRow::new(&s.name, ours.width, ours.height, preset.reference_spp, &ours.pixels, &mitsuba);
        print_peer_row(&row);
        rows.push(row);
    }
    write_peer(out, &rows)?;
    Ok(rows)
}

fn print_peer_row(r: &peer::PeerRow) {
    let d = r.mean_deviation();
    println!(
        "  {}: path {} spp against {}: mean {:+.3} % {:+.3} % {:+.3} %, relMSE {:.3e}, FLIP {:.4}",
        r.scene,
        r.path_spp,
        r.mitsuba,
        100.0 * d[0],
        100.0 * d[1],
        100.0 * d[2],
        r.relmse,
        r.flip_mean
    );
}

fn write_peer(out: &Path, rows: &[peer::PeerRow]) -> Result<()> {
    if rows.is_empty() {
        return Ok(());
    }
    let mut csv = peer::PEER_COLUMNS.join(",") + "\n";
    for r in rows {
        csv += &(r.csv_line() + "\n");
    }
    write_file(&out.join("peer.csv"), &csv)?;
    let md = format!(
        "# Our path tracer against Mitsuba 3\n\nEach scene's converged path-traced reference (the bench's own) \
         against Mitsuba's (`ci/mitsuba/render_reference.py`, `path`, max_depth -1, rr_depth 5).\n\n{}",
        peer::peer_table(rows)
    );
    write_file(&out.join("peer.md"), &md)
}

/// The error sweep: bench.csv, the charts, pareto.md, and peer.csv / peer.md for the
/// scenes with a Mitsuba reference. Returns the rows.
fn sweep(
    renderer: &mut Renderer,
    preset: &Preset,
    scenes: &[SceneSpec],
    runs: u32,
    out: &Path,
    peer_settings: &PeerSettings,
    quiet: bool,
) -> Result<Vec<Row>> {
    let configs = preset.configurations();
    let csv_path = out.join("bench.csv");
    let io = |e: std::io::Error| Error::Input(format!("{}: cannot write: {e}", csv_path.display()));
    let mut csv = std::fs::File::create(&csv_path).map_err(io)?;
    writeln!(csv, "{}", csv_header()).map_err(io)?;
    let mut md = format!(
        "# Pareto fronts\n\n`radioray bench --preset {}` on {}. Time is pass 1 + reduction + pass 2 GPU time \
         (wall time where the device has no timestamps), the median of {runs} runs; errors against a {}-spp \
         Mitsuba 3 reference where the cache has one, else a {}-spp path-traced reference (each table says \
         which). Each table lists the configurations no other beats in both time and that table's metric.\n",
        presets::value_name(&preset.name),
        renderer.ctx.info.name,
        peer_settings.spp,
        preset.reference_spp
    );
    let curve_path = out.join("mitsuba_curve.csv");
    let mut curve_csv = peer::MITSUBA_CURVE_COLUMNS.join(",") + "\n";
    let mut all_rows = Vec::new();
    let mut peer_rows = Vec::new();
    let mut names: Vec<String> = Vec::new();
    for spec in scenes {
        let s = load(spec, preset.width, &names)?;
        names.push(s.name.clone());
        let (w, h) = (s.scene.camera.width, s.scene.camera.height);
        let reference =
            reference::reference(renderer, &s.scene, &s.bytes, preset.reference_spp, &out.join("references"), !quiet)?;
        println!(
            "{}: {w}x{h}, path-traced reference {} ({}, {:.1} s)",
            s.name,
            reference.path.display(),
            if reference.rendered { "rendered" } else { "cached" },
            reference.ms / 1e3
        );
        let mitsuba = if peer_settings.off {
            None
        } else {
            peer::mitsuba_reference(
                &s.name,
                &s.scene,
                peer_settings.spp,
                out,
                peer_settings.cache,
                peer_settings.render,
            )?
        };
        let axis = match &mitsuba {
            Some(m) => {
                println!("  judged against {} ({})", m.label(), m.answer.exr.display());
                let row = peer::PeerRow::new(&s.name, w, h, preset.reference_spp, &reference.pixels, m);
                print_peer_row(&row);
                peer_rows.push(row);
                Axis { pixels: &m.pixels, label: m.label() }
            }
            None => Axis { pixels: &reference.pixels, label: format!("path-{}spp", preset.reference_spp) },
        };
        let mut rows = Vec::new();
        for (k, config) in configs.iter().enumerate() {
            let row = measure(renderer, &s, config, runs, &axis)?;
            println!(
                "  [{:>3}/{}] {:<40} {:>9.2} ms  relMSE {:.3e}  SMAPE {:.4}  FLIP {:.4}",
                k + 1,
                configs.len(),
                config.label(),
                row.time_ms(),
                row.relmse,
                row.smape,
                row.flip_mean
            );
            writeln!(csv, "{}", row.csv_line()).map_err(io)?;
            csv.flush().map_err(io)?;
            rows.push(row);
        }
        // Mitsuba's own curve, where its reference is the error axis (so Mitsuba runs here).
        let (curve, curve_note) = match &mitsuba {
            None if peer_settings.off => (Vec::new(), "No Mitsuba curve (--no-mitsuba).".to_string()),
            None => (Vec::new(), "No Mitsuba curve: Mitsuba or its reference of this scene is missing.".to_string()),
            Some(_) => match peer::mitsuba_curve(
                &s.name,
                out,
                &preset.path_spp,
                runs,
                &out.join("mitsuba-curve"),
                axis.pixels,
                &axis.label,
                (w, h),
            ) {
                Ok(points) => {
                    for p in &points {
                        println!(
                            "  [mitsuba] path {:>4} spp seed {}  {:>9.2} ms CPU  relMSE {:.3e}  SMAPE {:.4}  FLIP {:.4}",
                            p.spp, p.seed, p.wall_ms, p.relmse, p.smape, p.flip_mean
                        );
                        curve_csv += &(p.csv_line() + "\n");
                    }
                    let note = format!(
                        "Mitsuba: its path integrator (seed {}), CPU wall time after a JIT warm-up, median of {runs}; ours: GPU time on {}, same machine.",
                        peer::MITSUBA_CURVE_SEED, renderer.ctx.info.name
                    );
                    (points, note)
                }
                Err(e) => {
                    eprintln!("radioray bench: warning: {}: no Mitsuba curve: {e}", s.name);
                    (Vec::new(), format!("No Mitsuba curve: {e}"))
                }
            },
        };
        let along = preset.shadow_rays.iter().map(|&n| shadow_rays_name(Some(n))).collect::<Vec<_>>().join(", ");
        for metric in Metric::ALL {
            let mut groups = chart_groups(&rows, &curve, metric);
            groups.legend.notes.insert(0, format!("RadioRay: a curve per form factor × indirect × spp along shadow rays ({along}); path tracers: along spp."));
            groups.legend.notes.push(curve_note.clone());
            let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.time_ms(), r.metric(metric))).collect();
            let front: Vec<(f64, f64)> = metrics::pareto_front(&points).into_iter().map(|i| points[i]).collect();
            chart::grouped_chart(
                &out.join(format!("{}-{}.png", s.name, metric.name())),
                &format!("{} {w}x{h}: {} against time (reference: {})", s.name, metric.title(), axis.label),
                if curve.is_empty() {
                    "pass 1 + reduction + pass 2 GPU ms"
                } else {
                    "ms: ours pass 1 + reduction + pass 2 GPU, Mitsuba CPU wall"
                },
                metric.title(),
                &groups.curves,
                &groups.legend,
                Some(&front),
            )?;
            md += &format!(
                "\n## {} ({w}x{h}), {}, against {}\n\n{}",
                s.name,
                metric.title(),
                axis.label,
                pareto_table(&rows, metric)
            );
        }
        if !curve.is_empty() {
            md += &format!(
                "\n## {} ({w}x{h}), Mitsuba's path integrator against {}\n\n{}",
                s.name,
                axis.label,
                mitsuba_table(&curve)
            );
        }
        all_rows.extend(rows);
    }
    write_file(&out.join("pareto.md"), &md)?;
    write_file(&curve_path, &curve_csv)?;
    write_peer(out, &peer_rows)?;
    Ok(all_rows)
}

fn create_out(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out)
        .map_err(|e| Error::Input(format!("{}: cannot create the output folder: {e}", out.display())))
}

/// `radioray bench --part build`: the BVH build rates, without a device.
fn run_build(args: &BenchArgs, preset: &Preset, started: std::time::Instant) -> Result<()> {
    let runs = args.runs.unwrap_or(preset.runs);
    create_out(&args.out)?;
    println!(
        "radioray bench --part build: {} sizes × threads {:?} × {runs} runs",
        preset.throughput.bvh_triangles.len(),
        build::thread_counts()
    );
    build::run(&preset.throughput.bvh_triangles, runs, &args.out)?;
    println!(
        "radioray bench: done in {:.0} s; results in {}",
        started.elapsed().as_secs_f64(),
        args.out.join("build.csv").display()
    );
    Ok(())
}

/// `--part mitsuba`: the Mitsuba references the cache lacks, rendered (no Vulkan needed).
fn mitsuba_references(preset: &Preset, scenes: &[SceneSpec], out: &Path, peer_settings: &PeerSettings) -> Result<()> {
    let mut names: Vec<String> = Vec::new();
    for spec in scenes {
        let s = load(spec, preset.width, &names)?;
        names.push(s.name.clone());
        let started = std::time::Instant::now();
        if let Some(m) = peer::mitsuba_reference(&s.name, &s.scene, peer_settings.spp, out, peer_settings.cache, true)?
        {
            println!(
                "{}: {}x{} {} {} ({:.1} s)",
                s.name,
                m.answer.width,
                m.answer.height,
                m.label(),
                if m.answer.rendered {
                    format!("rendered into {}", m.answer.exr.display())
                } else {
                    "in the cache".into()
                },
                started.elapsed().as_secs_f64()
            );
        }
    }
    Ok(())
}

/// `radioray bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    let started = std::time::Instant::now();
    let mut preset = Preset::new(args.preset);
    preset.width = args.width.unwrap_or(preset.width);
    preset.reference_spp = args.reference_spp.unwrap_or(preset.reference_spp);
    if args.part == Part::Build {
        return run_build(args, &preset, started);
    }
    let peer_settings = PeerSettings {
        cache: &args.mitsuba_cache,
        spp: args.mitsuba_spp.unwrap_or(preset.mitsuba_spp),
        render: matches!(args.part, Part::Mitsuba | Part::Peer),
        off: args.no_mitsuba,
    };
    let scenes: Vec<SceneSpec> = if args.scenes.is_empty() {
        preset.scenes.clone()
    } else {
        args.scenes.iter().map(|p| SceneSpec::from_arg(p)).collect()
    };
    let runs = args.runs.unwrap_or(preset.runs);
    create_out(&args.out)?;
    if args.part == Part::Mitsuba {
        mitsuba_references(&preset, &scenes, &args.out, &peer_settings)?;
        println!(
            "radioray bench: done in {:.0} s; references in {}",
            started.elapsed().as_secs_f64(),
            args.mitsuba_cache.display()
        );
        return Ok(());
    }
    // A missing font fails now, not after minutes of rendering (the rays and peer parts draw no chart).
    if !matches!(args.part, Part::Rays | Part::Peer) {
        chart::load_font()?;
    }
    let mut renderer = Renderer::new(&DeviceRequest {
        device: args.device.clone(),
        validation: false,
        accel: args.accel,
        ..Default::default()
    })?;
    println!(
        "radioray bench --preset {} on {}: {} scenes × {} configurations × {runs} runs",
        presets::value_name(&args.preset),
        renderer.ctx.info.name,
        if matches!(args.part, Part::Throughput | Part::Rays) { 0 } else { scenes.len() },
        preset.configurations().len()
    );
    if args.part == Part::Peer {
        let rows = peer_check(&mut renderer, &preset, &scenes, &args.out, &peer_settings, args.quiet)?;
        println!("peer: {} scenes in {}", rows.len(), args.out.join("peer.csv").display());
    }
    if matches!(args.part, Part::All | Part::Sweep) {
        let rows = sweep(&mut renderer, &preset, &scenes, runs, &args.out, &peer_settings, args.quiet)?;
        println!("sweep: {} rows in {}", rows.len(), args.out.join("bench.csv").display());
    }
    if matches!(args.part, Part::All | Part::Throughput) {
        throughput::run(&mut renderer, &preset.throughput, runs, &args.out)?;
    }
    if matches!(args.part, Part::All | Part::Rays) {
        // The rays bench has its own default scenes; --scene replaces them as for the sweep.
        let scenes: Vec<SceneSpec> = args.scenes.iter().map(|p| SceneSpec::from_arg(p)).collect();
        rays::run(&mut renderer, &scenes, args.rays as usize, &args.out)?;
    }
    println!("radioray bench: done in {:.0} s; results in {}", started.elapsed().as_secs_f64(), args.out.display());
    Ok(())
}
