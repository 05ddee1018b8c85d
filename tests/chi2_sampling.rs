//! χ² goodness-of-fit tests of the shaders' sampling routines, as Mitsuba 3 and pbrt-v4
//! test theirs: the probe kernel draws samples with the shaders' own code and random
//! numbers; the host bins them and compares the counts with the probabilities the stated
//! density gives each bin, integrated numerically (not derived from the sampler).
//! Cells expecting fewer than 5 samples are pooled into one, as Pearson's test needs.
//!
//! The composite choices (the path tracer's lobe choice, light choice and Russian roulette,
//! the adaptive shadow-ray rule) are drawn by the code that renders too: the path tracer
//! itself at one path per pixel where the choice is written inline in its kernel, the probe
//! where it is a shared function. The photon budget's split among shooters is the host's
//! and deterministic, so it is checked exactly instead.
//!
//! Every test here is deterministic (fixed seeds); the thresholds are what make a pass
//! mean something: the file's χ² tests together would raise a false alarm with probability
//! [`ALPHA`] if the samplers were exactly right (Bonferroni: each test uses ALPHA / TESTS).
//! The composite-choice tests also show they can fail: the same samples against a
//! distribution a few percent off must be rejected (a planted defect; not counted in
//! TESTS, since it cannot raise a false alarm).

mod common;

use glam::{DVec2, DVec3, Vec3};
use indicatif::ProgressBar;
use radioray::gpu::layout::{probe_mode, GpuProbeQuery};
use radioray::gpu::Buffer;
use radioray::radiosity::pass1_photons::{share, MIN_PHOTONS_PER_SHOOTER};
use radioray::render::frame::{FrameOptions, Method};
use radioray::render::probe::{run_probe, ProbeRequest};
use radioray::render::session::Session;
use radioray::resident::arrays::scene_arrays;
use radioray::scene::*;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Family-wise false-alarm rate of the χ² tests in this file.
const ALPHA: f64 = 0.01;
/// An upper bound on the χ² tests in this file (each test below says how many it runs).
const TESTS: f64 = 64.0;
/// Samples per χ² test: a few hundred per cell on average.
const SAMPLES: usize = 200_000;

fn material(name: &str, emission: f32) -> Material {
    Material {
        name: name.into(),
        diffuse: Vec3::splat(0.5),
        emission: Vec3::splat(emission),
        mirror: Vec3::ZERO,
        transmission: Vec3::ZERO,
        ior: 1.5,
        texture: None,
    }
}

fn scene(objects: Vec<Object>) -> Scene {
    Scene {
        origin: "chi2 sampling".into(),
        camera: Camera {
            eye: Vec3::new(0.0, 1.0, -5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 45.0,
            width: 8,
            height: 8,
        },
        materials: vec![material("grey", 0.0), material("lamp", 1.0)],
        objects,
        point_lights: vec![],
        textures: vec![],
        views: vec![],
        settings: RenderSettings::default(),
    }
}

/// A floor far below everything: the probe needs a scene, the sampling modes do not use it.
fn floor() -> Object {
    Object {
        name: "floor".into(),
        material: 0,
        shape: Shape::Quad {
            origin: Vec3::new(-5.0, -10.0, -5.0),
            edge_u: Vec3::new(0.0, 0.0, 10.0),
            edge_v: Vec3::new(10.0, 0.0, 0.0),
        },
        source: None,
    }
}

fn probe(scene: &Scene, mode: u32, source: u32, seed: u32, queries: &[GpuProbeQuery]) -> Option<Vec<[f32; 4]>> {
    let mut renderer = common::renderer()?;
    let request = ProbeRequest {
        mode,
        source,
        seed,
        shadow_rays: 1,
        form_factor: FormFactorEstimator::Area,
        adaptive_shadow_rays: false,
        queries,
    };
    let out = run_probe(&mut renderer, &scene_arrays(scene), &request).expect("probe");
    Some(out)
}

fn query(a: [f32; 4], b: [f32; 4]) -> GpuProbeQuery {
    GpuProbeQuery { a, b }
}

/// Pearson's χ² statistic of `observed` counts against cell probabilities `expected`
/// (summing to 1), cells expecting < 5 samples pooled; panics (naming `what`) when a
/// sample fell where the density is zero or the p-value is below ALPHA / TESTS.
fn chi2_test(what: &str, observed: &[u64], expected: &[f64]) {
    let (stat, dof, p) = chi2(what, observed, expected);
    eprintln!("{what}: χ² = {stat:.1} over {dof} degrees of freedom, p = {p:.3}");
    assert!(
        p >= ALPHA / TESTS,
        "{what}: χ² = {stat:.1} over {dof} degrees of freedom, p = {p:.2e} < {:.1e}: the samples do not follow the density",
        ALPHA / TESTS
    );
}

/// The planted defect of a test: the same samples against a slightly wrong distribution
/// must fail the threshold, or the test could not have failed at all.
fn chi2_rejects(what: &str, observed: &[u64], wrong: &[f64]) {
    let (stat, dof, p) = chi2(what, observed, wrong);
    eprintln!("{what} (planted defect): χ² = {stat:.1} over {dof} degrees of freedom, p = {p:.2e}, rejected");
    assert!(
        p < ALPHA / TESTS,
        "{what}: a wrong distribution passed (χ² = {stat:.1} over {dof} degrees of freedom, p = {p:.2e}): the test cannot see a defect this large"
    );
}

/// `expected` with cell `cell`'s probability times `factor`, the rest rescaled to keep the sum 1.
fn planted(expected: &[f64], cell: usize, factor: f64) -> Vec<f64> {
    let moved = expected[cell] * factor;
    let rest = (1.0 - moved) / (1.0 - expected[cell]);
    expected.iter().enumerate().map(|(i, &e)| if i == cell { moved } else { e * rest }).collect()
}

/// (χ², degrees of freedom, p) of [`chi2_test`].
fn chi2(what: &str, observed: &[u64], expected: &[f64]) -> (f64, f64, f64) {
    assert_eq!(observed.len(), expected.len());
    let total: u64 = observed.iter().sum();
    let n = total as f64;
    let sum: f64 = expected.iter().sum();
    assert!((sum - 1.0).abs() < 1e-6, "{what}: the cell probabilities sum to {sum}, not 1 (the test's integration)");
    for (i, (&o, &e)) in observed.iter().zip(expected).enumerate() {
        assert!(!(e == 0.0 && o > 0), "{what}: {o} samples in cell {i}, where the density is zero");
    }
    let (mut stat, mut cells) = (0.0, 0usize);
    let (mut pooled_o, mut pooled_e) = (0.0, 0.0);
    for (&o, &e) in observed.iter().zip(expected) {
        let e = e * n;
        if e < 5.0 {
            pooled_o += o as f64;
            pooled_e += e;
        } else {
            stat += (o as f64 - e).powi(2) / e;
            cells += 1;
        }
    }
    if pooled_e > 0.0 {
        stat += (pooled_o - pooled_e).powi(2) / pooled_e;
        cells += 1;
    }
    assert!(cells >= 2, "{what}: fewer than two cells");
    let dof = (cells - 1) as f64;
    (stat, dof, ChiSquared::new(dof).unwrap().sf(stat))
}

/// ∫∫ f over [x0, x1] × [y0, y1] by 8-point Gauss–Legendre in each direction (exact for
/// polynomials of degree 15; the densities here are smooth within a cell).
fn integrate(f: &impl Fn(f64, f64) -> f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    const X: [f64; 4] =
        [0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_3];
    const W: [f64; 4] =
        [0.362_683_783_378_362, 0.313_706_645_877_887_3, 0.222_381_034_453_374_5, 0.101_228_536_290_376_3];
    let (cx, hx, cy, hy) = ((x0 + x1) / 2.0, (x1 - x0) / 2.0, (y0 + y1) / 2.0, (y1 - y0) / 2.0);
    let mut sum = 0.0;
    for (i, wi) in W.iter().enumerate() {
        for sx in [-1.0, 1.0] {
            for (j, wj) in W.iter().enumerate() {
                for sy in [-1.0, 1.0] {
                    sum += wi * wj * f(cx + sx * hx * X[i], cy + sy * hy * X[j]);
                }
            }
        }
    }
    sum * hx * hy
}

const Z_CELLS: usize = 20;
const PHI_CELLS: usize = 40;

/// Cells of the sphere of directions, equal in z = cos θ (about `axis`) and in φ, with
/// their probabilities under the solid-angle density `pdf(z, φ)` (dω = dz dφ).
fn direction_cells(pdf: impl Fn(f64, f64) -> f64) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    let mut cells = Vec::with_capacity(Z_CELLS * PHI_CELLS);
    for i in 0..Z_CELLS {
        let (z0, z1) = (-1.0 + 2.0 * i as f64 / Z_CELLS as f64, -1.0 + 2.0 * (i + 1) as f64 / Z_CELLS as f64);
        for j in 0..PHI_CELLS {
            let (p0, p1) = (tau * j as f64 / PHI_CELLS as f64, tau * (j + 1) as f64 / PHI_CELLS as f64);
            cells.push(integrate(&pdf, z0, z1, p0, p1));
        }
    }
    cells
}

