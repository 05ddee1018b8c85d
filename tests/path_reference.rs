//! The reference path tracer against analytic answers: the white furnace (walls alone and
//! with a ball of each lobe), the closed
//! sphere with a small emitter (the method issue's case), a diffuse plane under a point light.
//! Every check judges red, green and blue separately, in scenes whose three channels have
//! different answers (a reflectance or an emission that differs per channel), so a channel
//! that reads another's value fails; each verdict is also fed a planted defect, below.

mod common;

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use glam::Vec3;
use radioray::render::frame::{render, FrameOptions, Method};
use radioray::resident::Renderer;
use radioray::scene::*;

const CHANNELS: [&str; 3] = ["red", "green", "blue"];

fn path() -> FrameOptions {
    FrameOptions { method: Method::Path, ..Default::default() }
}

fn material(name: &str, rho: Vec3, emission: Vec3) -> Material {
    Material { name: name.into(), diffuse: rho, emission, ior: 1.5, ..Default::default() }
}

fn rgb(v: Vec3) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

fn inside_sphere_camera(width: u32) -> Camera {
    Camera { eye: Vec3::ZERO, target: Vec3::Y, up: Vec3::Z, fov_y_deg: 90.0, width, height: width }
}

/// Renders of one scene (one image per seed).
type Runs = Vec<Vec<[f32; 3]>>;

/// Each scene's renders, made once per process: a check and its planted-defect test judge
/// the same images (renders are bit-deterministic, so a second render would only cost
/// time). None when the GPU tests are skipped.
fn renders(key: &str, make: impl FnOnce(&mut Renderer) -> Runs) -> Option<Arc<Runs>> {
    // Always taken before the renderer, so the two locks cannot deadlock.
    static DONE: Mutex<BTreeMap<String, Arc<Runs>>> = Mutex::new(BTreeMap::new());
    let mut done = DONE.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(runs) = done.get(key) {
        return Some(runs.clone());
    }
    let mut renderer = common::renderer()?;
    let runs = Arc::new(make(&mut renderer));
    common::assert_no_validation_messages();
    done.insert(key.into(), runs.clone());
    Some(runs)
}

/// `runs` with every pixel passed through `defect` (its index, its value).
fn planted(runs: &[Vec<[f32; 3]>], defect: impl Fn(usize, [f32; 3]) -> [f32; 3]) -> Runs {
    runs.iter().map(|run| run.iter().enumerate().map(|(i, &p)| defect(i, p)).collect()).collect()
}

/// One channel of a pixel times `scale`.
fn scale_channel(p: [f32; 3], c: usize, scale: f32) -> [f32; 3] {
    let mut p = p;
    p[c] *= scale;
    p
}

/// A closed cube of six inward-facing emitting quads (side 2, centred at the origin).
fn furnace_walls() -> Vec<Object> {
    let q = |name: &str, origin: Vec3, u: Vec3, v: Vec3| Object {
        name: name.into(),
        material: 0,
        shape: Shape::Quad { origin, edge_u: u, edge_v: v },
        source: None,
    };
    let (x, y, z) = (Vec3::X * 2.0, Vec3::Y * 2.0, Vec3::Z * 2.0);
    let lo = Vec3::splat(-1.0);
    // Each u × v points into the cube.
    vec![
        q("floor", lo, z, x),
        q("ceiling", Vec3::new(-1.0, 1.0, -1.0), x, z),
        q("left", lo, y, z),
        q("right", Vec3::new(1.0, -1.0, -1.0), z, y),
        q("front", lo, x, y),
        q("back", Vec3::new(-1.0, -1.0, 1.0), y, x),
    ]
}

