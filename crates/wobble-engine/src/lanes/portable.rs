//! Lanes without vector registers: one `f32`, and `N` of them in an array the compiler vectorises.

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::{Integer, Real};

impl Integer for u32 {
    #[inline(always)]
    fn splat(v: u32) -> Self {
        v
    }
    #[inline(always)]
    fn load(values: &[u32], start: usize) -> Self {
        values[start]
    }
    #[inline(always)]
    fn store(self, values: &mut [u32], start: usize) {
        values[start] = self;
    }
}

impl Real for f32 {
    type Mask = bool;
    type Int = u32;
    const LANES: usize = 1;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn truncate(self) -> u32 {
        self as u32
    }
    #[inline(always)]
    fn equal(a: u32, b: u32) -> bool {
        a == b
    }
    #[inline(always)]
    fn le(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn ge(self, other: Self) -> bool {
        self >= other
    }
    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f32::abs(self)
    }
    #[inline(always)]
    fn and_not(a: bool, b: bool) -> bool {
        a && !b
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a || b
    }
    #[inline(always)]
    fn bits(mask: bool) -> u32 {
        mask as u32
    }
    #[inline(always)]
    fn select(mask: bool, a: Self, b: Self) -> Self {
        if mask { a } else { b }
    }
    #[inline(always)]
    fn defined(self) -> bool {
        !self.is_nan()
    }
    #[inline(always)]
    fn any(mask: bool) -> bool {
        mask
    }
    #[inline(always)]
    fn min_lane(self) -> f32 {
        self
    }
    #[inline(always)]
    fn max_lane(self) -> f32 {
        self
    }
    #[inline(always)]
    fn load(values: &[f32], start: usize) -> Self {
        values[start]
    }
    #[inline(always)]
    fn store(self, values: &mut [f32], start: usize) {
        values[start] = self;
    }
    #[inline(always)]
    unsafe fn gather_unchecked(values: &[f32], indices: &[u32], start: usize) -> Self {
        // SAFETY: the caller keeps `start` within `indices` and the index within `values`.
        unsafe { *values.get_unchecked(*indices.get_unchecked(start) as usize) }
    }
}

/// `N` lanes of `f32`, aligned for vector registers; the loops below are what the compiler turns
/// into vector instructions.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Lanes<const N: usize>(pub [f32; N]);

macro_rules! lane_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const N: usize> $trait for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, other: Self) -> Self {
                let mut out = self.0;
                for (a, b) in out.iter_mut().zip(other.0) {
                    *a $op b;
                }
                Self(out)
            }
        }
    };
}
lane_op!(Add, add, +=);
lane_op!(Sub, sub, -=);
lane_op!(Mul, mul, *=);
lane_op!(Div, div, /=);

/// `N` lanes of `u32` beside [`Lanes<N>`]; `+` and `*` wrap.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct IntLanes<const N: usize>(pub [u32; N]);

impl<const N: usize> Add for IntLanes<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        Self(std::array::from_fn(|k| self.0[k].wrapping_add(other.0[k])))
    }
}

impl<const N: usize> Mul for IntLanes<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, other: Self) -> Self {
        Self(std::array::from_fn(|k| self.0[k].wrapping_mul(other.0[k])))
    }
}

impl<const N: usize> Integer for IntLanes<N> {
    #[inline(always)]
    fn splat(v: u32) -> Self {
        Self([v; N])
    }
    #[inline(always)]
    fn load(values: &[u32], start: usize) -> Self {
        let mut out = [0; N];
        out.copy_from_slice(&values[start..start + N]);
        Self(out)
    }
    #[inline(always)]
    fn store(self, values: &mut [u32], start: usize) {
        values[start..start + N].copy_from_slice(&self.0);
    }
}

