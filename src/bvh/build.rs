//! The BVH build: SAH (surface area heuristic) splits, top-down, in parallel.
//!
//! - Each primitive's padded bounds are computed once, into a 32-byte reference
//!   (`PrimRef`), in parallel over fixed chunks.
//! - Nodes of at least `SWEEP_BELOW` primitives take the binned SAH split of
//!   `binning.rs` (Wald 2007): centroids binned with bounds accumulated in the
//!   bins, the children's bounds read off the bins, references partitioned in place.
//! - Smaller subtrees take the full sweep of `sweep.rs`: every split position
//!   along the centroid order, cheaper there than binning and at least as good.
//! - Parallelism: subtrees of at least `PARALLEL_SUBTREE` primitives fork (`rayon::join`)
//!   and nodes of at least `PARALLEL_BINNING` bin in parallel chunks. Every split is a fixed
//!   function of its node's references and their order (chunks are fixed in size and their
//!   results combined in chunk order, ties are broken by position), so the tree has the same
//!   bits for any thread count.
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

use glam::{DVec3, Vec3, Vec4, Vec4Swizzles};
use rayon::prelude::*;

use super::binning::{best_split, median_split, partition, Binning, Bins, NodeInfo, PrimRef, CHUNK};
use super::flatten::{self, BuildContent, BuildNode};
use super::sweep::{self, Sweep, SWEEP_BELOW};
use super::{Aabb, Bvh, BvhStats, MAX_DEPTH, MAX_LEAF_SIZE, MIN_LEAF_SIZE};
use crate::gpu::layout::{kind, GpuPrimitive};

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
/// primitives are the same ones reordered into leaf order. Runs on rayon's current pool
/// (the global one unless called inside `ThreadPool::install`). Deterministic: the same
/// input gives the same bits, whatever the number of threads.
pub fn build(primitives: Vec<GpuPrimitive>) -> Bvh {
    build_from(&primitives)
}

/// [`build`] of primitives the caller keeps: the result holds its own reordered copy, so a
/// scene's arrays are not copied once more to be built (256 MB at 4·10⁶ triangles).
pub fn build_from(primitives: &[GpuPrimitive]) -> Bvh {
    let start = Instant::now();
    if primitives.is_empty() {
        let stats = BvhStats { nodes: 1, build_seconds: start.elapsed().as_secs_f64(), ..BvhStats::default() };
        return Bvh { nodes: vec![flatten::empty_root()], primitives: Vec::new(), stats };
    }
    let (mut refs, info) = references(primitives);
    let top = subtree(Task { refs: &mut refs, first: 0, info, depth: 0 });
    let tree = assemble(top);
    let ordered = refs.par_iter().map(|r| primitives[r.index() as usize]).collect();
    let (nodes, mut stats) = flatten::flatten(&tree, 0);
    stats.build_seconds = start.elapsed().as_secs_f64();
    Bvh { nodes, primitives: ordered, stats }
}

/// Every primitive's reference (its bounds, once) and the root's bounds, in one parallel
/// pass over fixed chunks whose results are combined in order.
fn references(primitives: &[GpuPrimitive]) -> (Vec<PrimRef>, NodeInfo) {
    // Zeroed memory comes fresh from the system: the pass below touches it first, in parallel.
    let mut refs: Vec<PrimRef> = bytemuck::zeroed_vec(primitives.len());
    let infos: Vec<NodeInfo> = refs
        .par_chunks_mut(CHUNK)
        .zip(primitives.par_chunks(CHUNK))
        .enumerate()
        .map(|(k, (refs, primitives))| {
            let mut info = NodeInfo::EMPTY;
            for (i, (r, p)) in refs.iter_mut().zip(primitives).enumerate() {
                *r = reference(p, (k * CHUNK + i) as u32);
                info.grow(r);
            }
            info
        })
        .collect();
    (refs, infos.iter().fold(NodeInfo::EMPTY, |a, b| a.union(b)))
}

/// The reference of a primitive: its [`primitive_bounds`], through a SIMD path for triangles
/// (most primitives) that gives the same box.
#[inline]
fn reference(p: &GpuPrimitive, index: u32) -> PrimRef {
    if p.kind != kind::TRIANGLE {
        return PrimRef::new(&primitive_bounds(p), index);
    }
    let o = Vec4::from_array(p.p0).with_w(0.0);
    let (a, b) = (o + Vec4::from_array(p.p1).with_w(0.0), o + Vec4::from_array(p.p2).with_w(0.0));
    let (min, max) = (o.min(a).min(b), o.max(a).max(b));
    // Aabb::padded, on lanes.
    let m = min.abs().max(max.abs());
    let pad = Vec4::splat((4.0 * f32::EPSILON * m.x.max(m.y).max(m.z)).max(f32::MIN_POSITIVE));
    let r = PrimRef::from_corners(min - pad, max + pad, index);
    debug_assert_eq!(r.bounds(), primitive_bounds(p));
    r
}

/// Subtrees of at least this many primitives split their children between threads; smaller
/// ones are built on the thread that reaches them.
const PARALLEL_SUBTREE: usize = 1 << 12;

/// A node to build: its references (which start at `first` in the final order), bounds and depth.
struct Task<'a> {
    refs: &'a mut [PrimRef],
    first: usize,
    info: NodeInfo,
    depth: usize,
}

/// The tree as the parallel recursion returns it: the top nodes, and below them subtrees
/// built on one thread, each a node list with its root first.
enum Subtree {
    Nodes(Vec<BuildNode>),
    Split { bounds: Aabb, children: Box<[Subtree; 2]> },
}

