//! Shared by the GPU test binaries: one renderer per process (pipelines are slow to
//! create on lavapipe), the validation-message check, and nv-flip image comparison.
//!
//! Every test that takes the renderer is checked: the guard [`TestRenderer`] fails the
//! test when the renderer's own validation counter moved while the test held it (the
//! mutex serialises the tests, so the message is that test's). The renderer is dropped
//! when the test binary exits (an `atexit` hook), so the layers' destruction-time checks
//! (objects never destroyed) run too; a message then makes the binary exit 1.
#![allow(dead_code)]

use std::ops::{Deref, DerefMut};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

use radioray::gpu::DeviceRequest;
use radioray::resident::Renderer;

static RENDERER: OnceLock<Mutex<Option<Renderer>>> = OnceLock::new();
/// The shared renderer's validation counter, and its value when the current holder took it.
static COUNTER: OnceLock<Arc<AtomicUsize>> = OnceLock::new();
static AT_START: AtomicUsize = AtomicUsize::new(0);
/// The device request the renderer was made for (Debug text: DeviceRequest has no PartialEq).
static REQUEST: OnceLock<String> = OnceLock::new();

extern "C" {
    fn atexit(callback: extern "C" fn()) -> i32;
    fn _exit(code: i32) -> !;
}

/// Runs after the test harness returns: drops the renderer (device, allocator, messenger)
/// so the validation layers check what was never destroyed. Registered after the driver
/// started its threads, so it runs before the driver's own exit hooks.
extern "C" fn drop_renderer_at_exit() {
    let Some(lock) = RENDERER.get() else { return };
    let renderer = lock.lock().unwrap_or_else(|e| e.into_inner()).take();
    let Some(renderer) = renderer else { return };
    let counter = renderer.ctx.validation_counter();
    let before = counter.load(Ordering::SeqCst);
    drop(renderer);
    let after = counter.load(Ordering::SeqCst);
    if after != before {
        eprintln!(
            "the Vulkan validation layers reported {} messages while the test renderer was destroyed (above)",
            after - before
        );
        // SAFETY: exit() is already running; _exit ends the process with this status.
        unsafe { _exit(1) };
    }
}

/// The shared renderer, held by one test; checks the renderer's validation counter when
/// the test lets go of it.
pub struct TestRenderer {
    guard: MutexGuard<'static, Option<Renderer>>,
}

impl Deref for TestRenderer {
    type Target = Renderer;
    fn deref(&self) -> &Renderer {
        self.guard.as_ref().expect("the test renderer was already dropped (at exit)")
    }
}

impl DerefMut for TestRenderer {
    fn deref_mut(&mut self) -> &mut Renderer {
        self.guard.as_mut().expect("the test renderer was already dropped (at exit)")
    }
}

impl Drop for TestRenderer {
    fn drop(&mut self) {
        let Some(renderer) = self.guard.as_ref() else { return };
        let (now, start) = (renderer.ctx.validation_messages(), AT_START.load(Ordering::SeqCst));
        if now != start && !std::thread::panicking() {
            panic!("the Vulkan validation layers reported {} messages during this test (see stderr)", now - start);
        }
    }
}

/// Whether CI runs this (`CI=true`: `.ci/run` exports it, as GitHub, GitLab and most
/// runners do): there the switches that make a test pass without testing are errors.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "0" && v != "false")
}

/// Panics when `variable=1` is set under CI; else says whether it is set.
fn switch(variable: &str) -> bool {
    let set = std::env::var(variable).is_ok_and(|v| v == "1");
    if set && in_ci() {
        panic!("{variable}=1 under CI=true: it would make tests pass without testing; unset it");
    }
    set
}

/// What a machine may lack, each with the one switch that skips the tests needing it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Skip {
    /// A Vulkan device.
    Gpu,
    /// Mitsuba 3 (ci/mitsuba_setup.sh).
    Mitsuba,
    /// A device with VK_KHR_ray_query (Mesa 25's lavapipe has it).
    RayQuery,
}

impl Skip {
    pub const ALL: [Skip; 3] = [Skip::Gpu, Skip::Mitsuba, Skip::RayQuery];

