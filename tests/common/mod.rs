//! Shared by the GPU test binaries: one renderer per process (pipelines are slow to
//! create on lavapipe), the validation-message check, and nv-flip image comparison.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, OnceLock};

use radioray::gpu::{validation_message_count, DeviceRequest};
use radioray::render::Renderer;

static RENDERER: OnceLock<Mutex<Renderer>> = OnceLock::new();

/// The process's renderer. No Vulkan device fails the test loudly, unless
/// RADIORAY_SKIP_GPU_TESTS=1 says this machine has none (then the test returns early).
pub fn renderer() -> Option<MutexGuard<'static, Renderer>> {
    if std::env::var("RADIORAY_SKIP_GPU_TESTS").is_ok_and(|v| v == "1") {
        eprintln!("RADIORAY_SKIP_GPU_TESTS=1: skipping a GPU test");
        return None;
    }
    let renderer = RENDERER.get_or_init(|| match Renderer::new(&DeviceRequest::default()) {
        Ok(r) => Mutex::new(r),
        Err(e) => panic!(
            "GPU tests need a Vulkan device: {e}\n(run ci/setup.sh for lavapipe, or set \
             RADIORAY_SKIP_GPU_TESTS=1 to skip them on a machine without Vulkan)"
        ),
    });
    // A test that panicked while holding the renderer leaves it usable for the others.
    Some(renderer.lock().unwrap_or_else(|e| e.into_inner()))
}

/// Every validation warning or error fails the test run.
pub fn assert_no_validation_messages() {
    assert_eq!(validation_message_count(), 0, "the Vulkan validation layers reported messages (see stderr)");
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
    let bless = std::env::var("RADIORAY_BLESS").is_ok_and(|v| v == "1");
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
