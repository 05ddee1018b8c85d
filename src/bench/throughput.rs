//! Throughput figures, apart from the error sweep: pass-2 Mrays/s of three kinds of rays,
//! BVH build time over generated meshes (measured by [`super::build`], which also writes
//! `build.csv`), and pass-1 time against sample points × sources. Written to
//! `DIR/throughput.csv`, `throughput.png`, `bvh_growth.png`, `pass1_scaling.png`.

use std::path::Path;

use glam::Vec3;

use super::build::BuildRow;
use super::chart::{self, Series};
use super::metrics::{self, median};
use super::presets::ThroughputPreset;
use crate::error::{Error, Result};
use crate::radiosity::{IndirectMode, RadiositySettings};
use crate::render::frame::{self, CachePolicy, FrameOptions, Method, RenderStats};
use crate::resident::Renderer;
use crate::scene::{self, Camera, Material, Object, RenderSettings, Scene, Shape};

/// One line of `throughput.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct ThroughputRow {
    /// `rays`, `bvh` or `pass1`.
    pub figure: &'static str,
    pub setting: String,
    /// Rays traced, triangles built, or sample points × sources.
    pub items: u64,
    /// Median pass-2 GPU time, build time, or pass-1 GPU time (+ reduction not included).
    pub time_ms: f64,
    pub rate: f64,
    pub unit: &'static str,
    pub sah_cost: Option<f64>,
    pub sample_points: Option<usize>,
    pub sources: Option<usize>,
}

pub const THROUGHPUT_COLUMNS: &[&str] =
    &["figure", "setting", "items", "time_ms", "rate", "unit", "sah_cost", "sample_points", "sources"];

impl ThroughputRow {
    pub fn csv_line(&self) -> String {
        let opt = |v: Option<String>| v.unwrap_or_default();
        [
            self.figure.to_string(),
            super::csv_name(&self.setting),
            self.items.to_string(),
            format!("{:.3}", self.time_ms),
            format!("{:.4}", self.rate),
            self.unit.to_string(),
            opt(self.sah_cost.map(|v| format!("{v:.3}"))),
            opt(self.sample_points.map(|v| v.to_string())),
            opt(self.sources.map(|v| v.to_string())),
        ]
        .join(",")
    }
}

/// Renders `runs` times, checks the images are bit-identical, returns every run's stats.
fn repeat(
    renderer: &mut Renderer,
    scene: &Scene,
    options: &FrameOptions,
    runs: u32,
    what: &str,
) -> Result<Vec<RenderStats>> {
    let mut first: Option<Vec<[f32; 3]>> = None;
    let mut stats = Vec::new();
    for run in 0..runs {
        let out = frame::render(renderer, scene, options)?;
        match &first {
            None => first = Some(out.pixels),
            Some(f) if !metrics::identical(f, &out.pixels) => {
                return Err(super::nondeterministic(what, run, metrics::differing_pixels(f, &out.pixels)));
            }
            Some(_) => {}
        }
        stats.push(out.stats);
    }
    Ok(stats)
}

/// The built-in Cornell box at `size` with its light but nothing lighting pass 2 (primary
/// rays only), or as it is.
fn cornell(size: (u32, u32), spp: u32, lit: bool) -> Scene {
    let mut s = scene::cornell_box();
    (s.camera.width, s.camera.height) = size;
    s.settings.spp = spp;
    s.settings.max_depth = 0;
    if !lit {
        for o in &mut s.objects {
            o.source = Some(false);
        }
        s.point_lights.clear();
    }
    s
}

fn ray_rates(renderer: &mut Renderer, p: &ThroughputPreset, runs: u32) -> Result<Vec<ThroughputRow>> {
    let (w, h) = p.size;
    let mut shadow = cornell(p.size, p.spp, true);
    shadow.settings.shadow_rays = p.shadow_rays;
    let cases = [
        (format!("primary only {w}x{h} spp {}", p.spp), cornell(p.size, p.spp, false), Method::Radioray),
        (format!("primary + {} shadow rays {w}x{h} spp {}", p.shadow_rays, p.spp), shadow, Method::Radioray),
        (format!("path tracer {w}x{h} spp {}", p.path_spp), cornell(p.size, p.path_spp, true), Method::Path),
    ];
    let mut rows = Vec::new();
    for (setting, scene, method) in cases {
        let options = FrameOptions {
            method,
            progress: false,
            radiosity: RadiositySettings { indirect: IndirectMode::None, ..Default::default() },
            cache: CachePolicy::Off,
            rows: None,
        };
        let stats = repeat(renderer, &scene, &options, runs, &setting)?;
        let ms = median(&stats.iter().map(|s| s.pass2_gpu_ms.unwrap_or(s.pass2_wall_ms)).collect::<Vec<_>>());
        let rays = stats[0].rays;
        let row = ThroughputRow {
            figure: "rays",
            setting,
            items: rays,
            time_ms: ms,
            rate: rays as f64 / (ms * 1e3),
            unit: "Mrays/s",
            sah_cost: None,
            sample_points: None,
            sources: None,
        };
        println!("  {}: {} rays in {:.1} ms, {:.3} Mrays/s", row.setting, row.items, row.time_ms, row.rate);
        rows.push(row);
    }
    Ok(rows)
}

