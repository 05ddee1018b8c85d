//! Full-sweep SAH for the small subtrees at the bottom of the tree: every split position
//! between the primitives sorted by centroid on each axis, not bin boundaries. Below
//! [`SWEEP_BELOW`] primitives this is both better and cheaper than binning: the primitives
//! are sorted once per subtree (three sorted index lists, kept sorted by partitioning them
//! stably at every split), and a node then costs a sweep over its primitives, with no bins
//! to fill, sweep and empty.

use super::binning::{Box4, PrimRef};
use super::build::capacity;
use super::flatten::{BuildContent, BuildNode};
use super::{MAX_DEPTH, MAX_LEAF_SIZE, MIN_LEAF_SIZE};

/// Subtrees of fewer primitives are built by the full sweep (at most 256: indices are u8).
/// 64 measured fastest of 64, 128 and 256 (callgrind, the bench's 10⁵ triangles: 2 % and
/// 4 % fewer instructions), with the same SAH cost to 0.1 %.
pub const SWEEP_BELOW: usize = 64;
const _: () = assert!(SWEEP_BELOW <= 256);

/// Scratch for one subtree, reused from subtree to subtree.
pub struct Sweep {
    /// Per axis, the subtree's primitives (indices into its references) sorted by centroid,
    /// ties by index. Every node's primitives are a range, the same in all three lists.
    lists: [[u8; SWEEP_BELOW]; 3],
    keys: [u64; SWEEP_BELOW],
    right_cost: [f32; SWEEP_BELOW],
    /// Per reference: goes to the left child of the node being split.
    left: [bool; SWEEP_BELOW],
    /// A stable partition's left and right sides.
    temp: [[u8; SWEEP_BELOW]; 2],
    order: [PrimRef; SWEEP_BELOW],
}

impl Sweep {
    pub fn new() -> Box<Sweep> {
        Box::new(Sweep {
            lists: [[0; SWEEP_BELOW]; 3],
            keys: [0; SWEEP_BELOW],
            right_cost: [0.0; SWEEP_BELOW],
            left: [false; SWEEP_BELOW],
            temp: [[0; SWEEP_BELOW]; 2],
            order: [PrimRef::ZERO; SWEEP_BELOW],
        })
    }
}

