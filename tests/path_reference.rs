//! The reference path tracer against analytic answers: the white furnace (walls alone and
//! with a ball of each lobe), the closed
//! sphere with a small emitter (the method issue's case), a diffuse plane under a point light.

mod common;

use glam::Vec3;
use radioray::render::frame::{render, FrameOptions, Method};
use radioray::scene::*;

fn path() -> FrameOptions {
    FrameOptions { method: Method::Path, ..Default::default() }
}

fn material(name: &str, rho: f32, emission: f32) -> Material {
    Material {
        name: name.into(),
        diffuse: Vec3::splat(rho),
        emission: Vec3::splat(emission),
        ior: 1.5,
        ..Default::default()
    }
}

fn inside_sphere_camera(width: u32) -> Camera {
    Camera { eye: Vec3::ZERO, target: Vec3::Y, up: Vec3::Z, fov_y_deg: 90.0, width, height: width }
}

fn mean_green(pixels: &[[f32; 3]]) -> f64 {
    pixels.iter().map(|p| p[1] as f64).sum::<f64>() / pixels.len() as f64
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

#[test]
fn white_furnace_radiance_is_emission_over_one_minus_rho() {
    // Inside any closed enclosure of uniform emission L_e and reflectance ρ, the radiance is
    // L_e / (1 − ρ) in every direction. The walls are sources, so next-event estimation and
    // BSDF sampling are both used and their MIS weights must add to one.
    for rho in [0.5f32, 0.8] {
        let scene = Scene {
            origin: "white furnace".into(),
            camera: Camera {
                eye: Vec3::new(0.1, 0.2, -0.3),
                target: Vec3::new(0.5, 0.6, 1.0),
                up: Vec3::Y,
                fov_y_deg: 100.0,
                width: 16,
                height: 16,
            },
            materials: vec![material("furnace", rho, 1.0)],
            objects: furnace_walls(),
            point_lights: vec![],
            textures: vec![],
            views: vec![],
            settings: RenderSettings::default(),
        };
        if !furnace_holds(&format!("rho = {rho}"), &scene, 1.0 / (1.0 - rho as f64)) {
            return;
        }
    }
}

/// Independent renders per furnace scene, and paths per pixel in each.
const SEEDS: u32 = 16;
const FURNACE_SPP: u32 = 64;
/// Family-wise false-alarm rate of the furnace checks: half for the pixels, half for the
/// image means, each split evenly (Bonferroni) over the file's 6 furnace scenes of 16 × 16.
const ALPHA: f64 = 0.01;
const FURNACE_SCENES: f64 = 6.0;

/// Renders `scene` (every pixel's expectation `want`) with the path tracer SEEDS times and
/// tests, from the renders' own spread: every pixel's mean against `want` (Student's t, its
/// variance estimated per pixel, since a glass ball's pixels are noisier than the walls'),
/// and the image mean (normal). A leak, a lobe that loses or gains energy or a bad sample
/// shows in one or both. False when the GPU tests are skipped.
fn furnace_holds(what: &str, scene: &Scene, want: f64) -> bool {
    use statrs::distribution::{ContinuousCDF, Normal, StudentsT};
    validate(scene).expect("valid");
    let Some(mut renderer) = common::renderer() else { return false };
    let mut runs = Vec::new();
    for k in 0..SEEDS {
        let mut scene = scene.clone();
        // Seeds far apart: consecutive seeds draw overlapping per-pixel streams (shifted by
        // a few pixels), which would correlate the renders.
        scene.settings.seed = (k + 1) << 20;
        scene.settings.spp = FURNACE_SPP;
        let out = render(&mut renderer, &scene, &path()).expect("render");
        runs.push(out.pixels.iter().map(|p| p[1] as f64).collect::<Vec<f64>>());
    }
    common::assert_no_validation_messages();
    let (r, pixels) = (SEEDS as f64, runs[0].len());
    let t = StudentsT::new(0.0, 1.0, r - 1.0).unwrap();
    let (mut worst_p, mut worst_pixel, mut variance_of_mean) = (1.0f64, 0, 0.0);
    let mut image_mean = 0.0;
    for i in 0..pixels {
        let mean = runs.iter().map(|run| run[i]).sum::<f64>() / r;
        let var = runs.iter().map(|run| (run[i] - mean).powi(2)).sum::<f64>() / (r - 1.0);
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
    eprintln!(
        "white furnace, {what}: mean {image_mean:.5} (want {want:.5}, z = {z:+.2}), least likely pixel {worst_pixel}: p = {worst_p:.2e}"
    );
    let pixel_alpha = ALPHA / 2.0 / (FURNACE_SCENES * pixels as f64);
    assert!(
        worst_p >= pixel_alpha,
        "{what}: pixel {worst_pixel}'s mean is off {want} with p = {worst_p:.2e} < {pixel_alpha:.1e}"
    );
    let mean_alpha = ALPHA / 2.0 / FURNACE_SCENES;
    assert!(
        p_mean >= mean_alpha,
        "{what}: image mean {image_mean} vs {want}: z = {z:.2}, p = {p_mean:.2e} < {mean_alpha:.1e}"
    );
    true
}

#[test]
fn white_furnace_holds_for_every_lobe() {
    // A ball that neither absorbs nor emits, inside the furnace (walls rho = 0.5, L_e = 1,
    // so L = 2 everywhere), leaves the radiance 2 in every direction, whatever its lobe:
    // white diffuse, a perfect mirror, clear glass (Fresnel choice, refraction, eta^2 in and
    // out, total internal reflection inside), and a ball half diffuse, half mirror (the
    // lobe choice and its weight). The camera sees the ball in the middle of the frame.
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
            materials: vec![material("furnace", 0.5, 1.0), ball],
            objects,
            point_lights: vec![],
            textures: vec![],
            views: vec![],
            settings: RenderSettings::default(),
        };
        if !furnace_holds(&format!("{what} ball"), &scene, 2.0) {
            return;
        }
    }
}

