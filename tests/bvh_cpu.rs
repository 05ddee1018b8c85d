//! CPU tests of the BVH: hand-computed intersections for each kind, BVH traversal against
//! brute force on random scenes, the tree's invariants, determinism and degenerate input.
//! The crate runs at opt-level 0 here, so scene sizes keep brute force to a few seconds.

use glam::Vec3;
use radioray::bvh::reference::{
    any_hit_brute_force, any_hit_bvh, closest_hit_brute_force, closest_hit_bvh, closest_hit_bvh_with_stats, intersect,
    offset_ray_origin, primitive_normal, TraversalStats, SHADOW_EPSILON,
};
use radioray::bvh::{self, primitive_bounds, Aabb, Bvh, MAX_DEPTH, MAX_LEAF_SIZE, TRAVERSAL_STACK_SIZE};
use radioray::gpu::layout::{bvh_ref, kind, GpuBvhNode, GpuPrimitive, EMITTER_FLAG};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

// ---------------------------------------------------------------- primitives

fn prim(kind: u32, p0: [f32; 4], p1: Vec3, p2: Vec3) -> GpuPrimitive {
    GpuPrimitive { p0, p1: p1.extend(0.0).to_array(), p2: p2.extend(0.0).to_array(), kind, ..Default::default() }
}

fn triangle(a: Vec3, b: Vec3, c: Vec3) -> GpuPrimitive {
    prim(kind::TRIANGLE, a.extend(0.0).to_array(), b - a, c - a)
}

fn parallelogram(o: Vec3, u: Vec3, v: Vec3) -> GpuPrimitive {
    prim(kind::PARALLELOGRAM, o.extend(0.0).to_array(), u, v)
}

fn sphere(c: Vec3, r: f32) -> GpuPrimitive {
    prim(kind::SPHERE, c.extend(r).to_array(), Vec3::ZERO, Vec3::ZERO)
}

fn cylinder(base: Vec3, top: Vec3, r: f32) -> GpuPrimitive {
    prim(kind::CYLINDER, base.extend(r).to_array(), top - base, Vec3::ZERO)
}

fn disc(c: Vec3, n: Vec3, r: f32) -> GpuPrimitive {
    prim(kind::DISC, c.extend(r).to_array(), n.normalize(), Vec3::ZERO)
}

fn v3(a: [f32; 4]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

// ---------------------------------------------------------------- reference intersections

const Z: Vec3 = Vec3::Z;
const INF: f32 = f32::INFINITY;

#[test]
fn sphere_from_outside_inside_and_past() {
    let s = sphere(Vec3::ZERO, 2.0);
    assert_eq!(intersect(&s, Vec3::new(0.0, 0.0, -5.0), Z, 0.0, INF), Some(3.0));
    // From inside: the far side.
    assert_eq!(intersect(&s, Vec3::ZERO, Z, 0.0, INF), Some(2.0));
    // t is in units of the direction's length.
    assert_eq!(intersect(&s, Vec3::ZERO, 2.0 * Z, 0.0, INF), Some(1.0));
    // tmin beyond the near root: the far root.
    assert_eq!(intersect(&s, Vec3::new(0.0, 0.0, -5.0), Z, 3.5, INF), Some(7.0));
    // Open interval: tmax at the hit rejects it.
    assert_eq!(intersect(&s, Vec3::new(0.0, 0.0, -5.0), Z, 0.0, 3.0), None);
    assert_eq!(intersect(&s, Vec3::new(0.0, 3.0, -5.0), Z, 0.0, INF), None);
    // Behind the ray.
    assert_eq!(intersect(&s, Vec3::new(0.0, 0.0, 5.0), Z, 0.0, INF), None);
    // Far away, off-centre: no cancellation blow-up in the discriminant.
    let far = intersect(&s, Vec3::new(1.0, 0.0, -1.0e4), Z, 0.0, INF).expect("hit");
    let exact = 1.0e4 - 3.0f32.sqrt();
    assert!((far - exact).abs() <= 1e-6 * exact, "{far} vs {exact}");
}

#[test]
fn cylinder_side_and_height() {
    let c = cylinder(Vec3::ZERO, Vec3::new(0.0, 0.0, 2.0), 1.0);
    let x = Vec3::X;
    assert_eq!(intersect(&c, Vec3::new(-5.0, 0.0, 1.0), x, 0.0, INF), Some(4.0));
    // From inside.
    assert_eq!(intersect(&c, Vec3::new(0.0, 0.0, 1.0), x, 0.0, INF), Some(1.0));
    // Beyond the height: rejected.
    assert_eq!(intersect(&c, Vec3::new(-5.0, 0.0, 3.0), x, 0.0, INF), None);
    assert_eq!(intersect(&c, Vec3::new(-5.0, 0.0, -0.5), x, 0.0, INF), None);
    // Enters through the open top, hits the inside of the far wall.
    let d = Vec3::new(1.0, 0.0, -1.0);
    assert_eq!(intersect(&c, Vec3::new(-3.0, 0.0, 4.5), d, 0.0, INF), Some(4.0));
    assert_eq!(intersect(&c, Vec3::new(-3.0, 0.0, 3.0), d, 0.0, INF), Some(2.0));
    // Parallel to the axis: the open side is never hit.
    assert_eq!(intersect(&c, Vec3::new(0.0, 0.0, -5.0), Z, 0.0, INF), None);
    assert_eq!(intersect(&c, Vec3::new(1.0, 0.0, -5.0), Z, 0.0, INF), None);
    // An oblique cylinder: axis along (1,1,0)/√2 from the origin, length 4√2, radius 1.
    let o = cylinder(Vec3::ZERO, Vec3::new(4.0, 4.0, 0.0), 1.0);
    let t = intersect(&o, Vec3::new(2.0, 2.0, -5.0), Z, 0.0, INF).expect("hit");
    assert!((t - 4.0).abs() < 1e-5, "{t}");
}

#[test]
fn triangle_two_sided_and_edges() {
    let t = triangle(Vec3::ZERO, Vec3::X, Vec3::Y);
    assert_eq!(intersect(&t, Vec3::new(0.25, 0.25, 1.0), -Z, 0.0, INF), Some(1.0));
    assert_eq!(intersect(&t, Vec3::new(0.25, 0.25, -2.0), Z, 0.0, INF), Some(2.0));
    assert_eq!(intersect(&t, Vec3::new(0.6, 0.6, 1.0), -Z, 0.0, INF), None);
    // Edges and vertices are inside (u + v = 1 exactly here).
    assert_eq!(intersect(&t, Vec3::new(0.5, 0.5, 1.0), -Z, 0.0, INF), Some(1.0));
    assert_eq!(intersect(&t, Vec3::new(0.0, 0.0, 1.0), -Z, 0.0, INF), Some(1.0));
    assert_eq!(intersect(&t, Vec3::new(-0.01, 0.5, 1.0), -Z, 0.0, INF), None);
    // Open interval and parallel rays.
    assert_eq!(intersect(&t, Vec3::new(0.25, 0.25, 1.0), -Z, 0.0, 1.0), None);
    assert_eq!(intersect(&t, Vec3::new(0.25, 0.25, 1.0), -Z, 1.0, INF), None);
    assert_eq!(intersect(&t, Vec3::new(-1.0, 0.25, 0.0), Vec3::X, 0.0, INF), None);
}

#[test]
fn parallelogram_corners_and_edges() {
    let p = parallelogram(Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 3.0, 0.0));
    // Inside the parallelogram but outside its first triangle.
    assert_eq!(intersect(&p, Vec3::new(1.9, 2.9, 1.0), -Z, 0.0, INF), Some(1.0));
    assert_eq!(intersect(&p, Vec3::new(1.9, 2.9, -1.0), Z, 0.0, INF), Some(1.0));
    assert_eq!(intersect(&p, Vec3::new(2.1, 1.0, 1.0), -Z, 0.0, INF), None);
    assert_eq!(intersect(&p, Vec3::new(1.0, -0.1, 1.0), -Z, 0.0, INF), None);
    // Corners and edges are inside.
    assert_eq!(intersect(&p, Vec3::new(2.0, 3.0, 1.0), -Z, 0.0, INF), Some(1.0));
    assert_eq!(intersect(&p, Vec3::new(0.0, 0.0, 1.0), -Z, 0.0, INF), Some(1.0));
    assert_eq!(intersect(&p, Vec3::new(2.0, 1.5, 1.0), -Z, 0.0, INF), Some(1.0));
    // A sheared one: (0,0,0) + a (2,0,0) + b (1,1,0).
    let s = parallelogram(Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0), Vec3::new(1.0, 1.0, 0.0));
    assert_eq!(intersect(&s, Vec3::new(2.9, 0.95, 1.0), -Z, 0.0, INF), Some(1.0));
    assert_eq!(intersect(&s, Vec3::new(0.2, 0.5, 1.0), -Z, 0.0, INF), None);
}

