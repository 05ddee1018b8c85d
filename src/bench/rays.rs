//! `radioray bench --part rays`: the traversal alone, in rays per second, against Mitsuba 3
//! in the same run where it is installed.
//!
//! Protocol, per scene: [`RAYS`] rays with origins uniform in the scene's bounding box and
//! directions uniform on the sphere (splitmix64 of a fixed seed), cast by
//! `shaders/bench_rays.comp` as closest-hit queries (tmax = ∞) and as any-hit queries on
//! segments of a fixed length, [`SEGMENT_FRACTION`] of the bounding box's diagonal, from the
//! origin along the direction. One warm-up dispatch (it includes the driver's compile on
//! lavapipe), then [`TIMED_RUNS`] dispatches timed by GPU timestamps: the median is reported.
//! Every run must return the same bits (hits and t), or the bench stops.
//!
//! Mitsuba rows (`accel = mitsuba`) come from `ci/mitsuba/cast_rays.py SCENE_DIR RAYS.bin
//! OUT.json` on the same rays (`RAYS.bin`: little-endian f32 origin xyz, direction xyz per
//! ray; `RAYS.json` beside it gives the count and the any-hit segment length as `maxt`),
//! after `radioray export-mitsuba SCENE -o SCENE_DIR`. Where the script, Python's
//! `mitsuba` or the exporter is missing, the bench says so and skips those rows.

use crate::gpu::constants::spec_id;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::Vec3;

use super::metrics::median;
use super::presets::SceneSpec;
use crate::bvh::{self, Aabb};
use crate::error::{Error, Result};
use crate::gpu::layout::{GpuBenchRay, GpuRayBenchParams};
use crate::gpu::pipeline::record_compute_barrier;
use crate::gpu::{shaders, AccelKind, Buffer, Timestamps};
use crate::render::frame::{self, RenderStats};
use crate::resident::arrays::scene_arrays;
use crate::resident::buffers::binding;
use crate::resident::Renderer;
use crate::scene::{self, Scene};

/// Rays per query kind and scene: 2²², the standard protocol.
pub const RAYS: usize = 1 << 22;
/// Timed dispatches after the warm-up; the median is reported.
pub const TIMED_RUNS: usize = 5;
/// Any-hit segments are this fraction of the scene's bounding-box diagonal long.
pub const SEGMENT_FRACTION: f32 = 0.25;
/// The seed of the rays (the same rays for every accel and for Mitsuba).
pub const SEED: u64 = 0x5241_5953_0000_0001;
/// Invocations per workgroup row of the dispatch (64 per group × 1024 groups).
const ROW: u32 = 64 * 1024;

/// The columns of `rays.csv`, in order.
pub const RAYS_COLUMNS: &[&str] = &["scene", "accel", "kind", "rays", "median_ms", "mrays_per_s"];

/// A query kind: the value of the kernel's BENCH_KIND constant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Closest,
    Any,
}

impl Kind {
    pub const ALL: [Kind; 2] = [Kind::Closest, Kind::Any];
    pub fn name(self) -> &'static str {
        match self {
            Kind::Closest => "closest",
            Kind::Any => "any",
        }
    }
}

/// One line of `rays.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct RaysRow {
    pub scene: String,
    /// `bvh` (the compute traversal), `rayquery`, or `mitsuba`.
    pub accel: String,
    pub kind: Kind,
    pub rays: u64,
    pub median_ms: f64,
}

impl RaysRow {
    pub fn mrays_per_s(&self) -> f64 {
        self.rays as f64 / (self.median_ms * 1e3)
    }

    pub fn csv_line(&self) -> String {
        [
            super::csv_name(&self.scene),
            self.accel.clone(),
            self.kind.name().to_string(),
            self.rays.to_string(),
            format!("{:.3}", self.median_ms),
            format!("{:.4}", self.mrays_per_s()),
        ]
        .join(",")
    }
}

/// splitmix64, as in throughput.rs: the rays must not depend on a crate's generator.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1), 24 bits.
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// The kernel's bindings: the scene's, the rays (at PROBE) and the results.
pub fn bindings() -> Vec<u32> {
    let mut b = binding::SCENE.to_vec();
    b.extend([binding::OUTPUT, binding::PROBE]);
    b
}