/// The furnace walls alone, reflectance ρ and emission L_e per channel; the radiance is
/// L_e / (1 − ρ) in every direction (the second value).
fn empty_furnace(rho: Vec3, emission: Vec3) -> (Scene, [f64; 3]) {
    let scene = Scene {
        origin: format!("white furnace, rho = {rho}, emission = {emission}"),
        camera: Camera {
            eye: Vec3::new(0.1, 0.2, -0.3),
            target: Vec3::new(0.5, 0.6, 1.0),
            up: Vec3::Y,
            fov_y_deg: 100.0,
            width: 16,
            height: 16,
        },
        materials: vec![material("furnace", rho, emission)],
        objects: furnace_walls(),
        point_lights: vec![],
        textures: vec![],
        views: vec![],
        settings: RenderSettings::default(),
    };
    let want = std::array::from_fn(|c| emission[c] as f64 / (1.0 - rho[c] as f64));
    (scene, want)
}

/// The two empty furnaces: each channel its own ρ (one channel of each at 0.8, whose paths
/// run longest) and L_e, so each channel has its own answer.
fn empty_furnaces() -> [(Scene, [f64; 3]); 2] {
    [
        empty_furnace(Vec3::new(0.5, 0.65, 0.8), Vec3::ONE),
        empty_furnace(Vec3::new(0.8, 0.3, 0.5), Vec3::new(0.5, 2.0, 1.0)),
    ]
}

#[test]
fn white_furnace_radiance_is_emission_over_one_minus_rho() {
    // Inside any closed enclosure of uniform emission L_e and reflectance ρ, the radiance is
    // L_e / (1 − ρ) in every direction, in each channel on its own. The walls are sources,
    // so next-event estimation and BSDF sampling are both used and their MIS weights must
    // add to one.
    for (scene, want) in empty_furnaces() {
        if !furnace_holds(&scene.origin, &scene, FURNACE_SPP, want) {
            return;
        }
    }
}

/// Independent renders per furnace scene, and paths per pixel in each.
const SEEDS: u32 = 16;
const FURNACE_SPP: u32 = 64;
/// Family-wise false-alarm rate of the checks by [`furnace_verdict`]: half for the pixels,
/// half for the image means, each split evenly (Bonferroni) over the file's 7 scenes judged
/// that way (6 furnaces of 16 × 16, the glass ball of 8 × 8) and their 3 channels.
const ALPHA: f64 = 0.01;
const FURNACE_SCENES: f64 = 7.0;

/// SEEDS path-traced renders of `scene`, `spp` paths a pixel.
fn furnace_runs(scene: &Scene, spp: u32) -> Option<Arc<Runs>> {
    validate(scene).expect("valid");
    renders(&format!("{} ({spp} spp)", scene.origin), |renderer| {
        (0..SEEDS)
            .map(|k| {
                let mut scene = scene.clone();
                // Seeds as measured (every seed is its own stream since seed_stream).
                scene.settings.seed = (k + 1) << 20;
                scene.settings.spp = spp;
                render(renderer, &scene, &path()).expect("render").pixels
            })
            .collect()
    })
}

