//! The energy reduction against a CPU f64 reference on 10⁵ faces, its determinism, and
//! the pass-1 cache (reuse from another viewpoint, corruption detected).

mod common;

use std::process::Command;

use glam::Vec3;
use radioray::radiosity::reduce_energy::reduce_cpu;
use radioray::render::frame::{render, CachePolicy, FrameOptions};
use radioray::render::Session;
use radioray::resident::arrays::gpu_faces;
use radioray::scene::*;

/// A floor of `n × n × 2` triangles under a square light, with a box on it. The vertices
/// are lifted by up to 4 mm in a fixed pattern, so no two triangles lie in one plane; each
/// triangle is a polygon object of its own, so every triangle is a face of its own (the
/// triangles of one mesh would be clustered into a few thousand faces: this is the
/// reduction at 10⁵ faces).
fn big_floor(n: usize) -> Scene {
    let mut vertices = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let bump = ((i as f32 * 12.9898 + j as f32 * 78.233).sin() * 43758.547).fract().abs() * 4e-3;
            vertices.push(Vec3::new(i as f32 / n as f32 * 10.0 - 5.0, bump, j as f32 / n as f32 * 10.0 - 5.0));
        }
    }
    let mut triangles = Vec::new();
    let w = (n + 1) as u32;
    for j in 0..n as u32 {
        for i in 0..n as u32 {
            let a = j * w + i;
            // Counter-clockwise seen from above: (b − a) × (c − a) points up.
            triangles.push([a, a + w, a + 1]);
            triangles.push([a + 1, a + w, a + w + 1]);
        }
    }
    let m = |name: &str, rho: f32, e: f32| Material {
        name: name.into(),
        diffuse: Vec3::splat(rho),
        emission: Vec3::splat(e),
        mirror: Vec3::ZERO,
        transmission: Vec3::ZERO,
        ior: 1.5,
        texture: None,
    };
    Scene {
        origin: "big floor".into(),
        camera: Camera {
            eye: Vec3::new(0.0, 4.0, -8.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 50.0,
            width: 24,
            height: 16,
        },
        materials: vec![m("floor", 0.6, 0.0), m("light", 0.5, 20.0), m("box", 0.4, 0.0)],
        objects: triangles
            .iter()
            .enumerate()
            .map(|(k, t)| Object {
                name: format!("floor {k}"),
                material: 0,
                shape: Shape::Polygon { vertices: t.iter().map(|&i| vertices[i as usize]).collect() },
                source: None,
            })
            .chain([
                Object {
                    name: "light".into(),
                    material: 1,
                    shape: Shape::Quad { origin: Vec3::new(-0.5, 3.0, -0.5), edge_u: Vec3::X, edge_v: Vec3::Z },
                    source: None,
                },
                Object {
                    name: "box".into(),
                    material: 2,
                    shape: Shape::Box {
                        min: Vec3::new(-1.0, 0.0, -1.0),
                        max: Vec3::new(0.0, 1.0, 0.0),
                        rotate_y_deg: 20.0,
                    },
                    source: None,
                },
            ])
            .collect(),
        point_lights: vec![],
        textures: vec![],
        views: vec![],
        settings: RenderSettings { shadow_rays: 4, spp: 1, ..Default::default() },
    }
}

#[test]
fn gpu_reduction_matches_cpu_f64_on_100k_faces_and_is_bit_identical() {
    let scene = big_floor(224);
    let Some(mut renderer) = common::renderer() else { return };
    // Five sessions, so pass 1 and the reduction run five times from scratch.
    let mut runs = Vec::new();
    let mut arrays = None;
    for _ in 0..5 {
        let mut session = Session::new(&mut *renderer, &scene).expect("prepare");
        session.solve(&scene.camera, &scene.settings, &FrameOptions::default()).expect("solve");
        runs.push(session.pass1().expect("pass 1 ran").clone());
        arrays.get_or_insert_with(|| session.arrays().clone());
    }
    common::assert_no_validation_messages();
    let (first, arrays) = (&runs[0], arrays.expect("a run"));
    let faces_count = arrays.faces.len();
    assert!(faces_count >= 100_000, "{faces_count} faces");
    // The CPU reference: the paper's sums in f64 over the same pass-1 result (the light
    // shot everything it had received, nothing; the box and floor never shot).
    let faces = gpu_faces(&arrays);
    let cpu = reduce_cpu(&faces, &first.sample_radiosity);
    let r = &first.report;
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-30);
    assert!(rel(r.area, cpu.area) < 1e-5, "sum A: GPU {} CPU {}", r.area, cpu.area);
    for c in 0..3 {
        let rho_area = r.rho_avg[c] * r.area;
        assert!(rel(rho_area, cpu.rho_area[c]) < 1e-5, "sum rho A: GPU {rho_area} CPU {}", cpu.rho_area[c]);
        assert!(
            rel(r.unshot_area[c], cpu.value_area[c]) < 1e-5,
            "sum U A: GPU {} CPU {}",
            r.unshot_area[c],
            cpu.value_area[c]
        );
    }
    assert!(cpu.value_area.x > 0.0, "nothing unshot: the test would prove nothing");
    for other in &runs[1..] {
        assert!(other == first, "pass 1 and the reduction differ between runs");
    }
}