/// Bins unit directions by z = d·axis and φ about axis (in a basis of the test's own).
fn bin_directions(what: &str, directions: &[[f32; 4]], axis: DVec3) -> Vec<u64> {
    let t = axis.any_orthonormal_vector();
    let b = axis.cross(t);
    let mut counts = vec![0u64; Z_CELLS * PHI_CELLS];
    for d in directions {
        let d = DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64);
        assert!(d.is_finite() && (d.length() - 1.0).abs() < 1e-5, "{what}: direction {d} is not a unit vector");
        let z = d.dot(axis).clamp(-1.0, 1.0);
        let phi = d.dot(b).atan2(d.dot(t)).rem_euclid(std::f64::consts::TAU);
        let i = (((z + 1.0) / 2.0 * Z_CELLS as f64) as usize).min(Z_CELLS - 1);
        let j = ((phi / std::f64::consts::TAU * PHI_CELLS as f64) as usize).min(PHI_CELLS - 1);
        counts[i * PHI_CELLS + j] += 1;
    }
    counts
}

#[test]
fn cosine_hemisphere_follows_cos_theta_over_pi() {
    // Five χ² tests: the poles (the basis has a branch on the sign of n.z), an axis, oblique,
    // and next to the pole where the basis divides by a small number.
    let normals = [
        DVec3::Z,
        DVec3::NEG_Z,
        DVec3::X,
        DVec3::new(0.3, -0.5, 0.81).normalize(),
        DVec3::new(1e-4, 0.0, -1.0).normalize(),
    ];
    let scene = scene(vec![floor()]);
    let expected = direction_cells(|z, _| z.max(0.0) / std::f64::consts::PI);
    for (k, n) in normals.iter().enumerate() {
        let nf = [n.x as f32, n.y as f32, n.z as f32, 0.0];
        let queries = vec![query(nf, [0.0; 4]); SAMPLES];
        let Some(out) = probe(&scene, probe_mode::SAMPLE_COSINE, 0, 100 + k as u32, &queries) else { return };
        let what = format!("sample_cosine_hemisphere about {n}");
        // Below the horizon only by f32 rounding, never by more.
        for d in &out {
            let z = d[0] as f64 * n.x + d[1] as f64 * n.y + d[2] as f64 * n.z;
            assert!(z > -1e-6, "{what}: direction {d:?} is below the surface (cos θ = {z})");
        }
        let mut counts = bin_directions(&what, &out, *n);
        // The rounding-only negatives (|z| < 1e-6) belong to the cell just above the horizon.
        let below: u64 = counts[..(Z_CELLS / 2) * PHI_CELLS].iter().sum();
        if below > 0 {
            let row = Z_CELLS / 2 - 1;
            for j in 0..PHI_CELLS {
                counts[(row + 1) * PHI_CELLS + j] += counts[row * PHI_CELLS + j];
                counts[row * PHI_CELLS + j] = 0;
            }
        }
        chi2_test(&what, &counts, &expected);
    }
}

#[test]
fn sphere_directions_are_uniform() {
    // One χ² test.
    let scene = scene(vec![floor()]);
    let queries = vec![query([0.0; 4], [0.0; 4]); SAMPLES];
    let Some(out) = probe(&scene, probe_mode::SAMPLE_SPHERE, 0, 7, &queries) else { return };
    let expected = direction_cells(|_, _| 1.0 / (4.0 * std::f64::consts::PI));
    chi2_test("sample_sphere", &bin_directions("sample_sphere", &out, DVec3::Z), &expected);
}