    pub fn variable(self) -> &'static str {
        match self {
            Skip::Gpu => "RADIORAY_SKIP_GPU_TESTS",
            Skip::Mitsuba => "RADIORAY_SKIP_MITSUBA_TESTS",
            Skip::RayQuery => "RADIORAY_SKIP_RAYQUERY_TESTS",
        }
    }
}

/// The file every skipped test is recorded in, one line each, so `ci/test.sh` counts the
/// skipped tests in its summary rather than counting them passed.
/// (RADIORAY_SKIP_LOG moves it: the guard's own tests skip in child processes that must
/// not count in the summary.)
pub fn skip_log() -> PathBuf {
    std::env::var_os("RADIORAY_SKIP_LOG")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_TARGET_TMPDIR")).join("skipped-tests.txt"))
}

/// The one guard of every skip: whether this machine's tests needing `what` are skipped
/// (its switch set to 1). Under CI a set switch panics; a skip is logged on stderr and in
/// [`skip_log`]. A test that gets `true` returns without testing.
pub fn skipped(what: Skip) -> bool {
    if !switch(what.variable()) {
        return false;
    }
    let test = std::thread::current().name().unwrap_or("?").to_string();
    eprintln!("{}=1: SKIPPED {test}", what.variable());
    if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(skip_log()) {
        use std::io::Write;
        let _ = writeln!(f, "{} {} {test}", what.variable(), env!("CARGO_CRATE_NAME"));
    }
    true
}

/// Whether GPU tests are skipped on this machine (RADIORAY_SKIP_GPU_TESTS=1).
pub fn gpu_tests_skipped() -> bool {
    skipped(Skip::Gpu)
}

/// The process's renderer. No Vulkan device fails the test loudly, unless
/// RADIORAY_SKIP_GPU_TESTS=1 says this machine has none (then the test returns early).
pub fn renderer() -> Option<TestRenderer> {
    renderer_for(
        &DeviceRequest::default(),
        "GPU tests need a Vulkan device (run ci/setup.sh for lavapipe, or set RADIORAY_SKIP_GPU_TESTS=1 to skip \
         them on a machine without Vulkan)",
    )
}

/// The process's renderer, made on first use for `request`: one renderer per test binary,
/// so every test of a binary asks for the same device (another request panics). No such
/// device panics with the device's error and `needs` (what the tests need, what to do).
pub fn renderer_for(request: &DeviceRequest, needs: &str) -> Option<TestRenderer> {
    if gpu_tests_skipped() {
        return None;
    }
    let asked = format!("{request:?}");
    let renderer = RENDERER.get_or_init(|| match Renderer::new(request) {
        Ok(r) => {
            let _ = COUNTER.set(r.ctx.validation_counter());
            let _ = REQUEST.set(asked.clone());
            // SAFETY: registering a plain function; it runs once, at exit.
            unsafe { atexit(drop_renderer_at_exit) };
            Mutex::new(Some(r))
        }
        Err(e) => panic!("{needs}: {e}"),
    });
    let made_for = REQUEST.get().map(String::as_str).unwrap_or("");
    assert_eq!(made_for, asked, "this test binary's renderer was made for another device request");
    // A test that panicked while holding the renderer leaves it usable for the others.
    let guard = renderer.lock().unwrap_or_else(|e| e.into_inner());
    AT_START.store(guard.as_ref().map_or(0, |r| r.ctx.validation_messages()), Ordering::SeqCst);
    Some(TestRenderer { guard })
}

/// No validation warning or error since the current test took the renderer (the guard
/// checks again when the test lets go of it; this checks at a point of the test's choice).
/// Without the shared renderer there is nothing counted, and that fails: a check that
/// cannot see messages must not pass.
pub fn assert_no_validation_messages() {
    let counter = COUNTER.get().expect(
        "assert_no_validation_messages: this process has no test renderer (common::renderer()), so no \
         validation message is counted",
    );
    let new = counter.load(Ordering::SeqCst).saturating_sub(AT_START.load(Ordering::SeqCst));
    assert_eq!(new, 0, "the Vulkan validation layers reported {new} messages during this test (see stderr)");
}

/// Takes the validation messages reported so far as this test's own deliberate ones (a
/// canary's), so the guard does not fail the test for them.
pub fn accept_deliberate_messages() {
    let counter = COUNTER.get().expect("accept_deliberate_messages: this process has no test renderer");
    AT_START.store(counter.load(Ordering::SeqCst), Ordering::SeqCst);
}

