//! Bad input at the command line and at the device's limits: a clear one-line error and
//! exit code 1, never a panic.

mod common;

use std::process::Command;

use radioray::render::frame::{render, FrameOptions};
use radioray::scene;

#[test]
fn unknown_output_extension() {
    common::input_error(&["render", "-o", "picture.bmp"], &["picture.bmp", "unknown output extension", ".png or .exr"]);
}

#[test]
fn output_in_a_missing_folder() {
    common::input_error(
        &["render", "-o", "/nonexistent-folder/x.png"],
        &["/nonexistent-folder/x.png", "does not exist"],
    );
}

#[test]
fn output_path_is_a_directory() {
    let dir = common::temp("a-folder.png");
    std::fs::create_dir_all(&dir).expect("mkdir");
    common::input_error(&["render", "-o", dir.to_str().unwrap()], &["is a directory"]);
}

#[test]
fn zero_samples_per_pixel() {
    let out = common::temp("spp0.png");
    common::input_error(&["render", "-o", out.to_str().unwrap(), "--spp", "0"], &["spp"]);
}

#[test]
fn zero_width() {
    let out = common::temp("w0.png");
    common::input_error(&["render", "-o", out.to_str().unwrap(), "--width", "0"], &["width"]);
}

#[test]
fn missing_scene_file() {
    let out = common::temp("missing.png");
    common::input_error(&["render", "no-such-scene.toml", "-o", out.to_str().unwrap()], &["no-such-scene.toml"]);
}

#[test]
fn unknown_device() {
    let out = common::temp("dev.png");
    common::input_error(
        &["render", "-o", out.to_str().unwrap(), "--device", "no-such-gpu-xyz"],
        &["no-such-gpu-xyz", "devices are"],
    );
}

#[test]
fn image_larger_than_the_storage_buffer_limit() {
    let Some(mut renderer) = common::renderer() else { return };
    let limit = renderer.ctx.info.max_storage_buffer_range as u64;
    let mut s = scene::cornell_box();
    // 16 bytes a pixel: the smallest image past the limit that validation still accepts.
    let width = 16384u64;
    let height = limit / 16 / width + 1;
    if height > 16384 {
        eprintln!("this device's maxStorageBufferRange ({limit}) holds any accepted image size; nothing to test");
        return;
    }
    s.camera.width = width as u32;
    s.camera.height = height as u32;
    scene::validate(&s).expect("size is valid");
    let err = match render(&mut renderer, &s, &FrameOptions::default()) {
        Ok(_) => panic!("a {width}x{height} image must exceed maxStorageBufferRange {limit}"),
        Err(e) => e.to_string(),
    };
    assert!(
        err.contains("pass2 radiance") && err.contains("maxStorageBufferRange") && err.contains(&limit.to_string()),
        "{err}"
    );
    common::assert_no_validation_messages();
}

#[test]
fn info_lists_a_device() {
    if common::gpu_tests_skipped() {
        return;
    }
    let out = common::radioray(&["info"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "radioray info failed: {}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("maxStorageBufferRange") && stdout.contains("subgroup size"), "{stdout}");
}

#[test]
fn no_vulkan_driver_exits_2_with_a_hint() {
    let out = Command::new(env!("CARGO_BIN_EXE_radioray"))
        .arg("info")
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .output()
        .expect("run radioray");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(stderr.contains("ci/setup.sh") && !stderr.contains("panicked"), "{stderr}");
}

#[test]
fn zero_sources() {
    let out = common::temp("sources0.png");
    common::input_error(&["render", "-o", out.to_str().unwrap(), "--sources", "0"], &["--sources 0", "at least 1"]);
}

#[test]
fn stats_print_the_shooting_order_and_the_energy_balance() {
    if common::gpu_tests_skipped() {
        return;
    }
    let png = common::temp("stats.png");
    let out = common::radioray(&[
        "render",
        "-o",
        png.to_str().unwrap(),
        "--width",
        "16",
        "--height",
        "16",
        "--spp",
        "1",
        "--stats",
        "-q",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for expected in
        ["pass 1: 1 steps", "light", "emitted", "absorbed", "escaped the scene", "in flight", "imbalance", "rho_avg"]
    {
        assert!(stdout.contains(expected), "--stats output lacks {expected:?}: {stdout}");
    }
}