#[test]
fn disc_radius_and_sides() {
    let d = disc(Vec3::new(0.0, 0.0, 1.0), Z, 1.0);
    assert_eq!(intersect(&d, Vec3::new(0.5, 0.5, 3.0), -Z, 0.0, INF), Some(2.0));
    assert_eq!(intersect(&d, Vec3::new(0.5, 0.5, -1.0), Z, 0.0, INF), Some(2.0));
    assert_eq!(intersect(&d, Vec3::new(0.8, 0.8, 3.0), -Z, 0.0, INF), None);
    // On the rim: inside.
    assert_eq!(intersect(&d, Vec3::new(1.0, 0.0, 3.0), -Z, 0.0, INF), Some(2.0));
    assert_eq!(intersect(&d, Vec3::new(1.001, 0.0, 3.0), -Z, 0.0, INF), None);
    // Oblique ray: from (-2, 0, 3) towards the centre.
    let t = intersect(&d, Vec3::new(-2.0, 0.0, 3.0), Vec3::new(1.0, 0.0, -1.0), 0.0, INF);
    assert_eq!(t, Some(2.0));
}

#[test]
fn unknown_kind_and_degenerate_rays_never_hit() {
    let mut p = sphere(Vec3::ZERO, 1.0);
    p.kind = 99;
    assert_eq!(intersect(&p, Vec3::new(0.0, 0.0, -5.0), Z, 0.0, INF), None);
    for q in [
        sphere(Vec3::ZERO, 1.0),
        cylinder(Vec3::ZERO, Z, 1.0),
        triangle(Vec3::ZERO, Vec3::X, Vec3::Y),
        parallelogram(Vec3::ZERO, Vec3::X, Vec3::Y),
        disc(Vec3::ZERO, Z, 1.0),
    ] {
        assert_eq!(intersect(&q, Vec3::new(0.1, 0.1, -5.0), Vec3::ZERO, 0.0, INF), None);
    }
}

#[test]
fn normals() {
    let eps = 1e-6;
    let n = primitive_normal(&triangle(Vec3::ZERO, Vec3::X, Vec3::Y), Vec3::new(0.2, 0.2, 0.0));
    assert!(n.abs_diff_eq(Z, eps));
    let n = primitive_normal(&parallelogram(Vec3::ZERO, 2.0 * Vec3::Y, 3.0 * Vec3::X), Vec3::ONE);
    assert!(n.abs_diff_eq(-Z, eps));
    let n = primitive_normal(&sphere(Vec3::ONE, 2.0), Vec3::new(1.0, 3.0, 1.0));
    assert!(n.abs_diff_eq(Vec3::Y, eps));
    let n = primitive_normal(&cylinder(Vec3::ZERO, 4.0 * Z, 1.0), Vec3::new(0.0, -1.0, 3.0));
    assert!(n.abs_diff_eq(-Vec3::Y, eps));
    let n = primitive_normal(&disc(Vec3::ZERO, Vec3::new(0.0, 3.0, 4.0), 1.0), Vec3::ZERO);
    assert!(n.abs_diff_eq(Vec3::new(0.0, 0.6, 0.8), eps));
}