/// Whether the validation layers run with `feature` (one of VK_LAYER_ENABLES's names, which
/// ci/test.sh sets for its synchronization and GPU-assisted runs).
pub fn layer_feature(feature: &str) -> bool {
    std::env::var("VK_LAYER_ENABLES").is_ok_and(|v| v.split([':', ',']).any(|f| f == feature))
}

/// `name` in this test binary's scratch folder (one per binary and process, under the
/// system's temporary folder).
pub fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("radioray-{}-{}", env!("CARGO_CRATE_NAME"), std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

/// The radioray binary run with `args`.
pub fn radioray(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_radioray")).args(args).output().expect("run radioray")
}

/// radioray with `args` must succeed; its standard output.
pub fn ok(args: &[&str]) -> String {
    let out = radioray(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// radioray with `args` must fail as bad input (exit 1, no panic), naming each of `expected`.
pub fn input_error(args: &[&str], expected: &[&str]) {
    let out = radioray(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: want exit code 1, got {:?}; stderr: {stderr}", out.status.code());
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    for e in expected {
        assert!(stderr.contains(e), "{args:?}: stderr should mention {e:?}: {stderr}");
    }
}

pub fn repo_path(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// Mean and 99th-percentile LDR FLIP between two sRGB 8-bit images of the same size.
pub fn flip_error(reference: &[u8], test: &[u8], width: u32, height: u32) -> (f32, f32, nv_flip::FlipImageFloat) {
    let r = nv_flip::FlipImageRgb8::with_data(width, height, reference);
    let t = nv_flip::FlipImageRgb8::with_data(width, height, test);
    let map = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let mut pool = nv_flip::FlipPool::from_image(&map);
    (pool.mean(), pool.get_percentile(0.99, true), map)
}

/// Thresholds of the golden comparison, in linear radiance (the references are float EXR)
/// and in FLIP. The renders are deterministic: an unchanged renderer on the pinned driver
/// gives 0 on every one (measured), so the limits sit just above that, where a localised
/// error fails (a leak or a missing thin object over 9 pixels of a 128² image; the planted
/// defects in tests/golden.rs show it) and a uniform 0.1 % shift fails the channel means.
/// Each channel's image mean, relative.
pub const GOLDEN_MEAN_RELATIVE: f64 = 5e-4;
/// A pixel is off when a channel differs by more than this share of the reference pixel
/// (plus 1 % of the image mean, so black pixels are not judged by their rounding)...
pub const GOLDEN_PIXEL_RELATIVE: f64 = 0.1;
/// ... and at most this share of the pixels may be off.
pub const GOLDEN_PIXELS_OFF: f64 = 5e-4;
pub const GOLDEN_MEAN_FLIP: f32 = 0.002;
pub const GOLDEN_P99_FLIP: f32 = 0.05;

/// What comparing a render with its golden found: each limit broken, the summary line, and
/// the FLIP map (for the difference image).
pub struct GoldenVerdict {
    pub failures: Vec<String>,
    pub summary: String,
    pub map: nv_flip::FlipImageFloat,
}

/// Compares linear `pixels` with the linear `reference` of the same size: the channel
/// means, the pixels (relative), and FLIP of their sRGB at `exposure`.
pub fn golden_verdict(
    width: u32,
    height: u32,
    pixels: &[[f32; 3]],
    reference: &[[f32; 3]],
    exposure: f32,
) -> GoldenVerdict {
    let mut failures = Vec::new();
    if pixels.iter().flatten().any(|c| !c.is_finite()) {
        failures.push("non-finite pixels".to_string());
    }
    let n = pixels.len() as f64;
    let mut means = [[0.0f64; 2]; 3];
    for (a, b) in pixels.iter().zip(reference) {
        for c in 0..3 {
            means[c][0] += a[c] as f64 / n;
            means[c][1] += b[c] as f64 / n;
        }
    }
    for (c, [ours, theirs]) in means.iter().enumerate() {
        let relative = (ours - theirs).abs() / theirs.abs().max(1e-12);
        if relative > GOLDEN_MEAN_RELATIVE && (ours - theirs).abs() > 1e-9 {
            failures.push(format!(
                "channel {c} mean {ours:.6} against {theirs:.6} ({:+.3} %, limit {} %)",
                100.0 * (ours / theirs - 1.0),
                100.0 * GOLDEN_MEAN_RELATIVE
            ));
        }
    }
    let floor = 0.01 * (means[0][1] + means[1][1] + means[2][1]) / 3.0;
    let off = pixels
        .iter()
        .zip(reference)
        .filter(|(a, b)| {
            (0..3).any(|c| ((a[c] - b[c]).abs() as f64) > GOLDEN_PIXEL_RELATIVE * (b[c].abs() as f64 + floor))
        })
        .count();
    if off as f64 > GOLDEN_PIXELS_OFF * n {
        failures.push(format!(
            "{off} pixels differ by more than {} % (limit {} of {})",
            100.0 * GOLDEN_PIXEL_RELATIVE,
            (GOLDEN_PIXELS_OFF * n) as usize,
            pixels.len()
        ));
    }
    let srgb = radioray::image_io::to_srgb8(pixels, exposure);
    let (mean, p99, map) = flip_error(&radioray::image_io::to_srgb8(reference, exposure), &srgb, width, height);
    if mean > GOLDEN_MEAN_FLIP || p99 > GOLDEN_P99_FLIP {
        failures.push(format!(
            "FLIP mean {mean:.5} (limit {GOLDEN_MEAN_FLIP}), 99th percentile {p99:.5} (limit {GOLDEN_P99_FLIP})"
        ));
    }
    let summary = format!(
        "means {:+.4} % {:+.4} % {:+.4} %, {off} pixels off, FLIP mean {mean:.5}, 99th percentile {p99:.5}",
        100.0 * (means[0][0] / means[0][1].max(1e-12) - 1.0),
        100.0 * (means[1][0] / means[1][1].max(1e-12) - 1.0),
        100.0 * (means[2][0] / means[2][1].max(1e-12) - 1.0)
    );
    GoldenVerdict { failures, summary, map }
}

/// tests/golden/NAME.exr (linear float RGB).
pub fn read_golden(name: &str) -> (u32, u32, Vec<[f32; 3]>) {
    let reference_path = repo_path(&format!("tests/golden/{name}.exr"));
    radioray::image_io::read_rgb(&reference_path).unwrap_or_else(|e| {
        panic!(
            "missing golden reference {} ({e}); render it with RADIORAY_BLESS=1 cargo test and check it by eye",
            reference_path.display()
        )
    })
}

/// Compares a linear render with tests/golden/NAME.exr ([`golden_verdict`]). A missing
/// reference fails (only RADIORAY_BLESS=1 writes references); a failure writes
/// NAME-actual.exr and NAME-difference.png (the FLIP map) beside it (git-ignored).
pub fn check_golden(name: &str, width: u32, height: u32, pixels: &[[f32; 3]], exposure: f32) {
    assert!(pixels.iter().flatten().all(|c| c.is_finite()), "{name}: non-finite pixels");
    let reference_path = repo_path(&format!("tests/golden/{name}.exr"));
    if switch("RADIORAY_BLESS") {
        radioray::image_io::write_image(&reference_path, width, height, pixels, 0.0).expect("write reference");
        eprintln!("RADIORAY_BLESS=1: wrote {}", reference_path.display());
        return;
    }
    let (w, h, reference) = read_golden(name);
    assert_eq!((w, h), (width, height), "{name}: reference has another size");
    let verdict = golden_verdict(width, height, pixels, &reference, exposure);
    eprintln!("{name}: {}", verdict.summary);
    if !verdict.failures.is_empty() {
        let actual = repo_path(&format!("tests/golden/{name}-actual.exr"));
        let difference = repo_path(&format!("tests/golden/{name}-difference.png"));
        radioray::image_io::write_image(&actual, width, height, pixels, 0.0).ok();
        let diff = verdict.map.apply_color_lut(&nv_flip::magma_lut());
        image::RgbImage::from_raw(width, height, diff.to_vec()).expect("image size").save(&difference).ok();
        panic!(
            "{name} differs from its golden:\n{}\nwrote {} and {}",
            verdict.failures.join("\n"),
            actual.display(),
            difference.display()
        );
    }
}
