//! The binned SAH step of one node (Wald 2007): the primitives' centroids are binned, each
//! bin accumulating the bounds and the centroid bounds of its primitives, the cheapest bin
//! boundary by the surface area heuristic wins, and the references are partitioned in place.
//! The children's bounds and centroid bounds come from the bins, so a node costs one binning
//! pass and one partition pass over its primitives, and no pass is spent on bounds.
//!
//! Everything works on 16-byte `Vec4` lanes (SSE on x86-64, the w lane unused). Bounds are
//! combined with min and max only, which are exact, and in a fixed order, so the result does
//! not depend on how the work was split between threads.

use glam::{Vec3, Vec4};
use rayon::prelude::*;

use super::Aabb;

/// Bins per axis: a power of two (bins are masked) of at most 32 (a u32 marks the used ones).
pub const BINS: usize = 32;
const _: () = assert!(BINS.is_power_of_two() && BINS <= 32);
/// Nodes of at least this many primitives bin only on the axis of their largest centroid
/// extent, smaller ones on all three. The small nodes are most of the tree's cost and cheap
/// to bin; the large ones are most of the build's work. Measured with binning at every node
/// on the bench's random triangles (10⁴, 10⁵, 10⁶): SAH cost 62.54, 142.44, 314.46 with this
/// rule, 62.64, 142.37, 314.30 binning all axes everywhere, 64.36, 146.32, 322.33 (+2.7 %)
/// binning one axis everywhere.
pub const SINGLE_AXIS: usize = 256;
/// Nodes of at least this many primitives bin them in parallel, in chunks of [`CHUNK`].
pub const PARALLEL_BINNING: usize = 1 << 15;
/// The fixed chunk of parallel passes: chunk results are combined in chunk order, so the
/// thread count changes nothing.
pub const CHUNK: usize = 1 << 13;

/// A primitive reference: its (padded) bounds, computed once, and its input index.
/// 32 bytes, two SIMD lanes. The centroid is kept as min + max, twice the centroid: exact,
/// one addition away, and it bins and orders exactly as the centroid does.
#[derive(Clone, Copy, Debug, bytemuck::Zeroable)]
#[repr(C)]
pub struct PrimRef {
    /// Min corner; w holds the input index's bits.
    lower: Vec4,
    /// Max corner; w is 0.
    upper: Vec4,
}

impl PrimRef {
    pub const ZERO: PrimRef = PrimRef { lower: Vec4::ZERO, upper: Vec4::ZERO };

    pub fn new(bounds: &Aabb, index: u32) -> PrimRef {
        PrimRef { lower: bounds.min.extend(f32::from_bits(index)), upper: bounds.max.extend(0.0) }
    }

    /// From the corners' lanes (w ignored).
    #[inline(always)]
    pub fn from_corners(min: Vec4, max: Vec4, index: u32) -> PrimRef {
        PrimRef { lower: min.with_w(f32::from_bits(index)), upper: max.with_w(0.0) }
    }

    pub fn bounds(&self) -> Aabb {
        Aabb::new(self.lower.truncate(), self.upper.truncate())
    }

    pub fn index(&self) -> u32 {
        self.lower.w.to_bits()
    }

    /// Twice the centroid (xyz; w is meaningless).
    #[inline(always)]
    pub fn center2(&self) -> Vec4 {
        self.lower + self.upper
    }
}

/// A box on SIMD lanes (xyz; w is meaningless). Empty: min = +∞, max = −∞.
#[derive(Clone, Copy, Debug)]
pub struct Box4 {
    pub min: Vec4,
    pub max: Vec4,
}

impl Box4 {
    pub const EMPTY: Box4 = Box4 { min: Vec4::INFINITY, max: Vec4::NEG_INFINITY };

    #[inline(always)]
    pub fn grow(&mut self, p: Vec4) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    #[inline(always)]
    pub fn grow_ref(&mut self, r: &PrimRef) {
        self.min = self.min.min(r.lower);
        self.max = self.max.max(r.upper);
    }

    #[inline(always)]
    pub fn union(&self, o: &Box4) -> Box4 {
        Box4 { min: self.min.min(o.min), max: self.max.max(o.max) }
    }

    pub fn aabb(&self) -> Aabb {
        Aabb::new(self.min.truncate(), self.max.truncate())
    }

    /// Half the surface area, for a box that is not empty. The SAH only compares costs, and
    /// halving every area (exact in f32) changes no comparison.
    #[inline(always)]
    pub fn half_area(&self) -> f32 {
        let e = self.max - self.min;
        // (xy, yz, zx) on three lanes, then their sum.
        let p = e * glam::Vec4Swizzles::yzxw(e);
        p.x + p.y + p.z
    }
}