#[test]
fn offset_ray_origin_in_ulps() {
    // 256 ulps of the largest coordinate, the same step in every component, towards n.
    let p = offset_ray_origin(Vec3::new(4.0, -2.0, 1.0), Vec3::new(1.0, 1.0, 0.0));
    let step = 2.0f32.powi(-13); // ulp(4) = 2^-21
    assert_eq!(p, Vec3::new(4.0 + step, -2.0 + step, 1.0));
    let p = offset_ray_origin(Vec3::new(4.0, -2.0, 1.0), Vec3::new(-1.0, -1.0, 0.0));
    assert_eq!(p, Vec3::new(4.0 - step, -2.0 - step, 1.0));
    // A coordinate at zero beside large ones moves by the large ones' step: the Cornell
    // box's floor (y = 0, x and z in mm) needs it, or bounce rays hit the floor again.
    let p = offset_ray_origin(Vec3::new(300.0, 0.0, 500.0), Vec3::Y);
    assert_eq!(p, Vec3::new(300.0, 2.0f32.powi(-7), 500.0)); // 256 ulp(500) = 2^(8 - 23 + 8)
    assert!(p.y > 100.0 * f32::EPSILON * 500.0);
    // Near the origin: at least 2^-16.
    let p = offset_ray_origin(Vec3::new(0.01, 0.0, -0.02), Vec3::new(0.0, 1.0, -1.0));
    assert_eq!(p, Vec3::new(0.01, 1.0 / 65536.0, -0.02 - 1.0 / 65536.0));
}

// ---------------------------------------------------------------- bounds

#[test]
fn bounds_of_each_kind() {
    let close = |b: Aabb, min: Vec3, max: Vec3| {
        assert!(b.min.abs_diff_eq(min, 1e-5) && b.max.abs_diff_eq(max, 1e-5), "{b:?} vs {min} {max}");
        assert!(b.min.cmple(min).all() && b.max.cmpge(max).all(), "not conservative: {b:?}");
    };
    let b = primitive_bounds(&cylinder(Vec3::ZERO, 2.0 * Z, 1.0));
    close(b, Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, 1.0, 2.0));
    let b = primitive_bounds(&disc(Vec3::ONE, Vec3::X, 0.5));
    close(b, Vec3::new(1.0, 0.5, 0.5), Vec3::new(1.0, 1.5, 1.5));
    let b = primitive_bounds(&sphere(Vec3::ONE, 0.5));
    close(b, Vec3::splat(0.5), Vec3::splat(1.5));
    let b = primitive_bounds(&parallelogram(Vec3::ZERO, Vec3::X, Vec3::Y));
    close(b, Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0));
    // A flat box still has thickness, tiny relative to the coordinates.
    let b = primitive_bounds(&parallelogram(Vec3::new(0.0, 0.0, 100.0), Vec3::X, Vec3::Y));
    assert!(b.max.z > 100.0 && b.min.z < 100.0 && b.max.z - b.min.z < 1e-3, "{b:?}");
    let b = primitive_bounds(&parallelogram(Vec3::ZERO, Vec3::X, Vec3::Y));
    assert!(b.max.z > 0.0 && b.min.z < 0.0);
}

#[test]
fn bounds_contain_random_surface_points() {
    let mut rng = SmallRng::seed_from_u64(7);
    for _ in 0..2000 {
        let p = random_primitive(&mut rng, 10.0);
        let b = primitive_bounds(&p);
        for _ in 0..8 {
            let x = point_on(&p, &mut rng);
            assert!(b.min.cmple(x).all() && x.cmple(b.max).all(), "{x} outside {b:?} of {p:?}");
        }
    }
}

#[test]
fn aabb_helpers() {
    let a = Aabb::new(Vec3::ZERO, Vec3::ONE);
    let b = Aabb::new(Vec3::splat(2.0), Vec3::new(3.0, 4.0, 5.0));
    let u = a.union(&b);
    assert_eq!(u, Aabb::new(Vec3::ZERO, Vec3::new(3.0, 4.0, 5.0)));
    assert_eq!(a.surface_area(), 6.0);
    assert_eq!(Aabb::EMPTY.surface_area(), 0.0);
    assert!(Aabb::EMPTY.is_empty() && !a.is_empty());
    assert_eq!(Aabb::EMPTY.union(&a), a);
    assert!(u.contains(&a) && u.contains(&b) && !a.contains(&b));
    assert_eq!(u.longest_axis(), 2);
    assert_eq!(b.centroid(), Vec3::new(2.5, 3.0, 3.5));
}

// ---------------------------------------------------------------- random scenes

/// A uniformly random unit vector.
fn unit(rng: &mut SmallRng) -> Vec3 {
    loop {
        let v = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
        let l = v.length_squared();
        if l > 1e-4 && l <= 1.0 {
            return v / l.sqrt();
        }
    }
}

fn point_in(rng: &mut SmallRng, size: f32) -> Vec3 {
    Vec3::new(rng.gen_range(0.0..size), rng.gen_range(0.0..size), rng.gen_range(0.0..size))
}

/// An orthonormal pair perpendicular to the unit vector n.
fn basis(n: Vec3) -> (Vec3, Vec3) {
    let a = if n.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    let u = n.cross(a).normalize();
    (u, n.cross(u))
}

/// Sometimes an axis, sometimes a random direction: flat boxes and zero direction
/// components must both be exercised.
fn axis_or_unit(rng: &mut SmallRng) -> Vec3 {
    match rng.gen_range(0..4) {
        0 => Vec3::X,
        1 => -Vec3::Z,
        _ => unit(rng),
    }
}

