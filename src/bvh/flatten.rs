//! The build's tree laid out for the GPU: depth first, the first child right after its
//! parent and the second child's position in `index` (see `GpuBvhNode`).

use super::{Aabb, BvhStats};
use crate::gpu::layout::GpuBvhNode;

/// A node of the tree the build makes, before layout. Children are indices into the
/// build's node list.
#[derive(Clone, Copy, Debug)]
pub struct BuildNode {
    pub bounds: Aabb,
    pub content: BuildContent,
}

#[derive(Clone, Copy, Debug)]
pub enum BuildContent {
    /// Primitives `first .. first + count` of the build's (final) primitive order.
    Leaf { first: u32, count: u32 },
    Interior { children: [u32; 2] },
}

/// The empty scene's only node: `count == 0` with `index == 0` (no interior node has a
/// second child at 0) and a box collapsed at +∞. An inverted box (min > max) would not do:
/// the min/max slab test swaps each axis' bounds and would see the box `[max, min]`. At +∞
/// every slab gives t = ±∞ without NaN (∞ − o is ∞, and ∞·(1/d) is ±∞), so either some axis
/// exits at −∞ or every axis enters at +∞ beyond any finite tmax: never hit.
pub fn empty_root() -> GpuBvhNode {
    GpuBvhNode { min: [f32::INFINITY; 3], index: 0, max: [f32::INFINITY; 3], count: 0 }
}

/// Lays out the subtree at `root` of `tree` and gathers the figures of [`BvhStats`]
/// (all but `build_seconds`).
pub fn flatten(tree: &[BuildNode], root: u32) -> (Vec<GpuBvhNode>, BvhStats) {
    let mut out = Flattener {
        tree,
        nodes: Vec::with_capacity(tree.len()),
        stats: BvhStats::default(),
        root_area: tree.get(root as usize).map_or(0.0, |n| area(&n.bounds)),
        weighted_cost: 0.0,
    };
    out.emit(root, 0);
    let mut stats = out.stats;
    stats.nodes = out.nodes.len();
    stats.sah_cost = if out.root_area > 0.0 { (out.weighted_cost / out.root_area) as f32 } else { 0.0 };
    (out.nodes, stats)
}

struct Flattener<'a> {
    tree: &'a [BuildNode],
    nodes: Vec<GpuBvhNode>,
    stats: BvhStats,
    root_area: f64,
    /// Σ area × cost, in f64 so a million terms add up without drift.
    weighted_cost: f64,
}

impl Flattener<'_> {
    // Recursion depth is the tree's depth, which the build bounds by MAX_DEPTH.
    fn emit(&mut self, id: u32, depth: usize) {
        let Some(node) = self.tree.get(id as usize).copied() else {
            return;
        };
        let slot = self.nodes.len();
        self.nodes.push(GpuBvhNode {
            min: node.bounds.min.to_array(),
            index: 0,
            max: node.bounds.max.to_array(),
            count: 0,
        });
        let area = area(&node.bounds);
        match node.content {
            BuildContent::Leaf { first, count } => {
                self.nodes[slot].index = first;
                self.nodes[slot].count = count;
                self.stats.leaves += 1;
                self.stats.max_depth = self.stats.max_depth.max(depth);
                self.stats.max_leaf_size = self.stats.max_leaf_size.max(count as usize);
                self.weighted_cost += area * count as f64;
            }
            BuildContent::Interior { children: [first, second] } => {
                self.weighted_cost += area;
                self.emit(first, depth + 1);
                self.nodes[slot].index = self.nodes.len() as u32;
                self.emit(second, depth + 1);
            }
        }
    }
}

/// Surface area in f64: an f32 area overflows for boxes beyond ~1e19.
fn area(b: &Aabb) -> f64 {
    let e = b.extent().as_dvec3();
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}
