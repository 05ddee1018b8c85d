//! CPU twin of `shaders/common/bvh.glsl` and `ray.glsl`: the same f32 math, operation for
//! operation where it matters, and the same traversal. The tests take it as ground truth for
//! the BVH (against brute force) and for the shader (the GPU probe compares against it).
//!
//! Semantics shared with the shader:
//! - a hit is a t strictly inside (tmin, tmax); closest-hit queries use tmin = 0 (the caller
//!   offsets the origin with [`offset_ray_origin`]);
//! - triangles, parallelograms and discs are two-sided; spheres and cylinder sides give the
//!   nearest root in range, so a ray from inside hits the far side;
//! - a shadow segment origin → end is blocked by a hit with segment parameter in
//!   (ε₀, 1 − ε), ε₀ = [`SHADOW_ORIGIN_EPSILON`], ε = [`SHADOW_EPSILON`]; d = end − origin
//!   is not normalised.
//!
//! Comparisons are written so that NaN (degenerate primitives, zero directions) rejects,
//! hence the `!(x >= 0.0)` forms.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{Vec3, Vec4, Vec4Swizzles};

use super::{Bvh, TRAVERSAL_STACK_SIZE};
use crate::gpu::layout::{bvh_ref, kind, GpuBvhNode, GpuPrimitive};

/// Segment parameter margin of shadow rays at their far end (`BVH_SHADOW_EPSILON` in bvh.glsl),
/// as pbrt's ShadowEpsilon: the end point usually lies on the light's surface, and 1 − ε
/// keeps that surface from blocking its own sample; the origin end is already offset.
pub const SHADOW_EPSILON: f32 = 1e-4;

/// The origin end's margin (`BVH_SHADOW_ORIGIN_EPSILON`): only the rounding of the receiver's
/// own plane, so a blocker close to the receiver still counts.
pub const SHADOW_ORIGIN_EPSILON: f32 = 1e-6;

