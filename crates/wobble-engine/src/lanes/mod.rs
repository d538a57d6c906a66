//! Arithmetic on one value or on a row of lanes, so that each formula is written once and runs
//! either on one point or on several side by side (vectorised).
//!
//! Every lane operation is the same IEEE operation as its scalar counterpart (`+ - * /`, `sqrt`,
//! no fused multiply-add), so a formula gives the same bits in a lane as it does alone: the wide
//! path and the one-point path of an architecture agree to the bit.
//!
//! A kernel is a loop written once for any [`Real`]: it gathers each lane's values, runs the
//! formula on them and scatters the results. [`lane_kernel!`](crate::lane_kernel) declares one,
//! [`run_in_widest_lanes`] runs it with the widest vectors the CPU has. The helpers below
//! ([`min`], [`max`], [`every_lane`], [`no_lane`], [`select_mask`], [`V3::min`], [`V3::max`])
//! are the lane operations every stage shares, so that no stage writes its own.

mod portable;
mod vector;
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86;

pub use portable::Lanes;
pub use vector::V3;

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A number, or a row of numbers computed in lock step.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// Per-lane truth values.
    type Mask: Copy;
    /// Values side by side.
    const LANES: usize;
    /// Every lane `v`.
    fn splat(v: f32) -> Self;
    /// Square root, correctly rounded.
    fn sqrt(self) -> Self;
    /// `self <= other` in each lane (false where either is NaN).
    fn le(self, other: Self) -> Self::Mask;
    /// `self >= other` in each lane (false where either is NaN).
    fn ge(self, other: Self) -> Self::Mask;
    /// `self < other` in each lane (false where either is NaN).
    fn lt(self, other: Self) -> Self::Mask;
    /// `|self|` (the sign bit cleared).
    fn abs(self) -> Self;
    /// Set in `a` and not in `b`.
    fn and_not(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Both set.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Either set.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// The mask as bits, lane `k` in bit `k`.
    fn bits(mask: Self::Mask) -> u32;
    /// `if mask { a } else { b }` in each lane.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Lanes that are not NaN.
    fn defined(self) -> Self::Mask;
    /// Whether any lane is set.
    fn any(mask: Self::Mask) -> bool;
    /// The smallest lane (the lanes must not be NaN for this to mean anything).
    fn min_lane(self) -> f32;
    /// The largest lane (likewise).
    fn max_lane(self) -> f32;
    /// `values[start..]`, as many as there are lanes.
    fn load(values: &[f32], start: usize) -> Self;
    /// Writes the lanes to `values[start..]`.
    fn store(self, values: &mut [f32], start: usize);
    /// [`load`](Real::load) without the bounds check where the type can skip it (the hot loops
    /// prove their bounds once per call instead of once per load).
    ///
    /// # Safety
    /// `start + Self::LANES <= values.len()`.
    #[inline(always)]
    unsafe fn load_unchecked(values: &[f32], start: usize) -> Self {
        Self::load(values, start)
    }
    /// [`store`](Real::store) without the bounds check where the type can skip it.
    ///
    /// # Safety
    /// `start + Self::LANES <= values.len()`.
    #[inline(always)]
    unsafe fn store_unchecked(self, values: &mut [f32], start: usize) {
        self.store(values, start)
    }
    /// `values[indices[start + k]]` in lane `k`: a gather, the load of each lane's own element.
    ///
    /// # Safety
    /// `start + Self::LANES <= indices.len()`, and each of those indices is below `values.len()`.
    unsafe fn gather_unchecked(values: &[f32], indices: &[u32], start: usize) -> Self;
}

/// A loop over rows of lanes, written once for any lane type: [`run_in_widest_lanes`] runs it
/// with the widest vectors this CPU has.
pub trait LaneKernel {
    /// What the loop returns.
    type Output;
    /// The loop, on lanes `W` (a row of `W::LANES` values), one `f32` at a time for what is left
    /// over.
    fn run<W: Real>(self) -> Self::Output;
}

/// Runs `kernel` with 16 AVX-512 lanes, or 8 AVX2 lanes, or 8 portable lanes, whichever is the
/// widest this CPU runs (checked at run time; the choice never changes a result).
#[inline]
pub fn run_in_widest_lanes<K: LaneKernel>(kernel: K) -> K::Output {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F, checked just above.
            return unsafe { x86::run_avx512(kernel) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { x86::run_avx2(kernel) };
        }
    }
    kernel.run::<Lanes<8>>()
}

/// Declares a [`LaneKernel`]: the struct that holds the loop's arguments and the call that runs
/// the loop on lane type `W`, e.g.
/// `lane_kernel!(Search<'_> => u32, |search| find::<W>(search))`, or with the struct's generics,
/// `lane_kernel!(Visit<'_, F> where [F: Fn()] => (), |visit| each::<W>(visit))`.
#[macro_export]
macro_rules! lane_kernel {
    ($kernel:ty $(where [$($generics:tt)*])? => $output:ty, |$arguments:ident| $run:expr) => {
        impl$(<$($generics)*>)? $crate::lanes::LaneKernel for $kernel {
            type Output = $output;
            #[inline(always)]
            fn run<W: $crate::lanes::Real>(self) -> $output {
                let $arguments = self;
                $run
            }
        }
    };
}

/// The lower of `a` and `b` in each lane: `a` where `a <= b`, else `b` (so `b` where either is
/// NaN).
#[inline(always)]
pub fn min<R: Real>(a: R, b: R) -> R {
    R::select(a.le(b), a, b)
}

/// The higher of `a` and `b` in each lane: `a` where `a >= b`, else `b` (so `b` where either is
/// NaN).
#[inline(always)]
pub fn max<R: Real>(a: R, b: R) -> R {
    R::select(a.ge(b), a, b)
}

/// A mask set in every lane.
#[inline(always)]
pub fn every_lane<R: Real>() -> R::Mask {
    R::splat(0.0).ge(R::splat(0.0))
}

/// A mask set in no lane.
#[inline(always)]
pub fn no_lane<R: Real>() -> R::Mask {
    R::splat(0.0).lt(R::splat(0.0))
}

/// `if mask { a } else { b }` for masks.
#[inline(always)]
pub fn select_mask<R: Real>(mask: R::Mask, a: R::Mask, b: R::Mask) -> R::Mask {
    R::or(R::and(mask, a), R::and_not(b, mask))
}

/// The first `taken` lanes of a row as bits (lane `k` in bit `k`), for a row that runs past the
/// end of its slice: lanes `taken..` are not part of it.
#[inline(always)]
pub fn first_lanes<R: Real>(taken: usize) -> u32 {
    debug_assert!(taken <= R::LANES && R::LANES <= 32);
    u32::MAX >> (32 - R::LANES) >> (R::LANES - taken)
}