fn random_primitive(rng: &mut SmallRng, size: f32) -> GpuPrimitive {
    let c = point_in(rng, size);
    let s = size * rng.gen_range(0.005..0.05);
    match rng.gen_range(0..5) {
        0 => triangle(c, c + s * unit(rng), c + s * unit(rng)),
        1 => {
            if rng.gen_bool(0.5) {
                // Axis-aligned, on a round coordinate: a zero-thickness box.
                let c = c.round();
                let (u, v) = [(Vec3::X, Vec3::Y), (Vec3::Y, Vec3::Z), (Vec3::Z, Vec3::X)][rng.gen_range(0..3)];
                parallelogram(c, 3.0 * s * u, 2.0 * s * v)
            } else {
                parallelogram(c, s * unit(rng), s * unit(rng))
            }
        }
        2 => sphere(c, s),
        3 => cylinder(c, c + 2.0 * s * axis_or_unit(rng), 0.5 * s),
        _ => disc(c, axis_or_unit(rng), s),
    }
}

fn point_on(p: &GpuPrimitive, rng: &mut SmallRng) -> Vec3 {
    let (p0, p1, p2) = (v3(p.p0), v3(p.p1), v3(p.p2));
    let (a, b): (f32, f32) = (rng.gen(), rng.gen());
    match p.kind {
        kind::TRIANGLE => {
            let (a, b) = if a + b > 1.0 { (1.0 - a, 1.0 - b) } else { (a, b) };
            p0 + a * p1 + b * p2
        }
        kind::PARALLELOGRAM => p0 + a * p1 + b * p2,
        kind::SPHERE => p0 + p.p0[3] * unit(rng),
        kind::CYLINDER => {
            let (u, v) = basis(p1.normalize());
            let phi = std::f32::consts::TAU * b;
            p0 + a * p1 + p.p0[3] * (phi.cos() * u + phi.sin() * v)
        }
        _ => {
            let (u, v) = basis(p1.normalize());
            let phi = std::f32::consts::TAU * b;
            p0 + a.sqrt() * p.p0[3] * (phi.cos() * u + phi.sin() * v)
        }
    }
}

/// The scenes the traversal is checked on. Each primitive's `object` is its input index,
/// so the tests can tell that the build kept every one.
fn scenes() -> Vec<(&'static str, Vec<GpuPrimitive>)> {
    let mut rng = SmallRng::seed_from_u64(2024);
    let mut mixed: Vec<GpuPrimitive> = Vec::new();
    for _ in 0..2000 {
        let c = point_in(&mut rng, 10.0);
        mixed.push(triangle(c, c + 0.3 * unit(&mut rng), c + 0.3 * unit(&mut rng)));
    }
    mixed.extend((0..400).map(|_| random_primitive(&mut rng, 10.0)));

    // A closed room of axis-aligned walls sharing edges, with objects inside: rays start
    // inside, every ray hits something.
    let mut room = vec![
        parallelogram(Vec3::ZERO, 4.0 * Vec3::X, 4.0 * Vec3::Y),
        parallelogram(4.0 * Z, 4.0 * Vec3::X, 4.0 * Vec3::Y),
        parallelogram(Vec3::ZERO, 4.0 * Vec3::Y, 4.0 * Z),
        parallelogram(4.0 * Vec3::X, 4.0 * Vec3::Y, 4.0 * Z),
        parallelogram(Vec3::ZERO, 4.0 * Z, 4.0 * Vec3::X),
        parallelogram(4.0 * Vec3::Y, 4.0 * Z, 4.0 * Vec3::X),
    ];
    room.extend((0..300).map(|_| {
        let mut p = random_primitive(&mut rng, 4.0);
        // Keep the objects inside the room.
        p.p0[0] = p.p0[0].clamp(0.5, 3.5);
        p.p0[1] = p.p0[1].clamp(0.5, 3.5);
        p.p0[2] = p.p0[2].clamp(0.5, 3.5);
        p
    }));

    // The same kind of content far from the origin, where ulps are large.
    let offset = Vec3::new(1000.0, -2000.0, 500.0);
    let far: Vec<GpuPrimitive> = (0..600)
        .map(|_| {
            let mut p = random_primitive(&mut rng, 20.0);
            let o = v3(p.p0).round() + offset;
            p.p0 = [o.x, o.y, o.z, p.p0[3]];
            p
        })
        .collect();

    // Many overlapping primitives crowded together: boxes overlap everywhere.
    let dense: Vec<GpuPrimitive> = (0..150)
        .map(|_| random_primitive(&mut rng, 2.0))
        .map(|mut p| {
            p.p0[3] *= 4.0;
            p
        })
        .collect();

    let mut out = vec![("mixed", mixed), ("room", room), ("far", far), ("dense", dense)];
    for (_, prims) in &mut out {
        for (i, p) in prims.iter_mut().enumerate() {
            p.object = i as u32;
        }
    }
    out
}

/// Random rays for a scene with bounds `b`: origins inside the bounds (some on surfaces,
/// offset like the renderer does), directions random, along an axis, or aimed at a point on
/// a primitive so that most rays hit.
fn random_ray(rng: &mut SmallRng, b: &Aabb, prims: &[GpuPrimitive]) -> (Vec3, Vec3, f32) {
    let origin = b.min + (b.max - b.min) * Vec3::new(rng.gen(), rng.gen(), rng.gen());
    let dir = match rng.gen_range(0..8) {
        0 => [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z][rng.gen_range(0..6)],
        1 => Vec3::new(rng.gen_range(-1.0..1.0), 0.0, rng.gen_range(-1.0..1.0)),
        2 | 3 => unit(rng),
        _ => point_on(&prims[rng.gen_range(0..prims.len())], rng) - origin,
    };
    let tmax = if rng.gen_bool(0.7) { INF } else { rng.gen_range(0.1..2.0) };
    (origin, dir, tmax)
}

fn scene_bounds(prims: &[GpuPrimitive]) -> Aabb {
    prims.iter().fold(Aabb::EMPTY, |acc, p| acc.union(&primitive_bounds(p)))
}

