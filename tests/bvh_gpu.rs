//! The shader's BVH traversal (through the probe kernel) against a brute-force CPU loop:
//! closest hit and any hit on 10⁵ random rays each over random mixed-primitive scenes.

mod common;

use glam::Vec3;
use radioray::bvh::reference::{any_hit_brute_force, closest_hit_brute_force};
use radioray::gpu::layout::{kind, probe_mode, GpuMaterial, GpuPrimitive, GpuProbeQuery};
use radioray::render::probe::{run_probe, ProbeRequest};
use radioray::resident::arrays::SceneArrays;
use radioray::scene::FormFactorEstimator;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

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

/// Mixed primitives in a cube of side `size`, some axis-aligned (zero-thickness boxes).
fn random_scene(rng: &mut SmallRng, count: usize, size: f32) -> Vec<GpuPrimitive> {
    (0..count)
        .map(|i| {
            let p = Vec3::new(rng.gen_range(0.0..size), rng.gen_range(0.0..size), rng.gen_range(0.0..size));
            let s = size * 0.03;
            let axis_aligned = i % 7 == 0;
            let u = if axis_aligned { Vec3::X * s } else { random_unit(rng) * s };
            let v = if axis_aligned { Vec3::Z * s } else { random_unit(rng) * s };
            let (k, p0, p1, p2) = match i % 5 {
                0 | 1 => (kind::TRIANGLE, v4(p, 0.0), v4(u, 0.0), v4(v, 0.0)),
                2 => (kind::PARALLELOGRAM, v4(p, 0.0), v4(u, 0.0), v4(v, 0.0)),
                3 => (kind::SPHERE, v4(p, s * 0.5), [0.0; 4], [0.0; 4]),
                _ if i % 2 == 0 => (kind::CYLINDER, v4(p, s * 0.3), v4(u * 2.0, 0.0), [0.0; 4]),
                _ => (
                    kind::DISC,
                    v4(p, s * 0.6),
                    v4(if axis_aligned { Vec3::Y } else { random_unit(rng) }, 0.0),
                    [0.0; 4],
                ),
            };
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

fn probe(arrays: &SceneArrays, mode: u32, queries: &[GpuProbeQuery]) -> Option<Vec<[f32; 4]>> {
    let mut renderer = common::renderer()?;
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
fn closest_hit_matches_brute_force() {
    let mut total = 0;
    let mut hits = 0;
    for seed in 0..2u64 {
        let mut rng = SmallRng::seed_from_u64(seed);
        let prims = random_scene(&mut rng, 1500, 100.0);
        let mut rays = Vec::new();
        for _ in 0..50_000 {
            let o = Vec3::new(rng.gen_range(-10.0..110.0), rng.gen_range(-10.0..110.0), rng.gen_range(-10.0..110.0));
            let d = random_unit(&mut rng);
            let tmax = if rng.gen_bool(0.8) { 3.0e38 } else { rng.gen_range(1.0..80.0) };
            rays.push((o, d, tmax));
        }
        let queries: Vec<GpuProbeQuery> =
            rays.iter().map(|(o, d, t)| GpuProbeQuery { a: v4(*o, *t), b: v4(*d, 0.0) }).collect();
        let a = arrays(prims.clone());
        let Some(out) = probe(&a, probe_mode::CLOSEST_HIT, &queries) else { return };
        for ((o, d, tmax), r) in rays.iter().zip(&out) {
            total += 1;
            let want = closest_hit_brute_force(&prims, *o, *d, *tmax);
            match want {
                None => assert!(r[0] < 0.0, "ray {o} {d}: GPU hit t = {} (object {}), brute force none", r[0], r[1]),
                Some((t, index)) => {
                    hits += 1;
                    assert!(r[0] >= 0.0, "ray {o} {d}: GPU missed, brute force t = {t} on {index}");
                    let rel = (r[0] - t).abs() / t.max(1e-3);
                    assert!(rel < 1e-4, "ray {o} {d}: GPU t = {}, brute force t = {t}", r[0]);
                    let got = r[1] as usize;
                    if got != index {
                        // Two primitives at the same t (within the tolerance) are both right.
                        let other = radioray::bvh::reference::intersect(&prims[got], *o, *d, 0.0, *tmax);
                        assert!(
                            other.is_some_and(|u| (u - t).abs() / t.max(1e-3) < 1e-4),
                            "ray {o} {d}: GPU hit {got}, brute force {index}"
                        );
                    }
                }
            }
        }
    }
    assert!(total >= 100_000 && hits > total / 10, "{hits} hits of {total} rays: too few to test anything");
}

#[test]
fn any_hit_matches_brute_force() {
    let mut rng = SmallRng::seed_from_u64(7);
    let prims = random_scene(&mut rng, 2000, 100.0);
    let mut segments = Vec::new();
    for _ in 0..100_000 {
        let o = Vec3::new(rng.gen_range(0.0..100.0), rng.gen_range(0.0..100.0), rng.gen_range(0.0..100.0));
        let e = o + random_unit(&mut rng) * rng.gen_range(1.0..60.0);
        segments.push((o, e));
    }
    let queries: Vec<GpuProbeQuery> =
        segments.iter().map(|(o, e)| GpuProbeQuery { a: v4(*o, 0.0), b: v4(*e, 0.0) }).collect();
    let a = arrays(prims.clone());
    let Some(out) = probe(&a, probe_mode::ANY_HIT, &queries) else { return };
    let mut blocked = 0;
    let mut mismatches = Vec::new();
    for ((o, e), r) in segments.iter().zip(&out) {
        let want = any_hit_brute_force(&prims, *o, *e);
        blocked += want as usize;
        if want != (r[0] > 0.5) {
            mismatches.push((*o, *e, want));
        }
    }
    assert!(blocked > 1000 && blocked < 99_000, "{blocked} of 100000 blocked: the test needs both outcomes");
    // A blocker grazing the segment within f32 rounding of the brute force may go either way
    // (fused multiply-adds on the GPU); anything more is a traversal bug.
    assert!(
        mismatches.len() <= 5,
        "{} any-hit mismatches, e.g. {:?}",
        mismatches.len(),
        &mismatches[..mismatches.len().min(5)]
    );
}

/// `random_scene` restricted to some kinds (re-kinded in turn), a clipped sphere for every
/// other sphere, and every third primitive marked an emitter.
fn scene_of_kinds(rng: &mut SmallRng, kinds: &[u32], count: usize) -> Vec<GpuPrimitive> {
    let mut prims = random_scene(rng, count, 100.0);
    for (i, p) in prims.iter_mut().enumerate() {
        let k = kinds[i % kinds.len()];
        // Large enough that most of the rays hit something.
        let s = 8.0;
        let centre = Vec3::new(p.p0[0], p.p0[1], p.p0[2]);
        (p.p0, p.p1, p.p2) = match k {
            kind::TRIANGLE | kind::PARALLELOGRAM => {
                (v4(centre, 0.0), v4(random_unit(rng) * s, 0.0), v4(random_unit(rng) * s, 0.0))
            }
            kind::SPHERE => (v4(centre, s * 0.5), [0.0; 4], [0.0; 4]),
            kind::CLIPPED_SPHERE => {
                (v4(centre, s * 0.5), v4(random_unit(rng), rng.gen_range(-0.8..0.8) * s * 0.5), [0.0; 4])
            }
            kind::CYLINDER => (v4(centre, s * 0.3), v4(random_unit(rng) * s, 0.0), [0.0; 4]),
            _ => (v4(centre, s * 0.6), v4(random_unit(rng), 0.0), [0.0; 4]),
        };
        p.kind = k;
        p.p2[3] = if i % 3 == 0 { radioray::gpu::layout::EMITTER_FLAG } else { 0.0 };
    }
    prims
}

#[test]
fn leaf_tests_specialized_to_the_scenes_kinds_match_brute_force() {
    // The probe kernel is specialized to the scene's kinds (PRIMITIVE_KINDS): one kind (no
    // kind read at all), two that share their code, and others; each against brute force
    // with the emitter tie rule, which is order-independent, so the primitive must agree too
    // unless two distinct primitives lie at the same t.
    let cases: [&[u32]; 4] = [
        &[kind::TRIANGLE],
        &[kind::SPHERE, kind::CLIPPED_SPHERE],
        &[kind::PARALLELOGRAM, kind::DISC],
        &[kind::CLIPPED_SPHERE, kind::CYLINDER, kind::TRIANGLE],
    ];
    for (c, kinds) in cases.iter().enumerate() {
        let mut rng = SmallRng::seed_from_u64(100 + c as u64);
        let prims = scene_of_kinds(&mut rng, kinds, 800);
        let rays: Vec<(Vec3, Vec3)> = (0..8_000)
            .map(|_| {
                (
                    Vec3::new(rng.gen_range(-10.0..110.0), rng.gen_range(-10.0..110.0), rng.gen_range(-10.0..110.0)),
                    random_unit(&mut rng),
                )
            })
            .collect();
        let queries: Vec<GpuProbeQuery> =
            rays.iter().map(|(o, d)| GpuProbeQuery { a: v4(*o, 3.0e38), b: v4(*d, 0.0) }).collect();
        let Some(out) = probe(&arrays(prims.clone()), probe_mode::CLOSEST_HIT, &queries) else { return };
        let mut hits = 0;
        for ((o, d), r) in rays.iter().zip(&out) {
            match closest_hit_brute_force(&prims, *o, *d, 3.0e38) {
                None => {
                    assert!(r[0] < 0.0, "kinds {kinds:?}: ray {o} {d}: GPU hit {} on {}, brute force none", r[0], r[1])
                }
                Some((t, index)) => {
                    hits += 1;
                    assert!(r[0] >= 0.0, "kinds {kinds:?}: ray {o} {d}: GPU missed, brute force t = {t}");
                    assert!(
                        (r[0] - t).abs() / t.max(1e-3) < 1e-4,
                        "kinds {kinds:?}: ray {o} {d}: GPU t = {}, brute force {t}",
                        r[0]
                    );
                    let got = r[1] as usize;
                    if got != index {
                        let other = radioray::bvh::reference::intersect(&prims[got], *o, *d, 0.0, 3.0e38);
                        assert!(
                            other.is_some_and(|u| (u - t).abs() / t.max(1e-3) < 1e-4),
                            "kinds {kinds:?}: ray {o} {d}: GPU hit {got}, brute force {index}"
                        );
                    }
                }
            }
        }
        assert!(hits > 1000, "kinds {kinds:?}: {hits} hits of 8000: too few to test anything");
    }
}

#[test]
fn coplanar_emitter_wins_on_the_gpu() {
    // A lamp in a ceiling's plane: rays from below into the lamp see the lamp (object 1),
    // never the ceiling (object 0), whatever the traversal's order.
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
        p2: v4(Vec3::new(-130.0, 0.0, 0.0), radioray::gpu::layout::EMITTER_FLAG),
        kind: kind::PARALLELOGRAM,
        object: 1,
        face: 1,
        ..Default::default()
    };
    let mut rng = SmallRng::seed_from_u64(3);
    let mut queries = Vec::new();
    for _ in 0..20_000 {
        let o = Vec3::new(rng.gen_range(10.0..540.0), rng.gen_range(1.0..500.0), rng.gen_range(10.0..540.0));
        let target = Vec3::new(rng.gen_range(214.0..342.0), y, rng.gen_range(228.0..331.0));
        queries.push(GpuProbeQuery { a: v4(o, 3.0e38), b: v4((target - o).normalize(), 0.0) });
    }
    for prims in [vec![ceiling, lamp], vec![lamp, ceiling]] {
        let Some(out) = probe(&arrays(prims), probe_mode::CLOSEST_HIT, &queries) else { return };
        let ceiling_hits = out.iter().filter(|r| r[0] >= 0.0 && r[1] == 0.0).count();
        let lamp_hits = out.iter().filter(|r| r[0] >= 0.0 && r[1] == 1.0).count();
        assert_eq!((lamp_hits, ceiling_hits), (queries.len(), 0), "rays into the lamp must see it");
    }
}
