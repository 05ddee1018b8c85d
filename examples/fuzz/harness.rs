//! A small mutation fuzzer for the scene parsers, on stable Rust and with no dependency
//! beyond `rand`: inputs from a corpus (the shipped scenes, tests/fuzz/corpus/), mutated
//! by a fixed-seed RNG (so a run is reproducible from its seed and count), each fed to the
//! parser under `catch_unwind`. A panic is a failure; so is an input that takes longer
//! than `HANG_SECONDS` (a watchdog thread ends the process and names the input's file).
//! On success the scene is also flattened (what a render does next), so a scene the
//! parser accepts but the flattener trips on is found too.
//!
//! Used by examples/fuzz_scene.rs and examples/fuzz_gltf.rs (long runs) and by
//! tests/fuzz_short.rs (a short run in the test suite).
#![allow(dead_code)]

use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

/// An input running longer than this is a hang (the slowest shipped scene parses in
/// milliseconds).
pub const HANG_SECONDS: u64 = 10;

/// What a run found.
#[derive(Debug, Default)]
pub struct Report {
    pub executions: u64,
    pub accepted: u64,
    pub rejected: u64,
    pub panics: Vec<PathBuf>,
    pub slowest_ms: f64,
}

/// Which parser a run drives.
#[derive(Clone, Copy, PartialEq)]
pub enum Target {
    /// The native TOML format (`parse_scene`).
    Scene,
    /// The glTF importer (`parse_gltf`), `.gltf` text and `.glb` bytes.
    Gltf,
}

pub fn repo(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

fn files_under(dir: &Path, ext: &[&str], out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files_under(&p, ext, out);
        } else if p.extension().and_then(|e| e.to_str()).is_some_and(|e| ext.contains(&e)) {
            out.push(p);
        }
    }
}

/// The corpus: for scenes every shipped scene and tests/fuzz/corpus/scene; for glTF
/// tests/fuzz/corpus/gltf. Sorted, so a seed means the same run everywhere.
pub fn corpus(target: Target) -> Vec<(PathBuf, Vec<u8>)> {
    let mut paths = Vec::new();
    match target {
        Target::Scene => {
            files_under(&repo("scenes"), &["toml"], &mut paths);
            files_under(&repo("tests/fuzz/corpus/scene"), &["toml"], &mut paths);
        }
        Target::Gltf => files_under(&repo("tests/fuzz/corpus/gltf"), &["gltf", "glb"], &mut paths),
    }
    let corpus: Vec<_> = paths.into_iter().filter_map(|p| std::fs::read(&p).ok().map(|b| (p, b))).collect();
    assert!(!corpus.is_empty(), "the fuzz corpus is empty");
    corpus
}

/// Numbers that find edges: zeros, signs, f32 and u32 limits, NaN and infinity spelled as
/// TOML and JSON may or may not accept them.
const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "1",
    "-1",
    "0.5",
    "1e-45",
    "1e-38",
    "3.4e38",
    "3.5e38",
    "1e39",
    "1e308",
    "-1e308",
    "1e-320",
    "4294967295",
    "4294967296",
    "-2147483649",
    "18446744073709551616",
    "65535",
    "65536",
    "16384",
    "16385",
    "nan",
    "inf",
    "-inf",
    "1e9",
    "1.0000001e9",
    "1e12",
    "1e18",
    "1e19",
    "7",
    "255",
    "256",
    "1e-7",
    "2e-23",
];