/// Area of the convex polygon `poly` clipped to the rectangle [x0, x1] × [y0, y1]
/// (Sutherland–Hodgman, then the shoelace formula).
fn clipped_area(poly: &[DVec2], x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    let mut p = poly.to_vec();
    // Each half-plane as (inside test, intersection along the edge a → b).
    let planes: [(DVec2, f64); 4] = [(DVec2::X, x0), (DVec2::NEG_X, -x1), (DVec2::Y, y0), (DVec2::NEG_Y, -y1)];
    for (normal, offset) in planes {
        let d = |v: DVec2| v.dot(normal) - offset;
        let mut out = Vec::new();
        for i in 0..p.len() {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            if d(a) >= 0.0 {
                out.push(a);
            }
            if (d(a) >= 0.0) != (d(b) >= 0.0) {
                out.push(a + (b - a) * (d(a) / (d(a) - d(b))));
            }
        }
        p = out;
        if p.is_empty() {
            return 0.0;
        }
    }
    let mut twice = 0.0;
    for i in 0..p.len() {
        twice += p[i].perp_dot(p[(i + 1) % p.len()]);
    }
    twice.abs() / 2.0
}

#[test]
fn source_points_are_uniform_on_triangles_parallelograms_and_polygons() {
    // Four χ² tests, one per source; sample_source_at must give the same points.
    let polygon = |name: &str, vertices: Vec<Vec3>| Object {
        name: name.into(),
        material: 1,
        shape: Shape::Polygon { vertices },
        source: Some(true),
    };
    // Seen from the front (counter-clockwise), tilted out of the axis planes; the pentagon
    // and octagon are irregular, so their fan triangles differ in area.
    let lamps = vec![
        polygon("triangle", vec![Vec3::new(0.0, 2.0, 0.0), Vec3::new(1.0, 2.2, 0.1), Vec3::new(0.2, 2.1, 0.9)]),
        Object {
            name: "parallelogram".into(),
            material: 1,
            shape: Shape::Quad {
                origin: Vec3::new(-1.0, 3.0, -1.0),
                edge_u: Vec3::new(0.3, 0.1, 1.2),
                edge_v: Vec3::new(0.9, -0.2, 0.0),
            },
            source: Some(true),
        },
        polygon(
            "pentagon",
            vec![
                Vec3::new(0.0, 0.0, 4.0),
                Vec3::new(2.0, 0.0, 4.0),
                Vec3::new(2.5, 1.0, 4.0),
                Vec3::new(1.0, 2.5, 4.0),
                Vec3::new(-0.2, 1.2, 4.0),
            ],
        ),
        polygon(
            "octagon",
            (0..8)
                .map(|k| {
                    let a = std::f32::consts::TAU * (k as f32 + 0.3 * (k % 3) as f32) / 8.0;
                    Vec3::new(3.0 + 1.5 * a.cos(), 0.5 * a.sin(), 2.0 + a.sin())
                })
                .collect(),
        ),
    ];
    let names: Vec<String> = lamps.iter().map(|o| o.name.clone()).collect();
    let scene = scene([vec![floor()], lamps].concat());
    let arrays = scene_arrays(&scene);
    assert_eq!(arrays.sources.len(), 4, "one source per lamp");
    for (s, record) in arrays.sources.iter().enumerate() {
        let v: Vec<DVec3> = record.vertices[..record.vertex_count as usize]
            .iter()
            .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
            .collect();
        let e1 = (v[1] - v[0]).normalize();
        let normal = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        let e2 = normal.cross(e1);
        let flat: Vec<DVec2> = v.iter().map(|p| DVec2::new((*p - v[0]).dot(e1), (*p - v[0]).dot(e2))).collect();
        let (lo, hi) = flat.iter().fold((DVec2::MAX, DVec2::MIN), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let size = (hi - lo).max_element();
        const CELLS: usize = 12;
        let cell = (hi - lo) / CELLS as f64;
        let area = clipped_area(&flat, lo.x, hi.x, lo.y, hi.y);
        let mut expected = Vec::new();
        for i in 0..CELLS {
            for j in 0..CELLS {
                let c0 = lo + cell * DVec2::new(i as f64, j as f64);
                expected.push(clipped_area(&flat, c0.x, c0.x + cell.x, c0.y, c0.y + cell.y) / area);
            }
        }
        let what = format!("sample_source on the {} (source {s})", names[s]);
        let mut draws = Vec::new();
        for which in [0.0, 1.0] {
            let queries = vec![query([which, 0.0, 0.0, 0.0], [0.0; 4]); SAMPLES];
            let Some(out) = probe(&scene, probe_mode::SAMPLE_SOURCE, s as u32, 31 + s as u32, &queries) else {
                return;
            };
            draws.push(out);
        }
        // The path tracer's copy (reading the record in place) is the same function.
        assert!(draws[0] == draws[1], "{what}: sample_source_at differs from sample_source");
        let mut counts = vec![0u64; CELLS * CELLS];
        for p in &draws[0] {
            let p = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) - v[0];
            let off_plane = p.dot(normal).abs();
            assert!(off_plane < 1e-5 * size, "{what}: a point {off_plane} off the source's plane");
            let q = DVec2::new(p.dot(e1), p.dot(e2));
            // Inside every edge, up to f32 rounding.
            for k in 0..flat.len() {
                let (a, b) = (flat[k], flat[(k + 1) % flat.len()]);
                let inside = (b - a).perp_dot(q - a) / (b - a).length();
                assert!(inside > -1e-5 * size, "{what}: point {q} outside edge {k} by {}", -inside);
            }
            let i = (((q.x - lo.x) / cell.x) as usize).min(CELLS - 1);
            let j = (((q.y - lo.y) / cell.y) as usize).min(CELLS - 1);
            counts[i * CELLS + j] += 1;
        }
        // A point on an edge may fall, by rounding, into a cell the polygon only touches.
        for (c, e) in counts.iter_mut().zip(&expected) {
            if *e == 0.0 && *c > 0 {
                assert!(*c <= 2, "{what}: {c} points in a cell outside the source");
                *c = 0;
            }
        }
        chi2_test(&what, &counts, &expected);
    }
}

