//! `--accel rayquery` (VK_KHR_ray_query, shaders/common/rayquery.glsl) against the compute
//! traversal (`bvh`) on the same device: the same image within mean FLIP 0.005 (the Cornell
//! box with pass 1 and pass 2, analytic primitives, a glTF mesh, the path tracer), the same
//! bits run to run, the traversal itself against brute force, and no validation message.
//!
//! A device without ray queries fails these tests loudly, naming what it lacks (Mesa 22.3's
//! lavapipe has none; ci/setup.sh installs Mesa 25 from bookworm-backports, which has them).
//! RADIORAY_SKIP_RAYQUERY_TESTS=1 says this machine has no such device and skips them.

#[allow(dead_code)]
#[path = "gltf_import/builder.rs"]
mod builder;
mod common;

use glam::Vec3;
use radioray::bvh::reference::{any_hit_brute_force, closest_hit_brute_force};
use radioray::gpu::layout::{kind, probe_mode, GpuMaterial, GpuPrimitive, GpuProbeQuery, EMITTER_FLAG};
use radioray::gpu::{Accel, AccelKind, DeviceRequest};
use radioray::image_io::to_srgb8;
use radioray::radiosity::{IndirectMode, RadiositySettings};
use radioray::render::frame::{render, FrameOptions, Method};
use radioray::render::probe::{run_probe, ProbeRequest};
use radioray::resident::arrays::SceneArrays;
use radioray::resident::Renderer;
use radioray::scene::{self, FormFactorEstimator, Scene};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use serde_json::json;

/// The bound: mean FLIP between the two traversals' images.
const MEAN_FLIP: f32 = 0.005;

/// The shared test renderer (tests/common), made with `--accel rayquery`; the tests switch
/// it to `bvh` and back. Its validation counter is the guard's, as in every GPU test.
fn renderer() -> Option<common::TestRenderer> {
    if common::skipped(common::Skip::RayQuery) {
        return None;
    }
    let request = DeviceRequest { accel: Some(Accel::Rayquery), ..Default::default() };
    let needs = "the ray-query tests need a Vulkan device with VK_KHR_ray_query (ci/setup.sh installs Mesa 25's \
                 lavapipe, which has it; set RADIORAY_SKIP_RAYQUERY_TESTS=1 to skip these tests on a machine \
                 without such a device)";
    common::renderer_for(&request, needs)
}

fn load(file: &str) -> Scene {
    scene::load_scene(&common::repo_path(file)).unwrap_or_else(|e| panic!("{e}"))
}

fn sized(mut s: Scene, width: u32, height: u32, spp: u32) -> Scene {
    s.camera.width = width;
    s.camera.height = height;
    s.settings.spp = spp;
    scene::validate(&s).expect("valid test scene");
    s
}

/// The sRGB image of `scene` under `accel`.
fn image(renderer: &mut Renderer, scene: &Scene, options: &FrameOptions, accel: AccelKind) -> Vec<u8> {
    renderer.ctx.set_accel(accel).expect("switch traversal");
    let out = render(renderer, scene, options).unwrap_or_else(|e| panic!("{}: {e}", accel.name()));
    common::assert_no_validation_messages();
    assert_eq!(out.stats.accel, accel.name(), "the frame must have been traced by the traversal asked for");
    assert_eq!(out.stats.accel_build_ms.is_some(), accel == AccelKind::RayQuery, "acceleration structures built");
    to_srgb8(&out.pixels, scene.settings.exposure)
}