/// A node's bounds and its primitives' (doubled) centroid bounds.
#[derive(Clone, Copy, Debug)]
pub struct NodeInfo {
    pub bounds: Box4,
    pub centroids: Box4,
}

impl NodeInfo {
    pub const EMPTY: NodeInfo = NodeInfo { bounds: Box4::EMPTY, centroids: Box4::EMPTY };

    /// Of `refs`, by a pass over them (the median split's children).
    pub fn of(refs: &[PrimRef]) -> NodeInfo {
        if refs.len() >= PARALLEL_BINNING {
            let parts: Vec<NodeInfo> = refs.par_chunks(CHUNK).map(NodeInfo::of_seq).collect();
            parts.iter().fold(NodeInfo::EMPTY, |a, b| a.union(b))
        } else {
            NodeInfo::of_seq(refs)
        }
    }

    fn of_seq(refs: &[PrimRef]) -> NodeInfo {
        let mut info = NodeInfo::EMPTY;
        for r in refs {
            info.grow(r);
        }
        info
    }

    #[inline(always)]
    pub fn grow(&mut self, r: &PrimRef) {
        self.bounds.grow_ref(r);
        self.centroids.grow(r.center2());
    }

    pub fn union(&self, o: &NodeInfo) -> NodeInfo {
        NodeInfo { bounds: self.bounds.union(&o.bounds), centroids: self.centroids.union(&o.centroids) }
    }
}

/// Maps a centroid to its bin on each axis. Used for binning and for partitioning, so both
/// agree exactly.
#[derive(Clone, Copy)]
pub struct Binning {
    origin: Vec4,
    /// BINS / extent on the axes binned, 0 on the others (all in bin 0).
    scale: Vec4,
    /// The axes binned: those whose centroid extent can be binned, and of them only the
    /// longest for a node of at least [`SINGLE_AXIS`] primitives.
    pub axes: [bool; 3],
}

impl Binning {
    /// The binning of a node of `n` primitives with (doubled) centroid bounds `centroids`.
    pub fn new(centroids: &Box4, n: usize) -> Binning {
        let extent = (centroids.max - centroids.min).truncate();
        let scale = Vec3::splat(BINS as f32) / extent;
        let mut axes = [0, 1, 2].map(|a| extent[a] > 0.0 && scale[a].is_finite());
        if n >= SINGLE_AXIS {
            let longest = Aabb::new(Vec3::ZERO, extent).longest_axis();
            axes = [0, 1, 2].map(|a| a == longest && axes[a]);
        }
        let scale = Vec3::from_array([0, 1, 2].map(|a| if axes[a] { scale[a] } else { 0.0 }));
        Binning { origin: centroids.min, scale: scale.extend(0.0), axes }
    }

    pub fn any(&self) -> bool {
        self.axes.iter().any(|&a| a)
    }

    /// The one axis binned, where only one is.
    fn single(&self) -> Option<usize> {
        match self.axes {
            [true, false, false] => Some(0),
            [false, true, false] => Some(1),
            [false, false, true] => Some(2),
            _ => None,
        }
    }

    /// The bin of the centroid `c` on each axis (w: meaningless).
    #[inline(always)]
    fn bins(&self, c: Vec4) -> [u32; 4] {
        bin_lanes((c - self.origin) * self.scale)
    }
}

/// trunc(clamp(x, 0, BINS − 1)) on each lane, NaN to 0: the bin of a scaled coordinate.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn bin_lanes(x: Vec4) -> [u32; 4] {
    use std::arch::x86_64::{_mm_cvttps_epi32, _mm_max_ps, _mm_min_ps, _mm_set1_ps, _mm_setzero_ps};
    // SAFETY: SSE and SSE2 are part of the x86-64 baseline, so these are always available.
    // maxps returns its second operand where either is NaN.
    let bins = unsafe {
        let clamped = _mm_min_ps(_mm_max_ps(x.into(), _mm_setzero_ps()), _mm_set1_ps((BINS - 1) as f32));
        _mm_cvttps_epi32(clamped)
    };
    bytemuck::cast(bins)
}

#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn bin_lanes(x: Vec4) -> [u32; 4] {
    // `as` saturates: NaN and negatives to 0.
    x.to_array().map(|v| (v as u32).min(BINS as u32 - 1))
}

/// What a bin accumulates: its primitives' bounds and their (doubled) centroids' bounds.
#[derive(Clone, Copy, Debug)]
struct Bin {
    bounds: Box4,
    centroids: Box4,
}