#[test]
fn cmj_points_are_stratified_and_each_uniform() {
    // Fifteen χ² tests: five patterns, three sample indices each.
    let scene = scene(vec![floor()]);
    for (m, n) in [(4u32, 4u32), (3, 5), (2, 8), (1, 6), (7, 7)] {
        let count = m * n;
        // Every pattern: one sample in each of the m × n cells, and one in each of the m·n
        // strata of either axis (the correlated multi-jittered property).
        let patterns = 2_000u32;
        let queries: Vec<_> = (0..patterns)
            .flat_map(|p| {
                (0..count).map(move |s| query([s as f32, m as f32, n as f32, 0.0], [p as f32, 0.0, 0.0, 0.0]))
            })
            .collect();
        let Some(out) = probe(&scene, probe_mode::SAMPLE_CMJ, 0, 5, &queries) else { return };
        for (p, samples) in out.chunks(count as usize).enumerate() {
            let mut grid = vec![0; count as usize];
            let (mut xs, mut ys) = (vec![0; count as usize], vec![0; count as usize]);
            for (s, u) in samples.iter().enumerate() {
                let (x, y) = (u[0] as f64, u[1] as f64);
                assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y), "{m}×{n} pattern {p} sample {s}: {u:?}");
                let (i, j) = ((x * m as f64) as usize, (y * n as f64) as usize);
                assert_eq!(
                    (i, j),
                    (s % m as usize, s / m as usize),
                    "{m}×{n} pattern {p}: sample {s} at {u:?} is not in its cell"
                );
                grid[j * m as usize + i] += 1;
                xs[(x * count as f64) as usize] += 1;
                ys[(y * count as f64) as usize] += 1;
            }
            assert!(grid.iter().all(|&c| c == 1), "{m}×{n} pattern {p}: cells {grid:?}");
            assert!(xs.iter().all(|&c| c == 1), "{m}×{n} pattern {p}: x strata {xs:?}");
            assert!(ys.iter().all(|&c| c == 1), "{m}×{n} pattern {p}: y strata {ys:?}");
        }
        // Over patterns, each sample is uniform within its cell: what keeps the average over
        // the pattern unbiased.
        for s in [0, count / 2, count - 1] {
            let patterns = 40_000u32;
            let queries: Vec<_> =
                (0..patterns).map(|p| query([s as f32, m as f32, n as f32, 0.0], [p as f32, 0.0, 0.0, 0.0])).collect();
            let Some(out) = probe(&scene, probe_mode::SAMPLE_CMJ, 0, 9, &queries) else { return };
            const CELLS: usize = 10;
            let mut counts = vec![0u64; CELLS * CELLS];
            for u in &out {
                // The point in its cell's own coordinates, [0, 1)^2.
                let x = u[0] as f64 * m as f64 - (s % m) as f64;
                let y = u[1] as f64 * n as f64 - (s / m) as f64;
                let i = ((x * CELLS as f64) as usize).min(CELLS - 1);
                let j = ((y * CELLS as f64) as usize).min(CELLS - 1);
                counts[i * CELLS + j] += 1;
            }
            let expected = vec![1.0 / (CELLS * CELLS) as f64; CELLS * CELLS];
            chi2_test(
                &format!("cmj_sample {s} of {m}×{n} within its cell over {patterns} patterns"),
                &counts,
                &expected,
            );
        }
    }
}

/// Unpolarised Fresnel reflectance of a smooth dielectric from the angles (the textbook
/// sine/tangent form, not the shader's cosine form), η = n_i / n_t.
fn fresnel_reference(cos_i: f64, eta: f64) -> f64 {
    let theta_i = cos_i.clamp(-1.0, 1.0).acos();
    let sin_t = eta * theta_i.sin();
    if sin_t >= 1.0 {
        return 1.0;
    }
    if theta_i < 1e-9 {
        return ((eta - 1.0) / (eta + 1.0)).powi(2);
    }
    let theta_t = sin_t.asin();
    let s = (theta_i - theta_t).sin() / (theta_i + theta_t).sin();
    let p = (theta_i - theta_t).tan() / (theta_i + theta_t).tan();
    0.5 * (s * s + p * p)
}

#[test]
fn dielectric_reflects_with_the_fresnel_probability_and_refracts_by_snell() {
    // Up to fifteen χ² tests (1 degree of freedom each): the cases that are not total
    // internal reflection.
    let scene = scene(vec![floor()]);
    let n = DVec3::new(0.2, 1.0, -0.1).normalize();
    let t = n.any_orthonormal_vector();
    let trials = 20_000usize;
    for (k, (cos_i, eta)) in
        [1.0, 0.8, 0.5, 0.2, 0.05].into_iter().flat_map(|c| [(c, 1.0 / 1.5), (c, 1.5), (c, 1.0 / 1.33)]).enumerate()
    {
        let sin_i = (1.0f64 - cos_i * cos_i).sqrt();
        let d = (-n * cos_i + t * sin_i).normalize();
        let (df, nf) = (d.as_vec3(), n.as_vec3());
        let queries = vec![query([df.x, df.y, df.z, eta as f32], [nf.x, nf.y, nf.z, 0.0]); trials];
        let Some(out) = probe(&scene, probe_mode::DIELECTRIC, 0, 1000 + k as u32, &queries) else { return };
        let what = format!("dielectric_scatter at cos θ_i = {cos_i}, η = {eta:.4}");
        let f = fresnel_reference(cos_i, eta);
        let mirror = d - 2.0 * d.dot(n) * n;
        let mut reflected = 0u64;
        for r in &out {
            let w = DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64);
            if r[3] == 1.0 {
                reflected += 1;
                assert!((w - mirror).length() < 1e-5, "{what}: reflected to {w}, the mirror direction is {mirror}");
            } else {
                assert_eq!(r[3], 0.0, "{what}: the reflected flag is {}", r[3]);
                assert!(w.dot(n) < 0.0, "{what}: the refracted direction {w} stays on the incident side");
                // The tangential length, not sqrt(1 − cos²), which loses digits near normal incidence.
                let sin_t = (w - w.dot(n) * n).length();
                assert!((sin_t - eta * sin_i).abs() < 1e-5, "{what}: sin θ_t = {sin_t}, Snell gives {}", eta * sin_i);
                // In the plane of incidence, on the far side of the normal from d's source.
                assert!(w.dot(n.cross(d)).abs() < 1e-5, "{what}: {w} leaves the plane of incidence");
                assert!(w.dot(t) >= -1e-6, "{what}: {w} refracts backwards");
            }
        }
        if f >= 1.0 {
            assert_eq!(reflected, trials as u64, "{what}: total internal reflection, but some rays refracted");
        } else {
            let observed = [reflected, trials as u64 - reflected];
            chi2_test(&what, &observed, &[f, 1.0 - f]);
        }
    }
}