/// Renders with both traversals (rayquery twice): equal within MEAN_FLIP, rayquery the same bits twice.
fn same_image(name: &str, scene: Scene, options: FrameOptions) {
    let Some(mut renderer) = renderer() else {
        return;
    };
    let bvh = image(&mut renderer, &scene, &options, AccelKind::Bvh);
    let rq = image(&mut renderer, &scene, &options, AccelKind::RayQuery);
    let again = image(&mut renderer, &scene, &options, AccelKind::RayQuery);
    assert!(rq == again, "{name}: two rayquery renders differ");
    let (w, h) = (scene.camera.width, scene.camera.height);
    let (mean, p99, _) = common::flip_error(&bvh, &rq, w, h);
    let differing = bvh.chunks(3).zip(rq.chunks(3)).filter(|(a, b)| a != b).count();
    eprintln!(
        "{name}: bvh vs rayquery FLIP mean {mean:.6}, 99th percentile {p99:.5}, {differing} of {} pixels differ",
        w * h
    );
    assert!(mean <= MEAN_FLIP, "{name}: bvh vs rayquery FLIP mean {mean} above {MEAN_FLIP} (99th percentile {p99})");
}

fn with_indirect(indirect: IndirectMode) -> FrameOptions {
    FrameOptions { radiosity: RadiositySettings { indirect, ..Default::default() }, ..Default::default() }
}

#[test]
fn cornell_box_radioray_matches_bvh() {
    // Pass 1 (vertex radiosity steps and photons) and pass 2 both trace through ray queries.
    same_image(
        "cornell (radioray, face indirect)",
        sized(scene::cornell_box(), 128, 128, 4),
        with_indirect(IndirectMode::Face),
    );
}

#[test]
fn cornell_box_path_tracer_matches_bvh() {
    let options = FrameOptions { method: Method::Path, ..Default::default() };
    same_image("cornell (path tracer)", sized(scene::cornell_box(), 96, 96, 16), options);
}

#[test]
fn analytic_primitives_match_bvh() {
    // Spheres, cylinders and discs: the AABB geometry with our exact tests.
    same_image("primitives", sized(load("scenes/primitives.toml"), 160, 120, 4), with_indirect(IndirectMode::Face));
    same_image("mirror_glass", sized(load("scenes/mirror_glass.toml"), 160, 120, 4), with_indirect(IndirectMode::None));
}

#[test]
fn a_box_on_a_floor_matches_bvh() {
    // Shadow rays from the floor along the box's base meet its sides at their edges, where the
    // driver's watertight triangle test and ours may decide otherwise: the images differ
    // there (a few pixels), within the bound.
    same_image("soft_shadow", sized(load("scenes/soft_shadow.toml"), 160, 120, 2), with_indirect(IndirectMode::Face));
}

#[test]
fn gathered_indirect_light_matches_bvh() {
    // The `vertex` variant's gather kernel and pass 2's per-pixel gathers trace too.
    same_image(
        "cornell (vertex indirect)",
        sized(scene::cornell_box(), 96, 96, 2),
        with_indirect(IndirectMode::Vertex),
    );
    same_image(
        "cornell (gather indirect)",
        sized(scene::cornell_box(), 64, 64, 1),
        with_indirect(IndirectMode::Gather),
    );
}

