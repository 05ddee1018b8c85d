//! The BVH: binned SAH build on the CPU, flattened depth-first for the GPU.
//!
//! - [`build`](build::build) splits the primitives with a binned SAH into a tree,
//! - [`flatten`] lays that tree out as 64-byte [`GpuBvhNode`]s holding both children's boxes,
//! - [`reference`](mod@reference) is the CPU twin of `shaders/common/bvh.glsl`: the same intersection math and
//!   the same traversal, used by the tests as ground truth for the shader.
//!
//! Conventions the shader relies on:
//! - every leaf is at depth ≤ [`MAX_DEPTH`] (root = depth 0), so the traversal stack of
//!   [`TRAVERSAL_STACK_SIZE`] entries never overflows (one entry is pushed per level at most);
//! - a leaf holds at most [`MAX_LEAF_SIZE`] primitives;
//! - node 0 is the root; a root that is a leaf sits in node 0's first child slot;
//! - the empty scene is a single node whose two children are [`bvh_ref::EMPTY`] with boxes at
//!   +∞ that the slab test never enters; traversal stops at the root.

mod aabb;
mod binning;
pub mod build;
pub mod flatten;
pub mod reference;
mod sweep;

pub use aabb::Aabb;
pub use build::{build, build_from, primitive_bounds};

use crate::gpu::layout::{bvh_ref, GpuBvhNode, GpuPrimitive};

/// Entries of the shader's traversal stack (`BVH_STACK_SIZE` in bvh.glsl).
pub const TRAVERSAL_STACK_SIZE: usize = 32;
/// Deepest leaf the build makes (root = 0). Traversal pushes at most one entry per level
/// above the current node, so this many entries suffice; one more is spare.
pub const MAX_DEPTH: usize = TRAVERSAL_STACK_SIZE - 1;
/// A node of at most this many primitives is always a leaf.
pub const MIN_LEAF_SIZE: usize = 4;
/// No leaf holds more primitives than this, whatever the SAH or the depth bound says.
pub const MAX_LEAF_SIZE: usize = 16;

/// Figures of one build, for logs and tests.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BvhStats {
    pub nodes: usize,
    pub leaves: usize,
    /// Edges from the root to the deepest leaf (a lone root leaf: 0).
    pub max_depth: usize,
    pub max_leaf_size: usize,
    /// SAH cost with traversal and intersection costs 1, areas relative to the root's.
    pub sah_cost: f32,
    pub build_seconds: f64,
}

/// A built BVH, ready to upload: `nodes` index into `primitives`, which are in leaf order.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    pub nodes: Vec<GpuBvhNode>,
    pub primitives: Vec<GpuPrimitive>,
    pub stats: BvhStats,
}

impl Bvh {
    /// Whether this is the empty scene's single node (see the module docs).
    pub fn is_empty(&self) -> bool {
        match self.nodes.first() {
            None => true,
            Some(root) => root.children == [bvh_ref::EMPTY; 2],
        }
    }
}