/// The union of the primitives' (padded) bounds.
pub fn scene_bounds(scene: &Scene) -> Aabb {
    scene_arrays(scene).primitives.iter().fold(Aabb::EMPTY, |b, p| b.union(&bvh::primitive_bounds(p)))
}

/// `n` rays: origins uniform in `bounds`, directions uniform on the unit sphere.
pub fn random_rays(bounds: &Aabb, n: usize, seed: u64) -> Vec<(Vec3, Vec3)> {
    let mut rng = SplitMix(seed);
    let extent = bounds.extent();
    (0..n)
        .map(|_| {
            let o = bounds.min + Vec3::new(rng.unit(), rng.unit(), rng.unit()) * extent;
            let z = 1.0 - 2.0 * rng.unit();
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = std::f32::consts::TAU * rng.unit();
            (o, Vec3::new(r * phi.cos(), r * phi.sin(), z))
        })
        .collect()
}

/// `RAYS.bin`: little-endian f32 origin xyz, direction xyz per ray.
pub fn rays_bin(rays: &[(Vec3, Vec3)]) -> Vec<u8> {
    let mut out = Vec::with_capacity(rays.len() * 24);
    for (o, d) in rays {
        for v in [o.x, o.y, o.z, d.x, d.y, d.z] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// A generated big mesh: a torus with bumps, 2 · 512 · 200 = 204 800 triangles, no degenerate
/// one, as a native scene file (so Mitsuba's exporter reads the same triangles).
pub fn bumpy_torus_toml() -> String {
    let (nu, nv) = (512u32, 200u32);
    let (big, small) = (1.0f32, 0.35f32);
    let mut s = String::from(
        "# Generated by `radioray bench --part rays`: a bumpy torus of 204 800 triangles (a big mesh).\n\
         [camera]\neye = [0, 2.5, -3.5]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nfov_y_deg = 45\nwidth = 256\nheight = 256\n\n\
         [materials.white]\ndiffuse = [0.7, 0.7, 0.7]\n\n\
         [materials.lamp]\nemission = [10, 10, 10]\n\n\
         [[objects]]\nname = \"lamp\"\ntype = \"quad\"\nmaterial = \"lamp\"\norigin = [-0.25, 1.5, -0.25]\nedge_u = [0.5, 0, 0]\nedge_v = [0, 0, 0.5]\n\n\
         [[objects]]\nname = \"bumpy torus\"\ntype = \"mesh\"\nmaterial = \"white\"\nvertices = [\n",
    );
    for j in 0..nv {
        for i in 0..nu {
            let u = std::f32::consts::TAU * i as f32 / nu as f32;
            let v = std::f32::consts::TAU * j as f32 / nv as f32;
            let r = small * (1.0 + 0.12 * (7.0 * u).sin() * (5.0 * v).sin());
            let (x, y, z) = ((big + r * v.cos()) * u.cos(), r * v.sin(), (big + r * v.cos()) * u.sin());
            s += &format!("[{x:.6}, {y:.6}, {z:.6}],\n");
        }
    }
    s += "]\ntriangles = [\n";
    let at = |i: u32, j: u32| (j % nv) * nu + (i % nu);
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            s += &format!("[{a}, {c}, {b}], [{a}, {d}, {c}],\n");
        }
    }
    s += "]\n";
    s
}

/// The default scenes: the built-in Cornell box, a paper scene (boxes, spheres, quads),
/// the analytic primitives (spheres, cylinders, discs) and the generated big mesh.
fn default_scenes(out: &Path) -> Result<Vec<SceneSpec>> {
    let mut scenes = vec![SceneSpec::Cornell];
    match super::presets::scenes_dir() {
        Some(dir) => {
            for f in ["paper/fig3_spheres.toml", "primitives.toml"] {
                let p = dir.join(f);
                if p.is_file() {
                    scenes.push(SceneSpec::File(p));
                } else {
                    eprintln!("radioray bench: warning: {}: missing; the rays bench goes on without it", p.display());
                }
            }
        }
        None => eprintln!("radioray bench: warning: no scenes/ folder here; the rays bench uses the built-in and generated scenes only"),
    }
    let dir = out.join("scenes");
    std::fs::create_dir_all(&dir).map_err(|e| Error::Input(format!("{}: cannot create: {e}", dir.display())))?;
    let mesh = dir.join("bumpy_torus.toml");
    std::fs::write(&mesh, bumpy_torus_toml())
        .map_err(|e| Error::Input(format!("{}: cannot write: {e}", mesh.display())))?;
    scenes.push(SceneSpec::File(mesh));
    Ok(scenes)
}

