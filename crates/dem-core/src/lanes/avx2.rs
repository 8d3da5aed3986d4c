//! The AVX2 lane backend, for CPUs without AVX-512: a lane value is two 256-bit registers
//! (lanes 0-3 and 4-7), every operation two instructions. A mask is the comparisons' two
//! result registers (all ones in a lane that is set), which the selections take as they are;
//! it becomes eight bits (`movmsk`) only where a kernel tests lanes one by one. (Packing every
//! comparison to bits and unpacking it again for each selection cost about 60 instructions a
//! batch of eight contacts in 3D.)

use super::backend::{checked_pairs, Backend, PAIRS_ARE_WORDS};
use super::{Simd, LANES};
use std::arch::x86_64::*;

/// Proof that this CPU has AVX2; every AVX2 lane value is made through one.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Avx2(());

impl Avx2 {
    /// The token when the CPU has AVX2, nothing otherwise.
    #[inline]
    pub fn detect() -> Option<Avx2> {
        std::arch::is_x86_feature_detected!("avx2").then_some(Avx2(()))
    }
}

impl Simd for Avx2 {}

/// Lanes 0-3 and 4-7.
type Pair = [__m256d; 2];

// No closures around intrinsics here: a closure is a function of its own, compiled without
// the kernel's target features, so the intrinsics in it would not be inlined.

/// An intrinsic on both halves (of one operand or of two).
macro_rules! halves {
    ($f:ident, $a:expr) => {{
        let a = $a;
        [$f(a[0]), $f(a[1])]
    }};
    ($f:ident, $a:expr, $b:expr) => {{
        let (a, b) = ($a, $b);
        [$f(a[0], b[0]), $f(a[1], b[1])]
    }};
}

/// Lanes 0-1 from `a` and `b`, 2-3 from `c` and `d` (one f64 at each).
///
/// # Safety
/// AVX2; one f64 readable at each pointer.
#[inline(always)]
unsafe fn four(a: *const f64, b: *const f64, c: *const f64, d: *const f64) -> __m256d {
    unsafe {
        let lo = _mm_loadh_pd(_mm_load_sd(a), b);
        let hi = _mm_loadh_pd(_mm_load_sd(c), d);
        _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(lo), hi)
    }
}

/// x, y and z of the rows of three f64 at `a`, `b`, `c` and `d`, as columns.
///
/// # Safety
/// AVX2; three f64 readable at each pointer.
#[inline(always)]
unsafe fn xyz_of_4(a: *const f64, b: *const f64, c: *const f64, d: *const f64) -> [__m256d; 3] {
    unsafe {
        let [x, y] = xy_of_4(a, b, c, d);
        [x, y, four(a.add(2), b.add(2), c.add(2), d.add(2))]
    }
}

/// The register mask of four lanes whose flags are the bits of `m` at `bits` (all ones where
/// set).
#[inline(always)]
fn lane_mask(m: u8, bits: [i64; 4]) -> __m256d {
    // SAFETY: AVX2 (every caller holds the token).
    unsafe {
        let bits = _mm256_setr_epi64x(bits[0], bits[1], bits[2], bits[3]);
        let set = _mm256_and_si256(_mm256_set1_epi64x(i64::from(m)), bits);
        _mm256_castsi256_pd(_mm256_cmpeq_epi64(set, bits))
    }
}

/// The first two f64 at `a`, `b`, `c` and `d` (rows 0 to 3) as columns `[x0..x3]`,
/// `[y0..y3]`: rows 0 and 2 in one register, 1 and 3 in another, then their low and high
/// elements paired.
///
/// # Safety
/// AVX2; two f64 readable at each pointer.
#[inline(always)]
unsafe fn xy_of_4(a: *const f64, b: *const f64, c: *const f64, d: *const f64) -> [__m256d; 2] {
    unsafe {
        let even = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_loadu_pd(a)), _mm_loadu_pd(c));
        let odd = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_loadu_pd(b)), _mm_loadu_pd(d));
        [_mm256_unpacklo_pd(even, odd), _mm256_unpackhi_pd(even, odd)]
    }
}