/// Checks closest and any hit through the BVH against brute force; returns the counts of
/// (rays, closest hits found).
fn check_against_brute_force(name: &str, prims: &[GpuPrimitive], rays: usize, seed: u64) -> (usize, usize) {
    let bvh = bvh::build(prims.to_vec());
    let prims = &bvh.primitives;
    let b = scene_bounds(prims);
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut hits = 0;
    let mut stats = TraversalStats::default();
    for ray in 0..rays {
        let (o, d, tmax) = random_ray(&mut rng, &b, prims);
        let brute = closest_hit_brute_force(prims, o, d, tmax);
        let fast = closest_hit_bvh_with_stats(&bvh, o, d, tmax, &mut stats);
        match (brute, fast) {
            (None, None) => {}
            (Some((tb, ib)), Some((tf, i_f))) => {
                hits += 1;
                let tie = (tb - tf).abs() <= 1e-4 * tb.abs().max(tf.abs());
                assert!(ib == i_f && tb == tf || tie, "{name} ray {ray}: brute {brute:?} bvh {fast:?} (o {o}, d {d})");
            }
            _ => panic!("{name} ray {ray}: brute {brute:?} bvh {fast:?} (o {o}, d {d}, tmax {tmax})"),
        }

        // A shadow segment: to a point on a primitive (a light sample), or of random length.
        let end = if ray % 2 == 0 {
            point_on(&prims[rng.gen_range(0..prims.len())], &mut rng)
        } else {
            o + rng.gen_range(0.01..3.0) * d
        };
        let blocked = any_hit_brute_force(prims, o, end);
        assert_eq!(any_hit_bvh(&bvh, o, end), blocked, "{name} ray {ray}: segment {o} -> {end}");

        // Continue from a hit the way the renderer does: offset off the surface on the side
        // the reflected ray leaves, which must not find the same flat primitive again.
        if let Some((t, i)) = fast {
            let p = &prims[i];
            let x = o + t * d;
            let n = primitive_normal(p, x);
            let r = d - 2.0 * d.dot(n) * n;
            let n_out = if r.dot(n) >= 0.0 { n } else { -n };
            let o2 = offset_ray_origin(x, n_out);
            if matches!(p.kind, kind::TRIANGLE | kind::PARALLELOGRAM | kind::DISC) {
                let again = closest_hit_bvh(&bvh, o2, r, INF);
                assert!(again.is_none_or(|(_, j)| j != i), "{name} ray {ray}: self-hit of {i} from {o2}");
            }
        }
    }
    assert_eq!(stats.overflows, 0);
    assert!(stats.max_stack <= bvh.stats.max_depth);
    (rays, hits)
}

// Brute force costs rays × primitives at opt-level 0 (~0.1 µs a test): the big scene gets
// few rays, the small ones many; with the shadow segments and the reflected rays that makes
// over 10^5 rays.
#[test]
fn bvh_matches_brute_force_mixed() {
    let (name, prims) = scenes().swap_remove(0);
    let (rays, hits) = check_against_brute_force(name, &prims, 2_000, 1);
    assert!(hits > rays / 3, "{hits} hits of {rays}: the rays should mostly hit");
}

#[test]
fn bvh_matches_brute_force_room() {
    let (name, prims) = scenes().swap_remove(1);
    let (rays, hits) = check_against_brute_force(name, &prims, 15_000, 2);
    // Every ray hits the closed room but for those whose tmax (30 %, up to 2) ends short.
    assert!(hits > rays * 3 / 4, "{hits} hits of {rays}: a closed room should be hit");
}

#[test]
fn bvh_matches_brute_force_far_from_origin() {
    let (name, prims) = scenes().swap_remove(2);
    let (rays, hits) = check_against_brute_force(name, &prims, 8_000, 3);
    assert!(hits > rays / 3, "{hits} hits of {rays}");
}

#[test]
fn bvh_matches_brute_force_dense() {
    let (name, prims) = scenes().swap_remove(3);
    let (rays, hits) = check_against_brute_force(name, &prims, 25_000, 4);
    assert!(hits > rays / 3, "{hits} hits of {rays}");
}

// ---------------------------------------------------------------- tree invariants

/// Walks the flattened tree (64-byte nodes holding their children's boxes and references)
/// and checks its structure and stats against the input.
fn check_invariants(bvh: &Bvh, input: &[GpuPrimitive]) {
    let n = input.len();
    assert_eq!(bvh.primitives.len(), n);
    let mut covered = vec![0u32; n];
    let mut visited = vec![false; bvh.nodes.len()];
    let (mut leaves, mut interior, mut max_depth, mut max_leaf) = (0, 0, 0, 0);
    let child_box = |node: &GpuBvhNode, c: usize| {
        let xy = if c == 0 { node.xy0 } else { node.xy1 };
        Aabb::new(Vec3::new(xy[0], xy[2], node.z01[2 * c]), Vec3::new(xy[1], xy[3], node.z01[2 * c + 1]))
    };
    // (node, depth of its children, its own box)
    let mut todo = vec![(0usize, 0usize, None::<Aabb>)];
    // A root that is a leaf sits in node 0's slot 0 at depth 0; otherwise node 0 is the root.
    let root_is_leaf = bvh_ref::is_leaf(bvh.nodes[0].children[0]);
    if root_is_leaf {
        assert_eq!(bvh.nodes.len(), 1);
        assert_eq!(bvh.nodes[0].children[1], bvh_ref::EMPTY);
    }
    while let Some((i, depth, own)) = todo.pop() {
        assert!(!visited[i], "node {i} reached twice");
        visited[i] = true;
        if !root_is_leaf {
            interior += 1;
        }
        let node = bvh.nodes[i];
        for c in 0..2 {
            let (r, b) = (node.children[c], child_box(&node, c));
            if r == bvh_ref::EMPTY {
                assert!(root_is_leaf && c == 1, "node {i}: an empty child slot below the root");
                continue;
            }
            assert!(!b.is_empty(), "node {i} child {c} has an empty box");
            if let Some(own) = own {
                assert!(own.contains(&b), "node {i} child {c} sticks out of its parent");
            }
            let child_depth = if root_is_leaf { 0 } else { depth + 1 };
            if bvh_ref::is_leaf(r) {
                let (first, count) = bvh_ref::leaf_range(r);
                leaves += 1;
                max_depth = max_depth.max(child_depth);
                max_leaf = max_leaf.max(count as usize);
                assert!(count as usize <= MAX_LEAF_SIZE);
                let range = first as usize..(first + count) as usize;
                for (k, p) in range.clone().zip(&bvh.primitives[range]) {
                    covered[k] += 1;
                    assert!(b.contains(&primitive_bounds(p)), "primitive {k} outside its leaf in node {i}");
                }
            } else {
                let child = r as usize;
                assert!(child > i && child < bvh.nodes.len(), "node {i}: bad child {child}");
                if c == 0 {
                    assert_eq!(child, i + 1, "node {i}: the first interior child follows its parent");
                }
                todo.push((child, child_depth, Some(b)));
            }
        }
    }
    assert!(visited.iter().all(|&v| v), "unreachable nodes");
    assert!(covered.iter().all(|&c| c == 1), "a primitive slot is in no leaf or in two");
    // The reordered primitives are the input ones, each once (object = input index).
    let mut objects: Vec<u32> = bvh.primitives.iter().map(|p| p.object).collect();
    objects.sort_unstable();
    assert!(objects.iter().enumerate().all(|(i, &o)| o as usize == i));
    for p in &bvh.primitives {
        assert_eq!(*p, input[p.object as usize]);
    }
    let s = &bvh.stats;
    // The stats count the tree's nodes, leaves included.
    assert_eq!((s.nodes, s.leaves, s.max_depth, s.max_leaf_size), (interior + leaves, leaves, max_depth, max_leaf));
    assert!(s.max_depth <= MAX_DEPTH && MAX_DEPTH < TRAVERSAL_STACK_SIZE);
    assert!(s.sah_cost.is_finite() && s.sah_cost >= 1.0, "sah {}", s.sah_cost);
}