/// A scene's name, its model, and a file that holds it (for the Mitsuba exporter).
struct RaysScene {
    name: String,
    scene: Scene,
    file: PathBuf,
}

fn load(spec: &SceneSpec, out: &Path, taken: &[String]) -> Result<RaysScene> {
    let (base, scene, file) = match spec {
        SceneSpec::Cornell => {
            let file = out.join("scenes").join("cornell.toml");
            if let Some(dir) = file.parent() {
                std::fs::create_dir_all(dir)
                    .map_err(|e| Error::Input(format!("{}: cannot create: {e}", dir.display())))?;
            }
            std::fs::write(&file, super::reference::CORNELL_TEXT)
                .map_err(|e| Error::Input(format!("{}: cannot write: {e}", file.display())))?;
            ("cornell".to_string(), scene::cornell_box(), file)
        }
        SceneSpec::File(path) => {
            let stem = path.file_stem().map_or("scene".into(), |s| s.to_string_lossy().into_owned());
            let name =
                stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
            (name, scene::load_scene(path)?, path.clone())
        }
    };
    let mut name = base.clone();
    let mut k = 2;
    while taken.contains(&name) {
        name = format!("{base}-{k}");
        k += 1;
    }
    Ok(RaysScene { name, scene, file })
}

/// The rays of one scene on the GPU and on disk.
struct SceneRays {
    rays: Vec<(Vec3, Vec3)>,
    segment: f32,
    buffer: Buffer,
}

fn upload_rays(renderer: &Renderer, s: &RaysScene, count: usize) -> Result<SceneRays> {
    let bounds = scene_bounds(&s.scene);
    if bounds.is_empty() {
        return Err(Error::Input(format!("{}: the scene has no geometry to cast rays at", s.file.display())));
    }
    let segment = SEGMENT_FRACTION * bounds.extent().length();
    let rays = random_rays(&bounds, count, SEED);
    // The renderer moves a far scene to the origin (scene::recentre); the rays move with it.
    let shift = scene::recentre::far_shift(&s.scene).unwrap_or(Vec3::ZERO);
    let gpu: Vec<GpuBenchRay> = rays
        .iter()
        .map(|(o, d)| {
            let o = *o - shift;
            GpuBenchRay { origin: [o.x, o.y, o.z, f32::MAX], direction: [d.x, d.y, d.z, segment] }
        })
        .collect();
    let buffer = Buffer::storage_with(&renderer.ctx, "bench rays", &gpu)?;
    Ok(SceneRays { rays, segment, buffer })
}

/// CPU time of this process so far (all threads, lavapipe's included), in ms, where Linux's
/// /proc tells it (clock ticks of 10 ms): printed beside the GPU time, since on a loaded
/// machine a software driver's CPU time moves less than its elapsed time.
fn process_cpu_ms() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks * 10.0)
}

/// FNV-1a of the results, to check that every run returns the same bits.
fn fingerprint(words: &[u32]) -> u64 {
    words.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, w| (h ^ *w as u64).wrapping_mul(0x0100_0000_01b3))
}