/// Nearest t in (tmin, tmax) where the ray o + t·d meets `p`, if any.
pub fn intersect(p: &GpuPrimitive, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> Option<f32> {
    let p0 = Vec4::from_array(p.p0);
    let p1 = Vec4::from_array(p.p1).xyz();
    let p2 = Vec4::from_array(p.p2).xyz();
    let t = match p.kind {
        kind::TRIANGLE => intersect_planar(p0.xyz(), p1, p2, false, origin, dir)?,
        kind::PARALLELOGRAM => intersect_planar(p0.xyz(), p1, p2, true, origin, dir)?,
        kind::SPHERE => return intersect_sphere(p0.xyz(), p0.w, origin, dir, tmin, tmax),
        kind::CLIPPED_SPHERE => {
            return intersect_clipped_sphere(p0.xyz(), p0.w, p1, p.p1[3], origin, dir, tmin, tmax);
        }
        kind::CYLINDER => return intersect_cylinder(p0.xyz(), p0.w, p1, origin, dir, tmin, tmax),
        kind::DISC => intersect_disc(p0.xyz(), p0.w, p1, origin, dir)?,
        _ => return None,
    };
    (t > tmin && t < tmax).then_some(t)
}

/// Möller–Trumbore for a triangle (a, a + e1, a + e2), or the parallelogram spanned by e1 and
/// e2 from a (barycentrics each in [0, 1] instead of u + v ≤ 1). Two-sided: the sign of the
/// determinant is not tested. Returns the plane's t (unchecked against the range).
fn intersect_planar(a: Vec3, e1: Vec3, e2: Vec3, parallelogram: bool, o: Vec3, d: Vec3) -> Option<f32> {
    let pvec = d.cross(e2);
    let det = e1.dot(pvec);
    if det == 0.0 {
        return None;
    }
    let inv_det = 1.0 / det;
    let s = o - a;
    let u = s.dot(pvec) * inv_det;
    let q = s.cross(e1);
    let v = d.dot(q) * inv_det;
    let t = e2.dot(q) * inv_det;
    let inside = u >= 0.0 && v >= 0.0 && if parallelogram { u <= 1.0 && v <= 1.0 } else { u + v <= 1.0 };
    inside.then_some(t)
}

/// Roots of a·t² − 2b·t + c = 0, ordered, from `disc` = (b² − a·c)/a computed by the caller
/// as r² − |l|² (l the closest approach), which avoids the cancellation of b² − a·c far from
/// the surface (Ray Tracing Gems ch. 7); the second root comes from the product c/a.
fn quadratic_roots(a: f32, b: f32, c: f32, disc: f32) -> Option<(f32, f32)> {
    if !(disc >= 0.0) {
        return None;
    }
    let q = b + if b >= 0.0 { 1.0 } else { -1.0 } * (a * disc).sqrt();
    let (t0, t1) = (c / q, q / a);
    // Compare-and-swap rather than min/max, which the GPU leaves undefined for NaN.
    Some(if t0 > t1 { (t1, t0) } else { (t0, t1) })
}

/// A sphere cut by a plane: each root in order kept if (x − centre) · n ≤ offset.
#[allow(clippy::too_many_arguments)]
fn intersect_clipped_sphere(
    centre: Vec3,
    radius: f32,
    n: Vec3,
    offset: f32,
    o: Vec3,
    d: Vec3,
    tmin: f32,
    tmax: f32,
) -> Option<f32> {
    let f = o - centre;
    let a = d.dot(d);
    let b = -f.dot(d);
    let l = f + (b / a) * d;
    let r2 = radius * radius;
    let (t0, t1) = quadratic_roots(a, b, f.dot(f) - r2, r2 - l.dot(l))?;
    [t0, t1].into_iter().find(|&t| t > tmin && t < tmax && (f + t * d).dot(n) <= offset)
}

fn intersect_sphere(centre: Vec3, radius: f32, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<f32> {
    let f = o - centre;
    let a = d.dot(d);
    let b = -f.dot(d);
    let l = f + (b / a) * d;
    let r2 = radius * radius;
    let (t0, t1) = quadratic_roots(a, b, f.dot(f) - r2, r2 - l.dot(l))?;
    if t0 > tmin && t0 < tmax {
        Some(t0)
    } else if t1 > tmin && t1 < tmax {
        Some(t1)
    } else {
        None
    }
}

/// Open cylinder side from `base` to `base + axis`: the sphere's quadratic in the plane
/// perpendicular to the axis, then each root in order is kept if its height along the axis
/// is within [0, 1]. A ray parallel to the axis never meets the side.
fn intersect_cylinder(base: Vec3, radius: f32, axis: Vec3, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<f32> {
    let hh = axis.dot(axis);
    if !(hh > 0.0) {
        return None;
    }
    let f = o - base;
    let dp = d - axis * (d.dot(axis) / hh);
    let fp = f - axis * (f.dot(axis) / hh);
    let a = dp.dot(dp);
    if !(a > 0.0) {
        return None;
    }
    let b = -fp.dot(dp);
    let l = fp + (b / a) * dp;
    let r2 = radius * radius;
    let (t0, t1) = quadratic_roots(a, b, fp.dot(fp) - r2, r2 - l.dot(l))?;
    for t in [t0, t1] {
        if t > tmin && t < tmax {
            let h = (f + t * d).dot(axis) / hh;
            if (0.0..=1.0).contains(&h) {
                return Some(t);
            }
        }
    }
    None
}

/// Disc of `radius` around `centre` in the plane of `normal`, two-sided; the plane's t.
fn intersect_disc(centre: Vec3, radius: f32, normal: Vec3, o: Vec3, d: Vec3) -> Option<f32> {
    let denom = normal.dot(d);
    if denom == 0.0 {
        return None;
    }
    let oc = centre - o;
    let t = normal.dot(oc) / denom;
    let x = t * d - oc;
    (x.dot(x) <= radius * radius).then_some(t)
}

/// Unit geometric front normal of `p` at a point on it: triangle and parallelogram
/// e1 × e2, sphere and cylinder outward, disc its normal.
pub fn primitive_normal(p: &GpuPrimitive, hit_point: Vec3) -> Vec3 {
    let p0 = Vec4::from_array(p.p0).xyz();
    let p1 = Vec4::from_array(p.p1).xyz();
    let p2 = Vec4::from_array(p.p2).xyz();
    match p.kind {
        kind::TRIANGLE | kind::PARALLELOGRAM => p1.cross(p2).normalize(),
        kind::SPHERE | kind::CLIPPED_SPHERE => (hit_point - p0).normalize(),
        kind::CYLINDER => {
            let v = hit_point - p0;
            (v - p1 * (v.dot(p1) / p1.dot(p1))).normalize()
        }
        kind::DISC => p1.normalize(),
        _ => Vec3::Z,
    }
}

/// The origin of a ray leaving surface point p (normal n, flipped by the caller to the side
/// the ray leaves on): p moved along n by [`offset_ray_step`]. Twin of ray.glsl.
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    p + offset_ray_step(p) * n
}

/// The step of [`offset_ray_origin`]: 256 ulps of the point's largest coordinate (at
/// least 2^-16), in every component (see ray.glsl for why not per component).
pub fn offset_ray_step(p: Vec3) -> f32 {
    const MIN_MAGNITUDE: f32 = 0.5;
    const ULP_SCALE: f32 = 256.0 / 8388608.0;
    let m = p.abs().max_element().max(MIN_MAGNITUDE);
    f32::from_bits(m.to_bits() & 0x7f80_0000) * ULP_SCALE
}

/// Relative difference of two hit distances below which the closest-hit query calls them a
/// tie (`BVH_TIE` in bvh.glsl).
pub const TIE: f32 = 1e-6;

/// Whether `p` is an emitter's primitive (p2.w, set from its material).
pub fn is_emitter(p: &GpuPrimitive) -> bool {
    p.p2[3] != 0.0
}

/// The closest-hit query's choice among the hits seen, whatever their order: the nearest
/// hit n (the lower index among equal t), unless an emitter's hit lies within [`TIE`] of n
/// (relative): then the nearest such emitter (the lower index among equal t). A light set into
/// the ceiling's plane is seen, not the ceiling, however rounding orders the two.
#[derive(Clone, Copy, Debug)]
struct ClosestChoice {
    nearest: (f32, usize),
    emitter: (f32, usize),
}

impl ClosestChoice {
    fn new(limit: f32) -> ClosestChoice {
        ClosestChoice { nearest: (limit, usize::MAX), emitter: (limit, usize::MAX) }
    }

    /// How far a hit may be and still matter: a tie with the nearest so far.
    fn reach(&self) -> f32 {
        self.nearest.0 * (1.0 + TIE)
    }

    fn add(&mut self, t: f32, i: usize, emitter: bool) {
        let before = |a: (f32, usize)| t < a.0 || (t == a.0 && i < a.1);
        if before(self.nearest) {
            self.nearest = (t, i);
        }
        if emitter && before(self.emitter) {
            self.emitter = (t, i);
        }
    }

    fn result(&self) -> Option<(f32, usize)> {
        let (n, e) = (self.nearest, self.emitter);
        if e.1 != usize::MAX && e.0 - n.0 <= TIE * n.0 {
            Some(e)
        } else {
            (n.1 != usize::MAX).then_some(n)
        }
    }
}

/// Closest hit over all of `prims`, with the tie rule of the traversal (order-independent,
/// so brute force and any traversal order agree): (t, index) with t in (0, tmax).
pub fn closest_hit_brute_force(prims: &[GpuPrimitive], origin: Vec3, dir: Vec3, tmax: f32) -> Option<(f32, usize)> {
    let mut choice = ClosestChoice::new(tmax.min(f32::MAX));
    for (i, p) in prims.iter().enumerate() {
        if let Some(t) = intersect(p, origin, dir, 0.0, choice.reach()) {
            choice.add(t, i, is_emitter(p));
        }
    }
    choice.result()
}

/// Whether anything blocks the segment origin → end (parameter in (ε, 1 − ε)).
pub fn any_hit_brute_force(prims: &[GpuPrimitive], origin: Vec3, end: Vec3) -> bool {
    let d = end - origin;
    prims.iter().any(|p| intersect(p, origin, d, SHADOW_ORIGIN_EPSILON, 1.0 - SHADOW_EPSILON).is_some())
}

/// What a traversal did, for tests and diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalStats {
    /// Interior nodes read (each tests both children's boxes).
    pub nodes_visited: usize,
    pub primitive_tests: usize,
    /// Deepest the stack got (never above the tree's max_depth).
    pub max_stack: usize,
    /// Pushes dropped because the stack was full: always 0 for trees from `build`.
    pub overflows: usize,
}

/// Closest hit through the BVH, as `trace_closest` in bvh.glsl: (t, index into
/// `bvh.primitives`) with t in (0, tmax).
pub fn closest_hit_bvh(bvh: &Bvh, origin: Vec3, dir: Vec3, tmax: f32) -> Option<(f32, usize)> {
    closest_hit_bvh_with_stats(bvh, origin, dir, tmax, &mut TraversalStats::default())
}

/// Whether anything blocks the segment origin → end, through the BVH, as `trace_any`.
pub fn any_hit_bvh(bvh: &Bvh, origin: Vec3, end: Vec3) -> bool {
    any_hit_bvh_with_stats(bvh, origin, end, &mut TraversalStats::default())
}

/// Entry t of the ray into a child's box of `node` clipped to [tmin, tmax], or +∞ if it
/// misses. 1/d is ±∞ for a zero component; the only NaN left, 0·∞ (origin on a slab plane of
/// a ray parallel to it), either rejects (`<=` is false) or is ignored by min/max (the GPU
/// may do either): both are right, since boxes are padded strictly around their primitives.
fn child_entry(node: &GpuBvhNode, c: usize, o: Vec3, inv_d: Vec3, tmin: f32, tmax: f32) -> f32 {
    let xy = if c == 0 { node.xy0 } else { node.xy1 };
    let (lo, hi) = (Vec3::new(xy[0], xy[2], node.z01[2 * c]), Vec3::new(xy[1], xy[3], node.z01[2 * c + 1]));
    let t0 = (lo - o) * inv_d;
    let t1 = (hi - o) * inv_d;
    let near = t0.min(t1);
    let far = t0.max(t1);
    let t_near = near.x.max(near.y).max(near.z.max(tmin));
    let t_far = far.x.min(far.y).min(far.z.min(tmax));
    if t_near <= t_far {
        t_near
    } else {
        f32::INFINITY
    }
}

/// Closest hit with the traversal's figures added to `stats`. Same loop as the shader: both
/// children's boxes of a node are tested, the nearer is visited and the farther pushed with
/// its entry t, popped entries beyond the reach of the nearest hit so far are skipped, and
/// the tie rule of [`closest_hit_brute_force`] picks the hit.
pub fn closest_hit_bvh_with_stats(
    bvh: &Bvh,
    origin: Vec3,
    dir: Vec3,
    tmax: f32,
    stats: &mut TraversalStats,
) -> Option<(f32, usize)> {
    let mut choice = ClosestChoice::new(tmax.min(f32::MAX));
    traverse(bvh, origin, dir, 0.0, choice.reach(), false, stats, |i, p| {
        if let Some(t) = intersect(p, origin, dir, 0.0, choice.reach()) {
            choice.add(t, i, is_emitter(p));
        }
        (false, choice.reach())
    });
    choice.result()
}

/// Any hit with the traversal's figures added to `stats`; stops at the first blocker.
pub fn any_hit_bvh_with_stats(bvh: &Bvh, origin: Vec3, end: Vec3, stats: &mut TraversalStats) -> bool {
    let d = end - origin;
    let (tmin, tmax) = (SHADOW_ORIGIN_EPSILON, 1.0 - SHADOW_EPSILON);
    let mut blocked = false;
    traverse(bvh, origin, d, tmin, tmax, true, stats, |_, p| {
        blocked = intersect(p, origin, d, tmin, tmax).is_some();
        (blocked, tmax)
    });
    blocked
}

/// The shader's traversal loop (while-while: descend to a leaf, test it, pop).
/// `visit(index, primitive)` tests one primitive and returns (stop now, the reach of the
/// box tests from now on). With `any_hit` the stack's entry t are not checked at the pop (the
/// range never shrinks), as in the shader.
#[allow(clippy::too_many_arguments)]
fn traverse(
    bvh: &Bvh,
    o: Vec3,
    d: Vec3,
    tmin: f32,
    mut reach: f32,
    any_hit: bool,
    stats: &mut TraversalStats,
    mut visit: impl FnMut(usize, &GpuPrimitive) -> (bool, f32),
) {
    let (nodes, prims) = (&bvh.nodes, &bvh.primitives);
    let inv_d = d.recip();
    let mut stack = [(0u32, 0.0f32); TRAVERSAL_STACK_SIZE];
    let mut sp = 0;
    let pop = |stack: &[(u32, f32)], sp: &mut usize, reach: f32| -> u32 {
        while *sp > 0 {
            *sp -= 1;
            let (r, t) = stack[*sp];
            if any_hit || t <= reach {
                return r;
            }
        }
        bvh_ref::EMPTY
    };
    let mut r = 0u32;
    loop {
        while !bvh_ref::is_leaf(r) {
            stats.nodes_visited += 1;
            // A malformed tree (not from `build`) ends the traversal instead of panicking.
            let Some(node) = nodes.get(r as usize) else { return };
            let (t0, t1) = (child_entry(node, 0, o, inv_d, tmin, reach), child_entry(node, 1, o, inv_d, tmin, reach));
            let [c0, c1] = node.children;
            if t0 < f32::INFINITY && t1 < f32::INFINITY {
                let swap = t1 < t0;
                if sp < TRAVERSAL_STACK_SIZE {
                    stack[sp] = if swap { (c0, t0) } else { (c1, t1) };
                    sp += 1;
                    stats.max_stack = stats.max_stack.max(sp);
                } else {
                    stats.overflows += 1;
                }
                r = if swap { c1 } else { c0 };
            } else if t0 < f32::INFINITY || t1 < f32::INFINITY {
                r = if t0 < f32::INFINITY { c0 } else { c1 };
            } else {
                r = pop(&stack, &mut sp, reach);
            }
        }
        if r == bvh_ref::EMPTY {
            return;
        }
        let (first, count) = bvh_ref::leaf_range(r);
        for i in first as usize..first as usize + count as usize {
            let Some(p) = prims.get(i) else { return };
            stats.primitive_tests += 1;
            let (stop, next) = visit(i, p);
            if stop {
                return;
            }
            reach = next;
        }
        r = pop(&stack, &mut sp, reach);
    }
}
