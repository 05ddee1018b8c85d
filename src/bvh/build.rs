//! Binned SAH build (Wald 2007): at every node the primitives' centroids are binned on all
//! three axes, the cheapest bin boundary by the surface area heuristic wins, and the
//! primitives are partitioned in place, so a level costs O(n) and the build O(n log n).
//!
//! Termination and the depth bound: a node of n primitives at depth k always satisfies
//! n ≤ MAX_LEAF_SIZE · 2^(MAX_DEPTH − k) (true at the root for any n < 2^35). A split whose
//! larger side would break that for the children is replaced by a median split, which
//! halves n, so by depth MAX_DEPTH every node fits in a leaf. Degenerate input (all
//! centroids equal) has no SAH split at all and takes the median split by index.
//!
//! Comparisons are written so that NaN (degenerate input) takes the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::time::Instant;

use glam::{DVec3, Vec3, Vec4Swizzles};

use super::flatten::{self, BuildContent, BuildNode};
use super::{Aabb, Bvh, BvhStats, MAX_DEPTH, MAX_LEAF_SIZE, MIN_LEAF_SIZE};
use crate::gpu::layout::{kind, GpuPrimitive};

/// Bins per axis.
const BINS: usize = 32;
/// SAH costs of a traversal step and of one primitive test.
const TRAVERSAL_COST: f32 = 1.0;
const INTERSECTION_COST: f32 = 1.0;

/// The primitive's bounds, padded by a few ulps (see [`Aabb::padded`]) so that flat
/// primitives get a box of nonzero thickness and boxes stay conservative under rounding.
pub fn primitive_bounds(p: &GpuPrimitive) -> Aabb {
    let p0 = glam::Vec4::from_array(p.p0);
    let p1 = glam::Vec4::from_array(p.p1).xyz();
    let p2 = glam::Vec4::from_array(p.p2).xyz();
    let (origin, radius) = (p0.xyz(), p0.w.abs());
    let exact = match p.kind {
        kind::TRIANGLE => Aabb::from_points(&[origin, origin + p1, origin + p2]),
        kind::PARALLELOGRAM => Aabb::from_points(&[origin, origin + p1, origin + p2, origin + p1 + p2]),
        // The whole sphere's box: conservative for a clipped one.
        kind::SPHERE | kind::CLIPPED_SPHERE => Aabb::new(origin - Vec3::splat(radius), origin + Vec3::splat(radius)),
        kind::CYLINDER => {
            let e = disc_extent(p1, radius);
            let top = origin + p1;
            Aabb::new(origin.min(top) - e, origin.max(top) + e)
        }
        kind::DISC => {
            let e = disc_extent(p1, radius);
            Aabb::new(origin - e, origin + e)
        }
        // Unknown kinds never intersect; an empty box keeps them out of every node's bounds.
        _ => Aabb::EMPTY,
    };
    exact.padded()
}

/// Half-extents of a disc of `radius` with normal `axis`: r·sqrt(1 − a_i²) for the unit axis,
/// written as r·sqrt((a_j² + a_k²) / |a|²) and computed in f64 because 1 − a_i² cancels
/// badly when the axis is nearly aligned with i. A zero axis gives the sphere's extents.
fn disc_extent(axis: Vec3, radius: f32) -> Vec3 {
    let a = axis.as_dvec3();
    let sq = a * a;
    let len2 = sq.x + sq.y + sq.z;
    if !(len2 > 0.0) {
        return Vec3::splat(radius);
    }
    let other = DVec3::new(sq.y + sq.z, sq.x + sq.z, sq.x + sq.y);
    let e = (other / len2).map(|s| s.min(1.0).sqrt()) * radius as f64;
    // Round up so the f32 box still contains the exact one.
    e.as_vec3().map(|x| x.next_up())
}

/// Builds the BVH of `primitives` (any order, any count up to u32::MAX); the result's
/// primitives are the same ones reordered into leaf order. Deterministic: the same input
/// gives the same bits.
pub fn build(primitives: Vec<GpuPrimitive>) -> Bvh {
    let start = Instant::now();
    if primitives.is_empty() {
        let stats = BvhStats { nodes: 1, build_seconds: start.elapsed().as_secs_f64(), ..BvhStats::default() };
        return Bvh { nodes: vec![flatten::empty_root()], primitives, stats };
    }
    let mut refs: Vec<PrimRef> = primitives
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let bounds = primitive_bounds(p);
            PrimRef { bounds, centroid: bounds.centroid(), index: i as u32 }
        })
        .collect();
    let mut builder = Builder { tree: Vec::with_capacity(2 * refs.len() / MIN_LEAF_SIZE + 1) };
    let root = builder.node(&mut refs, 0, 0);
    let ordered = refs.iter().map(|r| primitives[r.index as usize]).collect();
    let (nodes, mut stats) = flatten::flatten(&builder.tree, root);
    stats.build_seconds = start.elapsed().as_secs_f64();
    Bvh { nodes, primitives: ordered, stats }
}

#[derive(Clone, Copy)]
struct PrimRef {
    bounds: Aabb,
    centroid: Vec3,
    /// Position in the input.
    index: u32,
}

#[derive(Clone, Copy)]
struct Bin {
    bounds: Aabb,
    count: u32,
}

const EMPTY_BIN: Bin = Bin { bounds: Aabb::EMPTY, count: 0 };

/// A candidate split: primitives whose centroid falls in bins `0..=last_left` of `axis` go left.
#[derive(Clone, Copy)]
struct Split {
    axis: usize,
    last_left: usize,
    /// Σ area × count of both sides (the SAH cost without the constant and the parent's area).
    cost: f32,
    left_count: usize,
}

