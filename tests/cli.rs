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
fn adaptive_refuses_to_lose_the_point_lights_caustics() {
    if common::gpu_tests_skipped() {
        return;
    }
    let out = common::temp("adaptive-no-map.png");
    let scene = common::repo_path("scenes/caustics.toml");
    common::input_error(
        &[
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            "16",
            "--height",
            "16",
            "--no-cache",
            "--indirect",
            "adaptive",
            "--no-caustic-map",
        ],
        &["caustics.toml", "--indirect adaptive", "caustic map", "drop --no-caustic-map"],
    );
    assert!(!out.exists(), "a refused render wrote {}", out.display());
}

#[test]
fn time_budget_chooses_the_spp_and_says_so() {
    if common::gpu_tests_skipped() {
        return;
    }
    let out = common::temp("budget.png");
    let o = out.to_str().unwrap();
    let stdout =
        common::ok(&["render", "-o", o, "--width", "24", "--height", "24", "--time-budget", "400", "-q", "--no-cache"]);
    let line = stdout.lines().find(|l| l.starts_with("time budget 400 ms:")).unwrap_or_else(|| panic!("{stdout}"));
    for part in ["pass 1", "pilot", "per spp", "--spp ", "predicted noise relMSE", "rendered", "spent", "x the budget"]
    {
        assert!(line.contains(part), "{part:?} missing: {line}");
    }
    // The render line says the spp of the two frames (half the plan, then what fit).
    let planned: u32 =
        line.split("--spp ").nth(1).and_then(|t| t.split_whitespace().next()?.parse().ok()).expect("spp");
    let frames: Vec<u32> = line
        .split("rendered ")
        .nth(1)
        .expect("rendered")
        .split(" spp")
        .next()
        .unwrap()
        .split(" + ")
        .map(|n| n.parse().expect("a count"))
        .collect();
    assert_eq!(frames[0], planned.div_ceil(2), "the first frame is half the plan: {line}");
    assert!(stdout.contains(&format!("spp {} on", frames[0] + frames[1])), "{stdout}");
    assert!(out.exists());
    for (args, want) in [
        (vec!["--time-budget", "0"], "--time-budget 0"),
        (vec!["--time-budget", "-5"], "-5"),
        (vec!["--time-budget", "100", "--spp", "4"], "--spp"),
        (vec!["--time-budget", "100", "--tile", "0/2"], "--tile"),
    ] {
        let mut all = vec!["render", "-o", o];
        all.extend(args);
        common::input_error(&all, &[want]);
    }
}

/// Output piped into a reader that is gone (`radioray render ... | head -1`) ends the process
/// without a panic, the image written first.
#[test]
fn a_closed_stdout_ends_the_render_quietly() {
    if common::gpu_tests_skipped() {
        return;
    }
    let out = common::temp("closed-stdout.png");
    let _ = std::fs::remove_file(&out);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_radioray"))
        .args(["render", "-q", "--width", "16", "--height", "16", "--spp", "1", "--no-cache", "-o"])
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run radioray");
    drop(child.stdout.take()); // the reader goes away before the summary line
    let run = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!stderr.contains("panicked"), "a closed stdout made radioray panic: {stderr}");
    assert_ne!(run.status.code(), Some(101), "exit 101 is a panic: {stderr}");
    assert!(out.exists(), "the image is written before the summary");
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

