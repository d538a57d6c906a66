//! Vector registers of x86-64: 16 lanes with AVX-512, 8 with AVX2. The lane types are private to
//! this module and reached only through [`run_avx512`](x86::run_avx512) and
//! [`run_avx2`](x86::run_avx2), which [`run_in_widest_lanes`] calls only after checking the CPU:
//! that is what makes their intrinsics safe to execute.

use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

use super::{Integer, LaneKernel, Real};

/// `kernel` compiled for AVX-512: its `run` and the lane operations are `#[inline(always)]`,
/// so they are compiled here with the feature (were one not inlined, it would still only be
/// reached from here, after the check, only slower).
#[target_feature(enable = "avx512f")]
pub(crate) fn run_avx512<K: LaneKernel>(kernel: K) -> K::Output {
    kernel.run::<F32x16>()
}

/// `kernel` compiled for AVX2.
#[target_feature(enable = "avx2")]
pub(crate) fn run_avx2<K: LaneKernel>(kernel: K) -> K::Output {
    kernel.run::<F32x8>()
}

/// 16 lanes in an AVX-512 register.
#[derive(Clone, Copy, Debug)]
struct F32x16(__m512);

/// 8 lanes in an AVX register.
#[derive(Clone, Copy, Debug)]
struct F32x8(__m256);

/// 16 `u32` lanes in an AVX-512 register.
#[derive(Clone, Copy, Debug)]
struct U32x16(__m512i);

/// 8 `u32` lanes in an AVX register.
#[derive(Clone, Copy, Debug)]
struct U32x8(__m256i);

/// Wrapping `+` and `*` of integer lanes, and their loads and stores.
macro_rules! integer_ops {
    ($t:ident, $lanes:literal, $add:ident, $mul:ident, $set1:ident, $load:ident, $store:ident) => {
        impl Add for $t {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                // SAFETY: reachable only after the CPU was checked for the feature (module docs).
                Self(unsafe { $add(self.0, o.0) })
            }
        }
        impl Mul for $t {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                // SAFETY: as above.
                Self(unsafe { $mul(self.0, o.0) })
            }
        }
        // SAFETY (every `unsafe` below): as above; loads and stores go through a bounds-checked
        // slice of exactly the lanes' length, or the caller's promise.
        impl Integer for $t {
            #[inline(always)]
            fn splat(v: u32) -> Self {
                Self(unsafe { $set1(v as i32) })
            }
            #[inline(always)]
            fn load(values: &[u32], start: usize) -> Self {
                let lanes = &values[start..start + $lanes];
                Self(unsafe { $load(lanes.as_ptr().cast()) })
            }
            #[inline(always)]
            fn store(self, values: &mut [u32], start: usize) {
                let lanes = &mut values[start..start + $lanes];
                unsafe { $store(lanes.as_mut_ptr().cast(), self.0) }
            }
            #[inline(always)]
            unsafe fn load_unchecked(values: &[u32], start: usize) -> Self {
                debug_assert!(
                    start + $lanes <= values.len(),
                    "lanes {start}.. of {}",
                    values.len()
                );
                // SAFETY: the caller keeps `start + lanes` within `values`.
                Self(unsafe { $load(values.as_ptr().add(start).cast()) })
            }
        }
    };
}
integer_ops!(
    U32x16,
    16,
    _mm512_add_epi32,
    _mm512_mullo_epi32,
    _mm512_set1_epi32,
    _mm512_loadu_si512,
    _mm512_storeu_si512
);
integer_ops!(
    U32x8,
    8,
    _mm256_add_epi32,
    _mm256_mullo_epi32,
    _mm256_set1_epi32,
    _mm256_loadu_si256,
    _mm256_storeu_si256
);

macro_rules! ops {
    ($t:ident, $add:ident, $sub:ident, $mul:ident, $div:ident) => {
        impl Add for $t {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                // SAFETY: reachable only through `run_avx512`/`run_avx2`, which are called
                // only after the CPU was checked for the feature (module docs).
                Self(unsafe { $add(self.0, o.0) })
            }
        }
        impl Sub for $t {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                // SAFETY: as above.
                Self(unsafe { $sub(self.0, o.0) })
            }
        }
        impl Mul for $t {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                // SAFETY: as above.
                Self(unsafe { $mul(self.0, o.0) })
            }
        }
        impl Div for $t {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                // SAFETY: as above.
                Self(unsafe { $div(self.0, o.0) })
            }
        }
    };
}
ops!(F32x16, _mm512_add_ps, _mm512_sub_ps, _mm512_mul_ps, _mm512_div_ps);

