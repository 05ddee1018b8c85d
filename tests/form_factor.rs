//! The three form-factor estimators of the shaders (through the probe kernel) against
//! Lambert's exact value for points under an unoccluded square source, with tolerances
//! that follow from the sample count; and convergence of the unbiased estimator.

mod common;

use glam::{DVec3, Vec3};
use radioray::gpu::layout::{probe_mode, GpuProbeQuery};
use radioray::render::probe::{run_probe, ProbeRequest};
use radioray::render::scene_arrays::scene_arrays;
use radioray::scene::*;

const SIDE: f64 = 1.0;
const HEIGHT: f64 = 1.0;

/// A 1 × 1 emitting square at y = HEIGHT facing down, centred over the origin.
fn square_scene() -> Scene {
    let h = HEIGHT as f32;
    Scene {
        origin: "test".into(),
        camera: Camera { eye: Vec3::new(0.0, 0.5, -3.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 45.0, width: 8, height: 8 },
        materials: vec![Material {
            name: "light".into(),
            diffuse: Vec3::ZERO,
            emission: Vec3::ONE,
            mirror: Vec3::ZERO,
            transmission: Vec3::ZERO,
            ior: 1.5,
            texture: None,
        }],
        objects: vec![Object {
            name: "light".into(),
            material: 0,
            // edge_u × edge_v = x × z = −y: the source faces down.
            shape: Shape::Quad { origin: Vec3::new(-0.5, h, -0.5), edge_u: Vec3::new(1.0, 0.0, 0.0), edge_v: Vec3::new(0.0, 0.0, 1.0) },
            source: None,
        }],
        point_lights: vec![],
        textures: vec![],
        settings: RenderSettings::default(),
    }
}

fn corners() -> Vec<DVec3> {
    let (s, h) = (SIDE / 2.0, HEIGHT);
    vec![DVec3::new(-s, h, -s), DVec3::new(-s, h, s), DVec3::new(s, h, s), DVec3::new(s, h, -s)]
}

/// Lambert's contour formula in f64 (every corner above the receiver's horizon here).
fn lambert(x: DVec3, n: DVec3) -> f64 {
    let c = corners();
    let mut sum = 0.0;
    for i in 0..c.len() {
        let (a, b) = ((c[i] - x).normalize(), (c[(i + 1) % c.len()] - x).normalize());
        let cr = a.cross(b);
        sum += cr.length().atan2(a.dot(b)) * n.dot(cr.normalize());
    }
    sum.abs() / (2.0 * std::f64::consts::PI)
}

/// Standard deviation of the one-sample area estimator A·cosθx·cosθy/(π r²) at x, by a
/// dense midpoint rule: an upper bound for the stratified estimator's.
fn one_sample_sigma(x: DVec3, n: DVec3) -> f64 {
    let k = 200;
    let area = SIDE * SIDE;
    let (mut m1, mut m2) = (0.0, 0.0);
    for i in 0..k {
        for j in 0..k {
            let y = DVec3::new(-0.5 + (i as f64 + 0.5) / k as f64, HEIGHT, -0.5 + (j as f64 + 0.5) / k as f64);
            let w = y - x;
            let r2 = w.length_squared();
            let w = w / r2.sqrt();
            let g = (n.dot(w)).max(0.0) * w.y.max(0.0) / (std::f64::consts::PI * r2);
            let f = area * g;
            m1 += f;
            m2 += f * f;
        }
    }
    let count = (k * k) as f64;
    (m2 / count - (m1 / count).powi(2)).max(0.0).sqrt()
}

/// Receivers below the square: positions and slightly tilted normals, all unoccluded.
fn receivers() -> Vec<(DVec3, DVec3)> {
    (0..24)
        .map(|i| {
            let x = DVec3::new((i % 6) as f64 * 0.3 - 0.75, -0.2 * (i / 12) as f64, (i / 6 % 2) as f64 * 0.5 - 0.25);
            let n = DVec3::new(0.15 * ((i % 3) as f64 - 1.0), 1.0, 0.1 * ((i % 2) as f64)).normalize();
            (x, n)
        })
        .collect()
}

fn estimate(estimator: FormFactorEstimator, rays: u32, seed: u32, pts: &[(DVec3, DVec3)]) -> Option<Vec<[f32; 4]>> {
    let queries: Vec<GpuProbeQuery> = pts
        .iter()
        .map(|(x, n)| GpuProbeQuery { a: [x.x as f32, x.y as f32, x.z as f32, 0.0], b: [n.x as f32, n.y as f32, n.z as f32, 0.0] })
        .collect();
    let mut renderer = common::renderer()?;
    let request = ProbeRequest { mode: probe_mode::FORM_FACTOR, source: 0, seed, shadow_rays: rays, form_factor: estimator, adaptive_shadow_rays: false, queries: &queries };
    let out = run_probe(&mut renderer, &scene_arrays(&square_scene()), &request).expect("probe");
    common::assert_no_validation_messages();
    Some(out)
}

#[test]
fn shader_lambert_matches_the_f64_contour_formula() {
    let pts = receivers();
    let Some(out) = estimate(FormFactorEstimator::Analytic, 4, 0, &pts) else { return };
    for ((x, n), r) in pts.iter().zip(&out) {
        let want = lambert(*x, *n);
        assert!((r[3] as f64 - want).abs() < 2e-6 + 1e-5 * want, "x = {x}: shader Lambert {} vs {want}", r[3]);
    }
}

#[test]
fn analytic_estimator_is_exact_when_unoccluded() {
    let pts = receivers();
    let Some(out) = estimate(FormFactorEstimator::Analytic, 16, 3, &pts) else { return };
    for ((x, n), r) in pts.iter().zip(&out) {
        let want = lambert(*x, *n);
        assert_eq!(r[1], 1.0, "x = {x}: every shadow ray reaches the unoccluded source");
        assert!((r[0] as f64 - want).abs() < 2e-6 + 1e-5 * want, "x = {x}: analytic {} vs Lambert {want}", r[0]);
    }
}

#[test]
fn area_estimator_is_within_its_standard_error() {
    let pts = receivers();
    for rays in [16u32, 64, 256] {
        for seed in 0..3 {
            let Some(out) = estimate(FormFactorEstimator::Area, rays, seed, &pts) else { return };
            for ((x, n), r) in pts.iter().zip(&out) {
                let want = lambert(*x, *n);
                // 4 standard errors of the i.i.d. estimator: stratification only lowers the error.
                let tol = 4.0 * one_sample_sigma(*x, *n) / (rays as f64).sqrt() + 1e-6;
                let err = (r[0] as f64 - want).abs();
                assert!(err < tol, "{rays} rays, seed {seed}, x = {x}: area {} vs Lambert {want} (error {err:.2e} > {tol:.2e})", r[0]);
            }
        }
    }
}

#[test]
fn disc_estimator_is_within_error_plus_its_bias_bound() {
    let pts = receivers();
    for rays in [16u32, 256] {
        let (Some(disc), Some(area)) =
            (estimate(FormFactorEstimator::Disc, rays, 7, &pts), estimate(FormFactorEstimator::Area, rays, 7, &pts))
        else {
            return;
        };
        for (((x, n), d), a) in pts.iter().zip(&disc).zip(&area) {
            let want = lambert(*x, *n);
            // Each disc term is the area term times πr²/(πr² + A/N): never larger, and smaller
            // by at most the relative bias A/(N·π·r_min²), r_min = the distance to the source plane.
            let r_min = HEIGHT - x.y;
            let bias = want * (SIDE * SIDE) / (rays as f64 * std::f64::consts::PI * r_min * r_min);
            assert!(d[0] <= a[0] * (1.0 + 1e-6), "disc {} must not exceed area {} on the same samples", d[0], a[0]);
            let tol = 4.0 * one_sample_sigma(*x, *n) / (rays as f64).sqrt() + bias + 1e-6;
            let err = (d[0] as f64 - want).abs();
            assert!(err < tol, "{rays} rays, x = {x}: disc {} vs Lambert {want} (error {err:.2e} > {tol:.2e})", d[0]);
        }
    }
}

#[test]
fn area_estimator_converges() {
    let pts = receivers();
    let mut previous = f64::INFINITY;
    let mut errors = Vec::new();
    for rays in [4u32, 16, 64, 256, 1024] {
        let mut sum2 = 0.0;
        let mut count = 0.0;
        for seed in 0..4 {
            let Some(out) = estimate(FormFactorEstimator::Area, rays, 100 + seed, &pts) else { return };
            for ((x, n), r) in pts.iter().zip(&out) {
                let want = lambert(*x, *n);
                sum2 += ((r[0] as f64 - want) / want).powi(2);
                count += 1.0;
            }
        }
        let rms = (sum2 / count).sqrt();
        errors.push((rays, rms));
        // 4× the rays must at least halve the error's square (i.i.d. rate); stratified is faster.
        assert!(rms < previous * 0.71, "RMS relative error {rms:.3e} at {rays} rays did not fall from {previous:.3e}: {errors:?}");
        previous = rms;
    }
    eprintln!("area estimator RMS relative error by shadow rays: {errors:?}");
    // Over the whole range the error must fall at least at the Monte Carlo rate N^-1/2.
    let (first, last) = (errors[0], errors[errors.len() - 1]);
    let slope = (last.1 / first.1).ln() / (last.0 as f64 / first.0 as f64).ln();
    assert!(slope < -0.5, "error falls as N^{slope:.2}, slower than N^-0.5: {errors:?}");
}

#[test]
fn adaptive_shadow_rays_spend_four_where_unoccluded_and_more_in_a_penumbra() {
    let mut scene = square_scene();
    // A blocker at y = 0.5 covering x < 0: points under its edge see part of the source.
    scene.materials.push(Material { name: "grey".into(), diffuse: Vec3::splat(0.5), ior: 1.5, ..Default::default() });
    scene.objects.push(Object {
        name: "blocker".into(),
        material: 1,
        shape: Shape::Quad { origin: Vec3::new(-3.0, 0.5, -3.0), edge_u: Vec3::new(3.0, 0.0, 0.0), edge_v: Vec3::new(0.0, 0.0, 6.0) },
        source: None,
    });
    let lit = (DVec3::new(2.5, 0.0, 0.0), DVec3::Y); // far right: the blocker hides nothing
    let penumbra = (DVec3::new(0.0, 0.0, 0.0), DVec3::Y); // under the blocker's edge
    let queries: Vec<GpuProbeQuery> = [lit, penumbra]
        .iter()
        .map(|(x, n)| GpuProbeQuery { a: [x.x as f32, x.y as f32, x.z as f32, 0.0], b: [n.x as f32, n.y as f32, n.z as f32, 0.0] })
        .collect();
    let Some(mut renderer) = common::renderer() else { return };
    let request = ProbeRequest {
        mode: probe_mode::FORM_FACTOR,
        source: 0,
        seed: 5,
        shadow_rays: 64,
        form_factor: FormFactorEstimator::Analytic,
        adaptive_shadow_rays: true,
        queries: &queries,
    };
    let out = run_probe(&mut renderer, &scene_arrays(&scene), &request).expect("probe");
    common::assert_no_validation_messages();
    let want = lambert(lit.0, lit.1);
    assert_eq!(out[0][2], 4.0, "an unoccluded point spends the first 4 rays only: {:?}", out[0]);
    assert!((out[0][0] as f64 - want).abs() < 1e-5 * want + 2e-6, "and is exact with the analytic estimator: {} vs {want}", out[0][0]);
    assert!(out[1][2] > 4.0, "a penumbra point spends more: {:?}", out[1]);
    assert!(out[1][1] > 0.0 && out[1][1] < 1.0, "the penumbra point is partly visible: {:?}", out[1]);
}