/// Fragments that change structure: brackets, tables, keys and values of the formats.
const FRAGMENTS: &[&str] = &[
    "[",
    "]",
    "{",
    "}",
    ",",
    "\"",
    "=",
    "\n",
    "[[objects]]\n",
    "[[include]]\nfile = \"x.gltf\"\n",
    "[render]\n",
    "[[point_lights]]\n",
    "type = \"mesh\"\n",
    "triangles = [[0, 1, 2]]\n",
    "vertices = []\n",
    "uvs = [[0, 0]]\n",
    "\"uri\": \"data:,\"",
    "\"byteOffset\": 4294967295",
    "\"count\": 0",
    "\"count\": 1000000000",
    "null",
    "true",
    "[]",
    "\"children\": [0]",
    "\"scale\": [0, 0, 0]",
    "\"matrix\": [0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]",
    "\"mode\": 5",
    "\"componentType\": 5121",
    "\"type\": \"SCALAR\"",
    "\"mesh\": 0",
    "\"source\": 0",
    "\"index\": 0",
    "\"texCoord\": 7",
    "\u{0}",
    "\u{ffff}",
    "é",
    "\\u0000",
];

/// One mutation of `input` (several stacked): bit flips, byte edits, numbers replaced by
/// edge values, fragments inserted, spans deleted, duplicated or spliced from `other`.
pub fn mutate(rng: &mut SmallRng, input: &[u8], other: &[u8]) -> Vec<u8> {
    let mut out = input.to_vec();
    let rounds = 1 + rng.gen_range(0..4);
    for _ in 0..rounds {
        let len = out.len();
        let at = if len == 0 { 0 } else { rng.gen_range(0..len) };
        match rng.gen_range(0..10) {
            0 if len > 0 => out[at] ^= 1 << rng.gen_range(0..8),
            1 if len > 0 => out[at] = rng.gen(),
            2 | 3 => {
                // Replace the number at or after `at` by an edge value.
                if let Some(start) = (at..len).find(|&i| out[i].is_ascii_digit()) {
                    let start =
                        (0..start).rev().take_while(|&i| matches!(out[i], b'-' | b'+' | b'.')).last().unwrap_or(start);
                    let end = (start..len)
                        .find(|&i| !(out[i].is_ascii_alphanumeric() || matches!(out[i], b'.' | b'-' | b'+' | b'_')))
                        .unwrap_or(len);
                    let n = NUMBERS[rng.gen_range(0..NUMBERS.len())];
                    out.splice(start..end, n.bytes());
                }
            }
            4 => {
                let f = FRAGMENTS[rng.gen_range(0..FRAGMENTS.len())];
                out.splice(at..at, f.bytes());
            }
            5 if len > 0 => {
                let n = rng.gen_range(1..=(len - at).min(64));
                out.drain(at..at + n);
            }
            6 if len > 0 => {
                // Duplicate a span (a table or an array twice).
                let n = rng.gen_range(1..=(len - at).min(256));
                let span: Vec<u8> = out[at..at + n].to_vec();
                let to = rng.gen_range(0..=len);
                out.splice(to..to, span);
            }
            7 if !other.is_empty() => {
                // Splice a span of another corpus file in.
                let from = rng.gen_range(0..other.len());
                let n = rng.gen_range(1..=(other.len() - from).min(512));
                out.splice(at..at, other[from..from + n].iter().copied());
            }
            8 if len > 0 => out.truncate(at),
            _ if len > 0 => {
                // A line removed: a missing key.
                let start = out[..at].iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
                let end = out[at..].iter().position(|&b| b == b'\n').map_or(len, |i| at + i + 1);
                out.drain(start..end);
            }
            _ => {}
        }
    }
    out
}

/// Parses one input; Ok(true) when the parser accepted it.
fn execute(target: Target, bytes: &[u8], dir: &Path) -> bool {
    let scene = match target {
        Target::Scene => {
            let Ok(text) = std::str::from_utf8(bytes) else { return false };
            radioray::scene::parse_scene(text, "fuzz.toml").ok()
        }
        Target::Gltf => radioray::scene::parse_gltf(bytes, "fuzz.gltf", dir, &Default::default()).ok().map(|(s, _)| s),
    };
    match scene {
        Some(scene) => {
            // What a render does next on the host.
            let _ = radioray::resident::arrays::scene_arrays(&scene);
            true
        }
        None => false,
    }
}