// The composite choices. The path tracer's lobe choice, light choice and Russian roulette are
// written inline in shaders/path_reference.comp, not as functions the probe kernel could call,
// so the path tracer draws them itself: one path per pixel (spp 1), in scenes built so that
// a pixel's radiance and ray count name what its path chose.

const PATH_WIDTH: u32 = 500;

/// A scene of `SAMPLES` pixels, one path each, seen by the path tracer.
fn path_scene(camera: Camera, materials: Vec<Material>, objects: Vec<Object>, seed: u32) -> Scene {
    let camera = Camera { width: PATH_WIDTH, height: SAMPLES as u32 / PATH_WIDTH, ..camera };
    let settings = RenderSettings { spp: 1, seed, ..Default::default() };
    Scene { materials, objects, settings, camera, ..scene(vec![]) }
}

/// Every pixel's (radiance, rays traced) of one path tracer frame at spp 1: one draw of the
/// path's random choices per pixel, by the shader that renders (shaders/path_reference.comp).
fn path_samples(scene: &Scene) -> Option<Vec<(DVec3, u32)>> {
    validate(scene).expect("a valid scene");
    assert_eq!(scene.settings.spp, 1, "one path per pixel");
    let mut renderer = common::renderer()?;
    let options = FrameOptions { method: Method::Path, ..Default::default() };
    let mut session = Session::new(&mut *renderer, scene).expect("session");
    let bytes = scene.camera.width as u64 * scene.camera.height as u64 * 16;
    let buffer = Buffer::storage(&session.renderer().ctx, "chi2 paths", bytes).expect("buffer");
    session.trace(&scene.camera, &scene.settings, &options, 0, &buffer, &ProgressBar::hidden()).expect("trace");
    let raw: Vec<[f32; 4]> = buffer.read_as(&session.renderer().ctx).expect("read back");
    drop(buffer);
    drop(session);
    // w is the pixel's ray count as integer bits.
    Some(raw.iter().map(|p| (DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64), p[3].to_bits())).collect())
}

/// Six quads closing the cube [−h, h]³, each edge_u × edge_v pointing into it.
fn closed_box(h: f32, material: usize, source: Option<bool>) -> Vec<Object> {
    let (x, y, z) = (Vec3::X * 2.0 * h, Vec3::Y * 2.0 * h, Vec3::Z * 2.0 * h);
    let lo = Vec3::splat(-h);
    [
        (lo, z, x),
        (Vec3::new(-h, h, -h), x, z),
        (lo, y, z),
        (Vec3::new(h, -h, -h), z, y),
        (lo, x, y),
        (Vec3::new(-h, -h, h), y, x),
    ]
    .into_iter()
    .enumerate()
    .map(|(k, (origin, edge_u, edge_v))| Object {
        name: format!("wall {k}"),
        material,
        shape: Shape::Quad { origin, edge_u, edge_v },
        source,
    })
    .collect()
}

/// Rec. 709 luminance, the weight a lobe's reflectance has in the lobe choice.
fn luminance(c: Vec3) -> f64 {
    0.2126 * c.x as f64 + 0.7152 * c.y as f64 + 0.0722 * c.z as f64
}