#[test]
fn closed_sphere_with_a_small_emitter() {
    let (rho, a, radiance) = (0.5f32, 0.1f32, 100.0f32);
    let y = -(1.0 - a * a / 2.0).sqrt() + 1e-4;
    let scene = Scene {
        origin: "sphere interior".into(),
        camera: inside_sphere_camera(16),
        materials: vec![material("wall", rho, 0.0), material("patch", rho, radiance)],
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
    let Some(mut renderer) = common::renderer() else { return };
    let out = render(&mut renderer, &scene, &path()).expect("render");
    common::assert_no_validation_messages();
    let (e, a_e, a_total) = (std::f64::consts::PI * radiance as f64, (a * a) as f64, 4.0 * std::f64::consts::PI);
    // The camera looks up, away from the emitter: every pixel sees the wall, L = B / π.
    let want = rho as f64 * e * a_e / (a_total * (1.0 - rho as f64)) / std::f64::consts::PI;
    let mean = mean_green(&out.pixels);
    // A_e/A_total as in the method's test, plus the flat square's sagitta (up to π·A_e/A_total,
    // see tests/radiosity.rs), plus the noise of 65 536 paths (measured: a few 1e-4).
    let tolerance = (1.0 + std::f64::consts::PI) * a_e / a_total + 1e-3;
    eprintln!(
        "sphere interior (path tracer): mean {mean:.6}, want {want:.6}, relative {:.2e}",
        (mean - want).abs() / want
    );
    assert!((mean - want).abs() / want < tolerance, "mean {mean} vs {want} (tolerance {tolerance:.2e})");
}

#[test]
fn diffuse_plane_under_a_point_light() {
    let (rho, intensity, height) = (0.5f32, 10.0f32, 2.0f32);
    let camera = Camera {
        eye: Vec3::new(0.0, 3.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::Z,
        fov_y_deg: 30.0,
        width: 16,
        height: 16,
    };
    let scene = Scene {
        origin: "plane under a point light".into(),
        camera: camera.clone(),
        materials: vec![material("grey", rho, 0.0)],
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
            position: Vec3::new(0.3, height, -0.2),
            intensity: Vec3::splat(intensity),
        }],
        textures: vec![],
        views: vec![],
        settings: RenderSettings { spp: 256, ..Default::default() },
    };
    let Some(mut renderer) = common::renderer() else { return };
    let out = render(&mut renderer, &scene, &path()).expect("render");
    common::assert_no_validation_messages();
    // The expected pixel: L = ρ/π · I cosθ / r², box-filtered over the pixel on the CPU.
    let forward = (camera.target - camera.eye).normalize();
    let right = forward.cross(camera.up).normalize();
    let up = right.cross(forward);
    let tan_half = (camera.fov_y_deg.to_radians() * 0.5).tan() as f64;
    let light = Vec3::new(0.3, height, -0.2).as_dvec3();
    let mut worst = 0.0f64;
    for py in 0..16 {
        for px in 0..16 {
            let (mut sum, mut sum2) = (0.0, 0.0);
            let k = 16;
            for sy in 0..k {
                for sx in 0..k {
                    let nx = ((px as f64 + (sx as f64 + 0.5) / k as f64) / 16.0) * 2.0 - 1.0;
                    let ny = ((py as f64 + (sy as f64 + 0.5) / k as f64) / 16.0) * 2.0 - 1.0;
                    let d = (forward.as_dvec3() + nx * tan_half * right.as_dvec3() - ny * tan_half * up.as_dvec3())
                        .normalize();
                    let x = camera.eye.as_dvec3() + d * (camera.eye.y as f64 / -d.y);
                    let to = light - x;
                    let r2 = to.length_squared();
                    let l = rho as f64 / std::f64::consts::PI * intensity as f64 * (to.y / r2.sqrt()) / r2;
                    sum += l;
                    sum2 += l * l;
                }
            }
            let want = sum / (k * k) as f64;
            // Jittered primary rays average L over the pixel: their error is the spread of L
            // within the pixel over √spp; 4 standard errors, plus f32 rounding.
            let sigma = (sum2 / (k * k) as f64 - want * want).max(0.0).sqrt();
            let tolerance = 4.0 * sigma / 256f64.sqrt() + 1e-5 * want;
            let got = out.pixels[py * 16 + px][1] as f64;
            worst = worst.max((got - want).abs() / tolerance);
        }
    }
    eprintln!("plane under a point light: worst pixel error {worst:.2} of its tolerance");
    assert!(worst < 1.0, "a pixel is {worst:.2} tolerances off the box-filtered I cos / r²");
}