impl Bin {
    const EMPTY: Bin = Bin { bounds: Box4::EMPTY, centroids: Box4::EMPTY };

    #[inline(always)]
    fn add(&mut self, r: &PrimRef, c: Vec4) {
        self.bounds.grow_ref(r);
        self.centroids.grow(c);
    }

    #[inline(always)]
    fn union(&self, o: &Bin) -> Bin {
        Bin { bounds: self.bounds.union(&o.bounds), centroids: self.centroids.union(&o.centroids) }
    }
}

/// Per axis and bin, what the bin holds and how many. Empty between uses: [`best_split`]
/// empties what it read, so a node costs its primitives and its non-empty bins, not 3 × BINS
/// bins to clear.
#[derive(Clone)]
pub struct Bins {
    bins: [[Bin; BINS]; 3],
    counts: [[u32; BINS]; 3],
}

impl Bins {
    pub fn new() -> Box<Bins> {
        Box::new(Bins { bins: [[Bin::EMPTY; BINS]; 3], counts: [[0; BINS]; 3] })
    }

    /// Bins `refs` into these (empty) bins, in parallel chunks for a large node.
    pub fn add(&mut self, refs: &[PrimRef], binning: &Binning) {
        if refs.len() >= PARALLEL_BINNING {
            let parts: Vec<Box<Bins>> = refs
                .par_chunks(CHUNK)
                .map(|c| {
                    let mut bins = Bins::new();
                    bins.add_seq(c, binning);
                    bins
                })
                .collect();
            for p in &parts {
                self.merge(p);
            }
        } else {
            self.add_seq(refs, binning);
        }
    }

    fn add_seq(&mut self, refs: &[PrimRef], binning: &Binning) {
        match binning.single() {
            Some(0) => self.add_on::<0>(refs, binning),
            Some(1) => self.add_on::<1>(refs, binning),
            Some(_) => self.add_on::<2>(refs, binning),
            None => {
                for r in refs {
                    let c = r.center2();
                    let b = binning.bins(c);
                    for axis in 0..3 {
                        // A no-op mask (bins are clamped) that spares the bounds checks.
                        let bin = b[axis] as usize & (BINS - 1);
                        self.bins[axis][bin].add(r, c);
                        self.counts[axis][bin] += 1;
                    }
                }
            }
        }
    }

    /// Bins on axis `A` only.
    fn add_on<const A: usize>(&mut self, refs: &[PrimRef], binning: &Binning) {
        for r in refs {
            let c = r.center2();
            let bin = binning.bins(c)[A] as usize & (BINS - 1);
            self.bins[A][bin].add(r, c);
            self.counts[A][bin] += 1;
        }
    }

    fn merge(&mut self, o: &Bins) {
        for axis in 0..3 {
            for i in 0..BINS {
                self.bins[axis][i] = self.bins[axis][i].union(&o.bins[axis][i]);
                self.counts[axis][i] += o.counts[axis][i];
            }
        }
    }
}

/// A chosen split: primitives whose centroid falls in bins `0..=last_left` of `axis` go left.
#[derive(Clone, Copy, Debug)]
pub struct Split {
    pub axis: usize,
    pub last_left: usize,
    /// Σ half area × count of both sides (the SAH cost without the constant and the
    /// parent's half area).
    pub cost: f32,
    pub left_count: usize,
    /// The children's bounds and centroid bounds, from the bins.
    pub children: [NodeInfo; 2],
}