#[test]
fn path_tracer_chooses_lobes_by_luminance() {
    // Four χ² tests, one per material. Stated rule: diffuse, mirror and dielectric with
    // probabilities proportional to the luminance of kd, ks and kt, the path's weight the
    // lobe's reflectance over that probability. Each lobe has a colour channel of its own,
    // and the material's quad fills the view inside a closed box of white emitters that are
    // not sources (no next-event estimation, MIS weight 1), so a pixel's radiance is
    // exactly its lobe's weight: the channel says which lobe, the value checks the weight.
    let one = |c: usize, v: f32| Vec3::from_array(std::array::from_fn(|k| if k == c { v } else { 0.0 }));
    let materials = [
        (one(0, 0.6), one(1, 0.3), one(2, 0.5)),
        (one(1, 0.2), one(2, 0.9), one(0, 0.4)),
        (one(2, 0.7), one(0, 0.5), one(1, 0.1)),
        (one(1, 0.5), one(0, 0.4), Vec3::ZERO),
    ];
    let ior = 1.5f32;
    let camera = Camera {
        eye: Vec3::new(0.0, 0.0, -1.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y_deg: 45.0,
        width: 0,
        height: 0,
    };
    for (k, &(kd, ks, kt)) in materials.iter().enumerate() {
        let surface =
            Material { name: "lobes".into(), diffuse: kd, mirror: ks, transmission: kt, ior, ..Default::default() };
        let wall = Material { name: "wall".into(), emission: Vec3::ONE, ior, ..Default::default() };
        // Front (u × v = −z) toward the camera: the dielectric refracts with η = 1 / ior.
        let quad = Object {
            name: "lobes".into(),
            material: 0,
            shape: Shape::Quad {
                origin: Vec3::new(-5.0, -5.0, 0.0),
                edge_u: Vec3::new(0.0, 10.0, 0.0),
                edge_v: Vec3::new(10.0, 0.0, 0.0),
            },
            source: None,
        };
        let objects = [vec![quad], closed_box(20.0, 1, Some(false))].concat();
        let scene = path_scene(camera.clone(), vec![surface, wall], objects, 300 + k as u32);
        let Some(samples) = path_samples(&scene) else { return };
        let lobes = [kd, ks, kt];
        let p: Vec<f64> = lobes.iter().map(|&c| luminance(c)).collect();
        let total: f64 = p.iter().sum();
        let what = format!("lobe choice of kd = {kd}, ks = {ks}, kt = {kt}");
        let mut counts = [0u64; 3];
        for (i, (radiance, rays)) in samples.iter().enumerate() {
            assert_eq!(*rays, 2, "{what}: pixel {i} traced {rays} rays, not the surface and one wall");
            let lit: Vec<usize> = (0..3).filter(|&c| radiance[c] != 0.0).collect();
            assert_eq!(lit.len(), 1, "{what}: pixel {i} has radiance {radiance}, not one lobe's colour");
            let c = lit[0];
            let lobe = lobes.iter().position(|l| l[c] > 0.0).expect("a lobe of that colour");
            let weight = lobes[lobe][c] as f64 * total / p[lobe];
            // Refraction scales radiance by η² (the dielectric's reflection does not).
            let allowed: &[f64] = if lobe == 2 { &[weight, weight / (ior * ior) as f64] } else { &[weight] };
            assert!(
                allowed.iter().any(|w| (radiance[c] - w).abs() <= 1e-5 * w),
                "{what}: pixel {i}'s lobe {lobe} carries {}, its reflectance over its probability is {allowed:?}",
                radiance[c]
            );
            counts[lobe] += 1;
        }
        let expected: Vec<f64> = p.iter().map(|p| p / total).collect();
        chi2_test(&what, &counts, &expected);
        chi2_rejects(&what, &counts, &planted(&expected, 0, 1.05));
    }
}

#[test]
fn path_tracer_roulette_survives_by_the_strongest_channel() {
    // Two χ² tests. Stated rule: from depth 5 on, after each bounce's lobe, a path survives
    // with keep = min(max channel of its throughput, 0.95) and is weighted up by 1 / keep.
    // A closed box of mirrors (no next-event estimation, the lobe's weight is ks) makes a
    // path's rays 6 + the roulettes it survived. One mirror whose strongest channel is below
    // the cap and far from its luminance (0.8, 0.55), one whose throughput reaches the cap.
    for (k, ks) in [Vec3::new(0.8, 0.5, 0.3), Vec3::new(0.98, 0.9, 0.6)].into_iter().enumerate() {
        let mirror = Material { name: "mirror".into(), mirror: ks, ior: 1.5, ..Default::default() };
        let camera = Camera {
            eye: Vec3::new(0.1, 0.2, -0.3),
            target: Vec3::new(0.5, 0.6, 1.0),
            up: Vec3::Y,
            fov_y_deg: 100.0,
            width: 0,
            height: 0,
        };
        let scene = path_scene(camera, vec![mirror], closed_box(1.0, 0, None), 400 + k as u32);
        let Some(samples) = path_samples(&scene) else { return };
        // The rule's survival probabilities, roulette by roulette (keep[j] for the j-th).
        const CELLS: usize = 400;
        let keep_at = |factor: f64| -> Vec<f64> {
            let mut t = DVec3::ONE;
            let mut keep = Vec::new();
            for depth in 0.. {
                t *= ks.as_dvec3();
                if depth >= 5 {
                    let q = t.max_element().min(0.95);
                    keep.push(q * factor);
                    t /= q;
                    if keep.len() == CELLS {
                        break;
                    }
                }
            }
            keep
        };
        // P(N = n) for n < CELLS, then P(N ≥ CELLS).
        let cells = |keep: &[f64]| -> Vec<f64> {
            let mut alive = 1.0;
            let mut out = Vec::with_capacity(CELLS + 1);
            for q in keep {
                out.push(alive * (1.0 - q));
                alive *= q;
            }
            out.push(alive);
            out
        };
        let what = format!("Russian roulette of a ks = {ks} mirror box");
        let mut counts = vec![0u64; CELLS + 1];
        for (i, (_, rays)) in samples.iter().enumerate() {
            assert!(*rays >= 6, "{what}: pixel {i} ended after {rays} bounces, before the roulette starts");
            counts[(*rays as usize - 6).min(CELLS)] += 1;
        }
        chi2_test(&what, &counts, &cells(&keep_at(1.0)));
        // The planted defect: every survival 2 % less likely than the rule.
        chi2_rejects(&what, &counts, &cells(&keep_at(0.98)));
    }
}

#[test]
fn path_tracer_chooses_lights_by_light_pdf() {
    // One χ² test. Stated rule (light_pdf in path_reference.comp): next-event estimation
    // picks source s and a point y of it with solid-angle density r² / (cos θ_y · A_s · K),
    // K sources; its mass over source s's solid angle is ∫ r² / (cos θ_y A_s K) · cos θ_y dA / r²
    // = 1 / K whatever the source's size, distance or tilt. Ten sources of unequal sizes and
    // distances: seven lit, each emitting its own colour pattern; one behind an occluder
    // (its shadow ray is traced, and blocked); one facing away and one below the receiver's
    // horizon (no shadow ray). The camera sees a diffuse floor near (0, 0, 0) through a 1°
    // field of view, so a pixel's colour is the light its next-event estimate chose: the
    // lamps are small, and where the diffuse bounce hits one its MIS weight, below
    // (cos θ/π)² / light_pdf², leaves a trace far under the least next-event estimate.
    const E: f32 = 100.0;
    let patterns: Vec<Vec3> =
        (1..8u32).map(|b| Vec3::new((b & 1) as f32, ((b >> 1) & 1) as f32, ((b >> 2) & 1) as f32)).collect();
    let mut materials =
        vec![Material { name: "floor".into(), diffuse: Vec3::splat(0.5), ior: 1.5, ..Default::default() }];
    materials.push(Material { name: "black".into(), ior: 1.5, ..Default::default() });
    for (k, c) in patterns.iter().enumerate() {
        materials.push(Material { name: format!("lamp {k}"), emission: *c * E, ior: 1.5, ..Default::default() });
    }
    let white = materials.len();
    materials.push(Material { name: "white lamp".into(), emission: Vec3::splat(E), ior: 1.5, ..Default::default() });
    // A square source of side `side` centred at `c`, facing down (or up).
    let lamp = |name: &str, material: usize, c: Vec3, side: f32, down: bool| {
        let (u, v) = (Vec3::X * side, Vec3::Z * side);
        let (edge_u, edge_v) = if down { (u, v) } else { (v, u) };
        Object {
            name: name.into(),
            material,
            shape: Shape::Quad { origin: c - (u + v) / 2.0, edge_u, edge_v },
            source: Some(true),
        }
    };
    let lit = [
        (Vec3::new(-1.5, 2.0, 0.3), 0.025),
        (Vec3::new(1.2, 2.5, -0.8), 0.015),
        (Vec3::new(0.2, 3.0, 1.4), 0.03),
        (Vec3::new(-0.7, 2.2, -1.3), 0.02),
        (Vec3::new(1.6, 3.4, 1.1), 0.025),
        (Vec3::new(-1.1, 3.5, 1.2), 0.01),
        (Vec3::new(0.6, 2.8, 0.1), 0.025),
    ];
    let mut objects = vec![Object {
        name: "floor".into(),
        material: 0,
        shape: Shape::Quad {
            origin: Vec3::new(-5.0, 0.0, -5.0),
            edge_u: Vec3::new(0.0, 0.0, 10.0),
            edge_v: Vec3::new(10.0, 0.0, 0.0),
        },
        source: None,
    }];
    for (k, &(c, side)) in lit.iter().enumerate() {
        objects.push(lamp(&format!("lamp {k}"), 2 + k, c, side, true));
    }
    let blocked = Vec3::new(-0.2, 2.6, -0.6);
    objects.push(lamp("blocked lamp", white, blocked, 0.025, true));
    // On the line from the floor's origin, just below the lamp; black, so a path that hits it ends.
    objects.push(Object { source: None, ..lamp("occluder", 1, blocked * (1.0 - 0.1 / blocked.y), 0.3, true) });
    objects.push(lamp("lamp facing away", white, Vec3::new(-0.4, 2.4, 1.8), 0.025, false));
    objects.push(lamp("lamp below the floor", white, Vec3::new(0.5, -1.0, 0.5), 0.025, false));
    let sources = 10usize;
    let camera =
        Camera { eye: Vec3::new(0.0, 1.0, 0.0), target: Vec3::ZERO, up: Vec3::Z, fov_y_deg: 1.0, width: 0, height: 0 };
    let scene = path_scene(camera, materials, objects, 500);
    assert_eq!(scene_arrays(&scene).sources.len(), sources);
    let Some(samples) = path_samples(&scene) else { return };
    // At the floor's origin, up to the lamp's size and the pixel's footprint (the lamps face
    // straight down, so cos θ_y = cos θ_x): lamp k's light_pdf, its next-event estimate
    // ρ/π · L_e · cos θ_x / light_pdf (MIS weight 1), and the most a bounce that hits it adds,
    // ρ · L_e · (1/π)² / light_pdf².
    let light_pdf = |k: usize| -> (f64, f64) {
        let (c, side) = lit[k];
        let w = c.as_dvec3();
        let (r2, cos) = (w.length_squared(), w.y / w.length());
        (r2 / (cos * (side * side) as f64 * sources as f64), cos)
    };
    let nee = |k: usize| -> f64 {
        let (pdf, cos) = light_pdf(k);
        0.5 / std::f64::consts::PI * E as f64 * cos / pdf
    };
    let trace = |k: usize| 0.5 * E as f64 / (std::f64::consts::PI * light_pdf(k).0).powi(2);
    let least_nee = (0..lit.len()).map(nee).fold(f64::MAX, f64::min);
    let most_trace = (0..lit.len()).map(trace).fold(0.0, f64::max);
    assert!(most_trace * 100.0 < least_nee, "the lamps are too large to tell a trace from an estimate");
    let dark = (most_trace * least_nee).sqrt();
    // Cells: the seven lit lamps, the blocked one, no shadow ray.
    let what = "next-event estimation's light choice";
    let mut counts = vec![0u64; 9];
    for (i, (radiance, rays)) in samples.iter().enumerate() {
        let brightest = radiance.max_element();
        match rays {
            2 => {
                assert!(brightest < dark, "{what}: pixel {i} traced no shadow ray, but has radiance {radiance}");
                counts[8] += 1;
            }
            3 if brightest < dark => counts[7] += 1,
            3 => {
                let pattern = Vec3::from_array(std::array::from_fn(|c| (radiance[c] > 0.5 * brightest) as u32 as f32));
                let k = patterns.iter().position(|p| *p == pattern).expect("a lamp's colour");
                let want = nee(k) * pattern.as_dvec3();
                assert!(
                    (*radiance - want).abs().max_element() <= 0.05 * want.max_element(),
                    "{what}: pixel {i} saw lamp {k} with radiance {radiance}; light_pdf gives {want}"
                );
                counts[k] += 1;
            }
            _ => panic!("{what}: pixel {i} traced {rays} rays (the floor, at most one shadow ray, one bounce)"),
        }
    }
    let k = sources as f64;
    let mut expected = vec![1.0 / k; 8];
    expected.push(2.0 / k);
    chi2_test(what, &counts, &expected);
    chi2_rejects(what, &counts, &planted(&expected, 8, 1.05));
}

/// The probe's form factors (PROBE_FORM_FACTOR) under `--shadow-rays auto` with
/// `shadow_rays` rays at most.
fn adaptive_form_factors(
    scene: &Scene,
    shadow_rays: u32,
    seed: u32,
    queries: &[GpuProbeQuery],
) -> Option<Vec<[f32; 4]>> {
    let mut renderer = common::renderer()?;
    let request = ProbeRequest {
        mode: probe_mode::FORM_FACTOR,
        source: 0,
        seed,
        shadow_rays,
        form_factor: FormFactorEstimator::Area,
        adaptive_shadow_rays: true,
        queries,
    };
    Some(run_probe(&mut renderer, &scene_arrays(scene), &request).expect("probe"))
}

#[test]
fn adaptive_shadow_rays_check_agreeing_probes_one_time_in_eight() {
    // Two χ² tests (lit, dark). Stated rule (form_factor.glsl, --shadow-rays auto): 4 probe
    // rays; where they agree, the exact answer (g, or 0), and with probability
    // AUTO_CHECK_PROBABILITY = 1/8 the full estimate as well, on
    // clamp(⌈N · min(Ω / 0.01 sr, 1)⌉, 4, N) rays, Ω = A cos θ_s / r² to the source's centre.
    // Receivers straight below a 0.5 × 0.5 source, wholly lit or (under an occluder) wholly
    // dark: their ray counts, 4 or 4 + that count, say whether the check was made.
    const N: u32 = 16;
    let lamp = Object {
        name: "lamp".into(),
        material: 1,
        shape: Shape::Quad {
            origin: Vec3::new(-0.25, 10.0, -0.25),
            edge_u: Vec3::new(0.5, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 0.5),
        },
        source: Some(true),
    };
    let occluder = Object {
        name: "occluder".into(),
        material: 0,
        shape: Shape::Quad {
            origin: Vec3::new(-1.5, 9.5, -1.5),
            edge_u: Vec3::new(3.0, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 3.0),
        },
        source: None,
    };
    // Distances whose N · Ω / 0.01 is far from an integer (f32 and f64 round alike).
    let distances = [2.0f32, 5.5, 6.5, 8.5, 9.5, 12.0];
    let full_count = |r: f32| -> u32 {
        let solid_angle = 0.25 / (r as f64 * r as f64);
        ((N as f64 * (solid_angle / 0.01).min(1.0)).ceil() as u32).clamp(4, N)
    };
    assert_eq!(distances.map(full_count), [16, 14, 10, 6, 5, 4], "the distances cover the count's range");
    let per = SAMPLES / distances.len();
    let queries: Vec<_> =
        distances.iter().flat_map(|&r| vec![query([0.0, 10.0 - r, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]); per]).collect();
    for (k, (case, objects)) in
        [("lit", vec![floor(), lamp.clone()]), ("dark", vec![floor(), lamp.clone(), occluder])].into_iter().enumerate()
    {
        let scene = scene(objects);
        let Some(out) = adaptive_form_factors(&scene, N, 600 + k as u32, &queries) else { return };
        let what = format!("--shadow-rays auto, {case} receivers");
        let mut checked = 0u64;
        for (i, r) in out.iter().enumerate() {
            let count = full_count(distances[i / per]);
            let rays = r[2] as u32;
            assert!(rays == 4 || rays == 4 + count, "{what}: query {i} traced {rays} rays, not 4 or 4 + {count}");
            checked += (rays > 4) as u64;
            // Where the probes were right the check changes nothing: g (or 0) either way.
            let (f, visible, g) = (r[0], r[1], r[3]);
            if case == "lit" {
                assert!(
                    (f - g).abs() <= 1e-5 * g && visible == 1.0,
                    "{what}: query {i} gave F = {f} (g = {g}), visible {visible}"
                );
            } else {
                assert!(f == 0.0 && visible == 0.0, "{what}: query {i} gave F = {f}, visible {visible}");
            }
        }
        let observed = [checked, out.len() as u64 - checked];
        let p = 0.125;
        chi2_test(&what, &observed, &[p, 1.0 - p]);
        chi2_rejects(&what, &observed, &planted(&[p, 1.0 - p], 0, 1.05));
    }
}

/// Whether `counts` is the photon budget split by `powers` as `share` documents it: in
/// proportion (the share rounded to the nearest photon), at least MIN_PHOTONS_PER_SHOOTER,
/// rounded up to a multiple of 64; the rule as the documentation states it, not share's code.
fn split_follows_power(budget: u32, powers: &[f64], counts: &[u32]) -> Result<(), String> {
    if counts.len() != powers.len() {
        return Err(format!("{} counts for {} shooters", counts.len(), powers.len()));
    }
    let total: f64 = powers.iter().sum();
    for (i, (&p, &n)) in powers.iter().zip(counts).enumerate() {
        let exact = if total > 0.0 { budget as f64 * p / total } else { budget as f64 / powers.len() as f64 };
        let nearest = if total > 0.0 { (exact + 0.5).floor() as u64 } else { exact.floor() as u64 };
        let want = nearest.max(MIN_PHOTONS_PER_SHOOTER as u64).div_ceil(64) * 64;
        if n as u64 != want {
            return Err(format!("shooter {i} of power {p}: {n} photons, the rule gives {want} (share {exact:.2})"));
        }
    }
    // Only the minimum and the workgroup rounding move the sum off the budget.
    let sum: u64 = counts.iter().map(|&n| n as u64).sum();
    let k = powers.len() as u64;
    let (lo, hi) = ((budget as u64).saturating_sub(k), budget as u64 + k * (MIN_PHOTONS_PER_SHOOTER as u64 + 64));
    if !(lo..=hi).contains(&sum) {
        return Err(format!("{sum} photons in all for a budget of {budget}"));
    }
    Ok(())
}

#[test]
fn photon_budget_is_split_by_power() {
    // No χ²: the split is the host's and deterministic (pass1_photons::share, as pass 1
    // calls it with the shooters' luminance powers), so its counts are checked exactly.
    let cases: [(u32, &[f64]); 6] = [
        (1 << 16, &[3.0, 1.0, 0.5, 0.25]),
        (1 << 16, &[1.0]),
        (1 << 16, &[1.0, 1e-4, 0.3]),
        (1 << 20, &[0.7, 0.2, 0.1, 0.05, 0.05, 2.0]),
        (1 << 16, &[0.0, 0.0, 0.0]),
        (1000, &[1.0, 1.0]),
    ];
    for (budget, powers) in cases {
        let counts = share(budget, powers);
        split_follows_power(budget, powers, &counts)
            .unwrap_or_else(|e| panic!("share({budget}, {powers:?}) = {counts:?}: {e}"));
        // Equal power per photon, up to the rounding, where the minimum does not bind.
        let total: f64 = powers.iter().sum();
        for (&p, &n) in powers.iter().zip(&counts) {
            if total > 0.0 && n > MIN_PHOTONS_PER_SHOOTER + 64 {
                let exact = budget as f64 * p / total;
                assert!(
                    (n as f64 - exact).abs() < 64.0,
                    "share({budget}, {powers:?}): {n} photons for a share of {exact}"
                );
            }
        }
        eprintln!("photon split of {budget} by {powers:?}: {counts:?} (sum {})", counts.iter().sum::<u32>());
    }
    // The planted defect: the first shooter's count 3 % off (still a multiple of 64).
    let (budget, powers) = cases[0];
    let mut wrong = share(budget, powers);
    wrong[0] = (wrong[0] as f64 * 1.03 / 64.0).round() as u32 * 64;
    let rejected = split_follows_power(budget, powers, &wrong);
    eprintln!("photon split (planted defect {wrong:?}): {rejected:?}");
    assert!(rejected.is_err(), "a split 3 % off the powers passed");
}