/// Judges renders (one per seed) of a scene in which every pixel's expectation is `want`,
/// from the renders' own spread, in each channel: every pixel's mean against `want`
/// (Student's t, its variance estimated per pixel, since a glass ball's pixels are noisier
/// than the walls'), and the image mean (normal: its variance sums every pixel's). A leak,
/// a lobe that loses or gains energy, a bad sample or a channel that reads another's value
/// shows in one or both. Ok: what was measured.
fn furnace_verdict(runs: &[Vec<[f32; 3]>], want: [f64; 3]) -> Result<String, String> {
    use statrs::distribution::{ContinuousCDF, Normal, StudentsT};
    let (r, pixels) = (runs.len() as f64, runs[0].len());
    let t = StudentsT::new(0.0, 1.0, r - 1.0).unwrap();
    let pixel_alpha = ALPHA / 2.0 / (FURNACE_SCENES * 3.0 * pixels as f64);
    let mean_alpha = ALPHA / 2.0 / (FURNACE_SCENES * 3.0);
    let (mut measured, mut failures) = (Vec::new(), Vec::new());
    for (c, channel) in CHANNELS.iter().enumerate() {
        let want = want[c];
        let (mut worst_p, mut worst_pixel, mut variance_of_mean) = (1.0f64, 0, 0.0);
        let mut image_mean = 0.0;
        for i in 0..pixels {
            let mean = runs.iter().map(|run| run[i][c] as f64).sum::<f64>() / r;
            let var = runs.iter().map(|run| (run[i][c] as f64 - mean).powi(2)).sum::<f64>() / (r - 1.0);
            image_mean += mean / pixels as f64;
            variance_of_mean += var / r / (pixels * pixels) as f64;
            let p = if var > 0.0 {
                2.0 * (1.0 - t.cdf(((mean - want) / (var / r).sqrt()).abs()))
            } else if (mean - want).abs() <= 1e-5 * want {
                1.0
            } else {
                0.0
            };
            if p < worst_p {
                (worst_p, worst_pixel) = (p, i);
            }
        }
        let z = (image_mean - want) / variance_of_mean.sqrt();
        let p_mean = 2.0 * (1.0 - Normal::new(0.0, 1.0).unwrap().cdf(z.abs()));
        measured.push(format!(
            "{channel} mean {image_mean:.5} (want {want:.5}, z = {z:+.2}), least likely pixel {worst_pixel}: p = {worst_p:.2e}"
        ));
        if !(worst_p >= pixel_alpha) {
            failures.push(format!(
                "{channel}: pixel {worst_pixel}'s mean is off {want} with p = {worst_p:.2e} < {pixel_alpha:.1e}"
            ));
        }
        if !(p_mean >= mean_alpha) {
            failures.push(format!(
                "{channel}: image mean {image_mean} vs {want}: z = {z:.2}, p = {p_mean:.2e} < {mean_alpha:.1e}"
            ));
        }
    }
    if failures.is_empty() {
        Ok(measured.join("; "))
    } else {
        Err(format!("{} (measured: {})", failures.join("; "), measured.join("; ")))
    }
}

/// [`furnace_verdict`] on `scene`'s renders, every pixel's expectation `want`. False when
/// the GPU tests are skipped.
fn furnace_holds(what: &str, scene: &Scene, spp: u32, want: [f64; 3]) -> bool {
    let Some(runs) = furnace_runs(scene, spp) else { return false };
    match furnace_verdict(&runs, want) {
        Ok(measured) => eprintln!("{what}: {measured}"),
        Err(failure) => panic!("{what}: {failure}"),
    }
    true
}

#[test]
fn white_furnace_holds_for_every_lobe() {
    // A ball that neither absorbs nor emits, inside the furnace (walls ρ = (0.5, 0.6, 0.4),
    // L_e = (1, 2, 0.6), so L = (2, 5, 1) everywhere), leaves that radiance in every
    // direction, whatever its lobe: white diffuse, a perfect mirror, clear glass (Fresnel
    // choice, refraction, eta^2 in and out, total internal reflection inside), and a ball
    // half diffuse, half mirror (the lobe choice and its weight). The camera sees the ball
    // in the middle of the frame.
    let (walls, emission) = (Vec3::new(0.5, 0.6, 0.4), Vec3::new(1.0, 2.0, 0.6));
    let want = std::array::from_fn(|c| emission[c] as f64 / (1.0 - walls[c] as f64));
    let lobes = [
        ("white diffuse", Material { name: "ball".into(), diffuse: Vec3::ONE, ior: 1.5, ..Default::default() }),
        ("mirror", Material { name: "ball".into(), mirror: Vec3::ONE, ior: 1.5, ..Default::default() }),
        ("glass", Material { name: "ball".into(), transmission: Vec3::ONE, ior: 1.5, ..Default::default() }),
        (
            "half diffuse, half mirror",
            Material {
                name: "ball".into(),
                diffuse: Vec3::splat(0.5),
                mirror: Vec3::splat(0.5),
                ior: 1.5,
                ..Default::default()
            },
        ),
    ];
    for (what, ball) in lobes {
        let mut objects = furnace_walls();
        objects.push(Object {
            name: "ball".into(),
            material: 1,
            shape: Shape::Sphere { center: Vec3::new(0.2, 0.1, 0.4), radius: 0.45 },
            source: None,
        });
        let scene = Scene {
            origin: format!("white furnace, {what} ball"),
            camera: Camera {
                eye: Vec3::new(0.0, 0.0, -0.9),
                target: Vec3::new(0.2, 0.1, 0.4),
                up: Vec3::Y,
                fov_y_deg: 70.0,
                width: 16,
                height: 16,
            },
            materials: vec![material("furnace", walls, emission), ball],
            objects,
            point_lights: vec![],
            textures: vec![],
            views: vec![],
            settings: RenderSettings::default(),
        };
        if !furnace_holds(&scene.origin, &scene, FURNACE_SPP, want) {
            return;
        }
    }
}