/// One traversal's rows of one scene: per kind, a warm-up and [`TIMED_RUNS`] timed
/// dispatches. Returns (median ms, fraction of rays that hit, median process CPU ms) per kind.
/// The scene is prepared under `accel` (which builds the acceleration structures for
/// `rayquery`), and the kernel is that traversal's variant of bench_rays.comp.
fn cast(
    renderer: &mut Renderer,
    s: &RaysScene,
    rays: &SceneRays,
    accel: AccelKind,
) -> Result<Vec<(Kind, f64, f64, Option<f64>)>> {
    renderer.ctx.set_accel(accel)?;
    let mut stats = RenderStats::default();
    let prepared = frame::prepare(renderer, &s.scene, &mut stats)?;
    let ctx = &renderer.ctx;
    let count = rays.rays.len();
    let results = Buffer::storage(ctx, "bench results", count as u64 * 8)?;
    let push_size = std::mem::size_of::<GpuRayBenchParams>() as u32;
    let timestamps = Timestamps::new(ctx, "bench rays timestamps", 2)?;
    let params = GpuRayBenchParams { count: count as u32, row: ROW, _pad: [0; 2] };
    let groups = [ROW / 64, (count as u32).div_ceil(ROW), 1];
    let mut out = Vec::new();
    for kind in Kind::ALL {
        // The scene's primitive kinds, as every renderer kernel gets them (resident/features.rs).
        let spec = [(spec_id::PRIMITIVE_KINDS, prepared.arrays.primitive_kinds()), (spec_id::BENCH_KIND, kind as u32)];
        let kernel =
            renderer.kernels.get(&renderer.ctx, "bench_rays", shaders::BENCH_RAYS, &bindings(), push_size, &spec)?;
        let ctx = &renderer.ctx;
        let mut set = prepared.buffers.bindings();
        set.extend([(binding::OUTPUT, &results), (binding::PROBE, &rays.buffer)]);
        kernel.bind(ctx, &set)?;
        let mut times = Vec::new();
        let mut cpu = Vec::new();
        let mut first: Option<u64> = None;
        let mut hit_fraction = 0.0;
        for run in 0..=TIMED_RUNS {
            let cpu_before = process_cpu_ms();
            ctx.submit("bench rays", |device, cmd| {
                timestamps.record_reset(device, cmd);
                timestamps.record(device, cmd, 0);
                kernel.record_dispatch(device, cmd, groups, bytemuck::bytes_of(&params));
                timestamps.record(device, cmd, 1);
                record_compute_barrier(device, cmd);
            })?;
            let cpu_ms = process_cpu_ms().zip(cpu_before).map(|(a, b)| a - b);
            let ns = timestamps.elapsed_ns(ctx, 0, 1)?.ok_or_else(|| {
                Error::Gpu(format!(
                    "{}: the device has no timestamps on its compute queue; the rays bench needs them",
                    ctx.info.name
                ))
            })?;
            let words: Vec<u32> = results.read_as(ctx)?;
            let print = fingerprint(&words);
            match first {
                None => {
                    first = Some(print);
                    let hits = match kind {
                        Kind::Closest => words.chunks(2).filter(|w| w[0] != u32::MAX).count(),
                        Kind::Any => words.chunks(2).filter(|w| w[0] == 1).count(),
                    };
                    hit_fraction = hits as f64 / count as f64;
                }
                Some(f) if f != print => {
                    return Err(Error::Gpu(format!(
                        "bench rays: {} {} {}: run {run} returned other results than the warm-up; traversal must be deterministic",
                        s.name,
                        accel.name(),
                        kind.name()
                    )))
                }
                Some(_) => {}
            }
            if run > 0 {
                times.push(ns * 1e-6);
                cpu.extend(cpu_ms);
            }
        }
        let cpu = (cpu.len() == times.len()).then(|| median(&cpu));
        out.push((kind, median(&times), hit_fraction, cpu));
    }
    Ok(out)
}

/// Where the Mitsuba ray-casting script is: `ci/mitsuba/cast_rays.py` under the current
/// folder, else the source tree's.
fn mitsuba_script() -> Option<PathBuf> {
    let rel = Path::new("ci/mitsuba/cast_rays.py");
    [rel.to_path_buf(), Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)].into_iter().find(|p| p.is_file())
}

/// Why the Mitsuba rows cannot be made here, or None if they can be tried.
fn mitsuba_unavailable() -> Option<String> {
    if mitsuba_script().is_none() {
        return Some("ci/mitsuba/cast_rays.py is not in this tree".into());
    }
    // The interpreter every Mitsuba script runs with (target/mitsuba-venv where
    // ci/mitsuba_setup.sh made it), not whichever python3 is first on PATH.
    let python = crate::peer::Mitsuba::locate().python;
    match Command::new(&python).args(["-c", "import mitsuba"]).output() {
        Err(e) => Some(format!("{} cannot be run ({e})", python.display())),
        Ok(o) if !o.status.success() => {
            Some(format!("{} cannot import mitsuba (run ci/mitsuba_setup.sh)", python.display()))
        }
        Ok(_) => None,
    }
}

/// A median time in milliseconds from the script's JSON: `value` is a number (seconds if
/// `key` ends in `_s`, else milliseconds) or an object with `median_ms` or `median_s`.
fn json_ms(key: &str, value: &serde_json::Value) -> Option<f64> {
    match value {
        serde_json::Value::Number(n) => {
            let v = n.as_f64()?;
            Some(if key.ends_with("_s") || key.ends_with("_seconds") { v * 1e3 } else { v })
        }
        serde_json::Value::Object(map) => {
            let ms = map.get("median_ms").and_then(|v| v.as_f64());
            ms.or_else(|| map.get("median_s").and_then(|v| v.as_f64()).map(|s| s * 1e3))
        }
        _ => None,
    }
}

