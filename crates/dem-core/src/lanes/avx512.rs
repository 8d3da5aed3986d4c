//! The AVX-512 lane backend: one 512-bit register per lane value, one instruction per
//! operation.

use super::backend::{checked_pairs, Backend, PAIRS_ARE_WORDS};
use super::{Simd, LANES};
use std::arch::x86_64::*;

/// Proof that this CPU has AVX-512 (F and VL); every AVX-512 lane value is made through one.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Avx512(());

impl Avx512 {
    /// The token when the CPU has AVX-512 (F, VL), nothing otherwise.
    #[inline]
    pub fn detect() -> Option<Avx512> {
        use std::arch::is_x86_feature_detected as has;
        (has!("avx512f") && has!("avx512vl")).then_some(Avx512(()))
    }
}

impl Simd for Avx512 {}

/// Eight i64 as a register (the permutations' indices).
#[inline(always)]
fn pick(at: [i64; LANES]) -> __m512i {
    // SAFETY: AVX-512F (every caller holds the token); the load reads the 8 values of `at`.
    unsafe { _mm512_loadu_si512(at.as_ptr().cast()) }
}

/// Element `STRIDE * at[l] + offset` of the f64 at `base`, in lane `l`.
///
/// # Safety
/// AVX-512F; every element read lies inside one allocation starting at `base`, and
/// `STRIDE * at[l] + offset` fits in i32.
#[inline(always)]
unsafe fn strided<const STRIDE: u32>(base: *const f64, at: __m256i, offset: u32) -> __m512d {
    unsafe {
        let at = _mm256_mullo_epi32(at, _mm256_set1_epi32(STRIDE as i32));
        let at = _mm256_add_epi32(at, _mm256_set1_epi32(offset as i32));
        _mm512_i32gather_pd::<8>(at, base)
    }
}

// SAFETY (every method): the token exists, so the CPU has AVX-512F and VL.
impl Backend for Avx512 {
    type Reg = __m512d;
    type Idx = __m256i;
    type Bits = u8;

