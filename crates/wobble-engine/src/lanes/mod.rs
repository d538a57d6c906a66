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
//! are the lane operations every stage shares, so that no stage writes its own. Indices (cells,
//! bodies) ride beside the values in [`Integer`] lanes ([`Real::Int`]), compared exactly
//! whatever their size.

mod portable;
mod vector;
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86;

pub use portable::{IntLanes, Lanes};
pub use vector::V3;

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Unsigned 32-bit integers side by side, one per lane of a [`Real`]: cell and body indices.
/// `+` and `*` wrap in the lanes of a vector and panic on overflow in a debug build's single
/// `u32`: the indices they compute stay below 2^32.
pub trait Integer: Copy + Add<Output = Self> + Mul<Output = Self> {
    /// Every lane `v`.
    fn splat(v: u32) -> Self;
    /// `values[start..]`, as many as there are lanes.
    fn load(values: &[u32], start: usize) -> Self;
    /// Writes the lanes to `values[start..]`.
    fn store(self, values: &mut [u32], start: usize);
    /// [`load`](Integer::load) without the bounds check where the type can skip it.
    ///
    /// # Safety
    /// `start + lanes <= values.len()`.
    #[inline(always)]
    unsafe fn load_unchecked(values: &[u32], start: usize) -> Self {
        Self::load(values, start)
    }
}

/// A number, or a row of numbers computed in lock step.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// Per-lane truth values.
    type Mask: Copy;
    /// As many `u32` lanes, with the same masks.
    type Int: Integer;
    /// Values side by side.
    const LANES: usize;
    /// Every lane `v`.
    fn splat(v: f32) -> Self;
    /// Square root, correctly rounded.
    fn sqrt(self) -> Self;
    /// Each lane rounded toward zero to an integer, as `value as u32` does, for lanes in
    /// `0.0..2^31` (callers clamp first: other lanes give an unspecified integer).
    fn truncate(self) -> Self::Int;
    /// `a == b` in each lane.
    fn equal(a: Self::Int, b: Self::Int) -> Self::Mask;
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

/// The mask set in the lanes whose bits are set in `bits` (lane `k` in bit `k`).
#[inline(always)]
pub fn mask_of_bits<R: Real>(bits: u32) -> R::Mask {
    let mut ones = [0.0f32; 32];
    for (k, one) in ones.iter_mut().enumerate().take(R::LANES) {
        if bits >> k & 1 == 1 {
            *one = 1.0;
        }
    }
    R::load(&ones, 0).ge(R::splat(0.5))
}

/// The first `taken` lanes of a row as bits (lane `k` in bit `k`), for a row that runs past the
/// end of its slice: lanes `taken..` are not part of it.
#[inline(always)]
pub fn first_lanes<R: Real>(taken: usize) -> u32 {
    debug_assert!(taken <= R::LANES && R::LANES <= 32);
    u32::MAX >> (32 - R::LANES) >> (R::LANES - taken)
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    /// Each lane's truncation, equality, sum and product, a row of lanes at a time (the lanes
    /// past the last whole row are not computed).
    struct IntegerOps<'a> {
        values: &'a [f32],
        a: &'a [u32],
        b: &'a [u32],
    }

    crate::lane_kernel!(IntegerOps<'_> => Vec<(u32, bool, u32, u32)>, |ops| integer_ops::<W>(ops));

    fn integer_ops<W: Real>(ops: IntegerOps<'_>) -> Vec<(u32, bool, u32, u32)> {
        let (mut truncated, mut sums, mut products) = ([0; 16], [0; 16], [0; 16]);
        let mut out = Vec::new();
        let mut k = 0;
        while k + W::LANES <= ops.values.len() {
            let (a, b) = (W::Int::load(ops.a, k), W::Int::load(ops.b, k));
            W::load(ops.values, k).truncate().store(&mut truncated, 0);
            (a + b).store(&mut sums, 0);
            (a * b).store(&mut products, 0);
            let equal = W::bits(W::equal(a, b));
            out.extend((0..W::LANES).map(|lane| (truncated[lane], equal >> lane & 1 == 1, sums[lane], products[lane])));
            k += W::LANES;
        }
        out
    }

    proptest! {
        /// Integer lanes give what one `u32` gives: `as u32` for values in `0..2^31`, exact
        /// equality (also of indices past 2^24, which an `f32` cannot tell apart), and wrapping
        /// sums and products, in every lane type this CPU runs.
        #[test]
        fn integer_lanes_are_exact(
            raw in prop::collection::vec((0.0f32..2_147_483_520.0, any::<u32>(), 0u8..3), 0..80),
        ) {
            let values: Vec<f32> = raw.iter().map(|&(v, ..)| v).collect();
            let a: Vec<u32> = raw.iter().map(|&(_, a, _)| a).collect();
            // Equal, one apart (near 2^24 too), or unrelated.
            let b: Vec<u32> = raw.iter().map(|&(v, a, kind)| match kind {
                0 => a,
                1 => a ^ 1,
                _ => v as u32,
            }).collect();
            let expected: Vec<_> = (0..raw.len())
                .map(|k| (values[k] as u32, a[k] == b[k], a[k].wrapping_add(b[k]), a[k].wrapping_mul(b[k])))
                .collect();
            let ops = || IntegerOps { values: &values, a: &a, b: &b };
            let widest = run_in_widest_lanes(ops());
            prop_assert_eq!(&widest[..], &expected[..widest.len()]);
            let portable = ops().run::<Lanes<8>>();
            prop_assert_eq!(&portable[..], &expected[..portable.len()]);
            let near_2_24: Vec<u32> = a.iter().map(|&a| (1 << 24) + (a & 3)).collect();
            let one_apart: Vec<u32> = near_2_24.iter().map(|&a| a ^ 1).collect();
            let apart = IntegerOps { values: &values, a: &near_2_24, b: &one_apart };
            prop_assert!(run_in_widest_lanes(apart).iter().all(|&(_, equal, ..)| !equal));
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2, checked just above.
                let avx2 = unsafe { x86::run_avx2(ops()) };
                prop_assert_eq!(&avx2[..], &expected[..avx2.len()]);
            }
        }
    }
}
