//! Three lanes' worth of components: a 3-vector of [`Real`]s.

use std::ops::{Add, Sub};

use super::Real;

/// A 3-vector of [`Real`]s: one vector, or one per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<R> {
    /// x.
    pub x: R,
    /// y.
    pub y: R,
    /// z.
    pub z: R,
}

impl<R: Real> V3<R> {
    /// `(x, y, z)`.
    #[inline(always)]
    pub fn new(x: R, y: R, z: R) -> Self {
        Self { x, y, z }
    }
    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: glam::Vec3) -> Self {
        Self::new(R::splat(v.x), R::splat(v.y), R::splat(v.z))
    }
    /// `(x·x + y·y) + z·z`, in glam's order.
    #[inline(always)]
    pub fn dot(self, o: Self) -> R {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Each component times `s`.
    #[inline(always)]
    pub fn scale(self, s: R) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
    /// [`min`](super::min) of each component.
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        Self::new(
            super::min(self.x, o.x),
            super::min(self.y, o.y),
            super::min(self.z, o.z),
        )
    }
    /// [`max`](super::max) of each component.
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        Self::new(
            super::max(self.x, o.x),
            super::max(self.y, o.y),
            super::max(self.z, o.z),
        )
    }
    /// `if mask { a } else { b }` per lane.
    #[inline(always)]
    pub fn select(mask: R::Mask, a: Self, b: Self) -> Self {
        Self::new(
            R::select(mask, a.x, b.x),
            R::select(mask, a.y, b.y),
            R::select(mask, a.z, b.z),
        )
    }
}

impl<R: Real> Add for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<R: Real> std::ops::Neg for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}

impl<R: Real> Sub for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl From<glam::Vec3> for V3<f32> {
    #[inline(always)]
    fn from(v: glam::Vec3) -> Self {
        Self::new(v.x, v.y, v.z)
    }
}

impl From<V3<f32>> for glam::Vec3 {
    #[inline(always)]
    fn from(v: V3<f32>) -> Self {
        glam::Vec3::new(v.x, v.y, v.z)
    }
}