    #[inline(always)]
    fn set1(self, v: f64) -> __m512d {
        unsafe { _mm512_set1_pd(v) }
    }
    #[inline(always)]
    fn load8(self, a: &[f64; LANES]) -> __m512d {
        // The load reads the 8 values of `a`.
        unsafe { _mm512_loadu_pd(a.as_ptr()) }
    }
    #[inline(always)]
    fn store8(self, r: __m512d, a: &mut [f64; LANES]) {
        // The store writes the 8 values of `a`.
        unsafe { _mm512_storeu_pd(a.as_mut_ptr(), r) }
    }
    #[inline(always)]
    fn add(self, a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_add_pd(a, b) }
    }
    #[inline(always)]
    fn sub(self, a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_sub_pd(a, b) }
    }
    #[inline(always)]
    fn mul(self, a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_mul_pd(a, b) }
    }
    #[inline(always)]
    fn div(self, a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_div_pd(a, b) }
    }
    #[inline(always)]
    fn sqrt(self, a: __m512d) -> __m512d {
        unsafe { _mm512_sqrt_pd(a) }
    }
    #[inline(always)]
    fn neg(self, a: __m512d) -> __m512d {
        unsafe { _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(a), _mm512_set1_epi64(i64::MIN))) }
    }
    #[inline(always)]
    fn max_or_second(self, a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_max_pd(a, b) }
    }
    #[inline(always)]
    fn min_or_second(self, a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_min_pd(a, b) }
    }
    #[inline(always)]
    fn cmp<const P: i32>(self, a: __m512d, b: __m512d) -> u8 {
        unsafe { _mm512_cmp_pd_mask::<P>(a, b) }
    }
    #[inline(always)]
    fn blend(self, m: u8, no: __m512d, yes: __m512d) -> __m512d {
        unsafe { _mm512_mask_blend_pd(m, no, yes) }
    }
    #[inline(always)]
    fn bits_from_u8(self, m: u8) -> u8 {
        m
    }
    #[inline(always)]
    fn bits_to_u8(self, m: u8) -> u8 {
        m
    }
    #[inline(always)]
    fn bits_and(self, a: u8, b: u8) -> u8 {
        a & b
    }
    #[inline(always)]
    fn bits_or(self, a: u8, b: u8) -> u8 {
        a | b
    }
    #[inline(always)]
    fn bits_not(self, a: u8) -> u8 {
        !a
    }
    #[inline(always)]
    fn load_idx(self, at: [u32; LANES]) -> __m256i {
        // The load reads the 8 values of `at`.
        unsafe { _mm256_loadu_si256(at.as_ptr().cast()) }
    }
    #[inline(always)]
    fn pairs_idx(self, pairs: &[(u32, u32); LANES], len: usize) -> Option<(__m256i, __m256i, u32)> {
        if !PAIRS_ARE_WORDS {
            return checked_pairs(self, pairs, len);
        }
        // The load reads the 64 bytes of `pairs`, whose pair l is word 2l (first) and word
        // 2l + 1 (second).
        unsafe {
            let both = _mm512_loadu_si512(pairs.as_ptr().cast());
            let largest = _mm512_reduce_max_epu32(both);
            let first = _mm512_cvtepi64_epi32(both);
            let second = _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(both));
            ((largest as usize) < len).then_some((first, second, largest))
        }
    }
    #[inline(always)]
    unsafe fn gather(self, base: *const f64, at: __m256i) -> __m512d {
        // Within the caller's bounds (the contract).
        unsafe { strided::<1>(base, at, 0) }
    }
    #[inline(always)]
    unsafe fn gather_rows2(self, base: *const f64, at: __m256i) -> [__m512d; 2] {
        // Within the caller's bounds (the contract).
        unsafe { [strided::<2>(base, at, 0), strided::<2>(base, at, 1)] }
    }
    #[inline(always)]
    unsafe fn gather_rows3(self, base: *const f64, at: __m256i) -> [__m512d; 3] {
        // Within the caller's bounds (the contract).
        unsafe {
            [
                strided::<3>(base, at, 0),
                strided::<3>(base, at, 1),
                strided::<3>(base, at, 2),
            ]
        }
    }
    #[inline(always)]
    fn columns2(self, rows: &[f64; 2 * LANES]) -> [__m512d; 2] {
        // The loads read the 16 values of `rows`. Positions 0..8 of an index pick from the
        // first register, 8..16 from the second.
        unsafe {
            let (a, b) = (
                _mm512_loadu_pd(rows.as_ptr()),
                _mm512_loadu_pd(rows.as_ptr().add(LANES)),
            );
            let x = _mm512_permutex2var_pd(a, pick([0, 2, 4, 6, 8, 10, 12, 14]), b);
            let y = _mm512_permutex2var_pd(a, pick([1, 3, 5, 7, 9, 11, 13, 15]), b);
            [x, y]
        }
    }
    #[inline(always)]
    fn columns3(self, rows: &[f64; 3 * LANES]) -> [__m512d; 3] {
        // The loads read the 24 values of `rows`. The first two registers give the lanes
        // below 16, the third the rest.
        unsafe {
            let part = |p: usize| _mm512_loadu_pd(rows.as_ptr().add(LANES * p));
            let (a, b, c) = (part(0), part(1), part(2));
            let x = _mm512_permutex2var_pd(a, pick([0, 3, 6, 9, 12, 15, 0, 0]), b);
            let x = _mm512_permutex2var_pd(x, pick([0, 1, 2, 3, 4, 5, 10, 13]), c);
            let y = _mm512_permutex2var_pd(a, pick([1, 4, 7, 10, 13, 0, 0, 0]), b);
            let y = _mm512_permutex2var_pd(y, pick([0, 1, 2, 3, 4, 8, 11, 14]), c);
            let z = _mm512_permutex2var_pd(a, pick([2, 5, 8, 11, 14, 0, 0, 0]), b);
            let z = _mm512_permutex2var_pd(z, pick([0, 1, 2, 3, 4, 9, 12, 15]), c);
            [x, y, z]
        }
    }
    #[inline(always)]
    fn rows2(self, [x, y]: [__m512d; 2], rows: &mut [f64; 2 * LANES]) {
        // The stores write the 16 values of `rows`.
        unsafe {
            let base = rows.as_mut_ptr();
            _mm512_storeu_pd(base, _mm512_permutex2var_pd(x, pick([0, 8, 1, 9, 2, 10, 3, 11]), y));
            _mm512_storeu_pd(
                base.add(LANES),
                _mm512_permutex2var_pd(x, pick([4, 12, 5, 13, 6, 14, 7, 15]), y),
            );
        }
    }
    #[inline(always)]
    fn rows3(self, [x, y, z]: [__m512d; 3], rows: &mut [f64; 3 * LANES]) {
        // The stores write the 24 values of `rows`: x and y first (the first register picks
        // from x at 0..8, y at 8..16), then z into the places left (z at 8..16 of the second
        // pick).
        unsafe {
            let base = rows.as_mut_ptr();
            let put = |p: usize, v: __m512d| _mm512_storeu_pd(base.add(LANES * p), v);
            let a = _mm512_permutex2var_pd(x, pick([0, 8, 0, 1, 9, 0, 2, 10]), y);
            put(0, _mm512_permutex2var_pd(a, pick([0, 1, 8, 3, 4, 9, 6, 7]), z));
            let b = _mm512_permutex2var_pd(x, pick([0, 3, 11, 0, 4, 12, 0, 5]), y);
            put(1, _mm512_permutex2var_pd(b, pick([10, 1, 2, 11, 4, 5, 12, 7]), z));
            let c = _mm512_permutex2var_pd(x, pick([13, 0, 6, 14, 0, 7, 15, 0]), y);
            put(2, _mm512_permutex2var_pd(c, pick([0, 13, 2, 3, 14, 5, 6, 15]), z));
        }
    }
}
