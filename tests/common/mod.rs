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
use radioray::render::Renderer;

static RENDERER: OnceLock<Mutex<Option<Renderer>>> = OnceLock::new();
/// The shared renderer's validation counter, and its value when the current holder took it.
static COUNTER: OnceLock<Arc<AtomicUsize>> = OnceLock::new();
static AT_START: AtomicUsize = AtomicUsize::new(0);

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

/// Whether CI runs this (`CI=true`, as GitHub, GitLab and most runners set it): there the
/// switches that make a test pass without testing are errors.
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

/// Whether GPU tests are skipped on this machine (RADIORAY_SKIP_GPU_TESTS=1, an error
/// under CI). A skipped test is recorded in target/tmp/skipped-gpu-tests.txt, one line
/// each, so `ci/test.sh` reports how many were skipped rather than counting them passed.
pub fn gpu_tests_skipped() -> bool {
    if !switch("RADIORAY_SKIP_GPU_TESTS") {
        return false;
    }
    let test = std::thread::current().name().unwrap_or("?").to_string();
    eprintln!("RADIORAY_SKIP_GPU_TESTS=1: SKIPPED {test}");
    let log = Path::new(env!("CARGO_TARGET_TMPDIR")).join("skipped-gpu-tests.txt");
    if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(log) {
        use std::io::Write;
        let _ = writeln!(f, "{} {test}", env!("CARGO_CRATE_NAME"));
    }
    true
}

/// The process's renderer. No Vulkan device fails the test loudly, unless
/// RADIORAY_SKIP_GPU_TESTS=1 says this machine has none (then the test returns early).
pub fn renderer() -> Option<TestRenderer> {
    if gpu_tests_skipped() {
        return None;
    }
    let renderer = RENDERER.get_or_init(|| match Renderer::new(&DeviceRequest::default()) {
        Ok(r) => {
            let _ = COUNTER.set(r.ctx.validation_counter());
            // SAFETY: registering a plain function; it runs once, at exit.
            unsafe { atexit(drop_renderer_at_exit) };
            Mutex::new(Some(r))
        }
        Err(e) => panic!(
            "GPU tests need a Vulkan device: {e}\n(run ci/setup.sh for lavapipe, or set \
             RADIORAY_SKIP_GPU_TESTS=1 to skip them on a machine without Vulkan)"
        ),
    });
    // A test that panicked while holding the renderer leaves it usable for the others.
    let guard = renderer.lock().unwrap_or_else(|e| e.into_inner());
    AT_START.store(guard.as_ref().map_or(0, |r| r.ctx.validation_messages()), Ordering::SeqCst);
    Some(TestRenderer { guard })
}

/// No validation warning or error since the current test took the renderer (the guard
/// checks again when the test lets go of it; this checks at a point of the test's choice).
pub fn assert_no_validation_messages() {
    let Some(counter) = COUNTER.get() else { return };
    let new = counter.load(Ordering::SeqCst).saturating_sub(AT_START.load(Ordering::SeqCst));
    assert_eq!(new, 0, "the Vulkan validation layers reported {new} messages during this test (see stderr)");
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

/// Thresholds of the golden comparison. The renders are deterministic, so an unchanged
/// renderer on the same driver gives 0; these leave room for another CPU's LLVM code
/// generation (a few ulps moving a shadow-ray decision) but not for a visible change.
pub const GOLDEN_MEAN_FLIP: f32 = 0.01;
pub const GOLDEN_P99_FLIP: f32 = 0.1;

/// Compares an sRGB render with tests/golden/NAME.png. A missing reference fails (only
/// RADIORAY_BLESS=1 writes references); a failure writes NAME-actual.png and
/// NAME-difference.png beside it (git-ignored).
pub fn check_golden(name: &str, width: u32, height: u32, srgb: &[u8]) {
    let reference_path = repo_path(&format!("tests/golden/{name}.png"));
    let bless = switch("RADIORAY_BLESS");
    if bless {
        image::RgbImage::from_raw(width, height, srgb.to_vec())
            .expect("image size")
            .save(&reference_path)
            .expect("write reference");
        eprintln!("RADIORAY_BLESS=1: wrote {}", reference_path.display());
        return;
    }
    let reference = image::open(&reference_path)
        .unwrap_or_else(|e| {
            panic!(
                "missing golden reference {} ({e}); render it with RADIORAY_BLESS=1 cargo test and check it by eye",
                reference_path.display()
            )
        })
        .to_rgb8();
    assert_eq!(reference.dimensions(), (width, height), "{name}: reference has another size");
    let (mean, p99, map) = flip_error(reference.as_raw(), srgb, width, height);
    eprintln!("{name}: FLIP mean {mean:.5}, 99th percentile {p99:.5}");
    if mean > GOLDEN_MEAN_FLIP || p99 > GOLDEN_P99_FLIP {
        let actual = repo_path(&format!("tests/golden/{name}-actual.png"));
        let difference = repo_path(&format!("tests/golden/{name}-difference.png"));
        image::RgbImage::from_raw(width, height, srgb.to_vec()).expect("image size").save(&actual).ok();
        let diff = map.apply_color_lut(&nv_flip::magma_lut());
        image::RgbImage::from_raw(width, height, diff.to_vec()).expect("image size").save(&difference).ok();
        panic!(
            "{name}: FLIP mean {mean:.5} (limit {GOLDEN_MEAN_FLIP}), 99th percentile {p99:.5} (limit {GOLDEN_P99_FLIP}); \
             wrote {} and {}",
            actual.display(),
            difference.display()
        );
    }
}