#[test]
fn furnace_verdict_rejects_a_planted_defect() {
    // The first empty furnace's renders, as rendered and with one defect each. Sizes from
    // the measured noise: the image mean's standard error is 2e-4 of the mean in the ρ = 0.5
    // channel, 1.2e-3 in the ρ = 0.8 one, and the bound 3.7 of them (measured: a channel
    // 0.6 % off is found in all three, 0.4 % not in the ρ = 0.8 one), so 1 % is found with
    // room to spare; one pixel 20 % off is found by the pixel test in all three, 10 % not
    // in the ρ = 0.8 one, so 30 % (and too little of the image for the mean test).
    let [(scene, want), _] = empty_furnaces();
    let Some(runs) = furnace_runs(&scene, FURNACE_SPP) else { return };
    furnace_verdict(&runs, want).expect("the furnace as rendered");
    for c in 0..3 {
        for scale in [1.01f32, 0.99] {
            let verdict = furnace_verdict(&planted(&runs, |_, p| scale_channel(p, c, scale)), want);
            assert!(verdict.is_err(), "{} × {scale} passed: {verdict:?}", CHANNELS[c]);
        }
        for scale in [1.3f32, 0.7] {
            let one_pixel = planted(&runs, |i, p| if i == 100 { scale_channel(p, c, scale) } else { p });
            let verdict = furnace_verdict(&one_pixel, want);
            assert!(
                verdict.as_ref().is_err_and(|e| e.contains("pixel 100's mean is off")),
                "pixel 100's {} × {scale} was not found by the pixel test: {verdict:?}",
                CHANNELS[c]
            );
        }
    }
    // Red and blue swapped (a channel read from the wrong place).
    let verdict = furnace_verdict(&planted(&runs, |_, p| [p[2], p[1], p[0]]), want);
    assert!(verdict.is_err(), "red and blue swapped passed: {verdict:?}");
    // The glass ball's path-traced renders: their image mean's standard error is 2e-4 of
    // it (measured: one channel 0.1 % off is found, z = 4.4 or more), so 0.2 %.
    let (glass, glass_want) = camera_inside_glass();
    let Some(glass_runs) = furnace_runs(&glass, GLASS_SPP) else { return };
    furnace_verdict(&glass_runs, glass_want).expect("the glass ball as rendered");
    for c in 0..3 {
        for scale in [1.002f32, 0.998] {
            let verdict = furnace_verdict(&planted(&glass_runs, |_, p| scale_channel(p, c, scale)), glass_want);
            assert!(verdict.is_err(), "glass ball, {} × {scale} passed: {verdict:?}", CHANNELS[c]);
        }
    }
}

