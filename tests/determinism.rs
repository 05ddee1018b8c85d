//! Same scene and settings, same bits: twice in one process, and in separate processes
//! with lavapipe on one thread and on its default thread count.

mod common;

use std::process::Command;

use radioray::render::frame::{render, FrameOptions};
use radioray::scene;

fn small_cornell() -> scene::Scene {
    let mut s = scene::cornell_box();
    s.camera.width = 48;
    s.camera.height = 48;
    s.settings.spp = 2;
    s.settings.shadow_rays = 4;
    s
}

#[test]
fn two_renders_are_bit_identical() {
    let Some(mut renderer) = common::renderer() else { return };
    let scene = small_cornell();
    let a = render(&mut renderer, &scene, &FrameOptions::default()).expect("render");
    let b = render(&mut renderer, &scene, &FrameOptions::default()).expect("render");
    common::assert_no_validation_messages();
    let bits = |p: &Vec<[f32; 3]>| p.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.pixels), bits(&b.pixels), "two renders of the same scene differ");
    assert_eq!(a.stats.rays, b.stats.rays);
    assert!(a.pixels.iter().flatten().any(|&c| c > 0.0), "the render is black: the test would prove nothing");
}

/// Renders the small Cornell box to EXR in a child process with extra environment.
fn render_in_process(out: &std::path::Path, env: &[(&str, &str)]) -> Vec<u32> {
    let status = Command::new(env!("CARGO_BIN_EXE_radioray"))
        .args(["render", "-o"])
        .arg(out)
        .args(["--width", "48", "--height", "48", "--spp", "2", "--shadow-rays", "4", "--quiet"])
        .envs(env.iter().copied())
        .status()
        .expect("run radioray");
    assert!(status.success(), "radioray render failed with {env:?}");
    let img = image::open(out).expect("read EXR").to_rgb32f();
    img.as_raw().iter().map(|c| c.to_bits()).collect()
}

#[test]
fn one_thread_and_default_threads_give_the_same_bits() {
    if common::gpu_tests_skipped() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("radioray-determinism-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let single = render_in_process(&dir.join("one.exr"), &[("LP_NUM_THREADS", "1")]);
    let default = render_in_process(&dir.join("default.exr"), &[]);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(single.len(), 48 * 48 * 3);
    assert!(single == default, "LP_NUM_THREADS=1 and the default thread count rendered different bits");
}