/// Four 2-component rows `[x0 y0 x1 y1]`, `[x2 y2 x3 y3]` as columns `[x0..x3]`, `[y0..y3]`.
#[inline(always)]
fn columns2_of_4(r0: __m256d, r1: __m256d) -> [__m256d; 2] {
    // SAFETY: AVX2 (every caller holds the token).
    unsafe {
        // [x0 x2 x1 x3] and [y0 y2 y1 y3], then the middle lanes swapped.
        let x = _mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_unpacklo_pd(r0, r1));
        let y = _mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_unpackhi_pd(r0, r1));
        [x, y]
    }
}

/// The inverse of [`columns2_of_4`].
#[inline(always)]
fn rows2_of_4(x: __m256d, y: __m256d) -> [__m256d; 2] {
    // SAFETY: AVX2 (every caller holds the token).
    unsafe {
        // [x0 y0 x2 y2] and [x1 y1 x3 y3], then their low and high halves paired.
        let (lo, hi) = (_mm256_unpacklo_pd(x, y), _mm256_unpackhi_pd(x, y));
        [
            _mm256_permute2f128_pd::<0x20>(lo, hi),
            _mm256_permute2f128_pd::<0x31>(lo, hi),
        ]
    }
}

/// Four 3-component rows `[x0 y0 z0 x1]`, `[y1 z1 x2 y2]`, `[z2 x3 y3 z3]` as columns.
#[inline(always)]
fn columns3_of_4(r0: __m256d, r1: __m256d, r2: __m256d) -> [__m256d; 3] {
    // SAFETY: AVX2 (every caller holds the token).
    unsafe {
        let t0 = _mm256_blend_pd::<0b1100>(r0, r1); // [x0 y0 | x2 y2]
        let t1 = _mm256_permute2f128_pd::<0x21>(r0, r2); // [z0 x1 | z2 x3]
        let t2 = _mm256_blend_pd::<0b1100>(r1, r2); // [y1 z1 | y3 z3]
        [
            _mm256_shuffle_pd::<0b1010>(t0, t1),
            _mm256_shuffle_pd::<0b0101>(t0, t2),
            _mm256_shuffle_pd::<0b1010>(t1, t2),
        ]
    }
}

/// The inverse of [`columns3_of_4`].
#[inline(always)]
fn rows3_of_4(x: __m256d, y: __m256d, z: __m256d) -> [__m256d; 3] {
    // SAFETY: AVX2 (every caller holds the token).
    unsafe {
        let t0 = _mm256_shuffle_pd::<0b0000>(x, y); // [x0 y0 | x2 y2]
        let t1 = _mm256_shuffle_pd::<0b1010>(z, x); // [z0 x1 | z2 x3]
        let t2 = _mm256_shuffle_pd::<0b1111>(y, z); // [y1 z1 | y3 z3]
        [
            _mm256_permute2f128_pd::<0x20>(t0, t1),
            _mm256_blend_pd::<0b1100>(t2, t0),
            _mm256_permute2f128_pd::<0x31>(t1, t2),
        ]
    }
}

// SAFETY (every method): the token exists, so the CPU has AVX2 (and AVX).
impl Backend for Avx2 {
    type Reg = Pair;
    type Idx = [u32; LANES];
    type Bits = Pair;