/// Judges an image's mean radiance against `want` in each channel: a relative error within
/// `tolerance`. Ok: what was measured.
fn mean_verdict(pixels: &[[f32; 3]], want: [f64; 3], tolerance: f64) -> Result<String, String> {
    let (mut measured, mut failures) = (Vec::new(), Vec::new());
    for (c, channel) in CHANNELS.iter().enumerate() {
        let mean = pixels.iter().map(|p| p[c] as f64).sum::<f64>() / pixels.len() as f64;
        let relative = (mean - want[c]) / want[c];
        measured.push(format!("{channel} {mean:.6} (want {:.6}, relative {relative:+.2e})", want[c]));
        if !(relative.abs() < tolerance) {
            failures.push(format!("{channel}: mean {mean} vs {} (tolerance {tolerance:.2e})", want[c]));
        }
    }
    if failures.is_empty() {
        Ok(measured.join(", "))
    } else {
        Err(format!("{} (measured: {})", failures.join("; "), measured.join(", ")))
    }
}

/// The closed sphere (radius 1) with a small emitting square (side a, radiance 100) on its
/// floor, ρ per channel; the camera looks up, away from the emitter. Also: every pixel's
/// radiance (it sees the wall, L = B / π) and the check's relative tolerance.
fn sphere_with_a_small_emitter() -> (Scene, [f64; 3], f64) {
    let (rho, a, radiance) = (Vec3::new(0.5, 0.7, 0.3), 0.1f32, 100.0f32);
    let y = -(1.0 - a * a / 2.0).sqrt() + 1e-4;
    let scene = Scene {
        origin: "sphere interior".into(),
        camera: inside_sphere_camera(16),
        materials: vec![material("wall", rho, Vec3::ZERO), material("patch", rho, Vec3::splat(radiance))],
        objects: vec![
            Object {
                name: "sphere".into(),
                material: 0,
                shape: Shape::Sphere { center: Vec3::ZERO, radius: 1.0 },
                source: None,
            },
            Object {
                name: "patch".into(),
                material: 1,
                shape: Shape::Quad {
                    origin: Vec3::new(-a / 2.0, y, -a / 2.0),
                    edge_u: Vec3::new(0.0, 0.0, a),
                    edge_v: Vec3::new(a, 0.0, 0.0),
                },
                source: None,
            },
        ],
        point_lights: vec![],
        textures: vec![],
        views: vec![],
        settings: RenderSettings { spp: 256, ..Default::default() },
    };
    let (e, a_e, a_total) = (std::f64::consts::PI * radiance as f64, (a * a) as f64, 4.0 * std::f64::consts::PI);
    let want = std::array::from_fn(|c| {
        let rho = rho[c] as f64;
        rho * e * a_e / (a_total * (1.0 - rho)) / std::f64::consts::PI
    });
    // A_e/A_total as in the method's test, plus the flat square's sagitta (up to π·A_e/A_total,
    // see tests/radiosity.rs), plus the noise of 65 536 paths (measured: a few 1e-4).
    let tolerance = (1.0 + std::f64::consts::PI) * a_e / a_total + 1e-3;
    (scene, want, tolerance)
}

fn sphere_render(scene: &Scene) -> Option<Arc<Runs>> {
    renders(&scene.origin, |renderer| vec![render(renderer, scene, &path()).expect("render").pixels])
}

#[test]
fn closed_sphere_with_a_small_emitter() {
    let (scene, want, tolerance) = sphere_with_a_small_emitter();
    let Some(runs) = sphere_render(&scene) else { return };
    match mean_verdict(&runs[0], want, tolerance) {
        Ok(measured) => eprintln!("sphere interior (path tracer): {measured}"),
        Err(failure) => panic!("sphere interior (path tracer): {failure}"),
    }
}

