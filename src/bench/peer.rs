//! The bench's peer, Mitsuba 3: its converged references (from the cache that
//! `ci/mitsuba_references.sh` fills) as the error axis where they are present, and our
//! path tracer's own reference checked against them (`DIR/peer.csv`, `DIR/peer.md`).
//!
//! The scene is exported to `DIR/mitsuba/<scene>/` and `ci/mitsuba/render_reference.py`
//! is asked for its reference: the script alone computes the cache key (over the exported
//! files, size, spp, seed, Mitsuba's version and variant), so Rust never duplicates it.

use std::path::{Path, PathBuf};

use crate::bench::metrics;
use crate::error::Result;
use crate::image_io;
use crate::peer::{self, Mitsuba, ReferenceAnswer};
use crate::scene::Scene;

/// The seed of every Mitsuba reference.
pub const MITSUBA_SEED: u32 = 0;

/// The seed of Mitsuba's own curve in the charts: not the reference's, so that its noise
/// is independent of the reference it is judged against.
pub const MITSUBA_CURVE_SEED: u32 = 1;

/// The default cache of Mitsuba references (what ci/mitsuba_references.sh fills).
pub const DEFAULT_CACHE: &str = "target/mitsuba-references";

pub struct MitsubaReference {
    pub answer: ReferenceAnswer,
    pub pixels: Vec<[f32; 3]>,
}

impl MitsubaReference {
    pub fn label(&self) -> String {
        self.answer.label()
    }
}

/// Mitsuba's reference of a bench scene (already sized): exported to `out/mitsuba/<name>/`,
/// then read from `cache`, or with `render` rendered into it when missing. Ok(None), with
/// the reason printed, where Mitsuba cannot run or (without `render`) the cache has none.
pub fn mitsuba_reference(
    name: &str,
    scene: &Scene,
    spp: u32,
    out: &Path,
    cache: &Path,
    render: bool,
) -> Result<Option<MitsubaReference>> {
    let dir: PathBuf = out.join("mitsuba").join(name);
    for w in peer::export_to_dir(scene, &dir)? {
        eprintln!("radioray bench: warning: {w}");
    }
    let mitsuba = Mitsuba::locate();
    let answer = match mitsuba.reference(&dir, spp, MITSUBA_SEED, cache, !render) {
        Ok(a) => a,
        Err(e) => {
            println!("  {name}: no Mitsuba ({e}); judged against our path tracer");
            return Ok(None);
        }
    };
    if !answer.exists {
        println!(
            "  {name}: no {spp}-spp Mitsuba reference in {} (run ci/mitsuba_references.sh or --part mitsuba); \
             judged against our path tracer",
            cache.display()
        );
        return Ok(None);
    }
    let (w, h, pixels) = image_io::read_rgb(&answer.exr)?;
    if (w, h) != (scene.camera.width, scene.camera.height) {
        println!("  {name}: {} is {w}x{h}, not the bench's size; judged against our path tracer", answer.exr.display());
        return Ok(None);
    }
    Ok(Some(MitsubaReference { answer, pixels }))
}

/// Our path tracer's converged reference against Mitsuba's: one line of peer.csv.
#[derive(Clone, Debug, PartialEq)]
pub struct PeerRow {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub path_spp: u32,
    pub mitsuba: String,
    pub path_mean: [f64; 3],
    pub mitsuba_mean: [f64; 3],
    pub relmse: f64,
    pub flip_mean: f64,
    /// Mitsuba's render time after its warm-up (from the cache's JSON).
    pub mitsuba_wall_s: Option<f64>,
}

/// The columns of peer.csv.
pub const PEER_COLUMNS: &[&str] = &[
    "scene",
    "width",
    "height",
    "path_spp",
    "mitsuba",
    "path_mean_r",
    "path_mean_g",
    "path_mean_b",
    "mitsuba_mean_r",
    "mitsuba_mean_g",
    "mitsuba_mean_b",
    "relmse",
    "flip_mean",
    "mitsuba_wall_s",
];

/// The mean of each channel.
pub fn channel_means(pixels: &[[f32; 3]]) -> [f64; 3] {
    let mut sum = [0.0f64; 3];
    for p in pixels {
        for c in 0..3 {
            sum[c] += p[c] as f64;
        }
    }
    sum.map(|s| s / pixels.len().max(1) as f64)
}

impl PeerRow {
    pub fn new(
        scene: &str,
        width: u32,
        height: u32,
        path_spp: u32,
        path: &[[f32; 3]],
        mitsuba: &MitsubaReference,
    ) -> PeerRow {
        PeerRow {
            scene: scene.into(),
            width,
            height,
            path_spp,
            mitsuba: mitsuba.label(),
            path_mean: channel_means(path),
            mitsuba_mean: channel_means(&mitsuba.pixels),
            relmse: metrics::relmse(path, &mitsuba.pixels),
            flip_mean: metrics::flip_mean(path, &mitsuba.pixels, width, height),
            mitsuba_wall_s: mitsuba.answer.wall_seconds(),
        }
    }