    #[inline(always)]
    fn set1(self, v: f64) -> Pair {
        let r = unsafe { _mm256_set1_pd(v) };
        [r, r]
    }
    #[inline(always)]
    fn load8(self, a: &[f64; LANES]) -> Pair {
        // The loads read the 8 values of `a`.
        unsafe { [_mm256_loadu_pd(a.as_ptr()), _mm256_loadu_pd(a.as_ptr().add(4))] }
    }
    #[inline(always)]
    fn store8(self, r: Pair, a: &mut [f64; LANES]) {
        // The stores write the 8 values of `a`.
        unsafe {
            _mm256_storeu_pd(a.as_mut_ptr(), r[0]);
            _mm256_storeu_pd(a.as_mut_ptr().add(4), r[1]);
        }
    }
    #[inline(always)]
    fn add(self, a: Pair, b: Pair) -> Pair {
        unsafe { halves!(_mm256_add_pd, a, b) }
    }
    #[inline(always)]
    fn sub(self, a: Pair, b: Pair) -> Pair {
        unsafe { halves!(_mm256_sub_pd, a, b) }
    }
    #[inline(always)]
    fn mul(self, a: Pair, b: Pair) -> Pair {
        unsafe { halves!(_mm256_mul_pd, a, b) }
    }
    #[inline(always)]
    fn div(self, a: Pair, b: Pair) -> Pair {
        unsafe { halves!(_mm256_div_pd, a, b) }
    }
    #[inline(always)]
    fn sqrt(self, a: Pair) -> Pair {
        unsafe { halves!(_mm256_sqrt_pd, a) }
    }
    #[inline(always)]
    fn neg(self, a: Pair) -> Pair {
        unsafe {
            let sign = _mm256_set1_pd(-0.0);
            [_mm256_xor_pd(a[0], sign), _mm256_xor_pd(a[1], sign)]
        }
    }
    #[inline(always)]
    fn max_or_second(self, a: Pair, b: Pair) -> Pair {
        unsafe { halves!(_mm256_max_pd, a, b) }
    }
    #[inline(always)]
    fn min_or_second(self, a: Pair, b: Pair) -> Pair {
        unsafe { halves!(_mm256_min_pd, a, b) }
    }
    #[inline(always)]
    fn cmp<const P: i32>(self, a: Pair, b: Pair) -> Pair {
        unsafe { [_mm256_cmp_pd::<P>(a[0], b[0]), _mm256_cmp_pd::<P>(a[1], b[1])] }
    }
    #[inline(always)]
    fn blend(self, m: Pair, no: Pair, yes: Pair) -> Pair {
        unsafe {
            [
                _mm256_blendv_pd(no[0], yes[0], m[0]),
                _mm256_blendv_pd(no[1], yes[1], m[1]),
            ]
        }
    }
    #[inline(always)]
    fn bits_from_u8(self, m: u8) -> Pair {
        [lane_mask(m, [1, 2, 4, 8]), lane_mask(m, [16, 32, 64, 128])]
    }
    #[inline(always)]
    fn bits_to_u8(self, m: Pair) -> u8 {
        unsafe { (_mm256_movemask_pd(m[0]) | _mm256_movemask_pd(m[1]) << 4) as u8 }
    }
    #[inline(always)]
    fn bits_and(self, a: Pair, b: Pair) -> Pair {
        unsafe { halves!(_mm256_and_pd, a, b) }
    }
    #[inline(always)]
    fn bits_or(self, a: Pair, b: Pair) -> Pair {
        unsafe { halves!(_mm256_or_pd, a, b) }
    }
    #[inline(always)]
    fn bits_not(self, a: Pair) -> Pair {
        unsafe {
            let ones = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
            [_mm256_xor_pd(a[0], ones), _mm256_xor_pd(a[1], ones)]
        }
    }
    #[inline(always)]
    fn load_idx(self, at: [u32; LANES]) -> [u32; LANES] {
        at
    }
    #[inline(always)]
    fn pairs_idx(self, pairs: &[(u32, u32); LANES], len: usize) -> Option<([u32; LANES], [u32; LANES], u32)> {
        if !PAIRS_ARE_WORDS {
            return checked_pairs(self, pairs, len);
        }
        // The largest of the sixteen indices, in registers: two loads of the 64 bytes of
        // `pairs` (words 2l and 2l + 1 are pair l's), then halving maxima.
        // SAFETY: AVX2 (the token); the loads read within `pairs`.
        let largest = unsafe {
            let at = pairs.as_ptr().cast::<__m256i>();
            let m = _mm256_max_epu32(_mm256_loadu_si256(at), _mm256_loadu_si256(at.add(1)));
            let m = _mm_max_epu32(_mm256_castsi256_si128(m), _mm256_extracti128_si256::<1>(m));
            let m = _mm_max_epu32(m, _mm_shuffle_epi32::<0b01_00_11_10>(m));
            let m = _mm_max_epu32(m, _mm_shuffle_epi32::<0b10_11_00_01>(m));
            _mm_cvtsi128_si32(m) as u32
        };
        ((largest as usize) < len).then(|| (pairs.map(|p| p.0), pairs.map(|p| p.1), largest))
    }
    #[inline(always)]
    unsafe fn gather(self, base: *const f64, at: [u32; LANES]) -> Pair {
        // Within the caller's bounds (the contract): element at[l] for every l.
        unsafe {
            let e = at.map(|i| base.add(i as usize));
            [four(e[0], e[1], e[2], e[3]), four(e[4], e[5], e[6], e[7])]
        }
    }
    #[inline(always)]
    unsafe fn gather_rows2(self, base: *const f64, at: [u32; LANES]) -> [Pair; 2] {
        // Within the caller's bounds (the contract): the two f64 of row at[l].
        unsafe {
            let r = at.map(|i| base.add(2 * i as usize));
            let ([x0, y0], [x1, y1]) = (xy_of_4(r[0], r[1], r[2], r[3]), xy_of_4(r[4], r[5], r[6], r[7]));
            [[x0, x1], [y0, y1]]
        }
    }
    #[inline(always)]
    unsafe fn gather_rows3(self, base: *const f64, at: [u32; LANES]) -> [Pair; 3] {
        // Within the caller's bounds (the contract): the three f64 of row at[l].
        unsafe {
            let r = at.map(|i| base.add(3 * i as usize));
            let [x0, y0, z0] = xyz_of_4(r[0], r[1], r[2], r[3]);
            let [x1, y1, z1] = xyz_of_4(r[4], r[5], r[6], r[7]);
            [[x0, x1], [y0, y1], [z0, z1]]
        }
    }
    #[inline(always)]
    fn columns2(self, rows: &[f64; 2 * LANES]) -> [Pair; 2] {
        // The loads read the 16 values of `rows`.
        let p = rows.as_ptr();
        let mut r = [unsafe { _mm256_setzero_pd() }; 4];
        for (k, r) in r.iter_mut().enumerate() {
            *r = unsafe { _mm256_loadu_pd(p.add(4 * k)) };
        }
        let ([x0, y0], [x1, y1]) = (columns2_of_4(r[0], r[1]), columns2_of_4(r[2], r[3]));
        [[x0, x1], [y0, y1]]
    }
    #[inline(always)]
    fn columns3(self, rows: &[f64; 3 * LANES]) -> [Pair; 3] {
        // The loads read the 24 values of `rows`.
        let p = rows.as_ptr();
        let mut r = [unsafe { _mm256_setzero_pd() }; 6];
        for (k, r) in r.iter_mut().enumerate() {
            *r = unsafe { _mm256_loadu_pd(p.add(4 * k)) };
        }
        let [x0, y0, z0] = columns3_of_4(r[0], r[1], r[2]);
        let [x1, y1, z1] = columns3_of_4(r[3], r[4], r[5]);
        [[x0, x1], [y0, y1], [z0, z1]]
    }
    #[inline(always)]
    fn rows2(self, [x, y]: [Pair; 2], rows: &mut [f64; 2 * LANES]) {
        let [a, b] = rows2_of_4(x[0], y[0]);
        let [c, d] = rows2_of_4(x[1], y[1]);
        // The stores write the 16 values of `rows`.
        unsafe {
            for (p, r) in [a, b, c, d].into_iter().enumerate() {
                _mm256_storeu_pd(rows.as_mut_ptr().add(4 * p), r);
            }
        }
    }
    #[inline(always)]
    fn rows3(self, [x, y, z]: [Pair; 3], rows: &mut [f64; 3 * LANES]) {
        let [a, b, c] = rows3_of_4(x[0], y[0], z[0]);
        let [d, e, f] = rows3_of_4(x[1], y[1], z[1]);
        // The stores write the 24 values of `rows`.
        unsafe {
            for (p, r) in [a, b, c, d, e, f].into_iter().enumerate() {
                _mm256_storeu_pd(rows.as_mut_ptr().add(4 * p), r);
            }
        }
    }
}