#[test]
fn radiance_scales_by_eta_squared_inside_glass() {
    // The camera sits at the centre of a glass ball (n = 1.5) and looks, through its wall at
    // normal incidence, at an emitter. Radiance entering a denser medium is compressed into
    // a smaller solid angle: inside the glass it is n² (1 − F) L_e, F = ((n − 1)/(n + 1))²
    // the Fresnel reflectance, plus what the wall reflects twice inside the ball (back to
    // the far wall, where 1 − F leaves for the black background): n² (1 − F) L_e / (1 − F²).
    // Both pass 2 and the path tracer must give it; without the n² they give 0.44× of it.
    let glass = Material { name: "glass".into(), transmission: Vec3::ONE, ior: 1.5, ..Default::default() };
    let lamp = Material { name: "lamp".into(), emission: Vec3::splat(10.0), ior: 1.5, ..Default::default() };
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
    validate(&scene).expect("valid");
    let Some(mut renderer) = common::renderer() else { return };
    let f0 = ((1.5f64 - 1.0) / 2.5).powi(2);
    // The pixels are within 2.9° of the axis, where F differs from F0 by < 1e-4.
    let want = 1.5f64 * 1.5 * (1.0 - f0) * 10.0 / (1.0 - f0 * f0);
    for method in [Method::Radioray, Method::Path] {
        let out = render(&mut renderer, &scene, &FrameOptions { method, ..Default::default() }).expect("render");
        common::assert_no_validation_messages();
        let mean = mean_green(&out.pixels);
        eprintln!("camera inside glass, {method:?}: mean radiance {mean:.4} (want {want:.4})");
        assert!((mean - want).abs() / want < 1e-3, "{method:?}: {mean} vs {want}");
    }
}