/// f32 bits mapped to a u32 of the same order (−0 before +0; no NaN here).
fn ordered(x: f32) -> u32 {
    let b = x.to_bits();
    if b >> 31 == 1 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// Builds the subtree of `refs` (fewer than [`SWEEP_BELOW`], with bounds `bounds`, starting
/// at `first` in the final order, root at `depth`) into `out` and returns its root's id.
/// Leaves `refs` in leaf order.
pub fn subtree(
    refs: &mut [PrimRef],
    first: usize,
    bounds: Box4,
    depth: usize,
    out: &mut Vec<BuildNode>,
    s: &mut Sweep,
) -> u32 {
    let n = refs.len();
    debug_assert!(n < SWEEP_BELOW);
    for axis in 0..3 {
        for (i, r) in refs.iter().enumerate() {
            s.keys[i] = (ordered(r.center2()[axis]) as u64) << 8 | i as u64;
        }
        s.keys[..n].sort_unstable();
        for (l, k) in s.lists[axis].iter_mut().zip(&s.keys[..n]) {
            *l = *k as u8;
        }
    }
    let root = Node { refs, first, s: &mut *s, out }.build(0, n, bounds, depth);
    // Each node's primitives are a range of the lists: list 0's order puts every leaf's together.
    for (o, &i) in s.order.iter_mut().zip(&s.lists[0][..n]) {
        *o = refs[i as usize];
    }
    refs.copy_from_slice(&s.order[..n]);
    root
}

struct Node<'a, 'b> {
    refs: &'a [PrimRef],
    first: usize,
    s: &'a mut Sweep,
    out: &'b mut Vec<BuildNode>,
}

impl Node<'_, '_> {
    /// The cheapest split of list range `lo..hi` (the first of equal costs, axes x, y, z,
    /// positions left to right): (axis, last list position on the left, Σ half area ×
    /// count of both sides, the left side's bounds).
    fn best_split(&mut self, lo: usize, hi: usize) -> Option<(usize, usize, f32, Box4)> {
        let n = hi - lo;
        let mut best: Option<(usize, usize, f32, Box4)> = None;
        for axis in 0..3 {
            let list = &self.s.lists[axis][lo..hi];
            let (mut acc, mut count) = (Box4::EMPTY, 0.0f32);
            for j in (1..n).rev() {
                acc.grow_ref(&self.refs[list[j] as usize]);
                count += 1.0;
                self.s.right_cost[j] = acc.half_area() * count;
            }
            let (mut acc, mut count) = (Box4::EMPTY, 0.0f32);
            for j in 0..n - 1 {
                acc.grow_ref(&self.refs[list[j] as usize]);
                count += 1.0;
                let cost = acc.half_area() * count + self.s.right_cost[j + 1];
                if best.is_none_or(|b| cost < b.2) {
                    best = Some((axis, j, cost, acc));
                }
            }
        }
        best
    }

    /// The union of the bounds of `list`'s references.
    fn bounds(&self, list: &[u8]) -> Box4 {
        list.iter().fold(Box4::EMPTY, |mut b, &i| {
            b.grow_ref(&self.refs[i as usize]);
            b
        })
    }

    /// Builds the node of list range `lo..hi` and returns its id (recursion depth ≤ MAX_DEPTH).
    fn build(&mut self, lo: usize, hi: usize, bounds: Box4, depth: usize) -> u32 {
        let n = hi - lo;
        let id = self.out.len() as u32;
        self.out.push(BuildNode {
            bounds: bounds.aabb(),
            content: BuildContent::Leaf { first: (self.first + lo) as u32, count: n as u32 },
        });
        if n <= MIN_LEAF_SIZE || depth >= MAX_DEPTH {
            return id;
        }
        // Centroid extents, from the ends of the sorted lists.
        let extent = [0, 1, 2].map(|a| {
            let l = &self.s.lists[a][lo..hi];
            self.refs[l[n - 1] as usize].center2()[a] - self.refs[l[0] as usize].center2()[a]
        });
        let split = if extent.iter().any(|&e| e > 0.0) { self.best_split(lo, hi) } else { None };
        let split = split.filter(|&(_, last, _, _)| (last + 1).max(n - last - 1) <= capacity(depth + 1));
        let (axis, last, left_bounds) = match split {
            Some((axis, last, cost, left_bounds)) => {
                let area = bounds.half_area();
                if !(area + cost < n as f32 * area) && n <= MAX_LEAF_SIZE {
                    return id;
                }
                (axis, last, left_bounds)
            }
            None if n <= MAX_LEAF_SIZE => return id,
            None => {
                // The median split (of the depth bound, or of centroids all equal: then by
                // position, the lists' tie rule) on the axis of the largest centroid extent.
                let [x, y, z] = extent;
                let axis = if x >= y && x >= z {
                    0
                } else if y >= z {
                    1
                } else {
                    2
                };
                let last = n / 2 - 1;
                (axis, last, self.bounds(&self.s.lists[axis][lo..lo + last + 1]))
            }
        };
        let mid = lo + last + 1;
        let right_bounds = self.bounds(&self.s.lists[axis][mid..hi]);
        // Keep the other lists sorted within each child: a stable partition by side.
        let s = &mut *self.s;
        for (p, &i) in s.lists[axis][lo..hi].iter().enumerate() {
            s.left[i as usize] = p <= last;
        }
        for other in (0..3).filter(|&a| a != axis) {
            // Branchless: each index is written to both sides, and only its own side's
            // cursor moves on.
            let (mut l, mut r) = (0, 0);
            for &i in &s.lists[other][lo..hi] {
                let left = s.left[i as usize];
                s.temp[0][l] = i;
                s.temp[1][r] = i;
                l += left as usize;
                r += !left as usize;
            }
            let list = &mut s.lists[other][lo..hi];
            list[..l].copy_from_slice(&s.temp[0][..l]);
            list[l..].copy_from_slice(&s.temp[1][..r]);
        }
        let children = [self.build(lo, mid, left_bounds, depth + 1), self.build(mid, hi, right_bounds, depth + 1)];
        self.out[id as usize].content = BuildContent::Interior { children };
        id
    }
}
