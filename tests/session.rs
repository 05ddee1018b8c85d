//! The persistent renderer (src/render/session.rs): frames of one session equal the CLI's
//! renders of the same camera and settings bit for bit, and a series of frames that
//! changes only the camera and pass-2 settings runs pass 1 once.

mod common;

use std::process::Command;

use glam::Vec3;
use radioray::radiosity::IndirectMode;
use radioray::render::frame::{FrameOptions, Method};
use radioray::render::Session;
use radioray::scene::{self, Camera, FormFactorEstimator};

const W: u32 = 40;
const H: u32 = 32;
const SPP: u32 = 2;

/// `radioray render` of the built-in box at W × H, `spp`, with these extra arguments, read back.
fn cli(name: &str, spp: u32, extra: &[&str]) -> Vec<[f32; 3]> {
    let out = common::temp(&format!("{name}.exr"));
    let (w, h, spp) = (W.to_string(), H.to_string(), spp.to_string());
    let mut args =
        vec!["render", "-q", "--no-cache", "-o", out.to_str().unwrap(), "--width", &w, "--height", &h, "--spp", &spp];
    args.extend_from_slice(extra);
    let run = Command::new(env!("CARGO_BIN_EXE_radioray")).args(&args).output().expect("run radioray");
    assert!(run.status.success(), "{args:?}: {}", String::from_utf8_lossy(&run.stderr));
    let (rw, rh, pixels) = radioray::image_io::read_rgb(&out).expect("read the render");
    assert_eq!((rw, rh), (W, H));
    pixels
}

fn box_scene() -> radioray::scene::Scene {
    let mut s = scene::cornell_box();
    (s.camera.width, s.camera.height) = (W, H);
    s.settings.spp = SPP;
    scene::validate(&s).expect("valid");
    s
}

fn other_camera(base: &Camera) -> Camera {
    Camera { eye: Vec3::new(420.0, 390.0, -700.0), target: Vec3::new(260.0, 250.0, 280.0), ..base.clone() }
}

fn assert_same(what: &str, a: &[[f32; 3]], b: &[[f32; 3]]) {
    assert_eq!(a.len(), b.len(), "{what}: sizes");
    let differing = a.iter().zip(b).filter(|(x, y)| x.map(f32::to_bits) != y.map(f32::to_bits)).count();
    assert_eq!(differing, 0, "{what}: {differing} of {} pixels differ from the CLI's", a.len());
}

#[test]
fn session_frames_equal_the_cli_bit_for_bit_and_run_pass1_once() {
    let Some(mut renderer) = common::renderer() else {
        return;
    };
    let scene = box_scene();
    let moved = other_camera(&scene.camera);
    let path_file = common::temp("path.toml");
    let e = moved.eye;
    let t = moved.target;
    std::fs::write(
        &path_file,
        format!(
            "[[cameras]]\nname = \"moved\"\neye = [{}, {}, {}]\ntarget = [{}, {}, {}]\nup = [0.0, 1.0, 0.0]\nfov_y_deg = {}\nwidth = {W}\nheight = {H}\n",
            e.x, e.y, e.z, t.x, t.y, t.z, moved.fov_y_deg
        ),
    )
    .unwrap();

    let face = FrameOptions { progress: false, ..Default::default() };
    let mut vertex = face.clone();
    vertex.radiosity.indirect = IndirectMode::Vertex;
    let mut gather = face.clone();
    gather.radiosity.indirect = IndirectMode::Gather;
    let path = FrameOptions { method: Method::Path, ..face.clone() };
    let mut deeper = scene.settings.clone();
    deeper.spp = 3;
    deeper.max_depth = 2;

    let mut session = Session::new(&mut *renderer, &scene).expect("session");
    let frames = [
        ("default", session.render(&scene.camera, &scene.settings, &face).expect("frame 1")),
        ("moved", session.render(&moved, &scene.settings, &face).expect("frame 2")),
        ("vertex", session.render(&scene.camera, &scene.settings, &vertex).expect("frame 3")),
        ("path", session.render(&moved, &scene.settings, &path).expect("frame 4")),
        ("gather", session.render(&moved, &scene.settings, &gather).expect("frame 5")),
        ("deeper", session.render(&scene.camera, &deeper, &face).expect("frame 6")),
        ("default again", session.render(&scene.camera, &scene.settings, &face).expect("frame 7")),
    ];
    assert_eq!(session.pass1_runs(), 1, "seven frames, only camera and pass-2 settings changed: pass 1 once");
    drop(session);
    common::assert_no_validation_messages();

    let camera_path = path_file.to_str().unwrap();
    let expected = [
        cli("default", SPP, &[]),
        cli("moved", SPP, &["--camera-path", camera_path]),
        cli("vertex", SPP, &["--indirect", "vertex"]),
        cli("path", SPP, &["--camera-path", camera_path, "--method", "path"]),
        cli("gather", SPP, &["--camera-path", camera_path, "--indirect", "gather"]),
        cli("deeper", 3, &["--max-depth", "2"]),
        cli("default again", SPP, &[]),
    ];
    for ((what, frame), want) in frames.iter().zip(&expected) {
        assert_eq!((frame.width, frame.height), (W, H), "{what}");
        assert_same(what, &frame.pixels, want);
    }
}

#[test]
fn pass1_settings_rerun_pass1_and_progressive_frames_differ() {
    let Some(mut renderer) = common::renderer() else {
        return;
    };
    let scene = box_scene();
    let options = FrameOptions { progress: false, ..Default::default() };
    let mut session = Session::new(&mut *renderer, &scene).expect("session");
    let first = session.render(&scene.camera, &scene.settings, &options).expect("frame");
    let mut disc = scene.settings.clone();
    disc.form_factor = FormFactorEstimator::Disc;
    let with_disc = session.render(&scene.camera, &disc, &options).expect("disc frame");
    // The estimator is a pass-1 setting (pass 1 shoots with it): a second run, a new image.
    assert_eq!(session.pass1_runs(), 2);
    assert_ne!(first.pixels, with_disc.pixels);
    assert_eq!(session.stats().pass1_key, with_disc.stats.pass1_key);
    assert_ne!(first.stats.pass1_key, with_disc.stats.pass1_key);

    // Progressive frames: frame 0 is the render, later ones draw new random numbers.
    let ctx = &session.renderer().ctx;
    let buffer = radioray::gpu::Buffer::storage(ctx, "test frame", W as u64 * H as u64 * 16).expect("buffer");
    let hidden = indicatif::ProgressBar::hidden();
    let mut means = Vec::new();
    for pass in 0..2 {
        session.trace(&scene.camera, &scene.settings, &options, pass, &buffer, &hidden).expect("trace");
        let ctx = &session.renderer().ctx;
        let raw: Vec<[f32; 4]> = buffer.read_as(ctx).expect("read");
        means.push(raw.iter().map(|p| [p[0], p[1], p[2]]).collect::<Vec<_>>());
    }
    assert_eq!(session.pass1_runs(), 2, "back to the area estimator: its pass 1 is kept, not rerun");
    assert_same("progressive frame 0 after switching back", &means[0], &first.pixels);
    assert_ne!(means[0], means[1], "frame 1 of a progressive series has its own samples");
    drop(buffer);
    drop(session);
    common::assert_no_validation_messages();
}
