//! Axis-aligned bounding boxes for the build.

use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// The identity of [`union`](Self::union): contains nothing, min > max.
    pub const EMPTY: Aabb = Aabb { min: Vec3::INFINITY, max: Vec3::NEG_INFINITY };

    pub fn new(min: Vec3, max: Vec3) -> Aabb {
        Aabb { min, max }
    }

    pub fn from_points(points: &[Vec3]) -> Aabb {
        points.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p))
    }

    pub fn is_empty(&self) -> bool {
        !(self.min.cmple(self.max).all())
    }

    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    pub fn grow(&self, p: Vec3) -> Aabb {
        Aabb { min: self.min.min(p), max: self.max.max(p) }
    }

    pub fn extent(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    pub fn centroid(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// Zero for an empty box, so an empty child adds nothing to an SAH cost.
    pub fn surface_area(&self) -> f32 {
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// Index of the axis with the largest extent (the first of equals).
    pub fn longest_axis(&self) -> usize {
        let e = self.extent();
        if e.x >= e.y && e.x >= e.z {
            0
        } else if e.y >= e.z {
            1
        } else {
            2
        }
    }

    /// Whether `other` lies inside this box (an empty `other` always does).
    pub fn contains(&self, other: &Aabb) -> bool {
        other.is_empty() || (self.min.cmple(other.min).all() && other.max.cmple(self.max).all())
    }

    /// The box grown on every axis by a few ulps of its largest coordinate magnitude.
    ///
    /// Why: an axis-aligned quad has a zero-thickness box, and the f32 slab test in the
    /// shader then has to hit an interval of exactly one point, which rounding in the other
    /// axes' slabs can miss; likewise a hit on a primitive's edge is computed with rounding
    /// relative to the coordinates, not to the primitive's size. Padding by 4 ε·|coord|
    /// (4–8 ulps) on every axis makes every box strictly thick and conservative. The floor
    /// keeps a box at the origin from staying flat.
    pub fn padded(&self) -> Aabb {
        if self.is_empty() {
            return *self;
        }
        let magnitude = self.min.abs().max(self.max.abs()).max_element();
        let pad = (4.0 * f32::EPSILON * magnitude).max(f32::MIN_POSITIVE);
        Aabb { min: self.min - Vec3::splat(pad), max: self.max + Vec3::splat(pad) }
    }
}