/// The diffuse plane y = 0 (ρ per channel) under a point light (intensity per channel),
/// seen from above.
fn plane_under_a_point_light() -> Scene {
    Scene {
        origin: "plane under a point light".into(),
        camera: Camera {
            eye: Vec3::new(0.0, 3.0, 0.0),
            target: Vec3::ZERO,
            up: Vec3::Z,
            fov_y_deg: 30.0,
            width: 16,
            height: 16,
        },
        materials: vec![material("tinted", Vec3::new(0.5, 0.8, 0.3), Vec3::ZERO)],
        objects: vec![Object {
            name: "floor".into(),
            material: 0,
            shape: Shape::Quad {
                origin: Vec3::new(-5.0, 0.0, -5.0),
                edge_u: Vec3::new(0.0, 0.0, 10.0),
                edge_v: Vec3::new(10.0, 0.0, 0.0),
            },
            source: None,
        }],
        point_lights: vec![PointLight {
            name: "bulb".into(),
            position: Vec3::new(0.3, 2.0, -0.2),
            intensity: Vec3::new(10.0, 7.0, 4.0),
        }],
        textures: vec![],
        views: vec![],
        settings: RenderSettings { spp: 256, ..Default::default() },
    }
}

/// Per pixel and channel of the plane's render: the expected radiance L = ρ/π · I cosθ / r²,
/// box-filtered over the pixel on the CPU, and the tolerance of the render's value.
fn plane_expectation(scene: &Scene) -> Vec<[(f64, f64); 3]> {
    let camera = &scene.camera;
    let (rho, intensity) = (rgb(scene.materials[0].diffuse), rgb(scene.point_lights[0].intensity));
    let forward = (camera.target - camera.eye).normalize();
    let right = forward.cross(camera.up).normalize();
    let up = right.cross(forward);
    let tan_half = (camera.fov_y_deg.to_radians() * 0.5).tan() as f64;
    let light = scene.point_lights[0].position.as_dvec3();
    let (width, spp) = (camera.width as usize, scene.settings.spp as f64);
    let mut expected = Vec::new();
    for py in 0..width {
        for px in 0..width {
            // cosθ / (π r²), the part of L that every channel shares.
            let (mut sum, mut sum2) = (0.0, 0.0);
            let k = 16;
            for sy in 0..k {
                for sx in 0..k {
                    let nx = ((px as f64 + (sx as f64 + 0.5) / k as f64) / width as f64) * 2.0 - 1.0;
                    let ny = ((py as f64 + (sy as f64 + 0.5) / k as f64) / width as f64) * 2.0 - 1.0;
                    let d = (forward.as_dvec3() + nx * tan_half * right.as_dvec3() - ny * tan_half * up.as_dvec3())
                        .normalize();
                    let x = camera.eye.as_dvec3() + d * (camera.eye.y as f64 / -d.y);
                    let to = light - x;
                    let r2 = to.length_squared();
                    let g = (to.y / r2.sqrt()) / r2 / std::f64::consts::PI;
                    sum += g;
                    sum2 += g * g;
                }
            }
            let mean = sum / (k * k) as f64;
            let spread = (sum2 / (k * k) as f64 - mean * mean).max(0.0).sqrt();
            expected.push(std::array::from_fn(|c| {
                let (want, sigma) = (rho[c] * intensity[c] * mean, rho[c] * intensity[c] * spread);
                // Jittered primary rays average L over the pixel: their error is the spread
                // of L within the pixel over √spp; 4 standard errors, plus f32 rounding.
                (want, 4.0 * sigma / spp.sqrt() + 1e-5 * want)
            }));
        }
    }
    expected
}

/// Judges the plane's render against [`plane_expectation`], every pixel in each channel.
/// Ok: what was measured (each channel's worst pixel error, in tolerances).
fn plane_verdict(pixels: &[[f32; 3]], expected: &[[(f64, f64); 3]]) -> Result<String, String> {
    let mut measured = Vec::new();
    let mut failed = false;
    for (c, channel) in CHANNELS.iter().enumerate() {
        let (mut worst, mut worst_pixel) = (0.0f64, 0);
        for (i, (p, e)) in pixels.iter().zip(expected).enumerate() {
            let (want, tolerance) = e[c];
            let error = (p[c] as f64 - want).abs() / tolerance;
            if !(error <= worst) {
                (worst, worst_pixel) = (error, i);
            }
        }
        measured.push(format!("{channel} {worst:.2} (pixel {worst_pixel})"));
        failed |= !(worst < 1.0);
    }
    let measured = format!("worst pixel error of its tolerance: {}", measured.join(", "));
    if failed {
        Err(format!("a pixel is a tolerance or more off the box-filtered ρ I cos / (π r²): {measured}"))
    } else {
        Ok(measured)
    }
}

