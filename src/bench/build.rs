//! BVH build rates: `bvh::build` of random small triangles at each size and thread count,
//! the median of the runs, and the SAH cost of the tree (the same for every thread count:
//! the build makes the same tree whatever the pool). Written to `DIR/build.csv`.

use std::path::Path;

use glam::Vec3;

use super::metrics::median;
use crate::bvh::{self, BvhStats};
use crate::error::{Error, Result};
use crate::gpu::layout::{kind, GpuPrimitive};

/// One line of `build.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildRow {
    pub triangles: usize,
    pub threads: usize,
    pub median_ms: f64,
    pub mtris_per_s: f64,
    pub sah_cost: f64,
    /// The last run's figures (nodes, depth).
    pub stats: BvhStats,
}

pub const BUILD_COLUMNS: &[&str] = &["triangles", "threads", "median_ms", "mtris_per_s", "sah_cost"];

impl BuildRow {
    pub fn csv_line(&self) -> String {
        format!(
            "{},{},{:.3},{:.4},{:.3}",
            self.triangles, self.threads, self.median_ms, self.mtris_per_s, self.sah_cost
        )
    }
}

/// splitmix64: a tiny deterministic generator for the generated meshes.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn vec(&mut self) -> Vec3 {
        Vec3::new(self.unit(), self.unit(), self.unit())
    }
}

/// `n` random small triangles in the unit cube, each about half the mean spacing across.
pub fn random_triangles(n: usize, seed: u64) -> Vec<GpuPrimitive> {
    let mut rng = SplitMix(seed);
    let size = 0.5 / (n.max(1) as f32).cbrt();
    (0..n)
        .map(|i| {
            let a = rng.vec();
            let e1 = (rng.vec() - 0.5) * size;
            let e2 = (rng.vec() - 0.5) * size;
            let v4 = |v: Vec3| [v.x, v.y, v.z, 0.0];
            GpuPrimitive {
                p0: v4(a),
                p1: v4(e1),
                p2: v4(e2),
                kind: kind::TRIANGLE,
                material: 0,
                face: i as u32,
                object: 0,
            }
        })
        .collect()
}

/// The bench's input of `n` triangles (the seed depends on n only).
pub fn bench_triangles(n: usize) -> Vec<GpuPrimitive> {
    random_triangles(n, 0x5eed ^ n as u64)
}

/// The thread counts measured: 1, 2 and rayon's default (RAYON_NUM_THREADS, else the
/// machine's cores), each once.
pub fn thread_counts() -> Vec<usize> {
    let mut counts = vec![1, 2, rayon::current_num_threads()];
    counts.sort_unstable();
    counts.dedup();
    counts
}

/// Builds `n` triangles `runs` times in a pool of each of `threads` and returns a row per
/// thread count. The input is cloned before the clock starts (`build` takes it by value).
pub fn measure(n: usize, threads: &[usize], runs: u32) -> Result<Vec<BuildRow>> {
    let triangles = bench_triangles(n);
    let mut rows = Vec::new();
    for &t in threads {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .map_err(|e| Error::Input(format!("bench: cannot start a pool of {t} threads: {e}")))?;
        let mut seconds = Vec::new();
        let mut stats = BvhStats::default();
        for _ in 0..runs.max(1) {
            let input = triangles.clone();
            let built = pool.install(|| bvh::build(input));
            seconds.push(built.stats.build_seconds);
            stats = built.stats;
        }
        let s = median(&seconds);
        rows.push(BuildRow {
            triangles: n,
            threads: t,
            median_ms: s * 1e3,
            mtris_per_s: n as f64 / s / 1e6,
            sah_cost: stats.sah_cost as f64,
            stats,
        });
    }
    Ok(rows)
}

/// Every size × thread count; prints a line per row and writes `out/build.csv`.
pub fn run(sizes: &[usize], runs: u32, out: &Path) -> Result<Vec<BuildRow>> {
    let threads = thread_counts();
    let mut rows = Vec::new();
    for &n in sizes {
        for row in measure(n, &threads, runs)? {
            println!(
                "  BVH of {} triangles, {} thread{}: {:.1} ms (median of {runs}), {:.2} Mtriangles/s, SAH cost {:.2}, {} nodes, depth {}",
                row.triangles,
                row.threads,
                if row.threads == 1 { "" } else { "s" },
                row.median_ms,
                row.mtris_per_s,
                row.sah_cost,
                row.stats.nodes,
                row.stats.max_depth
            );
            rows.push(row);
        }
    }
    let mut csv = BUILD_COLUMNS.join(",") + "\n";
    for r in &rows {
        csv += &(r.csv_line() + "\n");
    }
    let path = out.join("build.csv");
    std::fs::write(&path, csv).map_err(|e| Error::Input(format!("{}: cannot write: {e}", path.display())))?;
    Ok(rows)
}