/// The closest-hit and any-hit median times (ms) in the script's JSON. Keys are matched by
/// their meaning: `closest…` or `…intersect…` for closest hit, `any…` or `…ray_test…` or
/// `…occlu…` for any hit; a plain number counts only under a time's key (`…_ms`, `…_s`,
/// `…_seconds`: not `closest_hits`), and for closest hit a `…preliminary…` time (the
/// traversal and the hit distance, as our kernel returns) wins over the full interaction.
pub fn parse_mitsuba_json(text: &str) -> std::result::Result<(Option<f64>, Option<f64>), String> {
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let map = value.as_object().ok_or("not a JSON object")?;
    let (mut closest, mut preliminary, mut any) = (None, None, None);
    for (key, v) in map {
        let k = key.to_lowercase();
        let time_key = (k.ends_with("_ms") || k.ends_with("_s") || k.ends_with("_seconds")) && !k.contains("per_s");
        if v.is_number() && !time_key {
            continue;
        }
        let Some(ms) = json_ms(&k, v) else { continue };
        if k.starts_with("closest") || k.contains("intersect") {
            if k.contains("preliminary") {
                preliminary = preliminary.or(Some(ms));
            } else {
                closest = closest.or(Some(ms));
            }
        } else if k.starts_with("any") || k.contains("ray_test") || k.contains("occlu") {
            any = any.or(Some(ms));
        }
    }
    Ok((preliminary.or(closest), any))
}

/// Mitsuba's rows for one scene, or why there are none.
fn cast_mitsuba(s: &RaysScene, rays: &SceneRays, out: &Path) -> std::result::Result<Vec<(Kind, f64)>, String> {
    let script = mitsuba_script().ok_or("ci/mitsuba/cast_rays.py is not in this tree")?;
    let dir = out.join("mitsuba");
    let scene_dir = dir.join(&s.name);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the radioray executable: {e}"))?;
    let export = Command::new(&exe)
        .arg("export-mitsuba")
        .arg(&s.file)
        .arg("-o")
        .arg(&scene_dir)
        .output()
        .map_err(|e| format!("cannot run {} export-mitsuba: {e}", exe.display()))?;
    if !export.status.success() {
        return Err(format!("radioray export-mitsuba failed: {}", String::from_utf8_lossy(&export.stderr).trim()));
    }
    let bin = dir.join("RAYS.bin");
    let meta = dir.join("RAYS.json");
    let json = dir.join(format!("{}.json", s.name));
    std::fs::write(&bin, rays_bin(&rays.rays)).map_err(|e| format!("{}: cannot write: {e}", bin.display()))?;
    let maxt = rays.segment * (1.0 - crate::bvh::reference::SHADOW_EPSILON);
    let meta_text = format!(
        "{{\"rays\": {}, \"format\": \"little-endian f32 origin xyz, unit direction xyz\", \"closest_maxt\": \"inf\", \"any_hit_maxt\": {maxt}}}\n",
        rays.rays.len()
    );
    std::fs::write(&meta, meta_text).map_err(|e| format!("{}: cannot write: {e}", meta.display()))?;
    // The any-hit segment length goes as --maxt where the script takes it.
    let python = crate::peer::Mitsuba::locate().python;
    let help = Command::new(&python)
        .arg(&script)
        .arg("--help")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned());
    let takes_maxt = help.as_deref().is_ok_and(|h| h.contains("--maxt"));
    let mut cmd = Command::new(&python);
    cmd.arg(&script).arg(&scene_dir).arg(&bin).arg(&json);
    if takes_maxt {
        cmd.arg("--maxt").arg(maxt.to_string());
    }
    let cast = cmd.output().map_err(|e| format!("cannot run {}: {e}", script.display()))?;
    let _ = std::fs::remove_file(&bin);
    if !cast.status.success() {
        return Err(format!("{} failed: {}", script.display(), String::from_utf8_lossy(&cast.stderr).trim()));
    }
    let text = std::fs::read_to_string(&json).map_err(|e| format!("{}: cannot read: {e}", json.display()))?;
    let (closest, any) = parse_mitsuba_json(&text).map_err(|e| format!("{}: {e}", json.display()))?;
    let mut rows = Vec::new();
    match closest {
        Some(ms) => rows.push((Kind::Closest, ms)),
        None => {
            eprintln!("radioray bench: {}: no closest-hit time in {}; no Mitsuba closest row", s.name, json.display())
        }
    }
    match (any, takes_maxt) {
        (Some(ms), true) => rows.push((Kind::Any, ms)),
        (Some(_), false) => eprintln!(
            "radioray bench: {}: Mitsuba any-hit row skipped: {} takes no --maxt, so its segments need not be ours ({maxt})",
            s.name,
            script.display()
        ),
        (None, _) => eprintln!("radioray bench: {}: no any-hit time in {}; no Mitsuba any row", s.name, json.display()),
    }
    Ok(rows)
}