fn plane_render(scene: &Scene) -> Option<Arc<Runs>> {
    renders(&scene.origin, |renderer| vec![render(renderer, scene, &path()).expect("render").pixels])
}

#[test]
fn diffuse_plane_under_a_point_light() {
    let scene = plane_under_a_point_light();
    let Some(runs) = plane_render(&scene) else { return };
    match plane_verdict(&runs[0], &plane_expectation(&scene)) {
        Ok(measured) => eprintln!("plane under a point light: {measured}"),
        Err(failure) => panic!("plane under a point light: {failure}"),
    }
}

/// The camera at the centre of a glass ball (n = 1.5), looking through its wall at an
/// emitter of radiance L_e per channel; also the radiance every pixel sees (below).
fn camera_inside_glass() -> (Scene, [f64; 3]) {
    let emission = Vec3::new(10.0, 6.0, 3.0);
    let glass = Material { name: "glass".into(), transmission: Vec3::ONE, ior: 1.5, ..Default::default() };
    let lamp = Material { name: "lamp".into(), emission, ior: 1.5, ..Default::default() };
    let scene = Scene {
        origin: "camera inside glass".into(),
        camera: Camera { eye: Vec3::ZERO, target: Vec3::Z, up: Vec3::Y, fov_y_deg: 4.0, width: 8, height: 8 },
        materials: vec![glass, lamp],
        objects: vec![
            Object {
                name: "ball".into(),
                material: 0,
                shape: Shape::Sphere { center: Vec3::ZERO, radius: 1.0 },
                source: None,
            },
            // Faces −z, towards the camera: (0,2,0) × (2,0,0) = (0,0,−4).
            Object {
                name: "lamp".into(),
                material: 1,
                shape: Shape::Quad {
                    origin: Vec3::new(-1.0, -1.0, 3.0),
                    edge_u: Vec3::new(0.0, 2.0, 0.0),
                    edge_v: Vec3::new(2.0, 0.0, 0.0),
                },
                source: None,
            },
        ],
        point_lights: vec![],
        textures: vec![],
        views: vec![],
        settings: RenderSettings { spp: 64, ..Default::default() },
    };
    let f0 = ((1.5f64 - 1.0) / 2.5).powi(2);
    // The pixels are within 2.9° of the axis, where F differs from F0 by < 1e-4.
    let want = std::array::from_fn(|c| 1.5f64 * 1.5 * (1.0 - f0) * emission[c] as f64 / (1.0 - f0 * f0));
    (scene, want)
}

/// Paths a pixel of each of the path tracer's SEEDS renders of the glass ball.
const GLASS_SPP: u32 = 1024;

/// The RadioRay method's render of the glass ball (its delta lobes are traced, not sampled:
/// one render has no noise to speak of).
fn glass_radioray_render(scene: &Scene) -> Option<Arc<Runs>> {
    validate(scene).expect("valid");
    renders(&format!("{} (RadioRay)", scene.origin), |renderer| {
        let options = FrameOptions { method: Method::Radioray, ..Default::default() };
        vec![render(renderer, scene, &options).expect("render").pixels]
    })
}