/// A torus mesh (`nu` × `nv` quads as triangles) on a floor under an emissive quad, as glTF.
fn torus_gltf(nu: u32, nv: u32) -> builder::Gltf {
    let mut g = builder::Gltf::new();
    let white = g.material(json!({ "name": "white", "pbrMetallicRoughness": { "baseColorFactor": [0.7, 0.7, 0.7, 1.0], "metallicFactor": 0.0 } }));
    let red = g.material(json!({ "name": "red", "pbrMetallicRoughness": { "baseColorFactor": [0.7, 0.2, 0.15, 1.0], "metallicFactor": 0.0 } }));
    let lamp = g.material(json!({ "name": "lamp", "emissiveFactor": [1.0, 1.0, 1.0],
        "extensions": { "KHR_materials_emissive_strength": { "emissiveStrength": 8.0 } } }));
    g.uses("KHR_materials_emissive_strength");
    let mut vertices = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            let (u, v) = (std::f32::consts::TAU * i as f32 / nu as f32, std::f32::consts::TAU * j as f32 / nv as f32);
            let r = 0.35 * (1.0 + 0.1 * (5.0 * u).sin() * (3.0 * v).sin());
            vertices.push([(1.0 + r * v.cos()) * u.cos(), 0.6 + r * v.sin(), (1.0 + r * v.cos()) * u.sin()]);
        }
    }
    let at = |i: u32, j: u32| (j % nv) * nu + (i % nu);
    let mut triangles = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            triangles.extend([at(i, j), at(i + 1, j + 1), at(i + 1, j), at(i, j), at(i, j + 1), at(i + 1, j + 1)]);
        }
    }
    let mut roots = Vec::new();
    let torus = g.primitive(&vertices, Some(&triangles), builder::TRIANGLES, Some(red));
    let mesh = g.mesh("torus", vec![torus]);
    roots.push(g.node(json!({ "name": "torus", "mesh": mesh })));
    let quad = |y: f32, s: f32, up: bool| -> (Vec<[f32; 3]>, Vec<u32>) {
        let v = vec![[-s, y, -s], [s, y, -s], [s, y, s], [-s, y, s]];
        (v, if up { vec![0, 2, 1, 0, 3, 2] } else { vec![0, 1, 2, 0, 2, 3] })
    };
    for (name, (v, t), m) in [("floor", quad(0.0, 3.0, true), white), ("lamp", quad(2.5, 0.5, false), lamp)] {
        let p = g.primitive(&v, Some(&t), builder::TRIANGLES, Some(m));
        let mesh = g.mesh(name, vec![p]);
        roots.push(g.node(json!({ "name": name, "mesh": mesh })));
    }
    let cam = g.push(
        "cameras",
        json!({ "name": "view", "type": "perspective",
        "perspective": { "yfov": 0.8, "znear": 0.1, "aspectRatio": 1.0 } }),
    );
    // At (0, 2.2, 3.6), looking down at the torus (a rotation of -30° about x).
    let half = (-30.0f32).to_radians() * 0.5;
    roots.push(g.node(json!({ "name": "camera", "camera": cam, "translation": [0.0, 2.2, 3.6], "rotation": [half.sin(), 0.0, 0.0, half.cos()] })));
    g.scene(&roots);
    g
}