/// Runs `executions` mutated inputs from `seed`; panicking inputs are written to
/// target/fuzz-failures/. Prints a progress line every `report_every` executions (0: never).
pub fn run(target: Target, executions: u64, seed: u64, report_every: u64) -> Report {
    let corpus = corpus(target);
    let failures = repo("target/fuzz-failures");
    // The watchdog: the start time (ms since `epoch`) of the running input, and its bytes.
    let epoch = Instant::now();
    let started = Arc::new(AtomicU64::new(u64::MAX));
    let current: Arc<Mutex<Vec<u8>>> = Arc::new(Mutex::new(Vec::new()));
    {
        let (started, current, failures) = (started.clone(), current.clone(), failures.clone());
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(500));
            let s = started.load(Ordering::SeqCst);
            if s != u64::MAX && epoch.elapsed().as_millis() as u64 > s + HANG_SECONDS * 1000 {
                let _ = std::fs::create_dir_all(&failures);
                let path = failures.join("hang.bin");
                let bytes = current.lock().map(|b| b.clone()).unwrap_or_default();
                let _ = std::fs::write(&path, bytes);
                eprintln!("fuzz: HANG: an input ran over {HANG_SECONDS} s; written to {}", path.display());
                std::process::exit(2);
            }
        });
    }
    // Panics are caught and counted; the default hook's message would flood the output.
    let previous_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let dir = repo("tests/fuzz/corpus/gltf");
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut report = Report::default();
    for i in 0..executions {
        let (_, base) = &corpus[rng.gen_range(0..corpus.len())];
        let (_, other) = &corpus[rng.gen_range(0..corpus.len())];
        let input = mutate(&mut rng, base, other);
        if let Ok(mut c) = current.lock() {
            c.clone_from(&input);
        }
        let t0 = Instant::now();
        started.store(epoch.elapsed().as_millis() as u64, Ordering::SeqCst);
        let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| execute(target, &input, &dir)));
        started.store(u64::MAX, Ordering::SeqCst);
        report.slowest_ms = report.slowest_ms.max(t0.elapsed().as_secs_f64() * 1e3);
        report.executions += 1;
        match outcome {
            Ok(true) => report.accepted += 1,
            Ok(false) => report.rejected += 1,
            Err(_) => {
                let _ = std::fs::create_dir_all(&failures);
                let path = failures.join(format!("panic-{seed}-{i}.bin"));
                let _ = std::fs::write(&path, &input);
                report.panics.push(path);
            }
        }
        if report_every > 0 && (i + 1) % report_every == 0 {
            eprintln!(
                "fuzz: {} executions, {} accepted, {} rejected, {} panics, slowest {:.1} ms, {:.0} s",
                report.executions,
                report.accepted,
                report.rejected,
                report.panics.len(),
                report.slowest_ms,
                epoch.elapsed().as_secs_f64()
            );
        }
    }
    std::panic::set_hook(previous_hook);
    report
}

/// The command-line front of the examples: `[EXECUTIONS] [SEED]`.
pub fn main_for(target: Target, name: &str) {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let executions = args.first().and_then(|a| a.parse().ok()).unwrap_or(1_000_000u64);
    let seed = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1u64);
    let started = Instant::now();
    let report = run(target, executions, seed, (executions / 20).max(1));
    println!(
        "{name}: {} executions (seed {seed}) in {:.1} s: {} accepted, {} rejected, {} panics, 0 hangs (watchdog {HANG_SECONDS} s), slowest input {:.1} ms",
        report.executions,
        started.elapsed().as_secs_f64(),
        report.accepted,
        report.rejected,
        report.panics.len(),
        report.slowest_ms
    );
    for p in &report.panics {
        println!("  panic: {}", p.display());
    }
    if !report.panics.is_empty() {
        std::process::exit(1);
    }
}