/// The generated meshes of the BVH figure (moved to [`super::build`]).
pub use super::build::random_triangles;

/// The BVH build figure: `build.csv` (every thread count, see [`super::build`]) and a
/// throughput row per size at rayon's default thread count.
fn bvh_growth(p: &ThroughputPreset, runs: u32, out: &Path) -> Result<(Vec<ThroughputRow>, Vec<BuildRow>)> {
    let builds = super::build::run(&p.bvh_triangles, runs, out)?;
    let threads = rayon::current_num_threads();
    let rows = builds
        .iter()
        .filter(|b| b.threads == threads)
        .map(|b| ThroughputRow {
            figure: "bvh",
            setting: format!("{} random triangles, {threads} threads", b.triangles),
            items: b.triangles as u64,
            time_ms: b.median_ms,
            rate: b.mtris_per_s,
            unit: "Mtriangles/s",
            sah_cost: Some(b.sah_cost),
            sample_points: None,
            sources: None,
        })
        .collect();
    Ok((rows, builds))
}

/// `k` small emissive quads facing down at y = 1 over a floor of 2·n² triangles (2 × 2 units).
pub fn pass1_scene(k: u32, n: u32, shadow_rays: u32) -> Scene {
    let materials = vec![
        Material { name: "floor".into(), diffuse: Vec3::splat(0.7), ior: 1.5, ..Default::default() },
        Material { name: "lamp".into(), emission: Vec3::splat(10.0), ior: 1.5, ..Default::default() },
    ];
    let mut vertices = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            vertices.push(Vec3::new(-1.0 + 2.0 * i as f32 / n as f32, 0.0, -1.0 + 2.0 * j as f32 / n as f32));
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            // Both front normals +y: (b − a) × (c − a) with b one step in z, c one in x.
            triangles.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
            triangles.push([at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]);
        }
    }
    let mut objects = vec![Object {
        name: "floor".into(),
        material: 0,
        shape: Shape::Mesh { vertices, triangles, uvs: vec![] },
        source: None,
    }];
    let side = (k as f32).sqrt().ceil() as u32;
    let size = 0.1;
    for l in 0..k {
        let (gx, gz) = (l % side, l / side);
        let centre = |g: u32| -0.8 + 1.6 * (g as f32 + 0.5) / side as f32;
        objects.push(Object {
            name: format!("lamp {l}"),
            material: 1,
            shape: Shape::Quad {
                origin: Vec3::new(centre(gx) - size / 2.0, 1.0, centre(gz) - size / 2.0),
                edge_u: Vec3::new(size, 0.0, 0.0),
                edge_v: Vec3::new(0.0, 0.0, size),
            },
            source: None,
        });
    }
    Scene {
        origin: format!("<generated pass-1 scene: {k} lamps over {} triangles>", 2 * n * n),
        camera: Camera {
            eye: Vec3::new(0.0, 2.0, -3.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 45.0,
            width: 16,
            height: 16,
        },
        materials,
        objects,
        point_lights: vec![],
        textures: vec![],
        views: vec![],
        settings: RenderSettings { spp: 1, shadow_rays, ..Default::default() },
    }
}

