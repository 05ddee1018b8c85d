//! The build's tree laid out for the GPU: 64-byte nodes that hold both children's boxes,
//! depth first (see `GpuBvhNode`).

use super::{Aabb, BvhStats};
use crate::gpu::layout::{bvh_ref, GpuBvhNode};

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
    Leaf {
        first: u32,
        count: u32,
    },
    Interior {
        children: [u32; 2],
    },
}

/// A child slot that holds nothing: a box collapsed at +∞ and [`bvh_ref::EMPTY`]. An
/// inverted box (min > max) would not do: the min/max slab test swaps each axis' bounds and
/// would see the box `[max, min]`. At +∞ every slab gives t = ±∞ without NaN (∞ − o is ∞,
/// and ∞·(1/d) is ±∞), so either some axis exits at −∞ or every axis enters at +∞ beyond
/// any finite tmax: never entered.
const EMPTY_BOX: Aabb = Aabb { min: glam::Vec3::INFINITY, max: glam::Vec3::INFINITY };

/// The empty scene's only node: both children empty, so traversal ends at the root.
pub fn empty_root() -> GpuBvhNode {
    let mut node = GpuBvhNode::default();
    set_child(&mut node, 0, &EMPTY_BOX, bvh_ref::EMPTY);
    set_child(&mut node, 1, &EMPTY_BOX, bvh_ref::EMPTY);
    node
}

fn set_child(node: &mut GpuBvhNode, c: usize, b: &Aabb, reference: u32) {
    let xy = [b.min.x, b.max.x, b.min.y, b.max.y];
    if c == 0 {
        node.xy0 = xy;
    } else {
        node.xy1 = xy;
    }
    node.z01[2 * c] = b.min.z;
    node.z01[2 * c + 1] = b.max.z;
    node.children[c] = reference;
}

/// Lays out the subtree at `root` of `tree` as 64-byte nodes holding their children's boxes
/// (interior nodes only; leaves live in their parent's child references), depth first with a
/// node's first child subtree right after it, and gathers the figures of [`BvhStats`] (all
/// but `build_seconds`; `nodes` counts the tree's nodes, leaves included). A root that is a
/// leaf becomes node 0 with the leaf in slot 0 and nothing in slot 1.
pub fn flatten(tree: &[BuildNode], root: u32) -> (Vec<GpuBvhNode>, BvhStats) {
    let mut out = Flattener {
        tree,
        nodes: Vec::with_capacity(tree.len() / 2 + 1),
        stats: BvhStats::default(),
        root_area: tree.get(root as usize).map_or(0.0, |n| area(&n.bounds)),
        weighted_cost: 0.0,
    };
    match tree.get(root as usize).map(|n| n.content) {
        None => out.nodes.push(empty_root()),
        Some(BuildContent::Leaf { .. }) => {
            let mut node = empty_root();
            let reference = out.child(root, 0);
            set_child(&mut node, 0, &tree[root as usize].bounds, reference);
            out.nodes.push(node);
        }
        Some(BuildContent::Interior { .. }) => {
            out.child(root, 0);
        }
    }
    let mut stats = out.stats;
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
    /// Lays out tree node `id` at `depth` and returns its reference: a leaf's range, or the
    /// index of the interior node written for it. Recursion depth is the tree's depth, which
    /// the build bounds by MAX_DEPTH.
    fn child(&mut self, id: u32, depth: usize) -> u32 {
        let Some(node) = self.tree.get(id as usize).copied() else {
            return bvh_ref::EMPTY;
        };
        self.stats.nodes += 1;
        let area = area(&node.bounds);
        match node.content {
            BuildContent::Leaf { first, count } => {
                self.stats.leaves += 1;
                self.stats.max_depth = self.stats.max_depth.max(depth);
                self.stats.max_leaf_size = self.stats.max_leaf_size.max(count as usize);
                self.weighted_cost += area * count as f64;
                assert!(
                    (1..=32).contains(&count) && first <= bvh_ref::FIRST_MASK,
                    "BVH leaf of {count} primitives from {first}: a leaf holds 1 to 32 primitives below 2^26"
                );
                bvh_ref::leaf(first, count)
            }
            BuildContent::Interior { children } => {
                self.weighted_cost += area;
                let slot = self.nodes.len();
                self.nodes.push(GpuBvhNode::default());
                for (c, &child) in children.iter().enumerate() {
                    let reference = self.child(child, depth + 1);
                    let bounds = if reference == bvh_ref::EMPTY { EMPTY_BOX } else { self.tree[child as usize].bounds };
                    set_child(&mut self.nodes[slot], c, &bounds, reference);
                }
                slot as u32
            }
        }
    }
}

/// Surface area in f64: an f32 area overflows for boxes beyond ~1e19.
fn area(b: &Aabb) -> f64 {
    let e = b.extent().as_dvec3();
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}