fn subtree(task: Task) -> Subtree {
    if task.refs.len() < PARALLEL_SUBTREE {
        let mut nodes = Vec::with_capacity(task.refs.len());
        node(task, &mut nodes, &mut Scratch { bins: Bins::new(), sweep: Sweep::new() });
        return Subtree::Nodes(nodes);
    }
    let bounds = task.info.bounds.aabb();
    match split(task, &mut Bins::new()) {
        Err(leaf) => Subtree::Nodes(vec![leaf]),
        Ok([left, right]) => {
            let (left, right) = rayon::join(|| subtree(left), || subtree(right));
            Subtree::Split { bounds, children: Box::new([left, right]) }
        }
    }
}

/// A thread's scratch for the subtrees it builds alone.
struct Scratch {
    /// Empty between nodes.
    bins: Box<Bins>,
    sweep: Box<Sweep>,
}

/// Builds the subtree of `task` into `out` (depth first, each node before its children)
/// and returns its root's id: binned SAH down to [`SWEEP_BELOW`] primitives, the full sweep
/// below. Recursion depth ≤ MAX_DEPTH.
fn node(task: Task, out: &mut Vec<BuildNode>, scratch: &mut Scratch) -> u32 {
    if task.refs.len() < SWEEP_BELOW {
        return sweep::subtree(task.refs, task.first, task.info.bounds, task.depth, out, &mut scratch.sweep);
    }
    let id = out.len() as u32;
    match split(task, &mut scratch.bins) {
        Err(leaf) => out.push(leaf),
        Ok([left, right]) => {
            out.push(BuildNode { bounds: Aabb::EMPTY, content: BuildContent::Leaf { first: 0, count: 0 } });
            let bounds = left.info.bounds.union(&right.info.bounds).aabb();
            let children = [node(left, out, scratch), node(right, out, scratch)];
            out[id as usize] = BuildNode { bounds, content: BuildContent::Interior { children } };
        }
    }
    id
}

/// The binned SAH decision for one node: a leaf, or the two children's tasks with the
/// references partitioned between them.
fn split<'a>(task: Task<'a>, bins: &mut Bins) -> Result<[Task<'a>; 2], BuildNode> {
    let Task { refs, first, info, depth } = task;
    let n = refs.len();
    let leaf =
        BuildNode { bounds: info.bounds.aabb(), content: BuildContent::Leaf { first: first as u32, count: n as u32 } };
    if n <= MIN_LEAF_SIZE || depth >= MAX_DEPTH {
        return Err(leaf);
    }
    let child_capacity = capacity(depth + 1);
    let binning = Binning::new(&info.centroids, n);
    let sah = if binning.any() {
        bins.add(refs, &binning);
        best_split(bins, &binning)
    } else {
        None
    };
    let sah = sah.filter(|s| s.left_count.max(n - s.left_count) <= child_capacity);
    let (mid, infos) = match sah {
        Some(s) => {
            let area = info.bounds.half_area();
            let leaf_cost = INTERSECTION_COST * n as f32 * area;
            let split_cost = TRAVERSAL_COST * area + INTERSECTION_COST * s.cost;
            if !(split_cost < leaf_cost) && n <= MAX_LEAF_SIZE {
                return Err(leaf);
            }
            let mid = partition(refs, &binning, &s);
            debug_assert_eq!(mid, s.left_count, "the partition and the bins disagree");
            (mid, s.children)
        }
        None if n <= MAX_LEAF_SIZE => return Err(leaf),
        None => {
            let mid = median_split(refs, &info.centroids);
            (mid, [NodeInfo::of(&refs[..mid]), NodeInfo::of(&refs[mid..])])
        }
    };
    let (left, right) = refs.split_at_mut(mid);
    Ok([
        Task { refs: left, first, info: infos[0], depth: depth + 1 },
        Task { refs: right, first: first + mid, info: infos[1], depth: depth + 1 },
    ])
}

/// Joins the parallel recursion's pieces into one node list (root at 0), each piece's
/// child ids shifted by where it lands.
fn assemble(top: Subtree) -> Vec<BuildNode> {
    fn size(t: &Subtree) -> usize {
        match t {
            Subtree::Nodes(nodes) => nodes.len(),
            Subtree::Split { children, .. } => 1 + size(&children[0]) + size(&children[1]),
        }
    }
    fn walk(t: Subtree, out: &mut Vec<BuildNode>) -> u32 {
        let id = out.len() as u32;
        match t {
            Subtree::Nodes(nodes) => {
                out.extend(nodes.iter().map(|n| match n.content {
                    BuildContent::Interior { children: [a, b] } => {
                        BuildNode { bounds: n.bounds, content: BuildContent::Interior { children: [a + id, b + id] } }
                    }
                    BuildContent::Leaf { .. } => *n,
                }));
            }
            Subtree::Split { bounds, children } => {
                out.push(BuildNode { bounds, content: BuildContent::Leaf { first: 0, count: 0 } });
                let [left, right] = *children;
                let children = [walk(left, out), walk(right, out)];
                out[id as usize].content = BuildContent::Interior { children };
            }
        }
        id
    }
    let mut out = Vec::with_capacity(size(&top));
    walk(top, &mut out);
    out
}

/// Most primitives a node at `depth` may hold and still be split into leaves of at most
/// MAX_LEAF_SIZE by depth MAX_DEPTH.
pub(super) fn capacity(depth: usize) -> usize {
    let levels = MAX_DEPTH.saturating_sub(depth) as u32;
    MAX_LEAF_SIZE.checked_shl(levels).filter(|c| c >> levels == MAX_LEAF_SIZE).unwrap_or(usize::MAX)
}