/// radioray with `args` and `env`, killed (and the test failed) if it runs past `limit`.
fn run_with_deadline(args: &[&str], env: &[(&str, &str)], limit: std::time::Duration) -> std::process::Output {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_radioray"))
        .args(args)
        .envs(env.iter().copied())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run radioray");
    let started = std::time::Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if started.elapsed() > limit {
            let _ = child.kill();
            panic!("{args:?} did not end within {limit:?}: a hang");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child.wait_with_output().expect("output")
}

/// A timed-out submission leaves the driver's threads running it. The process must still
/// end with exit code 3, never a crash: returning from `main` ran the C exit handlers under
/// those threads and died of SIGSEGV in about 1 of 15 such renders on lavapipe under load,
/// so several renders run side by side here, each of which must exit 3.
#[test]
fn a_submission_that_times_out_exits_3_saying_so_and_writes_nothing() {
    if common::gpu_tests_skipped() {
        return;
    }
    const RENDERS: usize = 12;
    let outs: Vec<_> = (0..RENDERS).map(|i| common::temp(&format!("timed_out_{i}.png"))).collect();
    let results: Vec<_> = std::thread::scope(|scope| {
        let runs: Vec<_> = outs
            .iter()
            .map(|out| {
                scope.spawn(move || {
                    let args = [
                        "render",
                        "-q",
                        "--no-cache",
                        "--width",
                        "512",
                        "--height",
                        "512",
                        "--spp",
                        "64",
                        "-o",
                        out.to_str().unwrap(),
                    ];
                    let limit = std::time::Duration::from_secs(300);
                    run_with_deadline(&args, &[("RADIORAY_FENCE_TIMEOUT_MS", "1")], limit)
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().expect("a render's thread")).collect()
    });
    for (result, out) in results.iter().zip(&outs) {
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(
            result.status.code(),
            Some(3),
            "a timed-out submission: want exit code 3 ({:?}); stderr: {stderr}",
            result.status
        );
        assert!(stderr.contains("did not finish within 1 ms") && stderr.contains("abandoned"), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!out.exists(), "a failed render wrote {}", out.display());
    }
}

/// A watchdog set to something unusable is refused, not silently replaced by the default.
#[test]
fn an_unusable_fence_timeout_is_an_input_error() {
    for bad in ["abc", "0", "-5", "1.5"] {
        let out = run_with_deadline(
            &["render", "-q", "-o", common::temp("bad_timeout.png").to_str().unwrap()],
            &[("RADIORAY_FENCE_TIMEOUT_MS", bad)],
            std::time::Duration::from_secs(60),
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "RADIORAY_FENCE_TIMEOUT_MS={bad}: {stderr}");
        assert!(stderr.contains("RADIORAY_FENCE_TIMEOUT_MS") && stderr.contains(bad), "{stderr}");
    }
}

/// The README's first command, `radioray render -o cornell.png`: the built-in box at its
/// defaults (256², 4 spp, 16 shadow rays), as its golden in linear EXR, and the PNG of the
/// same command equal to that render's sRGB byte for byte. (The debug binary: CI builds no
/// release one, and the GPU's work, all there is to an image, is the same in both.)
#[test]
fn readme_first_command_renders_the_builtin_box_as_its_golden() {
    if common::gpu_tests_skipped() {
        return;
    }
    let (exr, png) = (common::temp("cornell.exr"), common::temp("cornell.png"));
    common::ok(&["render", "-q", "-o", exr.to_str().unwrap()]);
    common::ok(&["render", "-q", "-o", png.to_str().unwrap()]);
    let (w, h, pixels) = radioray::image_io::read_rgb(&exr).expect("the EXR");
    assert_eq!((w, h), (256, 256), "the default size");
    common::check_golden("cornell_default", w, h, &pixels, 0.0);
    let written = image::open(&png).expect("the PNG").to_rgb8().into_raw();
    assert!(written == radioray::image_io::to_srgb8(&pixels, 0.0), "the PNG is not the EXR's render");
}

/// A render killed before it is done leaves the image that was there whole, and so does a
/// write that fails half-way (images go through a temporary file and a rename).
#[test]
fn an_interrupted_render_leaves_the_existing_image_whole() {
    use radioray::image_io::replace_atomically;
    let out = common::temp("kept.png");
    radioray::image_io::write_image(&out, 2, 1, &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], 0.0).expect("write");
    let before = std::fs::read(&out).expect("read");
    let half = replace_atomically(&out, |tmp| {
        std::fs::write(tmp, &before[..before.len() / 2]).expect("half a file");
        Err(radioray::Error::Input("the disk filled up (planted)".into()))
    });
    assert!(half.is_err());
    assert_eq!(std::fs::read(&out).expect("read"), before, "a failed write changed the image");
    let dir = out.parent().unwrap();
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "a failed write left its temporary file: {left:?}");
    if common::gpu_tests_skipped() {
        return;
    }
    // Killed mid-render (1 s into a render of several): the old image is untouched.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_radioray"))
        .args(["render", "-q", "--no-cache", "--width", "512", "--height", "512", "--spp", "64", "-o"])
        .arg(&out)
        .spawn()
        .expect("run radioray");
    std::thread::sleep(std::time::Duration::from_secs(1));
    child.kill().expect("kill");
    let _ = child.wait();
    assert_eq!(std::fs::read(&out).expect("read"), before, "a killed render changed the image");
}