/// The cheapest bin boundary over the axes binned (the first of equal costs, axes in order
/// x, y, z and boundaries left to right), if any has primitives on both sides. Empties the
/// bins.
///
/// Only boundaries after a non-empty bin are tried: those inside a run of empty bins cost
/// the same as the run's first, which the first-of-equals rule would pick anyway. A node of
/// n primitives so sweeps at most n bins per axis, not BINS.
pub fn best_split(bins: &mut Bins, binning: &Binning) -> Option<Split> {
    let mut best: Option<Split> = None;
    let mut used = [0u32; 3];
    for (axis, used) in used.iter_mut().enumerate() {
        *used = nonzero_mask(&bins.counts[axis]);
        if !binning.axes[axis] || used.count_ones() < 2 {
            continue;
        }
        // The non-empty bins, in order.
        let mut index = [0u8; BINS];
        let mut m = 0;
        let mut bits = *used;
        while bits != 0 {
            index[m] = bits.trailing_zeros() as u8;
            bits &= bits - 1;
            m += 1;
        }
        let (b, counts) = (&bins.bins[axis], &bins.counts[axis]);
        // right_cost[j]: half area × count of the non-empty bins j.. (the right side after j − 1).
        let mut right_cost = [0.0f32; BINS];
        let (mut acc, mut count) = (Box4::EMPTY, 0u32);
        for j in (1..m).rev() {
            let i = index[j] as usize;
            acc = acc.union(&b[i].bounds);
            count += counts[i];
            right_cost[j] = acc.half_area() * count as f32;
        }
        let (mut acc, mut count) = (Box4::EMPTY, 0u32);
        for j in 0..m - 1 {
            let i = index[j] as usize;
            acc = acc.union(&b[i].bounds);
            count += counts[i];
            let cost = acc.half_area() * count as f32 + right_cost[j + 1];
            if best.is_none_or(|b| cost < b.cost) {
                let children = [NodeInfo::EMPTY; 2];
                best = Some(Split { axis, last_left: i, cost, left_count: count as usize, children });
            }
        }
    }
    if let Some(s) = best.as_mut() {
        let left = used[s.axis] & (u32::MAX >> (31 - s.last_left));
        let side = |bits| {
            let b = union_of(&bins.bins[s.axis], bits);
            NodeInfo { bounds: b.bounds, centroids: b.centroids }
        };
        s.children = [side(left), side(used[s.axis] & !left)];
    }
    for (axis, &used) in used.iter().enumerate() {
        let mut bits = used;
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            bins.bins[axis][i] = Bin::EMPTY;
            bins.counts[axis][i] = 0;
        }
    }
    best
}

/// The union of the bins whose bit is set in `bits`.
fn union_of(bins: &[Bin; BINS], mut bits: u32) -> Bin {
    let mut acc = Bin::EMPTY;
    while bits != 0 {
        acc = acc.union(&bins[bits.trailing_zeros() as usize]);
        bits &= bits - 1;
    }
    acc
}

/// Bit i set where `counts[i] > 0`.
#[inline(always)]
fn nonzero_mask(counts: &[u32; BINS]) -> u32 {
    counts.iter().enumerate().fold(0, |mask, (i, &c)| mask | (((c > 0) as u32) << i))
}

/// Moves the references on the left of `split` to the front (not stable but deterministic)
/// and returns how many there are.
pub fn partition(refs: &mut [PrimRef], binning: &Binning, split: &Split) -> usize {
    let (o, s, k) = (binning.origin, binning.scale, split.last_left);
    match split.axis {
        0 => partition_on::<0>(refs, o.x, s.x, k),
        1 => partition_on::<1>(refs, o.y, s.y, k),
        _ => partition_on::<2>(refs, o.z, s.z, k),
    }
}

/// [`partition`] on axis `A`: branchless cyclic Lomuto (the order of each side is a fixed
/// function of the input order), since the side of a random primitive is a coin flip that a
/// branch would mispredict half the time. Left means bin ≤ `last_left` (< BINS − 1), which
/// for the clamped, truncated bin of y = (c − origin) · scale is exactly "not y ≥ last_left
/// + 1" (NaN and negative y are in bin 0).
fn partition_on<const A: usize>(refs: &mut [PrimRef], origin: f32, scale: f32, last_left: usize) -> usize {
    let limit = (last_left + 1) as f32;
    let is_left = |r: &PrimRef| !((r.center2()[A] - origin) * scale >= limit);
    let Some(&gap) = refs.first() else {
        return 0;
    };
    // refs[0] is taken out, leaving a gap that moves along: before step `right`, refs[..lt]
    // go left, refs[lt..right - 1] go right and the gap is at right - 1.
    let n = refs.len();
    let mut lt = 0;
    for right in 1..n {
        let x = refs[right];
        let left = is_left(&x);
        refs[right - 1] = refs[lt];
        refs[lt] = x;
        lt += left as usize;
    }
    let left = is_left(&gap);
    refs[n - 1] = refs[lt];
    refs[lt] = gap;
    lt + left as usize
}

/// Splits at the median (doubled) centroid on the longest centroid axis, ties broken by
/// input index, so all-equal centroids split by index. Both halves are non-empty for n ≥ 2.
pub fn median_split(refs: &mut [PrimRef], centroids: &Box4) -> usize {
    let e = centroids.max - centroids.min;
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let mid = refs.len() / 2;
    refs.select_nth_unstable_by(mid, |a, b| {
        a.center2()[axis].total_cmp(&b.center2()[axis]).then(a.index().cmp(&b.index()))
    });
    mid
}
