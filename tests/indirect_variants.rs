//! The indirect variants (`face`, `paper`, `vertex`, `gather`, `adaptive`): all give the closed
//! sphere's analytic radiosity (inside a sphere every point sees every area alike, so the
//! traced first bounce and the photons' per-face mean agree), and each is deterministic.

mod common;

use glam::Vec3;
use radioray::radiosity::{IndirectMode, RadiositySettings};
use radioray::render::frame::{render, FrameOptions};
use radioray::scene::*;

fn sphere_scene() -> Scene {
    let (rho, a, radiance) = (0.5f32, 0.1f32, 100.0f32);
    let y = -(1.0 - a * a / 2.0).sqrt() + 1e-4;
    let m = |name: &str, e: f32| Material {
        name: name.into(),
        diffuse: Vec3::splat(rho),
        emission: Vec3::splat(e),
        ior: 1.5,
        ..Default::default()
    };
    Scene {
        origin: "sphere interior".into(),
        camera: Camera { eye: Vec3::ZERO, target: Vec3::Y, up: Vec3::Z, fov_y_deg: 90.0, width: 16, height: 16 },
        materials: vec![m("wall", 0.0), m("patch", radiance)],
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
        settings: RenderSettings {
            spp: 1,
            shadow_rays: 16,
            form_factor: FormFactorEstimator::Analytic,
            ..Default::default()
        },
    }
}

fn options(indirect: IndirectMode) -> FrameOptions {
    FrameOptions {
        radiosity: RadiositySettings { indirect, gather_rays: 64, ..Default::default() },
        ..Default::default()
    }
}

#[test]
fn every_variant_gives_the_closed_sphere_and_is_deterministic() {
    let scene = sphere_scene();
    let Some(mut renderer) = common::renderer() else { return };
    let (rho, a_e, a_total) = (0.5f64, 0.01f64, 4.0 * std::f64::consts::PI);
    let e = std::f64::consts::PI * 100.0;
    let want = rho * e * a_e / (a_total * (1.0 - rho)) / std::f64::consts::PI;
    for mode in
        [IndirectMode::Face, IndirectMode::Paper, IndirectMode::Vertex, IndirectMode::Gather, IndirectMode::Adaptive]
    {
        let a = render(&mut renderer, &scene, &options(mode)).expect("render");
        let b = render(&mut renderer, &scene, &options(mode)).expect("render");
        let bits = |p: &[[f32; 3]]| p.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.pixels), bits(&b.pixels), "{mode:?}: two renders differ");
        let mean = a.pixels.iter().map(|p| p[1] as f64).sum::<f64>() / a.pixels.len() as f64;
        let rel = (mean - want).abs() / want;
        // As in tests/radiosity.rs: A_e/A_total for the method, π·A_e/A_total for the flat
        // emitter's sagitta; gather and adaptive add the noise of 64 rays a pixel (measured
        // ~1e-3).
        let noisy = matches!(mode, IndirectMode::Gather | IndirectMode::Adaptive);
        let tolerance = (1.0 + std::f64::consts::PI) * a_e / a_total + if noisy { 3e-3 } else { 0.0 };
        eprintln!("{mode:?}: mean radiance {mean:.6}, closed form {want:.6}, relative {rel:.2e}");
        assert!(rel < tolerance, "{mode:?}: {rel:.3e} from the closed form (tolerance {tolerance:.2e})");
    }
    common::assert_no_validation_messages();
}