    /// Our mean over Mitsuba's, less one, per channel (0 where both are 0).
    pub fn mean_deviation(&self) -> [f64; 3] {
        [0, 1, 2].map(|c| {
            let (p, m) = (self.path_mean[c], self.mitsuba_mean[c]);
            if m == 0.0 && p == 0.0 {
                0.0
            } else {
                p / m - 1.0
            }
        })
    }

    pub fn csv_line(&self) -> String {
        let mut f = vec![
            super::csv_name(&self.scene),
            self.width.to_string(),
            self.height.to_string(),
            self.path_spp.to_string(),
            self.mitsuba.clone(),
        ];
        f.extend(self.path_mean.iter().chain(&self.mitsuba_mean).map(|v| format!("{v:.6e}")));
        f.push(format!("{:.6e}", self.relmse));
        f.push(format!("{:.6e}", self.flip_mean));
        f.push(self.mitsuba_wall_s.map_or(String::new(), |s| format!("{s:.3}")));
        f.join(",")
    }
}

/// The Markdown table of peer rows.
pub fn peer_table(rows: &[PeerRow]) -> String {
    let mut md = String::from(
        "| scene | size | path spp | Mitsuba | path / Mitsuba mean − 1 (r, g, b) | relMSE | mean FLIP |\n\
         |---|---|---:|---|---|---:|---:|\n",
    );
    for r in rows {
        let d = r.mean_deviation().map(|v| format!("{:+.2} %", 100.0 * v));
        md += &format!(
            "| {} | {}x{} | {} | {} | {}, {}, {} | {:.3e} | {:.4} |\n",
            r.scene, r.width, r.height, r.path_spp, r.mitsuba, d[0], d[1], d[2], r.relmse, r.flip_mean
        );
    }
    md
}

/// One point of Mitsuba's own error-against-time curve: one line of `mitsuba_curve.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct MitsubaPoint {
    pub scene: String,
    pub spp: u32,
    pub seed: u32,
    pub width: u32,
    pub height: u32,
    /// CPU wall time of the render after Mitsuba's JIT warm-up (the median of the runs).
    pub wall_ms: f64,
    pub relmse: f64,
    pub smape: f64,
    pub flip_mean: f64,
    /// `mitsuba-<version>-<variant>`: what rendered it.
    pub mitsuba: String,
    /// What the errors are against (as bench.csv's `reference`).
    pub reference: String,
}

/// The columns of mitsuba_curve.csv (bench.csv's columns are ours: GPU passes, rays).
pub const MITSUBA_CURVE_COLUMNS: &[&str] = &[
    "scene",
    "method",
    "spp",
    "seed",
    "width",
    "height",
    "wall_ms",
    "relmse",
    "smape",
    "flip_mean",
    "mitsuba",
    "reference",
];

impl MitsubaPoint {
    pub fn metric(&self, m: super::Metric) -> f64 {
        match m {
            super::Metric::RelMse => self.relmse,
            super::Metric::Smape => self.smape,
            super::Metric::Flip => self.flip_mean,
        }
    }

    pub fn csv_line(&self) -> String {
        [
            super::csv_name(&self.scene),
            "mitsuba".into(),
            self.spp.to_string(),
            self.seed.to_string(),
            self.width.to_string(),
            self.height.to_string(),
            format!("{:.3}", self.wall_ms),
            format!("{:.6e}", self.relmse),
            format!("{:.6e}", self.smape),
            format!("{:.6e}", self.flip_mean),
            super::csv_name(&self.mitsuba),
            super::csv_name(&self.reference),
        ]
        .join(",")
    }
}

/// Mitsuba's own path integrator on the scene exported in `out/mitsuba/<name>/` (by
/// [`mitsuba_reference`]) at each of `spps`, seed [`MITSUBA_CURVE_SEED`], `runs` timed
/// renders each, cached in `cache`; its errors against `reference` (`label`).
pub fn mitsuba_curve(
    name: &str,
    out: &Path,
    spps: &[u32],
    runs: u32,
    cache: &Path,
    reference: &[[f32; 3]],
    label: &str,
    (width, height): (u32, u32),
) -> Result<Vec<MitsubaPoint>> {
    let dir = out.join("mitsuba").join(name);
    let mitsuba = Mitsuba::locate();
    let mut points = Vec::new();
    for &spp in spps {
        let answer = mitsuba.timed(&dir, spp, MITSUBA_CURVE_SEED, cache, runs)?;
        let (w, h, pixels) = image_io::read_rgb(&answer.exr)?;
        if (w, h) != (width, height) {
            return Err(crate::error::Error::Input(format!(
                "{}: {w}x{h}, not the bench's {width}x{height}",
                answer.exr.display()
            )));
        }
        let wall_s = answer
            .wall_seconds()
            .ok_or_else(|| crate::error::Error::Input(format!("{}: no wall_s", answer.json.display())))?;
        points.push(MitsubaPoint {
            scene: name.into(),
            spp,
            seed: MITSUBA_CURVE_SEED,
            width,
            height,
            wall_ms: wall_s * 1e3,
            relmse: metrics::relmse(&pixels, reference),
            smape: metrics::smape(&pixels, reference),
            flip_mean: metrics::flip_mean(&pixels, reference, width, height),
            mitsuba: format!("mitsuba-{}-{}", answer.version, answer.variant),
            reference: label.into(),
        });
    }
    Ok(points)
}