#[test]
fn invariants_of_random_scenes() {
    for (name, prims) in scenes() {
        let bvh = bvh::build(prims.clone());
        check_invariants(&bvh, &prims);
        assert!(bvh.stats.max_depth < 20, "{name}: depth {}", bvh.stats.max_depth);
    }
}

#[test]
fn builds_are_bit_identical() {
    for (name, prims) in scenes() {
        let a = bvh::build(prims.clone());
        let b = bvh::build(prims);
        let bytes = |v: &Bvh| {
            (bytemuck::cast_slice::<_, u8>(&v.nodes).to_vec(), bytemuck::cast_slice::<_, u8>(&v.primitives).to_vec())
        };
        assert!(bytes(&a) == bytes(&b), "{name}: two builds differ");
        let strip = |v: &Bvh| bvh::BvhStats { build_seconds: 0.0, ..v.stats.clone() };
        assert_eq!(strip(&a), strip(&b));
    }
}

#[test]
fn empty_scene() {
    let bvh = bvh::build(Vec::new());
    assert_eq!(bvh.nodes.len(), 1);
    assert!(bvh.is_empty());
    let root = bvh.nodes[0];
    assert_eq!(root.children, [bvh_ref::EMPTY; 2]);
    assert_eq!((root.xy0, root.xy1, root.z01), ([INF; 4], [INF; 4], [INF; 4]));
    let mut rng = SmallRng::seed_from_u64(5);
    for _ in 0..1000 {
        let o = point_in(&mut rng, 10.0) - Vec3::splat(5.0);
        let d = axis_or_unit(&mut rng);
        assert_eq!(closest_hit_bvh(&bvh, o, d, INF), None);
        assert!(!any_hit_bvh(&bvh, o, o + d));
    }
}

#[test]
fn single_primitive() {
    let s = sphere(Vec3::ZERO, 1.0);
    let bvh = bvh::build(vec![s]);
    check_invariants(&bvh, &[s]);
    assert_eq!(bvh.stats.nodes, 1);
    assert_eq!(closest_hit_bvh(&bvh, Vec3::new(0.0, 0.0, -3.0), Z, INF), Some((2.0, 0)));
    assert!(any_hit_bvh(&bvh, Vec3::new(0.0, 0.0, -3.0), Vec3::new(0.0, 0.0, 3.0)));
    assert!(!any_hit_bvh(&bvh, Vec3::new(0.0, 0.0, -3.0), Vec3::new(0.0, 0.0, -1.5)));
}

#[test]
fn all_centroids_equal_terminates() {
    // Spheres of many radii and discs of random normals around one point: their boxes'
    // centres agree to rounding, so there is (next to) nothing to bin on.
    let mut rng = SmallRng::seed_from_u64(9);
    let c = Vec3::new(1.0, 2.0, 3.0);
    let mut prims: Vec<GpuPrimitive> = (0..3000).map(|i| sphere(c, 0.01 + i as f32 * 1e-3)).collect();
    prims.extend((0..3000).map(|_| disc(c, unit(&mut rng), rng.gen_range(0.1..1.0))));
    prims.extend((0..100).map(|_| sphere(c, 0.5)));
    for (i, p) in prims.iter_mut().enumerate() {
        p.object = i as u32;
    }
    // Identical copies only: the median split by index is all there is.
    let same: Vec<GpuPrimitive> = (0..5000).map(|i| GpuPrimitive { object: i, ..sphere(c, 0.5) }).collect();
    for input in [prims, same] {
        let bvh = bvh::build(input.clone());
        check_invariants(&bvh, &input);
        let o = c - Vec3::new(0.0, 0.0, 10.0);
        let brute = closest_hit_brute_force(&bvh.primitives, o, Z, INF).map(|h| h.0);
        assert_eq!(closest_hit_bvh(&bvh, o, Z, INF).map(|h| h.0), brute);
    }
}