// Negation flips the sign bit, as `-x` does on one `f32` (subtracting from zero would not
// for a zero).
impl Neg for F32x16 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: as above.
        Self(unsafe {
            _mm512_castsi512_ps(_mm512_xor_si512(
                _mm512_castps_si512(self.0),
                _mm512_set1_epi32(i32::MIN),
            ))
        })
    }
}

impl Neg for F32x8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: as above.
        Self(unsafe { _mm256_xor_ps(self.0, _mm256_set1_ps(-0.0)) })
    }
}
ops!(F32x8, _mm256_add_ps, _mm256_sub_ps, _mm256_mul_ps, _mm256_div_ps);

// SAFETY (every `unsafe` below): reachable only through `run_avx512`/`run_avx2`, called only
// after the CPU was checked for the feature; loads and stores go through a bounds-checked
// slice of exactly the lanes' length.
impl Real for F32x16 {
    type Mask = __mmask16;
    type Int = U32x16;
    const LANES: usize = 16;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Self(unsafe { _mm512_set1_ps(v) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Self(unsafe { _mm512_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn truncate(self) -> U32x16 {
        U32x16(unsafe { _mm512_cvttps_epi32(self.0) })
    }
    #[inline(always)]
    fn equal(a: U32x16, b: U32x16) -> __mmask16 {
        unsafe { _mm512_cmpeq_epi32_mask(a.0, b.0) }
    }
    #[inline(always)]
    fn le(self, other: Self) -> __mmask16 {
        unsafe { _mm512_cmp_ps_mask::<_CMP_LE_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn ge(self, other: Self) -> __mmask16 {
        unsafe { _mm512_cmp_ps_mask::<_CMP_GE_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn lt(self, other: Self) -> __mmask16 {
        unsafe { _mm512_cmp_ps_mask::<_CMP_LT_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Self(unsafe { _mm512_abs_ps(self.0) })
    }
    #[inline(always)]
    fn and_not(a: __mmask16, b: __mmask16) -> __mmask16 {
        a & !b
    }
    #[inline(always)]
    fn and(a: __mmask16, b: __mmask16) -> __mmask16 {
        a & b
    }
    #[inline(always)]
    fn or(a: __mmask16, b: __mmask16) -> __mmask16 {
        a | b
    }
    #[inline(always)]
    fn bits(mask: __mmask16) -> u32 {
        mask as u32
    }
    #[inline(always)]
    fn select(mask: __mmask16, a: Self, b: Self) -> Self {
        Self(unsafe { _mm512_mask_blend_ps(mask, b.0, a.0) })
    }
    #[inline(always)]
    fn defined(self) -> __mmask16 {
        unsafe { _mm512_cmp_ps_mask::<_CMP_ORD_Q>(self.0, self.0) }
    }
    #[inline(always)]
    fn any(mask: __mmask16) -> bool {
        mask != 0
    }
    #[inline(always)]
    fn min_lane(self) -> f32 {
        unsafe { _mm512_reduce_min_ps(self.0) }
    }
    #[inline(always)]
    fn max_lane(self) -> f32 {
        unsafe { _mm512_reduce_max_ps(self.0) }
    }
    #[inline(always)]
    fn load(values: &[f32], start: usize) -> Self {
        let lanes = &values[start..start + 16];
        Self(unsafe { _mm512_loadu_ps(lanes.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, values: &mut [f32], start: usize) {
        let lanes = &mut values[start..start + 16];
        unsafe { _mm512_storeu_ps(lanes.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    unsafe fn load_unchecked(values: &[f32], start: usize) -> Self {
        debug_assert!(start + 16 <= values.len(), "lanes {start}.. of {}", values.len());
        // SAFETY: the caller keeps `start + 16` within `values`.
        Self(unsafe { _mm512_loadu_ps(values.as_ptr().add(start)) })
    }
    #[inline(always)]
    unsafe fn store_unchecked(self, values: &mut [f32], start: usize) {
        debug_assert!(start + 16 <= values.len(), "lanes {start}.. of {}", values.len());
        // SAFETY: the caller keeps `start + 16` within `values`.
        unsafe { _mm512_storeu_ps(values.as_mut_ptr().add(start), self.0) }
    }
    #[inline(always)]
    unsafe fn gather_unchecked(values: &[f32], indices: &[u32], start: usize) -> Self {
        debug_assert!(start + 16 <= indices.len(), "lanes {start}.. of {}", indices.len());
        // SAFETY: the caller keeps the 16 indices within `indices` and each below
        // `values.len()`, so every lane loads an element of `values` (scale 4: f32s).
        unsafe {
            let at = _mm512_loadu_si512(indices.as_ptr().add(start).cast());
            Self(_mm512_i32gather_ps::<4>(at, values.as_ptr()))
        }
    }
}

impl Real for F32x8 {
    type Mask = __m256;
    type Int = U32x8;
    const LANES: usize = 8;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Self(unsafe { _mm256_set1_ps(v) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Self(unsafe { _mm256_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn truncate(self) -> U32x8 {
        U32x8(unsafe { _mm256_cvttps_epi32(self.0) })
    }
    #[inline(always)]
    fn equal(a: U32x8, b: U32x8) -> __m256 {
        unsafe { _mm256_castsi256_ps(_mm256_cmpeq_epi32(a.0, b.0)) }
    }
    #[inline(always)]
    fn le(self, other: Self) -> __m256 {
        unsafe { _mm256_cmp_ps::<_CMP_LE_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn ge(self, other: Self) -> __m256 {
        unsafe { _mm256_cmp_ps::<_CMP_GE_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn lt(self, other: Self) -> __m256 {
        unsafe { _mm256_cmp_ps::<_CMP_LT_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Self(unsafe { _mm256_andnot_ps(_mm256_set1_ps(-0.0), self.0) })
    }
    #[inline(always)]
    fn and_not(a: __m256, b: __m256) -> __m256 {
        unsafe { _mm256_andnot_ps(b, a) }
    }
    #[inline(always)]
    fn and(a: __m256, b: __m256) -> __m256 {
        unsafe { _mm256_and_ps(a, b) }
    }
    #[inline(always)]
    fn or(a: __m256, b: __m256) -> __m256 {
        unsafe { _mm256_or_ps(a, b) }
    }
    #[inline(always)]
    fn bits(mask: __m256) -> u32 {
        unsafe { _mm256_movemask_ps(mask) as u32 }
    }
    #[inline(always)]
    fn select(mask: __m256, a: Self, b: Self) -> Self {
        Self(unsafe { _mm256_blendv_ps(b.0, a.0, mask) })
    }
    #[inline(always)]
    fn defined(self) -> __m256 {
        unsafe { _mm256_cmp_ps::<_CMP_ORD_Q>(self.0, self.0) }
    }
    #[inline(always)]
    fn any(mask: __m256) -> bool {
        unsafe { _mm256_movemask_ps(mask) != 0 }
    }
    #[inline(always)]
    fn min_lane(self) -> f32 {
        let mut lanes = [0.0; 8];
        self.store(&mut lanes, 0);
        lanes.into_iter().fold(f32::INFINITY, f32::min)
    }
    #[inline(always)]
    fn max_lane(self) -> f32 {
        let mut lanes = [0.0; 8];
        self.store(&mut lanes, 0);
        lanes.into_iter().fold(f32::NEG_INFINITY, f32::max)
    }
    #[inline(always)]
    fn load(values: &[f32], start: usize) -> Self {
        let lanes = &values[start..start + 8];
        Self(unsafe { _mm256_loadu_ps(lanes.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, values: &mut [f32], start: usize) {
        let lanes = &mut values[start..start + 8];
        unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    unsafe fn load_unchecked(values: &[f32], start: usize) -> Self {
        debug_assert!(start + 8 <= values.len(), "lanes {start}.. of {}", values.len());
        // SAFETY: the caller keeps `start + 8` within `values`.
        Self(unsafe { _mm256_loadu_ps(values.as_ptr().add(start)) })
    }
    #[inline(always)]
    unsafe fn store_unchecked(self, values: &mut [f32], start: usize) {
        debug_assert!(start + 8 <= values.len(), "lanes {start}.. of {}", values.len());
        // SAFETY: the caller keeps `start + 8` within `values`.
        unsafe { _mm256_storeu_ps(values.as_mut_ptr().add(start), self.0) }
    }
    #[inline(always)]
    unsafe fn gather_unchecked(values: &[f32], indices: &[u32], start: usize) -> Self {
        debug_assert!(start + 8 <= indices.len(), "lanes {start}.. of {}", indices.len());
        // SAFETY: as for 16 lanes, with 8.
        unsafe {
            let at = _mm256_loadu_si256(indices.as_ptr().add(start).cast());
            Self(_mm256_i32gather_ps::<4>(values.as_ptr(), at))
        }
    }
}