#[test]
fn gltf_mesh_scene_matches_bvh() {
    let dir = builder::temp_dir("rayquery_torus");
    let path = torus_gltf(48, 24).write_glb(&dir.join("torus.glb"));
    let (scene, _) = scene::load_gltf(&path, &scene::GltfOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    same_image("glTF torus (radioray)", sized(scene.clone(), 128, 128, 4), with_indirect(IndirectMode::Face));
    same_image(
        "glTF torus (path tracer)",
        sized(scene, 64, 64, 8),
        FrameOptions { method: Method::Path, ..Default::default() },
    );
}

// ---- the traversal itself, through the probe kernel ----

fn v4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

fn random_unit(rng: &mut SmallRng) -> Vec3 {
    loop {
        let v = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
        if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

/// Every kind in a cube of side 100, some axis-aligned, every fourth an emitter.
fn random_scene(rng: &mut SmallRng, count: usize) -> Vec<GpuPrimitive> {
    let kinds = [kind::TRIANGLE, kind::PARALLELOGRAM, kind::SPHERE, kind::CLIPPED_SPHERE, kind::CYLINDER, kind::DISC];
    (0..count)
        .map(|i| {
            let p = Vec3::new(rng.gen_range(0.0..100.0), rng.gen_range(0.0..100.0), rng.gen_range(0.0..100.0));
            let s = 6.0;
            let axis_aligned = i % 7 == 0;
            let u = if axis_aligned { Vec3::X * s } else { random_unit(rng) * s };
            let v = if axis_aligned { Vec3::Z * s } else { random_unit(rng) * s };
            let k = kinds[i % kinds.len()];
            let (p0, p1, mut p2) = match k {
                kind::TRIANGLE | kind::PARALLELOGRAM => (v4(p, 0.0), v4(u, 0.0), v4(v, 0.0)),
                kind::SPHERE => (v4(p, s * 0.5), [0.0; 4], [0.0; 4]),
                kind::CLIPPED_SPHERE => {
                    (v4(p, s * 0.5), v4(random_unit(rng), rng.gen_range(-0.8..0.8) * s * 0.5), [0.0; 4])
                }
                kind::CYLINDER => (v4(p, s * 0.3), v4(u, 0.0), [0.0; 4]),
                _ => (v4(p, s * 0.6), v4(if axis_aligned { Vec3::Y } else { random_unit(rng) }, 0.0), [0.0; 4]),
            };
            p2[3] = if i % 4 == 0 { EMITTER_FLAG } else { 0.0 };
            GpuPrimitive { p0, p1, p2, kind: k, material: 0, face: i as u32, object: i as u32 }
        })
        .collect()
}

fn arrays(primitives: Vec<GpuPrimitive>) -> SceneArrays {
    SceneArrays {
        primitives,
        materials: vec![GpuMaterial { diffuse: [0.5; 4], ..Default::default() }],
        ..Default::default()
    }
}

fn probe_rq(arrays: &SceneArrays, mode: u32, queries: &[GpuProbeQuery]) -> Option<Vec<[f32; 4]>> {
    let mut renderer = renderer()?;
    renderer.ctx.set_accel(AccelKind::RayQuery).expect("ray queries");
    let request = ProbeRequest {
        mode,
        source: 0,
        seed: 0,
        shadow_rays: 1,
        form_factor: FormFactorEstimator::Area,
        adaptive_shadow_rays: false,
        queries,
    };
    let out = run_probe(&mut renderer, arrays, &request).expect("probe");
    common::assert_no_validation_messages();
    Some(out)
}

#[test]
fn ray_query_closest_and_any_hit_match_brute_force() {
    let mut rng = SmallRng::seed_from_u64(11);
    let prims = random_scene(&mut rng, 1200);
    let rays: Vec<(Vec3, Vec3, f32)> = (0..40_000)
        .map(|_| {
            let o = Vec3::new(rng.gen_range(-10.0..110.0), rng.gen_range(-10.0..110.0), rng.gen_range(-10.0..110.0));
            let tmax = if rng.gen_bool(0.8) { 3.0e38 } else { rng.gen_range(1.0..80.0) };
            (o, random_unit(&mut rng), tmax)
        })
        .collect();
    let queries: Vec<GpuProbeQuery> =
        rays.iter().map(|(o, d, t)| GpuProbeQuery { a: v4(*o, *t), b: v4(*d, 0.0) }).collect();
    let Some(out) = probe_rq(&arrays(prims.clone()), probe_mode::CLOSEST_HIT, &queries) else {
        return;
    };
    let (mut hits, mut mismatches) = (0, Vec::new());
    for ((o, d, tmax), r) in rays.iter().zip(&out) {
        let want = closest_hit_brute_force(&prims, *o, *d, *tmax);
        let agree = match want {
            None => r[0] < 0.0,
            Some((t, index)) => {
                hits += 1;
                // Another primitive at the same t (within rounding) is as right.
                let got = r[1] as usize;
                let same_t = |u: f32| (u - t).abs() / t.max(1e-3) < 1e-4;
                r[0] >= 0.0
                    && same_t(r[0])
                    && (got == index
                        || radioray::bvh::reference::intersect(&prims[got], *o, *d, 0.0, *tmax).is_some_and(same_t))
            }
        };
        if !agree {
            mismatches.push((*o, *d, want, r[0], r[1]));
        }
    }
    assert!(hits > rays.len() / 10, "{hits} hits of {}: too few to test anything", rays.len());
    // The driver's watertight triangle test may decide a ray on an edge otherwise than ours.
    assert!(
        mismatches.len() <= 4,
        "{} closest-hit mismatches, e.g. {:?}",
        mismatches.len(),
        &mismatches[..mismatches.len().min(4)]
    );

    let segments: Vec<(Vec3, Vec3)> = rays.iter().map(|(o, d, _)| (*o, *o + *d * rng.gen_range(1.0..60.0))).collect();
    let queries: Vec<GpuProbeQuery> =
        segments.iter().map(|(o, e)| GpuProbeQuery { a: v4(*o, 0.0), b: v4(*e, 0.0) }).collect();
    let Some(out) = probe_rq(&arrays(prims.clone()), probe_mode::ANY_HIT, &queries) else {
        return;
    };
    let mut blocked = 0;
    let mut mismatches = Vec::new();
    for ((o, e), r) in segments.iter().zip(&out) {
        let want = any_hit_brute_force(&prims, *o, *e);
        blocked += want as usize;
        if want != (r[0] > 0.5) {
            mismatches.push((*o, *e, want));
        }
    }
    assert!(
        blocked > 1000 && blocked < segments.len() - 1000,
        "{blocked} of {} blocked: the test needs both outcomes",
        segments.len()
    );
    assert!(
        mismatches.len() <= 4,
        "{} any-hit mismatches, e.g. {:?}",
        mismatches.len(),
        &mismatches[..mismatches.len().min(4)]
    );
}

#[test]
fn ray_query_coplanar_emitter_wins() {
    // A lamp in a ceiling's plane, as bvh_gpu.rs's test: every ray into the lamp sees it,
    // whatever order the records are in (the tie rule across the emitter query).
    let y = 548.7f32;
    let ceiling = GpuPrimitive {
        p0: v4(Vec3::new(0.0, y, 0.0), 0.0),
        p1: v4(Vec3::new(0.0, 0.0, 559.0), 0.0),
        p2: v4(Vec3::new(556.0, 0.0, 0.0), 0.0),
        kind: kind::PARALLELOGRAM,
        ..Default::default()
    };
    let lamp = GpuPrimitive {
        p0: v4(Vec3::new(343.0, y, 227.0), 0.0),
        p1: v4(Vec3::new(0.0, 0.0, 105.0), 0.0),
        p2: v4(Vec3::new(-130.0, 0.0, 0.0), EMITTER_FLAG),
        kind: kind::PARALLELOGRAM,
        object: 1,
        face: 1,
        ..Default::default()
    };
    let mut rng = SmallRng::seed_from_u64(3);
    let queries: Vec<GpuProbeQuery> = (0..20_000)
        .map(|_| {
            let o = Vec3::new(rng.gen_range(10.0..540.0), rng.gen_range(1.0..500.0), rng.gen_range(10.0..540.0));
            let target = Vec3::new(rng.gen_range(214.0..342.0), y, rng.gen_range(228.0..331.0));
            GpuProbeQuery { a: v4(o, 3.0e38), b: v4((target - o).normalize(), 0.0) }
        })
        .collect();
    for prims in [vec![ceiling, lamp], vec![lamp, ceiling]] {
        let Some(out) = probe_rq(&arrays(prims), probe_mode::CLOSEST_HIT, &queries) else {
            return;
        };
        let lamp_hits = out.iter().filter(|r| r[0] >= 0.0 && r[1] == 1.0).count();
        assert_eq!(lamp_hits, queries.len(), "rays into the lamp must see it");
    }
}

#[test]
fn auto_without_ray_queries_falls_back_and_rayquery_names_what_is_missing() {
    // The resolution on the test device's description: as it is, as a GPU, and with the
    // extension taken away.
    let Some(renderer) = renderer() else { return };
    let mut info = renderer.ctx.info.clone();
    assert_eq!(info.ray_query_missing, None, "{}: the test device must have ray queries", info.name);
    let resolve = |a, info: &radioray::gpu::DeviceInfo| radioray::gpu::accel::resolve(Some(a), info);
    let cpu = info.device_type == ash::vk::PhysicalDeviceType::CPU;
    let auto = if cpu { AccelKind::Bvh } else { AccelKind::RayQuery };
    assert_eq!(resolve(Accel::Auto, &info).expect("auto"), auto, "auto: rayquery on a GPU, bvh on a CPU device");
    assert_eq!(resolve(Accel::Rayquery, &info).expect("rayquery"), AccelKind::RayQuery);
    let mut gpu = info.clone();
    gpu.device_type = ash::vk::PhysicalDeviceType::DISCRETE_GPU;
    assert_eq!(resolve(Accel::Auto, &gpu).expect("auto"), AccelKind::RayQuery);
    info.ray_query_missing = Some("VK_KHR_ray_query".into());
    info.device_type = ash::vk::PhysicalDeviceType::DISCRETE_GPU;
    assert_eq!(radioray::gpu::accel::resolve(Some(Accel::Auto), &info).expect("auto"), AccelKind::Bvh);
    assert_eq!(radioray::gpu::accel::resolve(Some(Accel::Bvh), &info).expect("bvh"), AccelKind::Bvh);
    let e = radioray::gpu::accel::resolve(Some(Accel::Rayquery), &info).expect_err("rayquery must fail");
    let text = e.to_string();
    for part in ["VK_KHR_ray_query", "--accel bvh", "ci/setup.sh"] {
        assert!(text.contains(part), "the error must name {part}: {text}");
    }
    assert_eq!(e.exit_code(), 2);
}

#[test]
fn cli_renders_with_either_traversal_and_says_which() {
    if renderer().is_none() {
        return;
    }
    let dir = builder::temp_dir("rayquery_cli");
    let mut images = Vec::new();
    for accel in ["bvh", "rayquery"] {
        let png = dir.join(format!("{accel}.png"));
        let args = [
            "render",
            "--accel",
            accel,
            "--width",
            "48",
            "--height",
            "48",
            "--no-cache",
            "-q",
            "-o",
            png.to_str().expect("utf-8"),
        ];
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_radioray")).args(args).output().expect("run radioray");
        let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success(), "{args:?}: {stderr}");
        let named = if accel == "rayquery" { "rayquery (built".to_string() } else { format!(", {accel} |") };
        assert!(stdout.contains(&named), "{args:?}: the summary should name the traversal ({named}): {stdout}");
        images.push(std::fs::read(&png).expect("the image"));
    }
    assert!(images[0] == images[1], "the Cornell box's PNG differs between the traversals");
    // A bad RADIORAY_ACCEL is an input error naming the variable.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_radioray"))
        .args(["render", "-o", dir.join("x.png").to_str().expect("utf-8")])
        .env("RADIORAY_ACCEL", "sideways")
        .output()
        .expect("run radioray");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("RADIORAY_ACCEL=sideways") && stderr.contains("auto, bvh or rayquery"), "{stderr}");
}

/// The BLASes are compacted after their build where the driver says the copy would be
/// smaller (lavapipe's builds are exact, so there it is skipped unless forced by
/// RADIORAY_COMPACT_BLAS=always): the compacted structures trace the image of the ones as
/// built, bit for bit, with no validation message.
#[test]
fn compacted_blases_trace_the_image_of_the_blases_as_built() {
    if common::skipped(common::Skip::RayQuery) {
        return;
    }
    let render = |compact: &str| {
        let out = common::temp(&format!("compact-{compact}.png"));
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_radioray"))
            .args(["render", "-q", "--accel", "rayquery", "--width", "32", "--height", "32", "--spp", "1", "-o"])
            .arg(&out)
            .arg(common::repo_path("scenes/bumpy_ball.toml"))
            .env("RADIORAY_COMPACT_BLAS", compact)
            .env("RADIORAY_VALIDATION", "1")
            .output()
            .expect("run radioray");
        let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
        assert!(run.status.success(), "{compact}: {}", String::from_utf8_lossy(&run.stderr));
        assert!(stdout.contains("compacted from"), "the summary gives the structures' sizes: {stdout}");
        std::fs::read(&out).expect("image")
    };
    let (built, compacted) = (render(""), render("always"));
    assert!(built == compacted, "the compacted BLASes trace another image");
}