#[test]
fn depth_bound_holds_on_an_adversarial_scene() {
    // A sphere and a triangle of size ∝ 2^k at x = 2^k, k = −120 … 119: each level the SAH
    // splits off only the few largest, so without the bound the tree is 55 levels deep.
    let mut prims = Vec::new();
    for k in -120..120 {
        let x = 2.0f32.powi(k);
        prims.push(sphere(Vec3::new(x, 0.5 * x, 0.0), 0.01 * x));
        prims.push(triangle(Vec3::new(x, 0.0, 0.0), Vec3::new(x, x, 0.0), Vec3::new(x, 0.0, x)));
    }
    for (i, p) in prims.iter_mut().enumerate() {
        p.object = i as u32;
    }
    let bvh = bvh::build(prims.clone());
    check_invariants(&bvh, &prims);
    assert_eq!(bvh.stats.max_depth, MAX_DEPTH, "the bound should have been needed");
    // Traversal still agrees with brute force and the stack stays within bounds. Rays aim at
    // the primitives of moderate size, where f32 products neither overflow nor underflow.
    let mut rng = SmallRng::seed_from_u64(11);
    let mut stats = TraversalStats::default();
    let moderate: Vec<GpuPrimitive> =
        bvh.primitives.iter().copied().filter(|p| (1e-9..1e9).contains(&p.p0[0])).collect();
    let mut hits = 0;
    for _ in 0..3000 {
        let target = point_on(&moderate[rng.gen_range(0..moderate.len())], &mut rng);
        let o = target + target.abs().max_element() * unit(&mut rng);
        let d = target - o;
        let brute = closest_hit_brute_force(&bvh.primitives, o, d, INF);
        let fast = closest_hit_bvh_with_stats(&bvh, o, d, INF, &mut stats);
        match (brute, fast) {
            (None, None) => {}
            (Some((tb, ib)), Some((tf, i_f))) => {
                hits += 1;
                assert!(ib == i_f && tb == tf || (tb - tf).abs() <= 1e-4 * tb.max(tf), "o {o} d {d}");
            }
            _ => panic!("brute {brute:?} bvh {fast:?}: o {o} d {d}"),
        }
        assert_eq!(any_hit_brute_force(&bvh.primitives, o, target), any_hit_bvh(&bvh, o, target));
    }
    assert!(hits > 1000, "{hits}");
    assert_eq!(stats.overflows, 0);
    assert!(stats.max_stack <= MAX_DEPTH);
}

#[test]
fn shadow_segments_ignore_their_end_surfaces() {
    // A segment from just above a floor to a point on a light: neither end blocks.
    let floor = parallelogram(Vec3::ZERO, 4.0 * Vec3::X, 4.0 * Vec3::Y);
    let light = parallelogram(Vec3::new(1.0, 1.0, 3.0), Vec3::X, Vec3::Y);
    let blocker = sphere(Vec3::new(1.5, 1.5, 1.5), 0.2);
    let bvh = bvh::build(vec![floor, light]);
    let o = offset_ray_origin(Vec3::new(1.5, 1.5, 0.0), Z);
    let end = Vec3::new(1.5, 1.5, 3.0);
    assert!(!any_hit_bvh(&bvh, o, end));
    let bvh = bvh::build(vec![floor, light, blocker]);
    assert!(any_hit_bvh(&bvh, o, end));
    // A blocker within ε of the end does not count.
    let near_end = parallelogram(Vec3::new(1.0, 1.0, 3.0 - 0.5 * SHADOW_EPSILON * 3.0), Vec3::X, Vec3::Y);
    let bvh = bvh::build(vec![floor, light, near_end]);
    assert!(!any_hit_bvh(&bvh, o, end));
}

// ---------------------------------------------------------------- the parallel build

/// `bvh::build` of `prims` in a rayon pool of `threads` threads.
fn build_on(threads: usize, prims: &[GpuPrimitive]) -> Bvh {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a rayon pool");
    pool.install(|| bvh::build(prims.to_vec()))
}

fn tree_bytes(b: &Bvh) -> (Vec<u8>, Vec<u8>) {
    (bytemuck::cast_slice::<_, u8>(&b.nodes).to_vec(), bytemuck::cast_slice::<_, u8>(&b.primitives).to_vec())
}

/// The bench's random small triangles, `object` = input index (see `check_invariants`).
fn bench_triangles(n: usize) -> Vec<GpuPrimitive> {
    let mut prims = radioray::bench::build::bench_triangles(n);
    for (i, p) in prims.iter_mut().enumerate() {
        p.object = i as u32;
    }
    prims
}

/// Mixed primitives of every kind, `object` = input index.
fn many_mixed(n: usize, seed: u64) -> Vec<GpuPrimitive> {
    let mut rng = SmallRng::seed_from_u64(seed);
    (0..n as u32).map(|i| GpuPrimitive { object: i, ..random_primitive(&mut rng, 100.0) }).collect()
}

#[test]
fn same_tree_for_any_thread_count() {
    // 2·10⁵ triangles take every parallel path (nodes of ≥ 2^15 primitives bin in parallel
    // chunks, subtrees of ≥ 2^12 fork); the small scenes take the sequential ones.
    let mut inputs = vec![("random triangles", bench_triangles(200_000)), ("mixed kinds", many_mixed(60_000, 31))];
    inputs.extend(scenes());
    for (name, prims) in inputs {
        let one = build_on(1, &prims);
        check_invariants(&one, &prims);
        for threads in [2, 8, 8] {
            let other = build_on(threads, &prims);
            assert!(tree_bytes(&one) == tree_bytes(&other), "{name}: {threads} threads build another tree than 1");
            let strip = |v: &Bvh| bvh::BvhStats { build_seconds: 0.0, ..v.stats.clone() };
            assert_eq!(strip(&one), strip(&other), "{name}");
        }
    }
}

#[test]
fn depth_bound_holds_on_exponentially_spaced_triangles() {
    // 10⁵ triangles of size ∝ x at x = 2^(k/1000), k = −50 000 … 49 999: the SAH peels a
    // few of the largest off at every level, so the median split of the depth bound must
    // take over. Measured: depth 31 (= MAX_DEPTH), the bound was needed.
    let prims: Vec<GpuPrimitive> = (-50_000..50_000)
        .enumerate()
        .map(|(i, k)| {
            let x = 2.0f32.powf(k as f32 / 1000.0);
            let a = Vec3::new(x, 0.5 * x, -0.25 * x);
            GpuPrimitive { object: i as u32, ..triangle(a, a + 0.3 * x * Vec3::Y, a + 0.3 * x * Vec3::Z) }
        })
        .collect();
    let bvh = build_on(2, &prims);
    check_invariants(&bvh, &prims);
    assert_eq!(bvh.stats.max_depth, MAX_DEPTH, "the bound should have been needed");
    assert!(tree_bytes(&bvh) == tree_bytes(&build_on(1, &prims)));
}

