//! Arithmetic on one value or on a row of lanes, so that each formula is written once and runs
//! either on one point or on several side by side (vectorised).
//!
//! Every lane operation is the same IEEE operation as its scalar counterpart (`+ - * /`, `sqrt`,
//! no fused multiply-add), so a formula gives the same bits in a lane as it does alone: the wide
//! path and the one-point path of an architecture agree to the bit.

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

impl Real for f32 {
    type Mask = bool;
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

/// Vector registers of x86-64: 16 lanes with AVX-512, 8 with AVX2. The lane types are private to
/// this module and reached only through [`run_avx512`](x86::run_avx512) and
/// [`run_avx2`](x86::run_avx2), which [`run_in_widest_lanes`] calls only after checking the CPU:
/// that is what makes their intrinsics safe to execute.
#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    use super::{LaneKernel, Real};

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
}