#[test]
fn radiance_scales_by_eta_squared_inside_glass() {
    // The camera sits at the centre of a glass ball (n = 1.5) and looks, through its wall at
    // normal incidence, at an emitter. Radiance entering a denser medium is compressed into
    // a smaller solid angle: inside the glass it is n² (1 − F) L_e, F = ((n − 1)/(n + 1))²
    // the Fresnel reflectance, plus what the wall reflects twice inside the ball (back to
    // the far wall, where 1 − F leaves for the black background): n² (1 − F) L_e / (1 − F²).
    // Both pass 2 and the path tracer must give it; without the n² they give 0.44× of it.
    // The path tracer picks reflection or refraction by F, so its paths are worth 0 or
    // ~n² L_e: a relative spread of ~0.2 a path, 3e-3 (measured) over the 4096 paths of
    // one 64-spp render, three times the 1e-3 asked of pass 2. It is judged like a furnace,
    // from SEEDS renders of GLASS_SPP: the image mean's standard error is 2e-4 (measured),
    // the bound 3.7 of them, inside that 1e-3.
    let (scene, want) = camera_inside_glass();
    let Some(radioray) = glass_radioray_render(&scene) else { return };
    match mean_verdict(&radioray[0], want, 1e-3) {
        Ok(measured) => eprintln!("camera inside glass, Radioray: {measured}"),
        Err(failure) => panic!("camera inside glass, Radioray: {failure}"),
    }
    furnace_holds("camera inside glass, Path", &scene, GLASS_SPP, want);
}

#[test]
fn mean_verdict_rejects_a_planted_defect() {
    // The sphere's tolerance is 4.3e-3 of the answer (its render measured within 1.3e-3),
    // the glass ball's 1e-3 (RadioRay within 1e-6): one channel off by 1 % or by 0.2 % of
    // the render is past them, whatever the render's own error.
    let (sphere, sphere_want, tolerance) = sphere_with_a_small_emitter();
    let (glass, glass_want) = camera_inside_glass();
    let Some(sphere_runs) = sphere_render(&sphere) else { return };
    let Some(glass_runs) = glass_radioray_render(&glass) else { return };
    mean_verdict(&sphere_runs[0], sphere_want, tolerance).expect("the sphere as rendered");
    mean_verdict(&glass_runs[0], glass_want, 1e-3).expect("the glass ball as rendered");
    for c in 0..3 {
        for scale in [1.01f32, 0.99] {
            let verdict =
                mean_verdict(&planted(&sphere_runs, |_, p| scale_channel(p, c, scale))[0], sphere_want, tolerance);
            assert!(verdict.is_err(), "sphere, {} × {scale} passed: {verdict:?}", CHANNELS[c]);
        }
        for scale in [1.002f32, 0.998] {
            let verdict = mean_verdict(&planted(&glass_runs, |_, p| scale_channel(p, c, scale))[0], glass_want, 1e-3);
            assert!(verdict.is_err(), "glass ball, {} × {scale} passed: {verdict:?}", CHANNELS[c]);
        }
    }
}

#[test]
fn plane_verdict_rejects_a_planted_defect() {
    // The tolerances are 0.04 % to 0.5 % of the pixels' values, and the render's pixels
    // within 0.87 of theirs (the same in every channel: one set of primary rays): one
    // channel 1 % off moves every pixel 2 tolerances or more, past its bound whichever way
    // its own error points. Pixel 100's tolerance
    // is 0.19 % and its error 0.13 of it, so it alone 1 % off is ~5 tolerances off.
    let scene = plane_under_a_point_light();
    let Some(runs) = plane_render(&scene) else { return };
    let expected = plane_expectation(&scene);
    plane_verdict(&runs[0], &expected).expect("the plane as rendered");
    for c in 0..3 {
        for scale in [1.01f32, 0.99] {
            let verdict = plane_verdict(&planted(&runs, |_, p| scale_channel(p, c, scale))[0], &expected);
            assert!(verdict.is_err(), "{} × {scale} passed: {verdict:?}", CHANNELS[c]);
            let verdict = plane_verdict(
                &planted(&runs, |i, p| if i == 100 { scale_channel(p, c, scale) } else { p })[0],
                &expected,
            );
            assert!(verdict.is_err(), "pixel 100's {} × {scale} passed: {verdict:?}", CHANNELS[c]);
        }
    }
}
