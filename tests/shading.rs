//! The shaders' own point-light and Fresnel functions (through the probe kernel) against
//! closed forms: I·cosθ/r², ((n−1)/(n+1))² at normal incidence, total internal reflection.

mod common;

use glam::Vec3;
use radioray::gpu::layout::{probe_mode, GpuProbeQuery};
use radioray::render::probe::{run_probe, ProbeRequest};
use radioray::resident::arrays::scene_arrays;
use radioray::scene::*;

fn scene(objects: Vec<Object>, point_lights: Vec<PointLight>) -> Scene {
    Scene {
        origin: "test".into(),
        camera: Camera {
            eye: Vec3::new(0.0, 1.0, -5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 45.0,
            width: 8,
            height: 8,
        },
        materials: vec![Material {
            name: "grey".into(),
            diffuse: Vec3::splat(0.5),
            emission: Vec3::ZERO,
            mirror: Vec3::ZERO,
            transmission: Vec3::ZERO,
            ior: 1.5,
            texture: None,
        }],
        objects,
        point_lights,
        textures: vec![],
        views: vec![],
        settings: RenderSettings::default(),
    }
}

fn q(a: Vec3, aw: f32, b: Vec3) -> GpuProbeQuery {
    GpuProbeQuery { a: [a.x, a.y, a.z, aw], b: [b.x, b.y, b.z, 0.0] }
}

fn probe(scene: &Scene, mode: u32, queries: &[GpuProbeQuery]) -> Option<Vec<[f32; 4]>> {
    let mut renderer = common::renderer()?;
    let request = ProbeRequest {
        mode,
        source: 0,
        seed: 1,
        shadow_rays: 1,
        form_factor: FormFactorEstimator::Area,
        adaptive_shadow_rays: false,
        queries,
    };
    let out = run_probe(&mut renderer, &scene_arrays(scene), &request).expect("probe");
    common::assert_no_validation_messages();
    Some(out)
}

#[test]
fn point_light_irradiance_is_intensity_cos_over_r_squared() {
    let light =
        PointLight { name: "bulb".into(), position: Vec3::new(0.3, 2.0, -0.1), intensity: Vec3::new(10.0, 5.0, 1.0) };
    // The floor is far below the query points, so nothing blocks the light.
    let floor = Object {
        name: "floor".into(),
        material: 0,
        shape: Shape::Quad {
            origin: Vec3::new(-5.0, -1.0, -5.0),
            edge_u: Vec3::new(0.0, 0.0, 10.0),
            edge_v: Vec3::new(10.0, 0.0, 0.0),
        },
        source: None,
    };
    let s = scene(vec![floor], vec![light.clone()]);
    let mut queries = Vec::new();
    let mut expected = Vec::new();
    for i in 0..64 {
        let x = Vec3::new((i % 8) as f32 * 0.7 - 2.5, 0.0, (i / 8) as f32 * 0.6 - 2.0);
        let n = Vec3::new(0.1 * (i % 3) as f32, 1.0, 0.0).normalize();
        let to = light.position - x;
        let r2 = to.length_squared();
        let cos = n.dot(to) / r2.sqrt();
        queries.push(q(x, 0.0, n));
        expected.push(light.intensity * cos.max(0.0) / r2);
    }
    let Some(out) = probe(&s, probe_mode::POINT_LIGHTS, &queries) else { return };
    for (got, want) in out.iter().zip(&expected) {
        for c in 0..3 {
            let rel = (got[c] - want[c]).abs() / want[c].max(1e-12);
            assert!(rel < 1e-5, "irradiance {} vs I cos/r^2 = {} (relative error {rel})", got[c], want[c]);
        }
    }
}

#[test]
fn point_light_is_shadowed_by_a_blocker() {
    let light = PointLight { name: "bulb".into(), position: Vec3::new(0.0, 3.0, 0.0), intensity: Vec3::ONE };
    let blocker = Object {
        name: "ball".into(),
        material: 0,
        shape: Shape::Sphere { center: Vec3::new(0.0, 1.5, 0.0), radius: 0.5 },
        source: None,
    };
    let s = scene(vec![blocker], vec![light]);
    let queries = [q(Vec3::ZERO, 0.0, Vec3::Y), q(Vec3::new(3.0, 0.0, 0.0), 0.0, Vec3::Y)];
    let Some(out) = probe(&s, probe_mode::POINT_LIGHTS, &queries) else { return };
    assert_eq!(out[0][0], 0.0, "the point under the ball must be in its hard shadow");
    assert!(out[1][0] > 0.0, "the point beside the ball must be lit");
}

/// Exact unpolarised Fresnel reflectance, in f64.
fn fresnel_reference(cos_i: f64, eta: f64) -> Option<f64> {
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    // n_i = eta, n_t = 1.
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    Some(0.5 * (rs * rs + rp * rp))
}

#[test]
fn fresnel_normal_incidence_matches_the_closed_form() {
    let s = scene(vec![], vec![]);
    let iors = [1.2f32, 1.33, 1.5, 2.0, 2.4];
    let queries: Vec<_> = iors.iter().map(|&n| q(Vec3::new(1.0, 1.0 / n, 0.0), 0.0, Vec3::ZERO)).collect();
    let Some(out) = probe(&s, probe_mode::FRESNEL, &queries) else { return };
    for (n, r) in iors.iter().zip(&out) {
        let want = ((n - 1.0) / (n + 1.0)).powi(2);
        assert!((r[0] - want).abs() < 1e-6, "ior {n}: R(0°) = {}, want ((n-1)/(n+1))² = {want}", r[0]);
        assert_eq!(r[1], 0.0, "no total internal reflection entering glass");
    }
}

#[test]
fn fresnel_matches_reference_and_total_internal_reflection_past_the_critical_angle() {
    let s = scene(vec![], vec![]);
    let ior = 1.5f64;
    let critical = (1.0 / ior).asin();
    let mut queries = Vec::new();
    let mut cases = Vec::new();
    for i in 0..90 {
        let theta = (i as f64 + 0.5).to_radians();
        for eta in [1.0 / ior, ior] {
            queries.push(q(Vec3::new(theta.cos() as f32, eta as f32, 0.0), 0.0, Vec3::ZERO));
            cases.push((theta, eta));
        }
    }
    let Some(out) = probe(&s, probe_mode::FRESNEL, &queries) else { return };
    for ((theta, eta), r) in cases.iter().zip(&out) {
        let deg = theta.to_degrees();
        match fresnel_reference(theta.cos(), *eta) {
            Some(want) => {
                // Within a hair of the critical angle f32 rounding may decide TIR either way.
                if eta > &1.0 && (theta - critical).abs() < 1e-3 {
                    continue;
                }
                assert_eq!(r[1], 0.0, "θ = {deg:.1}°, η = {eta:.3}: unexpected TIR");
                assert!((r[0] as f64 - want).abs() < 2e-5, "θ = {deg:.1}°, η = {eta:.3}: R = {}, want {want}", r[0]);
            }
            None => {
                assert!(*eta > 1.0 && *theta > critical, "reference TIR only past the critical angle");
                assert_eq!(
                    (r[0], r[1]),
                    (1.0, 1.0),
                    "θ = {deg:.1}° past the critical angle {:.2}°: must be TIR",
                    critical.to_degrees()
                );
            }
        }
    }
}