#[test]
fn one_thread_and_default_threads_give_the_same_pass1_bits() {
    if common::gpu_tests_skipped() {
        return;
    }
    let run = |cache: &std::path::Path, env: &[(&str, &str)]| {
        let status = Command::new(env!("CARGO_BIN_EXE_radioray"))
            .args(["render", "-o"])
            .arg(common::temp("threads.png"))
            .args([
                "--width",
                "16",
                "--height",
                "16",
                "--spp",
                "1",
                "--shadow-rays",
                "4",
                "--quiet",
                "--sources",
                "auto",
                "--cache",
            ])
            .arg(cache)
            .envs(env.iter().copied())
            .status()
            .expect("run radioray");
        assert!(status.success());
        std::fs::read(cache).expect("cache written")
    };
    let one = run(&common::temp("one.rrcache"), &[("LP_NUM_THREADS", "1")]);
    let default = run(&common::temp("default.rrcache"), &[]);
    assert!(one == default, "pass 1 with LP_NUM_THREADS=1 and the default thread count wrote different bits");
}

fn small_cornell(eye: Vec3) -> Scene {
    let mut s = cornell_box();
    s.camera.eye = eye;
    s.camera.width = 32;
    s.camera.height = 32;
    s.settings.spp = 1;
    s.settings.shadow_rays = 4;
    s
}

fn bits(p: &[[f32; 3]]) -> Vec<u32> {
    p.iter().flatten().map(|c| c.to_bits()).collect()
}

#[test]
fn cache_from_another_viewpoint_gives_the_same_bits_and_corruption_is_detected() {
    let Some(mut renderer) = common::renderer() else { return };
    let path = common::temp("cornell.rrcache");
    let _ = std::fs::remove_file(&path);
    let cached = FrameOptions { cache: CachePolicy::File(path.clone()), ..Default::default() };
    let a = small_cornell(Vec3::new(278.0, 273.0, -800.0));
    let b = small_cornell(Vec3::new(150.0, 300.0, -600.0));
    let from_a = render(&mut renderer, &a, &cached).expect("render A");
    assert!(from_a.stats.cache.starts_with("saved"), "{}", from_a.stats.cache);
    let b_cached = render(&mut renderer, &b, &cached).expect("render B from A's cache");
    assert!(b_cached.stats.cache.starts_with("loaded"), "B did not use the cache: {}", b_cached.stats.cache);
    let b_fresh = render(&mut renderer, &b, &FrameOptions::default()).expect("render B");
    assert_eq!(bits(&b_cached.pixels), bits(&b_fresh.pixels), "B from the cache differs from B without it");

    // Flip one payload byte: the checksum must catch it and pass 1 must run again.
    let mut bytes = std::fs::read(&path).expect("cache");
    let last = bytes.len() - 1;
    bytes[last] ^= 0x40;
    std::fs::write(&path, &bytes).expect("write");
    let corrupted = render(&mut renderer, &b, &cached).expect("render with a corrupted cache");
    assert!(corrupted.stats.cache.starts_with("saved"), "a corrupted cache was used: {}", corrupted.stats.cache);
    assert_eq!(bits(&corrupted.pixels), bits(&b_fresh.pixels));

    // Truncated, and made for another scene: both recomputed.
    let bytes = std::fs::read(&path).expect("cache");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).expect("write");
    let truncated = render(&mut renderer, &b, &cached).expect("render with a truncated cache");
    assert!(truncated.stats.cache.starts_with("saved"), "{}", truncated.stats.cache);
    let mut changed = small_cornell(Vec3::new(150.0, 300.0, -600.0));
    changed.materials[0].diffuse *= 0.5;
    let other = render(&mut renderer, &changed, &cached).expect("render a changed scene");
    assert!(
        other.stats.cache.starts_with("saved"),
        "a stale cache was used for a changed scene: {}",
        other.stats.cache
    );
    common::assert_no_validation_messages();
}

#[test]
fn cache_path_that_is_a_directory_is_an_input_error() {
    let Some(mut renderer) = common::renderer() else { return };
    let dir = common::temp("a-directory.rrcache");
    std::fs::create_dir_all(&dir).expect("mkdir");
    let options = FrameOptions { cache: CachePolicy::File(dir.clone()), ..Default::default() };
    let err =
        render(&mut renderer, &small_cornell(Vec3::new(278.0, 273.0, -800.0)), &options).err().expect("must fail");
    assert_eq!(err.exit_code(), 1);
    assert!(err.to_string().contains("a-directory.rrcache") && err.to_string().contains("directory"), "{err}");
}

#[test]
fn the_cache_key_holds_the_traversal() {
    // bvh and rayquery agree to FLIP 0.005, not bit for bit: neither may load the other's pass 1.
    let arrays = radioray::resident::arrays::scene_arrays(&radioray::scene::cornell_box());
    let (render, radiosity) = (RenderSettings::default(), radioray::radiosity::RadiositySettings::default());
    let key = |accel| radioray::radiosity::cache::cache_key(&arrays, &render, &radiosity, accel);
    assert_ne!(key(radioray::gpu::AccelKind::Bvh), key(radioray::gpu::AccelKind::RayQuery));
}