/// Maps a centroid coordinate to its bin. Used for binning and for partitioning, so both
/// agree exactly; `as usize` saturates (NaN and negatives go to bin 0).
#[derive(Clone, Copy)]
struct Binning {
    min: Vec3,
    scale: Vec3,
    /// Axes whose centroid extent can be binned.
    usable: [bool; 3],
}

impl Binning {
    fn new(centroids: &Aabb) -> Binning {
        let extent = centroids.extent();
        let scale = Vec3::splat(BINS as f32) / extent;
        let usable = [0, 1, 2].map(|a| extent[a] > 0.0 && scale[a].is_finite());
        Binning { min: centroids.min, scale, usable }
    }

    fn bin(&self, c: Vec3, axis: usize) -> usize {
        (((c[axis] - self.min[axis]) * self.scale[axis]) as usize).min(BINS - 1)
    }
}

struct Builder {
    tree: Vec<BuildNode>,
}

impl Builder {
    /// Builds the subtree of `refs` (which start at `first` in the final order) at `depth`
    /// and returns its node id. Recursion depth ≤ MAX_DEPTH.
    fn node(&mut self, refs: &mut [PrimRef], first: usize, depth: usize) -> u32 {
        let (bounds, centroids) = refs.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), r| {
            (b.union(&r.bounds), c.grow(r.centroid))
        });
        let id = self.tree.len() as u32;
        let leaf = BuildNode { bounds, content: BuildContent::Leaf { first: first as u32, count: refs.len() as u32 } };
        self.tree.push(leaf);
        let n = refs.len();
        if n <= MIN_LEAF_SIZE || depth >= MAX_DEPTH {
            return id;
        }

        let child_capacity = capacity(depth + 1);
        let binning = Binning::new(&centroids);
        let sah = best_split(refs, &binning).filter(|s| s.left_count.max(n - s.left_count) <= child_capacity);
        let mid = match sah {
            Some(s) => {
                let leaf_cost = INTERSECTION_COST * n as f32 * bounds.surface_area();
                let split_cost = TRAVERSAL_COST * bounds.surface_area() + INTERSECTION_COST * s.cost;
                if !(split_cost < leaf_cost) && n <= MAX_LEAF_SIZE {
                    return id;
                }
                partition(refs, |r| binning.bin(r.centroid, s.axis) <= s.last_left)
            }
            None if n <= MAX_LEAF_SIZE => return id,
            None => median_split(refs, centroids.longest_axis()),
        };

        let (left_refs, right_refs) = refs.split_at_mut(mid);
        let left = self.node(left_refs, first, depth + 1);
        let right = self.node(right_refs, first + mid, depth + 1);
        self.tree[id as usize].content = BuildContent::Interior { children: [left, right] };
        id
    }
}

/// Most primitives a node at `depth` may hold and still be split into leaves of at most
/// MAX_LEAF_SIZE by depth MAX_DEPTH.
fn capacity(depth: usize) -> usize {
    let levels = MAX_DEPTH.saturating_sub(depth) as u32;
    MAX_LEAF_SIZE.checked_shl(levels).filter(|c| c >> levels == MAX_LEAF_SIZE).unwrap_or(usize::MAX)
}

/// The cheapest bin boundary over the three axes (the first of equal costs), if any axis
/// can be split with primitives on both sides.
fn best_split(refs: &[PrimRef], binning: &Binning) -> Option<Split> {
    if !binning.usable.iter().any(|&u| u) {
        return None;
    }
    let mut bins = [[EMPTY_BIN; BINS]; 3];
    for r in refs {
        for axis in 0..3 {
            if binning.usable[axis] {
                let bin = &mut bins[axis][binning.bin(r.centroid, axis)];
                bin.bounds = bin.bounds.union(&r.bounds);
                bin.count += 1;
            }
        }
    }
    let mut best: Option<Split> = None;
    for axis in (0..3).filter(|&a| binning.usable[a]) {
        let bins = &bins[axis];
        // right_cost[i]: area × count of bins i.. (the right side of the boundary before bin i).
        let mut right_cost = [0.0f32; BINS];
        let mut right_count = [0usize; BINS];
        let (mut acc, mut count) = (Aabb::EMPTY, 0usize);
        for i in (1..BINS).rev() {
            acc = acc.union(&bins[i].bounds);
            count += bins[i].count as usize;
            right_cost[i] = acc.surface_area() * count as f32;
            right_count[i] = count;
        }
        let (mut acc, mut count) = (Aabb::EMPTY, 0usize);
        for last_left in 0..BINS - 1 {
            acc = acc.union(&bins[last_left].bounds);
            count += bins[last_left].count as usize;
            if count == 0 || right_count[last_left + 1] == 0 {
                continue;
            }
            let cost = acc.surface_area() * count as f32 + right_cost[last_left + 1];
            if best.is_none_or(|b| cost < b.cost) {
                best = Some(Split { axis, last_left, cost, left_count: count });
            }
        }
    }
    best
}

/// Moves the refs for which `left` holds to the front (Hoare style, not stable but
/// deterministic) and returns how many there are.
fn partition(refs: &mut [PrimRef], left: impl Fn(&PrimRef) -> bool) -> usize {
    let (mut i, mut j) = (0, refs.len());
    while i < j {
        if left(&refs[i]) {
            i += 1;
        } else {
            j -= 1;
            refs.swap(i, j);
        }
    }
    i
}

/// Splits at the median centroid on `axis`, ties broken by input index, so all-equal
/// centroids split by index. Both halves are non-empty for n ≥ 2.
fn median_split(refs: &mut [PrimRef], axis: usize) -> usize {
    let mid = refs.len() / 2;
    refs.select_nth_unstable_by(mid, |a, b| {
        a.centroid[axis].total_cmp(&b.centroid[axis]).then(a.index.cmp(&b.index))
    });
    mid
}
