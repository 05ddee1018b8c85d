//! The three form-factor estimators of the shaders (through the probe kernel) against
//! Lambert's exact value for points under an unoccluded square source, with tolerances
//! that follow from the sample count; and convergence of the unbiased estimator.

mod common;

use glam::{DVec3, Vec3};
use radioray::gpu::layout::{probe_mode, GpuProbeQuery};
use radioray::render::probe::{run_probe, ProbeRequest};
use radioray::resident::arrays::scene_arrays;
use radioray::scene::*;

const SIDE: f64 = 1.0;
const HEIGHT: f64 = 1.0;

/// A 1 × 1 emitting square at y = HEIGHT facing down, centred over the origin.
fn square_scene() -> Scene {
    let h = HEIGHT as f32;
    Scene {
        origin: "test".into(),
        camera: Camera {
            eye: Vec3::new(0.0, 0.5, -3.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 45.0,
            width: 8,
            height: 8,
        },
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
            shape: Shape::Quad {
                origin: Vec3::new(-0.5, h, -0.5),
                edge_u: Vec3::new(1.0, 0.0, 0.0),
                edge_v: Vec3::new(0.0, 0.0, 1.0),
            },
            source: None,
        }],
        point_lights: vec![],
        textures: vec![],
        views: vec![],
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
        .map(|(x, n)| GpuProbeQuery {
            a: [x.x as f32, x.y as f32, x.z as f32, 0.0],
            b: [n.x as f32, n.y as f32, n.z as f32, 0.0],
        })
        .collect();
    let mut renderer = common::renderer()?;
    let request = ProbeRequest {
        mode: probe_mode::FORM_FACTOR,
        source: 0,
        seed,
        shadow_rays: rays,
        form_factor: estimator,
        adaptive_shadow_rays: false,
        queries: &queries,
    };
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
                assert!(
                    err < tol,
                    "{rays} rays, seed {seed}, x = {x}: area {} vs Lambert {want} (error {err:.2e} > {tol:.2e})",
                    r[0]
                );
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
        assert!(
            rms < previous * 0.71,
            "RMS relative error {rms:.3e} at {rays} rays did not fall from {previous:.3e}: {errors:?}"
        );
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
        shape: Shape::Quad {
            origin: Vec3::new(-3.0, 0.5, -3.0),
            edge_u: Vec3::new(3.0, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 6.0),
        },
        source: None,
    });
    let lit = (DVec3::new(2.5, 0.0, 0.0), DVec3::Y); // far right: the blocker hides nothing
    let penumbra = (DVec3::new(0.0, 0.0, 0.0), DVec3::Y); // under the blocker's edge
                                                          // 256 queries at each point: each query has its own sample pattern (its index).
    let queries: Vec<GpuProbeQuery> = [lit, penumbra]
        .iter()
        .flat_map(|(x, n)| {
            std::iter::repeat_n(
                GpuProbeQuery {
                    a: [x.x as f32, x.y as f32, x.z as f32, 0.0],
                    b: [n.x as f32, n.y as f32, n.z as f32, 0.0],
                },
                256,
            )
        })
        .collect();
    let Some(mut renderer) = common::renderer() else { return };
    let request = ProbeRequest {
        mode: probe_mode::FORM_FACTOR,
        source: 0,
        seed: 5,
        shadow_rays: 64,
        form_factor: FormFactorEstimator::Area,
        adaptive_shadow_rays: true,
        queries: &queries,
    };
    let out = run_probe(&mut renderer, &scene_arrays(&scene), &request).expect("probe");
    common::assert_no_validation_messages();
    let want = lambert(lit.0, lit.1);
    let (lit_out, penumbra_out) = out.split_at(256);
    // The unoccluded point: 4 rays, except the 1 in 8 random checks (4 + 64); and every
    // answer exact, checked or not (the check's control variate is exact there).
    let four = lit_out.iter().filter(|r| r[2] == 4.0).count();
    eprintln!(
        "adaptive: unoccluded point, {four} of 256 queries spent 4 rays, the others {:?}",
        lit_out.iter().find(|r| r[2] != 4.0)
    );
    assert!(lit_out.iter().all(|r| r[2] == 4.0 || r[2] == 68.0), "rays spent at an unoccluded point: 4, or 4 + 64");
    assert!((192..=250).contains(&four), "{four} of 256 unoccluded queries unchecked (expected about 7/8)");
    for r in lit_out {
        assert!((r[0] as f64 - want).abs() < 1e-5 * want + 2e-6, "an unoccluded point is exact: {} vs {want}", r[0]);
    }
    assert!(penumbra_out.iter().all(|r| r[2] > 4.0), "a penumbra point always spends more");
    assert!(penumbra_out.iter().all(|r| r[1] > 0.0 && r[1] < 1.0), "the penumbra point is partly visible");
}