/// `radioray bench --part rays`: every scene's rows into `DIR/rays.csv`, one printed line each.
/// `count` rays per scene and kind: [`RAYS`] is the protocol; fewer only to profile.
pub fn run(renderer: &mut Renderer, scenes: &[SceneSpec], count: usize, out: &Path) -> Result<Vec<RaysRow>> {
    let specs = if scenes.is_empty() { default_scenes(out)? } else { scenes.to_vec() };
    let mitsuba = mitsuba_unavailable();
    if let Some(why) = &mitsuba {
        println!("rays: Mitsuba rows skipped: {why}");
    }
    // The compute traversal always; ray queries where the renderer was created with them.
    let initial = renderer.ctx.accel();
    let mut accels = vec![AccelKind::Bvh];
    if renderer.ctx.ray_query_enabled() {
        accels.push(AccelKind::RayQuery);
    } else {
        let why = renderer.ctx.info.ray_query_missing.clone().unwrap_or_else(|| "--accel bvh was given".into());
        println!("rays: rayquery rows skipped: {why}");
    }
    let csv_path = out.join("rays.csv");
    let io = |e: std::io::Error| Error::Input(format!("{}: cannot write: {e}", csv_path.display()));
    let mut csv = std::fs::File::create(&csv_path).map_err(io)?;
    writeln!(csv, "{}", RAYS_COLUMNS.join(",")).map_err(io)?;
    let mut rows = Vec::new();
    let mut names = Vec::new();
    for spec in &specs {
        let s = load(spec, out, &names)?;
        names.push(s.name.clone());
        let rays = upload_rays(renderer, &s, count)?;
        println!(
            "rays: {} ({} primitives), {} rays, any-hit segments {:.4} long",
            s.name,
            scene_arrays(&s.scene).primitives.len(),
            count,
            rays.segment
        );
        let mut scene_rows: Vec<(RaysRow, String)> = Vec::new();
        for &accel in &accels {
            for (kind, ms, hits, cpu) in cast(renderer, &s, &rays, accel)? {
                let row = RaysRow {
                    scene: s.name.clone(),
                    accel: accel.name().into(),
                    kind,
                    rays: count as u64,
                    median_ms: ms,
                };
                let cpu = cpu.map_or(String::new(), |c| format!(", CPU {c:.0} ms"));
                scene_rows.push((row, format!("  ({:.1} % hit{cpu})", hits * 100.0)));
            }
        }
        if mitsuba.is_none() {
            match cast_mitsuba(&s, &rays, out) {
                Ok(m) => {
                    for (kind, ms) in m {
                        let row = RaysRow {
                            scene: s.name.clone(),
                            accel: "mitsuba".into(),
                            kind,
                            rays: count as u64,
                            median_ms: ms,
                        };
                        scene_rows.push((row, String::new()));
                    }
                }
                Err(why) => println!("rays: {}: Mitsuba rows skipped: {why}", s.name),
            }
        }
        for (row, note) in scene_rows {
            println!(
                "  {:<14} {:<9} {:<8} {} rays  {:>9.2} ms  {:>8.3} Mrays/s{}",
                row.scene,
                row.accel,
                row.kind.name(),
                row.rays,
                row.median_ms,
                row.mrays_per_s(),
                note
            );
            writeln!(csv, "{}", row.csv_line()).map_err(io)?;
            rows.push(row);
        }
        csv.flush().map_err(io)?;
    }
    renderer.ctx.set_accel(initial)?;
    println!("rays: {} rows in {}", rows.len(), csv_path.display());
    Ok(rows)
}