fn pass1_scaling(renderer: &mut Renderer, p: &ThroughputPreset, runs: u32) -> Result<Vec<ThroughputRow>> {
    let mut rows = Vec::new();
    for &(k, n) in &p.pass1_scenes {
        let scene = pass1_scene(k, n, p.pass1_shadow_rays);
        scene::validate(&scene)?;
        let options = FrameOptions { progress: false, cache: CachePolicy::Off, ..Default::default() };
        let mut times = Vec::new();
        let mut stats = RenderStats::default();
        for _ in 0..runs {
            // A new session each run: pass 1 runs every time (no cache).
            let mut session = crate::render::Session::new(&mut *renderer, &scene)?;
            session.solve(&scene.camera, &scene.settings, &options)?;
            stats = session.stats();
            times.push(stats.pass1_gpu_ms.unwrap_or(stats.pass1_wall_ms));
        }
        let ms = median(&times);
        let items = (stats.sample_points * stats.sources) as u64;
        let row = ThroughputRow {
            figure: "pass1",
            setting: format!("{k} lamps over {} floor triangles ({} shadow rays)", 2 * n * n, p.pass1_shadow_rays),
            items,
            time_ms: ms,
            rate: items as f64 / (ms * 1e3),
            unit: "M point-sources/s",
            sah_cost: None,
            sample_points: Some(stats.sample_points),
            sources: Some(stats.sources),
        };
        println!(
            "  pass 1, {} sources × {} sample points: {:.2} ms, {:.3} M point-sources/s",
            stats.sources, stats.sample_points, row.time_ms, row.rate
        );
        rows.push(row);
    }
    Ok(rows)
}

/// Every throughput figure; writes the CSV and the charts into `out`.
pub fn run(renderer: &mut Renderer, p: &ThroughputPreset, runs: u32, out: &Path) -> Result<Vec<ThroughputRow>> {
    println!("throughput: pass-2 rays");
    let mut rows = ray_rates(renderer, p, runs)?;
    println!("throughput: BVH builds (CPU)");
    let (bvh_rows, builds) = bvh_growth(p, runs, out)?;
    rows.extend(bvh_rows);
    println!("throughput: pass 1");
    rows.extend(pass1_scaling(renderer, p, runs)?);

    let mut csv = THROUGHPUT_COLUMNS.join(",") + "\n";
    for r in &rows {
        csv += &(r.csv_line() + "\n");
    }
    let path = out.join("throughput.csv");
    std::fs::write(&path, csv).map_err(|e| Error::Input(format!("{}: cannot write: {e}", path.display())))?;

    let bars: Vec<(String, f64)> = rows
        .iter()
        .filter(|r| r.figure == "rays")
        .map(|r| (r.setting.split(' ').take_while(|w| !w.contains('x')).collect::<Vec<_>>().join(" "), r.rate))
        .collect();
    let (w, h) = p.size;
    chart::bar_chart(
        &out.join("throughput.png"),
        &format!("Pass-2 throughput, Cornell box {w}x{h}"),
        "Mrays/s",
        &bars,
    )?;

    let mut series: Vec<Series> = Vec::new();
    for t in super::build::thread_counts() {
        let points: Vec<(f64, f64)> =
            builds.iter().filter(|b| b.threads == t).map(|b| (b.triangles as f64, b.median_ms)).collect();
        series.push(Series { name: format!("binned SAH build, {t} thread{}", if t == 1 { "" } else { "s" }), points });
    }
    if let Some(&(n0, t0)) = series.first().and_then(|s| s.points.first()) {
        let points = series[0].points.iter().map(|&(n, _)| (n, t0 * n / n0)).collect();
        series.push(Series { name: "linear in n, from the first".into(), points });
    }
    chart::log_log_chart(
        &out.join("bvh_growth.png"),
        "BVH build time (CPU, binned SAH), random small triangles",
        "triangles",
        "build ms",
        &series,
        None,
        "median of the runs",
    )?;

    let pass1: Vec<&ThroughputRow> = rows.iter().filter(|r| r.figure == "pass1").collect();
    let mut by_floor: Vec<Series> = Vec::new();
    for &(_, n) in &p.pass1_scenes {
        let name = format!("floor of {} triangles", 2 * n * n);
        if by_floor.iter().any(|s| s.name == name) {
            continue;
        }
        let points = pass1
            .iter()
            .filter(|r| r.setting.contains(&format!(" over {} floor", 2 * n * n)))
            .map(|r| (r.items as f64, r.time_ms))
            .collect();
        by_floor.push(Series { name, points });
    }
    chart::log_log_chart(
        &out.join("pass1_scaling.png"),
        &format!("Pass 1 GPU time, {} shadow rays", p.pass1_shadow_rays),
        "sample points × sources",
        "pass-1 ms",
        &by_floor,
        None,
        "one curve per floor, points along the lamps",
    )?;
    Ok(rows)
}