impl<const N: usize> Lanes<N> {
    /// `test(self, other)` in each lane.
    #[inline(always)]
    fn compare(self, other: Self, test: fn(f32, f32) -> bool) -> [bool; N] {
        let mut out = [false; N];
        for (o, (a, b)) in out.iter_mut().zip(self.0.into_iter().zip(other.0)) {
            *o = test(a, b);
        }
        out
    }
}

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut out = self.0;
        for v in &mut out {
            *v = -*v;
        }
        Self(out)
    }
}

impl<const N: usize> Real for Lanes<N> {
    type Mask = [bool; N];
    type Int = IntLanes<N>;
    const LANES: usize = N;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Self([v; N])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let mut out = self.0;
        for v in &mut out {
            *v = v.sqrt();
        }
        Self(out)
    }
    #[inline(always)]
    fn truncate(self) -> IntLanes<N> {
        IntLanes(self.0.map(|v| v as u32))
    }
    #[inline(always)]
    fn equal(a: IntLanes<N>, b: IntLanes<N>) -> [bool; N] {
        std::array::from_fn(|k| a.0[k] == b.0[k])
    }
    #[inline(always)]
    fn le(self, other: Self) -> [bool; N] {
        self.compare(other, |a, b| a <= b)
    }
    #[inline(always)]
    fn ge(self, other: Self) -> [bool; N] {
        self.compare(other, |a, b| a >= b)
    }
    #[inline(always)]
    fn lt(self, other: Self) -> [bool; N] {
        self.compare(other, |a, b| a < b)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Self(self.0.map(f32::abs))
    }
    #[inline(always)]
    fn and_not(a: [bool; N], b: [bool; N]) -> [bool; N] {
        std::array::from_fn(|k| a[k] && !b[k])
    }
    #[inline(always)]
    fn and(a: [bool; N], b: [bool; N]) -> [bool; N] {
        let mut out = a;
        for (o, b) in out.iter_mut().zip(b) {
            *o &= b;
        }
        out
    }
    #[inline(always)]
    fn or(a: [bool; N], b: [bool; N]) -> [bool; N] {
        let mut out = a;
        for (o, b) in out.iter_mut().zip(b) {
            *o |= b;
        }
        out
    }
    #[inline(always)]
    fn bits(mask: [bool; N]) -> u32 {
        let mut bits = 0;
        for (k, m) in mask.into_iter().enumerate() {
            bits |= (m as u32) << k;
        }
        bits
    }
    #[inline(always)]
    fn select(mask: [bool; N], a: Self, b: Self) -> Self {
        let mut out = b.0;
        for (o, (m, a)) in out.iter_mut().zip(mask.into_iter().zip(a.0)) {
            if m {
                *o = a;
            }
        }
        Self(out)
    }
    #[inline(always)]
    fn defined(self) -> [bool; N] {
        self.compare(self, |a, _| !a.is_nan())
    }
    #[inline(always)]
    fn any(mask: [bool; N]) -> bool {
        let mut any = false;
        for m in mask {
            any |= m;
        }
        any
    }
    #[inline(always)]
    fn min_lane(self) -> f32 {
        self.0.into_iter().fold(f32::INFINITY, f32::min)
    }
    #[inline(always)]
    fn max_lane(self) -> f32 {
        self.0.into_iter().fold(f32::NEG_INFINITY, f32::max)
    }
    #[inline(always)]
    fn load(values: &[f32], start: usize) -> Self {
        let mut out = [0.0; N];
        out.copy_from_slice(&values[start..start + N]);
        Self(out)
    }
    #[inline(always)]
    fn store(self, values: &mut [f32], start: usize) {
        values[start..start + N].copy_from_slice(&self.0);
    }
    #[inline(always)]
    unsafe fn gather_unchecked(values: &[f32], indices: &[u32], start: usize) -> Self {
        // SAFETY: as for `f32`, lane by lane.
        Self(std::array::from_fn(|k| unsafe {
            f32::gather_unchecked(values, indices, start + k)
        }))
    }
}