#[test]
fn sah_cost_of_random_triangles() {
    // The bench's 10⁵ random triangles. Measured: SAH cost 142.43 (the sequential binned
    // builder that came before the parallel one: 142.37). Bound: the old cost + 1 %.
    let prims = bench_triangles(100_000);
    let bvh = bvh::build(prims.clone());
    check_invariants(&bvh, &prims);
    assert!(bvh.stats.sah_cost <= 143.8, "SAH cost {}", bvh.stats.sah_cost);
}

#[test]
fn bvh_matches_brute_force_large() {
    // 4·10⁴ primitives: the root bins in parallel chunks and the top subtrees fork.
    let prims = many_mixed(40_000, 32);
    let (rays, hits) = check_against_brute_force("large mixed", &prims, 300, 5);
    assert!(hits > rays / 3, "{hits} hits of {rays}");
}

#[test]
fn coplanar_emitter_wins_its_tie_in_any_order() {
    // A lamp quad set into a ceiling quad's plane (and a second ceiling copy, so three
    // primitives tie): every ray from below that meets the lamp must see the lamp, whatever
    // the input order (so whatever the BVH's leaf order) and through brute force alike.
    let y = 548.7f32;
    let ceiling = parallelogram(Vec3::new(0.0, y, 0.0), Vec3::new(0.0, 0.0, 559.0), Vec3::new(556.0, 0.0, 0.0));
    let mut lamp = parallelogram(Vec3::new(343.0, y, 227.0), Vec3::new(0.0, 0.0, 105.0), Vec3::new(-130.0, 0.0, 0.0));
    lamp.p2[3] = EMITTER_FLAG;
    lamp.object = 1;
    let copy = GpuPrimitive { object: 2, ..ceiling };
    let floor =
        GpuPrimitive { object: 3, ..parallelogram(Vec3::ZERO, Vec3::new(0.0, 0.0, 559.0), Vec3::new(556.0, 0.0, 0.0)) };
    let mut rng = SmallRng::seed_from_u64(21);
    let orders: [[GpuPrimitive; 4]; 3] =
        [[ceiling, lamp, copy, floor], [lamp, floor, ceiling, copy], [copy, ceiling, floor, lamp]];
    let (mut on_lamp, mut off_lamp) = (0, 0);
    for _ in 0..2000 {
        let o = Vec3::new(rng.gen_range(10.0..540.0), rng.gen_range(1.0..500.0), rng.gen_range(10.0..540.0));
        let target = Vec3::new(rng.gen_range(200.0..480.0), y, rng.gen_range(180.0..380.0));
        let d = (target - o).normalize();
        let inside = (213.0..343.0).contains(&target.x) && (227.0..332.0).contains(&target.z);
        for order in &orders {
            let bvh = bvh::build(order.to_vec());
            let fast = closest_hit_bvh(&bvh, o, d, INF).map(|(_, i)| bvh.primitives[i].object);
            let brute = closest_hit_brute_force(&bvh.primitives, o, d, INF).map(|(_, i)| bvh.primitives[i].object);
            assert_eq!(fast, brute, "ray {o} -> {target}");
            if inside {
                assert_eq!(fast, Some(1), "ray {o} -> {target} inside the lamp saw object {fast:?}");
            } else if (200.0..210.0).contains(&target.x) || (350.0..480.0).contains(&target.x) {
                // Clear of the lamp's edges: the ceiling, the lower-index copy in leaf order.
                let i = closest_hit_bvh(&bvh, o, d, INF).unwrap().1;
                assert!(matches!(bvh.primitives[i].object, 0 | 2), "ray {o} -> {target}");
                let other = bvh
                    .primitives
                    .iter()
                    .position(|p| p.object == if bvh.primitives[i].object == 0 { 2 } else { 0 })
                    .unwrap();
                assert!(i < other, "equal t: the lower index wins");
            }
        }
        if inside {
            on_lamp += 1;
        } else {
            off_lamp += 1;
        }
    }
    assert!(on_lamp > 300 && off_lamp > 300, "{on_lamp} rays on the lamp, {off_lamp} off");
}

#[test]
fn tie_rule_needs_a_tie() {
    // An emitter behind the nearest hit by more than the tie tolerance loses; within it, wins.
    let near = parallelogram(Vec3::new(-1.0, -1.0, 10.0), 2.0 * Vec3::X, 2.0 * Vec3::Y);
    let mut lamp = parallelogram(Vec3::new(-1.0, -1.0, 10.0 + 1e-3), 2.0 * Vec3::X, 2.0 * Vec3::Y);
    lamp.p2[3] = EMITTER_FLAG;
    let bvh = bvh::build(vec![lamp, near]);
    let hit = closest_hit_bvh(&bvh, Vec3::ZERO, Z, INF).unwrap();
    assert!(!radioray::bvh::reference::is_emitter(&bvh.primitives[hit.1]) && hit.0 == 10.0, "{hit:?}");
    let mut close = lamp;
    close.p0[2] = 10.0 + 4e-6; // within 1e-6 relative of t = 10 (one f32 ulp of 10 is ~1e-6)
    let bvh = bvh::build(vec![near, close]);
    let hit = closest_hit_bvh(&bvh, Vec3::ZERO, Z, INF).unwrap();
    assert!(radioray::bvh::reference::is_emitter(&bvh.primitives[hit.1]), "{hit:?}");
    assert_eq!(closest_hit_brute_force(&bvh.primitives, Vec3::ZERO, Z, INF), Some(hit));
}
