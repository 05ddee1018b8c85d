//! χ² goodness-of-fit tests of the shaders' sampling routines, as Mitsuba 3 and pbrt-v4
//! test theirs: the probe kernel draws samples with the shaders' own code and random
//! numbers; the host bins them and compares the counts with the probabilities the stated
//! density gives each bin, integrated numerically (not derived from the sampler).
//! Cells expecting fewer than 5 samples are pooled into one, as Pearson's test needs.
//!
//! Every test here is deterministic (fixed seeds); the thresholds are what make a pass
//! mean something: the file's χ² tests together would raise a false alarm with probability
//! [`ALPHA`] if the samplers were exactly right (Bonferroni: each test uses ALPHA / TESTS).

mod common;

use glam::{DVec2, DVec3, Vec3};
use radioray::gpu::layout::{probe_mode, GpuProbeQuery};
use radioray::render::probe::{run_probe, ProbeRequest};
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
    let p = 1.0 - ChiSquared::new(dof).unwrap().cdf(stat);
    eprintln!("{what}: χ² = {stat:.1} over {dof} degrees of freedom, p = {p:.3}");
    assert!(
        p >= ALPHA / TESTS,
        "{what}: χ² = {stat:.1} over {dof} degrees of freedom, p = {p:.2e} < {:.1e}: the samples do not follow the density",
        ALPHA / TESTS
    );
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