/// Lambert's formula (f64) for the part x ≥ x0 of the square source, seen from x.
fn lambert_visible(x: DVec3, n: DVec3, x0: f64) -> f64 {
    let (s, h) = (SIDE / 2.0, HEIGHT);
    let c = [DVec3::new(x0, h, -s), DVec3::new(x0, h, s), DVec3::new(s, h, s), DVec3::new(s, h, -s)];
    let mut sum = 0.0;
    for i in 0..4 {
        let (a, b) = ((c[i] - x).normalize(), (c[(i + 1) % 4] - x).normalize());
        let cr = a.cross(b);
        sum += cr.length().atan2(a.dot(b)) * n.dot(cr.normalize());
    }
    sum.abs() / (2.0 * std::f64::consts::PI)
}

#[test]
fn adaptive_shadow_rays_are_unbiased_at_10_50_and_90_percent_visibility() {
    // A blocker at height 0.5 whose edge at x = b hides, from the origin, the part of the
    // source with x < 2b: 10 %, 50 % and 90 % of it stay visible for b = 0.2, 0, −0.2.
    // The exact form factor is Lambert's of the visible rectangle. The probes often all
    // miss a thin visible sliver (at 10 %, about 2/3 of the time), which the old rule
    // answered with 0 (0.41× the truth); the random check must make the mean right. Each
    // of 2^18 queries has its own pattern; the tolerance is the 2 % where the
    // mean's own noise (4 σ/√N, measured, printed) is below it.
    let x = DVec3::ZERO;
    let n = DVec3::Y;
    let Some(mut renderer) = common::renderer() else { return };
    for visible in [0.1f64, 0.5, 0.9] {
        let b = (0.5 - visible) / 2.0;
        let mut scene = square_scene();
        scene.materials.push(Material {
            name: "grey".into(),
            diffuse: Vec3::splat(0.5),
            ior: 1.5,
            ..Default::default()
        });
        scene.objects.push(Object {
            name: "blocker".into(),
            material: 1,
            shape: Shape::Quad {
                origin: Vec3::new(-3.0, 0.5, -3.0),
                edge_u: Vec3::new(3.0 + b as f32, 0.0, 0.0),
                edge_v: Vec3::new(0.0, 0.0, 6.0),
            },
            source: None,
        });
        let queries = vec![GpuProbeQuery { a: [0.0; 4], b: [0.0, 1.0, 0.0, 0.0] }; 1 << 18];
        let request = ProbeRequest {
            mode: probe_mode::FORM_FACTOR,
            source: 0,
            seed: 11,
            shadow_rays: 64,
            form_factor: FormFactorEstimator::Area,
            adaptive_shadow_rays: true,
            queries: &queries,
        };
        let out = run_probe(&mut renderer, &scene_arrays(&scene), &request).expect("probe");
        common::assert_no_validation_messages();
        let count = out.len() as f64;
        let mean = out.iter().map(|r| r[0] as f64).sum::<f64>() / count;
        let var = out.iter().map(|r| (r[0] as f64 - mean).powi(2)).sum::<f64>() / (count - 1.0);
        let rays = out.iter().map(|r| r[2] as f64).sum::<f64>() / count;
        let exact = lambert_visible(x, n, 2.0 * b);
        let noise = 4.0 * (var / count).sqrt() / exact;
        let error = (mean - exact) / exact;
        eprintln!(
            "adaptive, {:.0} % visible: mean F {mean:.6}, exact {exact:.6} ({error:+.4}), 4σ/√N = {noise:.4}, {rays:.1} rays a query",
            visible * 100.0
        );
        assert!(noise < 0.02, "the test cannot resolve 2 %: 4σ/√N = {noise:.4}");
        assert!(
            error.abs() < 0.02,
            "{:.0} % visible: the mean is {error:+.4} from the exact form factor",
            visible * 100.0
        );
    }
}
