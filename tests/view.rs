//! `radioray view` in a real window: each test starts its own Xvfb (Debian's `xvfb`,
//! installed by ci/setup.sh) on a free display and fails if it cannot. On lavapipe, with
//! the validation layers on under ci/test.sh (the viewer exits non-zero on any message):
//! the accumulated frame against `radioray render` of the same camera and sample count,
//! a scripted camera path that runs pass 1 once, resizes, keys typed into the window
//! (xdotool, through XTEST), and no display at all.

mod common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};

/// An Xvfb server, killed on drop.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    /// Starts a server on a display it picks itself (`-displayfd`: the first free one,
    /// safe against other servers starting at the same time), or panics.
    fn start() -> Xvfb {
        let child = Command::new("Xvfb")
            .args(["-displayfd", "1", "-screen", "0", "1024x768x24", "-nolisten", "tcp"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn();
        let mut child = match child {
            Ok(c) => c,
            Err(e) => panic!("cannot start Xvfb ({e}): install Debian's xvfb (ci/setup.sh does)"),
        };
        // Xvfb writes the display number once it accepts connections; EOF means it died.
        let mut line = String::new();
        let stdout = child.stdout.take().expect("piped stdout");
        let read = BufReader::new(stdout).read_line(&mut line);
        match (read, line.trim().parse::<u32>()) {
            (Ok(_), Ok(n)) => Xvfb { child, display: format!(":{n}") },
            (r, _) => {
                let _ = child.kill();
                let status = child.wait();
                panic!("Xvfb did not start ({r:?}, {status:?}, said {line:?})");
            }
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn radioray(display: Option<&str>, args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_radioray"));
    cmd.args(args).env_remove("WAYLAND_DISPLAY");
    match display {
        Some(d) => cmd.env("DISPLAY", d),
        None => cmd.env_remove("DISPLAY"),
    };
    cmd.output().expect("run radioray")
}

fn ok(display: Option<&str>, args: &[&str]) -> String {
    let out = radioray(display, args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{args:?} failed: {stderr}");
    assert!(!stderr.contains("vulkan validation"), "{args:?}: validation messages: {stderr}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn srgb(path: &Path) -> (u32, u32, Vec<u8>) {
    let (w, h, pixels) = radioray::image_io::read_rgb(path).expect("read image");
    (w, h, radioray::image_io::to_srgb8(&pixels, 0.0))
}

#[test]
fn accumulated_frames_match_the_render_of_their_sample_count() {
    if common::gpu_tests_skipped() {
        return;
    }
    let x = Xvfb::start();
    let size = ["--width", "96", "--height", "80"];
    // One frame of the viewer is `radioray render` bit for bit.
    let one = common::temp("one.exr");
    ok(
        Some(&x.display),
        &[&["view", "--frames", "1", "--spp", "4", "--screenshot", one.to_str().unwrap()], &size[..]].concat(),
    );
    let render4 = common::temp("render4.exr");
    ok(None, &[&["render", "-q", "--spp", "4", "-o", render4.to_str().unwrap()], &size[..]].concat());
    let (a, b) = (radioray::image_io::read_rgb(&one).unwrap(), radioray::image_io::read_rgb(&render4).unwrap());
    assert_eq!((a.0, a.1), (96, 80));
    let differing = a.2.iter().zip(&b.2).filter(|(p, q)| p.map(f32::to_bits) != q.map(f32::to_bits)).count();
    assert_eq!(differing, 0, "the viewer's first frame differs from the render in {differing} pixels");

    // Eight frames of 8 spp against one render of 64 spp: the same estimate from other
    // samples (at 4 x 4 against 16 the two images' own noise alone gives a FLIP of 0.012).
    let eight = common::temp("eight.exr");
    let view_args = ["view", "--frames", "8", "--spp", "8", "--screenshot", eight.to_str().unwrap()];
    let stdout = ok(Some(&x.display), &[&view_args[..], &size[..]].concat());
    assert!(stdout.contains("64 spp accumulated"), "{stdout}");
    let render64 = common::temp("render64.exr");
    let render_args = ["render", "-q", "--spp", "64", "-o", render64.to_str().unwrap()];
    ok(None, &[&render_args[..], &size[..]].concat());
    let (w, h, viewer) = srgb(&eight);
    let (_, _, render) = srgb(&render64);
    let (mean, _, _) = common::flip_error(&render, &viewer, w, h);
    println!("viewer 8 frames x 8 spp against render 64 spp: mean FLIP {mean:.5}");
    assert!(mean <= 0.01, "mean FLIP {mean} > 0.01");

    // The path tracer too: 3 frames of 2 paths against a render of 6.
    let path = common::temp("path.exr");
    ok(
        Some(&x.display),
        &[
            &["view", "--method", "path", "--frames", "3", "--spp", "2", "--screenshot", path.to_str().unwrap()],
            &size[..],
        ]
        .concat(),
    );
    let path_png = common::temp("path.png");
    ok(
        Some(&x.display),
        &[
            &["view", "--method", "path", "--frames", "1", "--spp", "1", "--screenshot", path_png.to_str().unwrap()],
            &size[..],
        ]
        .concat(),
    );
    assert!(path_png.exists());
    let render6 = common::temp("render6.exr");
    ok(
        None,
        &[&["render", "-q", "--method", "path", "--spp", "6", "-o", render6.to_str().unwrap()], &size[..]].concat(),
    );
    let (va, vb) = (radioray::image_io::read_rgb(&path).unwrap().2, radioray::image_io::read_rgb(&render6).unwrap().2);
    let mean = |v: &[[f32; 3]]| v.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>() / v.len() as f64;
    let (ma, mb) = (mean(&va), mean(&vb));
    assert!((ma - mb).abs() < 0.1 * mb, "path tracer: viewer mean {ma} against render mean {mb}");
}

#[test]
fn a_scripted_camera_path_runs_pass1_once_and_resizes_cleanly() {
    if common::gpu_tests_skipped() {
        return;
    }
    let x = Xvfb::start();
    let script = common::temp("script.toml");
    std::fs::write(
        &script,
        "[[poses]]\nframes = 2\neye = [278.0, 273.0, -800.0]\ntarget = [278.0, 273.0, 0.0]\n\
         [[poses]]\nframes = 2\neye = [420.0, 380.0, -700.0]\ntarget = [278.0, 273.0, 280.0]\n\
         [[poses]]\nframes = 3\neye = [150.0, 300.0, -650.0]\ntarget = [278.0, 273.0, 280.0]\nwidth = 64\nheight = 48\n\
         [[poses]]\nframes = 3\neye = [278.0, 273.0, -800.0]\ntarget = [278.0, 273.0, 0.0]\nwidth = 40\nheight = 72\n",
    )
    .unwrap();
    let shot = common::temp("scripted.png");
    let stdout = ok(
        Some(&x.display),
        &[
            "view",
            "--script",
            script.to_str().unwrap(),
            "--width",
            "80",
            "--height",
            "60",
            "--spp",
            "1",
            "--screenshot",
            shot.to_str().unwrap(),
        ],
    );
    assert!(stdout.contains("10 frames"), "{stdout}");
    assert!(stdout.contains("pass 1 ran 1 time "), "moving the camera must not rerun pass 1: {stdout}");
    assert_eq!(stdout.matches("radioray view: pass 1").count(), 1, "{stdout}");
    // Two resizes: three swapchains at least, the last frame at the last size.
    let swapchains: u32 = stdout
        .split(" swapchain")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no swapchain count in {stdout}"));
    assert!(swapchains >= 3, "{stdout}");
    let (w, h, _) = radioray::image_io::read_rgb(&shot).expect("screenshot");
    assert_eq!((w, h), (40, 72), "{stdout}");
}

#[test]
fn scripted_switches_of_method_indirect_and_estimator() {
    if common::gpu_tests_skipped() {
        return;
    }
    let x = Xvfb::start();
    let script = common::temp("switches.toml");
    let pose = "eye = [278.0, 273.0, -800.0]\ntarget = [278.0, 273.0, 0.0]\n";
    std::fs::write(
        &script,
        format!(
            "[[poses]]\nframes = 1\n{pose}[[poses]]\nframes = 1\n{pose}indirect = \"vertex\"\n\
             [[poses]]\nframes = 1\n{pose}method = \"path\"\n[[poses]]\nframes = 1\n{pose}method = \"radioray\"\n\
             form_factor = \"disc\"\n[[poses]]\nframes = 2\n{pose}form_factor = \"area\"\nindirect = \"patch\"\n"
        ),
    )
    .unwrap();
    let shot = common::temp("switched.exr");
    let stdout = ok(
        Some(&x.display),
        &[
            "view",
            "--script",
            script.to_str().unwrap(),
            "--width",
            "48",
            "--height",
            "40",
            "--spp",
            "1",
            "--screenshot",
            shot.to_str().unwrap(),
        ],
    );
    // Pass 1 for the area estimator, once for disc; back to area reuses the first.
    assert!(stdout.contains("pass 1 ran 2 times"), "{stdout}");
    assert!(stdout.contains("4 restarts"), "{stdout}");
    // The last two frames (area, patch) sum to what two frames of an untouched viewer sum to.
    let single = common::temp("single.exr");
    let args = [
        "view",
        "--frames",
        "2",
        "--width",
        "48",
        "--height",
        "40",
        "--spp",
        "1",
        "--screenshot",
        single.to_str().unwrap(),
    ];
    ok(Some(&x.display), &args);
    let (a, b) = (radioray::image_io::read_rgb(&shot).unwrap().2, radioray::image_io::read_rgb(&single).unwrap().2);
    let differing = a.iter().zip(&b).filter(|(p, q)| p.map(f32::to_bits) != q.map(f32::to_bits)).count();
    assert_eq!(differing, 0, "after switching back, the frames are the untouched viewer's: {differing} pixels differ");
}

#[test]
fn without_a_display_the_viewer_points_to_render() {
    let out = radioray(None, &["view", "--frames", "1"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("radioray render") && stderr.contains("display"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn bad_view_options_are_input_errors() {
    for (args, want) in [
        (vec!["view", "--frames", "0"], "--frames 0"),
        (vec!["view", "--screenshot", "shot.bmp"], "shot.bmp"),
        (vec!["view", "--script", "/nonexistent/poses.toml"], "poses.toml"),
    ] {
        let out = radioray(None, &args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(want), "{args:?}: {stderr}");
    }
}

/// Runs xdotool on `display` (the keys go through XTEST, as a keyboard's would).
fn xdotool(display: &str, args: &[&str]) -> String {
    let out = Command::new("xdotool").args(args).env("DISPLAY", display).output();
    let out = out.unwrap_or_else(|e| panic!("cannot run xdotool ({e}): install Debian's xdotool (ci/setup.sh does)"));
    assert!(out.status.success(), "xdotool {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn keys_switch_method_indirect_and_estimator_save_and_quit() {
    if common::gpu_tests_skipped() {
        return;
    }
    let x = Xvfb::start();
    let dir = common::temp("keys");
    std::fs::create_dir_all(&dir).unwrap();
    // Many frames: the keys, not the frame count, end the run (Escape).
    let mut viewer = Command::new(env!("CARGO_BIN_EXE_radioray"))
        .args(["view", "--frames", "1000000", "--width", "32", "--height", "32", "--spp", "1"])
        .current_dir(&dir)
        .env("DISPLAY", &x.display)
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the viewer");
    let window = xdotool(&x.display, &["search", "--sync", "--name", "radioray"]);
    let window = window.lines().next().expect("the viewer's window").trim().to_string();
    xdotool(&x.display, &["windowfocus", "--sync", &window]);
    // The title is set after each frame from the state that frame used: waiting for it
    // makes each key land between frames of its own, however slow a frame is.
    let wait_for = |what: &str| {
        let started = std::time::Instant::now();
        loop {
            let title = xdotool(&x.display, &["getwindowname", &window]);
            if title.contains(what) {
                return;
            }
            assert!(started.elapsed().as_secs() < 60, "the title never showed {what:?}: {title}");
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    };
    wait_for("radioray patch indirect, area form factors");
    // M to the path tracer and back, I (patch → adaptive), F (area → disc), P (save), Escape.
    for (key, then) in [
        ("m", "path tracer"),
        ("m", "radioray patch indirect, area form factors"),
        ("i", "radioray adaptive indirect, area form factors"),
        ("f", "radioray adaptive indirect, disc form factors"),
    ] {
        xdotool(&x.display, &["key", key]);
        wait_for(then);
    }
    xdotool(&x.display, &["key", "p"]);
    let png = dir.join("radioray-view-1.png");
    let started = std::time::Instant::now();
    while !png.exists() {
        assert!(started.elapsed().as_secs() < 60, "P saved nothing");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    xdotool(&x.display, &["key", "Escape"]);
    let started = std::time::Instant::now();
    let status = loop {
        if let Some(status) = viewer.try_wait().expect("wait for the viewer") {
            break status;
        }
        if started.elapsed().as_secs() > 60 {
            let _ = viewer.kill();
            panic!("the viewer did not quit on Escape within 60 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let out = viewer.wait_with_output().expect("the viewer's output");
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(status.success(), "the viewer failed: {stderr}");
    assert!(!stderr.contains("vulkan validation"), "validation messages: {stderr}");
    // Each of M, M, I, F changed what the frames are made of: four restarts of the sum.
    assert!(stdout.contains("4 restarts"), "{stdout}");
    // The disc estimator is a new pass-1 setting; the path tracer needs no pass 1.
    assert!(stdout.contains("pass 1 ran 2 times"), "{stdout}");
    for ext in ["exr", "png"] {
        let saved = dir.join(format!("radioray-view-1.{ext}"));
        assert!(stdout.contains(&format!("saved radioray-view-1.{ext}")), "{stdout}");
        let (w, h, pixels) = radioray::image_io::read_rgb(&saved).expect("the saved frame");
        assert_eq!((w, h), (32, 32), "{}", saved.display());
        assert!(pixels.iter().flatten().any(|&c| c > 0.0), "{}: the saved frame is black", saved.display());
    }
}
