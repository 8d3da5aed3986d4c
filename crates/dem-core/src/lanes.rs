//! Lanes: [`LANES`] values of one quantity side by side, so that a kernel evaluates that many
//! contacts with one instruction per operation.
//!
//! On x86-64 a lane value is one AVX-512 register and every operation one instruction; the
//! lane types can only be made through a [`Simd`] token, which exists only when the CPU has
//! AVX-512 ([`Simd::detect`]), and a kernel using them is compiled for AVX-512 by a
//! `#[target_feature]` function (see dem-contact's kernel). Elsewhere the same types are
//! arrays and [`Simd::detect`] says there is nothing to gain.
//!
//! Every lane is computed with exactly the scalar operation (no fused multiply-add, no
//! reassociation; `sqrt` and division are correctly rounded in both), so lane `l` of a lane
//! computation equals, bit for bit, the scalar computation written in the same order.
//! Branches become [`Mask::select`], which computes both sides and keeps one: a side that is
//! not kept may hold an infinity or a NaN, never one that is kept.

use crate::dim::Vector;
use glam::{DVec2, DVec3};
use std::fmt;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Number of lanes: eight f64, one AVX-512 register.
pub const LANES: usize = 8;

/// Proof that this CPU runs the lane instructions; every lane value is made through one.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Simd(());

impl Simd {
    /// The token when the CPU has AVX-512 (F, VL), nothing otherwise.
    #[inline]
    pub fn detect() -> Option<Simd> {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx512f") && has!("avx512vl") {
                return Some(Simd(()));
            }
        }
        None
    }

    /// `v` in every lane.
    #[inline(always)]
    pub fn splat(self, v: f64) -> F64s {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the token exists, so the CPU has AVX-512F.
        return F64s(unsafe { _mm512_set1_pd(v) });
        #[cfg(not(target_arch = "x86_64"))]
        F64s([v; LANES])
    }

    /// Lane `l` set to `a[l]`.
    #[inline(always)]
    pub fn array(self, a: [f64; LANES]) -> F64s {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX-512F (the token); the load reads the 8 values of `a`.
        return F64s(unsafe { _mm512_loadu_pd(a.as_ptr()) });
        #[cfg(not(target_arch = "x86_64"))]
        F64s(a)
    }

    /// Lane `l` set to `f(l)`.
    #[inline(always)]
    pub fn from_fn(self, f: impl FnMut(usize) -> f64) -> F64s {
        self.array(std::array::from_fn(f))
    }

    /// Lane `l` set when `f(l)`.
    #[inline(always)]
    pub fn mask(self, f: impl FnMut(usize) -> bool) -> Mask {
        let flags: [bool; LANES] = std::array::from_fn(f);
        Mask(flags.iter().enumerate().fold(0, |m, (l, &b)| m | (u8::from(b) << l)))
    }

    /// Indices into a column of `len` entries, checked to lie below `len`.
    ///
    /// # Panics
    /// When an index is `len` or more, or `len` is too long for 32-bit element offsets.
    #[inline(always)]
    pub fn indices(self, at: [u32; LANES], len: usize) -> Indices {
        check_gather_length(len);
        if at.iter().any(|&i| i as usize >= len) {
            outside(&at, len);
        }
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX-512F (the token); the load reads the 8 values of `at`.
        let at = unsafe { _mm256_loadu_si256(at.as_ptr().cast()) };
        Indices { at, below: len }
    }

    /// The first and the second indices of eight pairs, checked as [`Simd::indices`] checks
    /// (read with one load when pairs of u32 are laid out as two words).
    ///
    /// # Panics
    /// As [`Simd::indices`].
    #[inline(always)]
    pub fn pair_indices(self, pairs: &[(u32, u32); LANES], len: usize) -> (Indices, Indices) {
        #[cfg(target_arch = "x86_64")]
        if std::mem::offset_of!((u32, u32), 0) == 0 && std::mem::offset_of!((u32, u32), 1) == 4 {
            check_gather_length(len);
            // SAFETY: AVX-512F and VL (the token); the load reads the 64 bytes of `pairs`,
            // whose pair l is word 2l (first) and word 2l + 1 (second).
            unsafe {
                let both = _mm512_loadu_si512(pairs.as_ptr().cast());
                let first = _mm512_cvtepi64_epi32(both);
                let second = _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(both));
                let bound = _mm256_set1_epi32(len as i32);
                let outside = _mm256_cmpge_epu32_mask(first, bound) | _mm256_cmpge_epu32_mask(second, bound);
                if outside != 0 {
                    self::outside(pairs, len);
                }
                let checked = |at| Indices { at, below: len };
                return (checked(first), checked(second));
            }
        }
        (
            self.indices(pairs.map(|p| p.0), len),
            self.indices(pairs.map(|p| p.1), len),
        )
    }

    /// Asks the CPU to bring the cache line that holds `column[k]` (nothing when `k` is past
    /// the end) into its caches, without waiting for it: a hint that changes no value.
    ///
    /// For the streams a kernel walks in order (pairs, contact states): the hardware's own
    /// prefetcher follows only so many streams at once, and a batch that finds its lines
    /// already there does not stall on memory.
    #[inline(always)]
    pub fn prefetch<T>(self, column: &[T], k: usize) {
        if let Some(entry) = column.get(k) {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: a prefetch reads nothing into the program and never faults; the address
            // is that of an entry of `column` anyway.
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>((entry as *const T).cast());
            }
            #[cfg(not(target_arch = "x86_64"))]
            let _ = entry;
        }
    }
}

// The panics of the checks below are kept out of line: a message formatted in place takes
// the address of what it names, which then lives in memory and is reloaded at every use
// (the indices, at every gather).

/// The panic of a gather from a column shorter than its indices were checked against.
#[cold]
#[inline(never)]
fn gather_outside(rows: usize, below: usize) -> ! {
    panic!("a gather from {rows} rows with indices below {below}")
}

/// The panic of lane indices (or pairs of them) outside their column.
#[cold]
#[inline(never)]
fn outside(indices: &dyn fmt::Debug, len: usize) -> ! {
    panic!("lane indices {indices:?} outside a column of {len}")
}

/// The panic of a column too long for gathers.
#[cold]
#[inline(never)]
fn too_long(len: usize) -> ! {
    panic!("a column of {len} is too long for lane gathers")
}

/// Refuses a column too long for gathers: element offsets (up to three per row) are i32.
#[inline(always)]
fn check_gather_length(len: usize) {
    if len > (i32::MAX / 3) as usize {
        too_long(len);
    }
}

/// One f64 per lane.
#[derive(Copy, Clone)]
pub struct F64s(
    #[cfg(target_arch = "x86_64")] __m512d,
    #[cfg(not(target_arch = "x86_64"))] [f64; LANES],
);

/// One flag per lane (bit `l` for lane `l`); the default has none set.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct Mask(u8);

/// Indices of [`LANES`] entries, checked to lie below a length (see [`Simd::indices`]); a
/// gather with them reads a column at least that long.
#[derive(Copy, Clone, Debug)]
pub struct Indices {
    #[cfg(target_arch = "x86_64")]
    at: __m256i,
    #[cfg(not(target_arch = "x86_64"))]
    at: [u32; LANES],
    below: usize,
}

impl fmt::Debug for F64s {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.to_array().fmt(f)
    }
}

/// An element-wise binary operation: one AVX-512 instruction, or the scalar operation per lane.
macro_rules! binary {
    ($a:expr, $b:expr, $intrinsic:ident, $op:tt) => {{
        #[cfg(target_arch = "x86_64")]
        // SAFETY: a lane value exists only after the AVX-512 check (`Simd`).
        return F64s(unsafe { $intrinsic($a.0, $b.0) });
        #[cfg(not(target_arch = "x86_64"))]
        F64s(std::array::from_fn(|l| $a.0[l] $op $b.0[l]))
    }};
}

/// An element-wise comparison (ordered: false where either side is NaN, as `<` on f64).
macro_rules! compare {
    ($a:expr, $b:expr, $predicate:ident, $op:tt) => {{
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `binary!`.
        return Mask(unsafe { _mm512_cmp_pd_mask::<$predicate>($a.0, $b.0) });
        #[cfg(not(target_arch = "x86_64"))]
        Mask((0..LANES).fold(0, |m, l| m | (u8::from($a.0[l] $op $b.0[l]) << l)))
    }};
}

/// The larger (`>`) or smaller (`<`) of two lane values, the first where the second is NaN:
/// the instruction keeps the second operand where either is NaN or both are zeros, and the
/// selection restores the first where only the second is NaN.
macro_rules! extreme {
    ($a:expr, $b:expr, $intrinsic:ident, $op:tt) => {{
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `binary!`.
        let picked = F64s(unsafe { $intrinsic($a.0, $b.0) });
        #[cfg(not(target_arch = "x86_64"))]
        let picked = F64s(std::array::from_fn(|l| if $a.0[l] $op $b.0[l] { $a.0[l] } else { $b.0[l] }));
        $b.is_nan().select($a, picked)
    }};
}

impl F64s {
    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f64; LANES] {
        #[cfg(target_arch = "x86_64")]
        {
            let mut a = [0.0; LANES];
            // SAFETY: AVX-512F (a lane value exists); the store writes the 8 values of `a`.
            unsafe { _mm512_storeu_pd(a.as_mut_ptr(), self.0) };
            a
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.0
    }
    /// Element-wise `sqrt`.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `binary!`.
        return F64s(unsafe { _mm512_sqrt_pd(self.0) });
        #[cfg(not(target_arch = "x86_64"))]
        F64s(self.0.map(f64::sqrt))
    }
    /// Element-wise maximum; where `o` is NaN, `self` (and where `self` is NaN, `o`), as
    /// `f64::max`. Of two zeros of opposite sign it keeps `o`.
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        extreme!(self, o, _mm512_max_pd, >)
    }
    /// Element-wise minimum, with [`F64s::max`]'s rules for NaN and zeros.
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        extreme!(self, o, _mm512_min_pd, <)
    }
    /// Lanes holding a NaN.
    #[inline(always)]
    pub fn is_nan(self) -> Mask {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `binary!`.
        return Mask(unsafe { _mm512_cmp_pd_mask::<_CMP_UNORD_Q>(self.0, self.0) });
        #[cfg(not(target_arch = "x86_64"))]
        Mask((0..LANES).fold(0, |m, l| m | (u8::from(self.0[l].is_nan()) << l)))
    }
    /// Lanes where `self < o`.
    #[inline(always)]
    pub fn lt(self, o: Self) -> Mask {
        compare!(self, o, _CMP_LT_OQ, <)
    }
    /// Lanes where `self <= o`.
    #[inline(always)]
    pub fn le(self, o: Self) -> Mask {
        compare!(self, o, _CMP_LE_OQ, <=)
    }
    /// Lanes where `self > o`.
    #[inline(always)]
    pub fn gt(self, o: Self) -> Mask {
        o.lt(self)
    }
    /// Lanes where `self >= o`.
    #[inline(always)]
    pub fn ge(self, o: Self) -> Mask {
        o.le(self)
    }
    /// Lanes where `self == o`.
    #[inline(always)]
    pub fn eq(self, o: Self) -> Mask {
        compare!(self, o, _CMP_EQ_OQ, ==)
    }
    /// The `N` columns of eight rows of `N` f64 (`rows` holds `M = 8 N`): column `k`'s lane
    /// `l` is `rows[N l + k]`. N is 2 or 3.
    #[inline(always)]
    fn columns<const N: usize, const M: usize>(t: Simd, rows: &[f64; M]) -> [F64s; N] {
        assert!(M == N * LANES && (N == 2 || N == 3));
        #[cfg(target_arch = "x86_64")]
        {
            let _ = t;
            // SAFETY: AVX-512F (the token); the loads read the M = 8 N values of `rows`.
            unsafe {
                let part = |p: usize| _mm512_loadu_pd(rows.as_ptr().add(LANES * p));
                let pick = |at: [i64; LANES]| _mm512_loadu_si512(at.as_ptr().cast());
                if N == 2 {
                    // Positions 0..8 of the index pick from the first register, 8..16 the second.
                    let (a, b) = (part(0), part(1));
                    let x = _mm512_permutex2var_pd(a, pick([0, 2, 4, 6, 8, 10, 12, 14]), b);
                    let y = _mm512_permutex2var_pd(a, pick([1, 3, 5, 7, 9, 11, 13, 15]), b);
                    return std::array::from_fn(|k| F64s([x, y][k]));
                }
                // Three registers: the first two give the lanes below 16, the third the rest.
                let (a, b, c) = (part(0), part(1), part(2));
                let x = _mm512_permutex2var_pd(a, pick([0, 3, 6, 9, 12, 15, 0, 0]), b);
                let x = _mm512_permutex2var_pd(x, pick([0, 1, 2, 3, 4, 5, 10, 13]), c);
                let y = _mm512_permutex2var_pd(a, pick([1, 4, 7, 10, 13, 0, 0, 0]), b);
                let y = _mm512_permutex2var_pd(y, pick([0, 1, 2, 3, 4, 8, 11, 14]), c);
                let z = _mm512_permutex2var_pd(a, pick([2, 5, 8, 11, 14, 0, 0, 0]), b);
                let z = _mm512_permutex2var_pd(z, pick([0, 1, 2, 3, 4, 9, 12, 15]), c);
                std::array::from_fn(|k| F64s([x, y, z][k]))
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        std::array::from_fn(|k| t.from_fn(|l| rows[N * l + k]))
    }

    /// The inverse of [`F64s::columns`]: writes `rows[N l + k]` from column `k`'s lane `l`.
    #[inline(always)]
    fn rows<const N: usize, const M: usize>(columns: [F64s; N], rows: &mut [f64; M]) {
        assert!(M == N * LANES && (N == 2 || N == 3));
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX-512F (a lane value exists); the stores write the M = 8 N values of `rows`.
        unsafe {
            let pick = |at: [i64; LANES]| _mm512_loadu_si512(at.as_ptr().cast());
            let base = rows.as_mut_ptr();
            let put = |p: usize, v: __m512d| _mm512_storeu_pd(base.add(LANES * p), v);
            let (x, y) = (columns[0].0, columns[1].0);
            if N == 2 {
                put(0, _mm512_permutex2var_pd(x, pick([0, 8, 1, 9, 2, 10, 3, 11]), y));
                put(1, _mm512_permutex2var_pd(x, pick([4, 12, 5, 13, 6, 14, 7, 15]), y));
                return;
            }
            // x and y first (the first register picks from x at 0..8, y at 8..16), then z
            // into the places left (z at 8..16 of the second pick).
            let z = columns[N - 1].0;
            let a = _mm512_permutex2var_pd(x, pick([0, 8, 0, 1, 9, 0, 2, 10]), y);
            put(0, _mm512_permutex2var_pd(a, pick([0, 1, 8, 3, 4, 9, 6, 7]), z));
            let b = _mm512_permutex2var_pd(x, pick([0, 3, 11, 0, 4, 12, 0, 5]), y);
            put(1, _mm512_permutex2var_pd(b, pick([10, 1, 2, 11, 4, 5, 12, 7]), z));
            let c = _mm512_permutex2var_pd(x, pick([13, 0, 6, 14, 0, 7, 15, 0]), y);
            put(2, _mm512_permutex2var_pd(c, pick([0, 13, 2, 3, 14, 5, 6, 15]), z));
        }
        #[cfg(not(target_arch = "x86_64"))]
        for (k, c) in columns.iter().enumerate() {
            for (l, v) in c.0.iter().enumerate() {
                rows[N * l + k] = *v;
            }
        }
    }

    /// `col[at[l]]` in lane `l`.
    #[inline(always)]
    pub fn gather(col: &[f64], at: Indices) -> Self {
        Self::gather_strided::<1>(col.as_ptr(), col.len(), at, 0)
    }
    /// Element `stride * at[l] + offset` of the column of `rows` rows of `STRIDE` f64 at
    /// `base`, in lane `l`.
    ///
    /// # Panics
    /// When the column is shorter than the length the indices were checked against.
    #[inline(always)]
    fn gather_strided<const STRIDE: u32>(base: *const f64, rows: usize, at: Indices, offset: u32) -> Self {
        assert!(offset < STRIDE);
        if rows < at.below {
            gather_outside(rows, at.below);
        }
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX-512F (a lane value's token made `at`). Every index is below
        // `at.below <= rows`, so each element read lies inside the `rows * STRIDE` f64 at
        // `base`, and `STRIDE * index + offset < 3 at.below` fits in i32 (checked when `at`
        // was made).
        unsafe {
            let at = _mm256_mullo_epi32(at.at, _mm256_set1_epi32(STRIDE as i32));
            let at = _mm256_add_epi32(at, _mm256_set1_epi32(offset as i32));
            F64s(_mm512_i32gather_pd::<8>(at, base))
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            // SAFETY: as above, without the vector instructions.
            let col = unsafe { std::slice::from_raw_parts(base, rows * STRIDE as usize) };
            F64s(std::array::from_fn(|l| col[(at.at[l] * STRIDE + offset) as usize]))
        }
    }
}

impl Add for F64s {
    type Output = F64s;
    #[inline(always)]
    fn add(self, o: F64s) -> F64s {
        binary!(self, o, _mm512_add_pd, +)
    }
}
impl Sub for F64s {
    type Output = F64s;
    #[inline(always)]
    fn sub(self, o: F64s) -> F64s {
        binary!(self, o, _mm512_sub_pd, -)
    }
}
impl Mul for F64s {
    type Output = F64s;
    #[inline(always)]
    fn mul(self, o: F64s) -> F64s {
        binary!(self, o, _mm512_mul_pd, *)
    }
}
impl Div for F64s {
    type Output = F64s;
    #[inline(always)]
    fn div(self, o: F64s) -> F64s {
        binary!(self, o, _mm512_div_pd, /)
    }
}
impl Neg for F64s {
    type Output = F64s;
    /// Flips the sign bit, as scalar negation does.
    #[inline(always)]
    fn neg(self) -> F64s {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `binary!`.
        return F64s(unsafe {
            _mm512_castsi512_pd(_mm512_xor_si512(
                _mm512_castpd_si512(self.0),
                _mm512_set1_epi64(i64::MIN),
            ))
        });
        #[cfg(not(target_arch = "x86_64"))]
        F64s(self.0.map(|v| -v))
    }
}

impl Mask {
    /// Whether lane `l` is set.
    #[inline(always)]
    pub fn test(self, l: usize) -> bool {
        self.0 >> l & 1 == 1
    }
    /// `yes` in the set lanes, `no` in the others.
    #[inline(always)]
    pub fn select<T: Lanes>(self, yes: T, no: T) -> T {
        T::select(self, yes, no)
    }
    /// True when some lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0 != 0
    }
    /// True when every lane is set.
    #[inline(always)]
    pub fn all(self) -> bool {
        self.0 == u8::MAX
    }
}

impl BitAnd for Mask {
    type Output = Mask;
    /// Lanes set in both.
    #[inline(always)]
    fn bitand(self, o: Mask) -> Mask {
        Mask(self.0 & o.0)
    }
}

impl BitOr for Mask {
    type Output = Mask;
    /// Lanes set in either.
    #[inline(always)]
    fn bitor(self, o: Mask) -> Mask {
        Mask(self.0 | o.0)
    }
}

impl Not for Mask {
    type Output = Mask;
    /// Lanes not set.
    #[inline(always)]
    fn not(self) -> Mask {
        Mask(!self.0)
    }
}

/// Lanes of a [`Vector`] quantity: one lane per contact, each lane a `Scalar`.
pub trait Lanes:
    Copy + fmt::Debug + Add<Output = Self> + Sub<Output = Self> + Neg<Output = Self> + Mul<F64s, Output = Self>
{
    /// The quantity of one lane.
    type Scalar: Vector;
    /// Lane `l` set to `v[l]`.
    fn from_lanes(t: Simd, v: &[Self::Scalar; LANES]) -> Self;
    /// `col[at[l]]` in lane `l`.
    fn gather(col: &[Self::Scalar], at: Indices) -> Self;
    /// Writes lane `l` to `out[l]`.
    fn store(self, out: &mut [Self::Scalar; LANES]);
    /// The lanes, one scalar each.
    #[inline(always)]
    fn to_lanes(self) -> [Self::Scalar; LANES] {
        let mut out = [Self::Scalar::ZERO; LANES];
        self.store(&mut out);
        out
    }
    /// Scalar product per lane, summed over components in order as [`Vector::dot`] does.
    fn dot(self, o: Self) -> F64s;
    /// `yes` in the lanes set in `m`, `no` in the others.
    fn select(m: Mask, yes: Self, no: Self) -> Self;
    /// Component `k` of every lane.
    fn component(&self, k: usize) -> F64s;
    /// Sets component `k` of every lane.
    fn set_component(&mut self, k: usize, c: F64s);
    /// `col[at + l]` in lane `l`.
    ///
    /// # Panics
    /// When `col` has fewer than `at + LANES` entries.
    #[inline(always)]
    fn load(t: Simd, col: &[Self::Scalar], at: usize) -> Self {
        Self::from_lanes(t, col[at..at + LANES].try_into().expect("LANES entries"))
    }
    /// Writes lane `l` to `col[at + l]`.
    ///
    /// # Panics
    /// When `col` has fewer than `at + LANES` entries.
    #[inline(always)]
    fn store_at(self, col: &mut [Self::Scalar], at: usize) {
        self.store((&mut col[at..at + LANES]).try_into().expect("LANES entries"));
    }
    /// The sum of the lanes, component by component (in lane order).
    #[inline(always)]
    fn sum(self) -> Self::Scalar {
        let mut total = Self::Scalar::ZERO;
        for k in 0..Self::Scalar::N {
            total.set(k, self.component(k).to_array().iter().sum());
        }
        total
    }
    /// The same value in every lane.
    #[inline(always)]
    fn splat(t: Simd, v: Self::Scalar) -> Self {
        Self::from_lanes(t, &[v; LANES])
    }
    /// Squared norm per lane.
    #[inline(always)]
    fn norm_squared(self) -> F64s {
        self.dot(self)
    }
}

impl Lanes for F64s {
    type Scalar = f64;
    #[inline(always)]
    fn from_lanes(t: Simd, v: &[f64; LANES]) -> Self {
        t.array(*v)
    }
    #[inline(always)]
    fn gather(col: &[f64], at: Indices) -> Self {
        F64s::gather(col, at)
    }
    #[inline(always)]
    fn store(self, out: &mut [f64; LANES]) {
        *out = self.to_array();
    }
    #[inline(always)]
    fn dot(self, o: Self) -> F64s {
        self * o
    }
    #[inline(always)]
    fn select(m: Mask, yes: Self, no: Self) -> Self {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `binary!`.
        return F64s(unsafe { _mm512_mask_blend_pd(m.0, no.0, yes.0) });
        #[cfg(not(target_arch = "x86_64"))]
        F64s(std::array::from_fn(|l| if m.test(l) { yes.0[l] } else { no.0[l] }))
    }
    #[inline(always)]
    fn component(&self, _k: usize) -> F64s {
        *self
    }
    #[inline(always)]
    fn set_component(&mut self, _k: usize, c: F64s) {
        *self = c;
    }
}

/// Lanes of 2D vectors, one column per component.
#[derive(Copy, Clone, Debug)]
pub struct V2s {
    /// x components.
    pub x: F64s,
    /// y components.
    pub y: F64s,
}

/// Lanes of 3D vectors, one column per component.
#[derive(Copy, Clone, Debug)]
pub struct V3s {
    /// x components.
    pub x: F64s,
    /// y components.
    pub y: F64s,
    /// z components.
    pub z: F64s,
}

/// Element-wise operators, lane access and the in-order dot product of a lane vector type.
macro_rules! lane_vector {
    ($t:ident, $scalar:ty, $n:literal, $($c:ident $k:literal),+) => {
        impl Add for $t {
            type Output = $t;
            #[inline(always)]
            fn add(self, o: $t) -> $t {
                $t { $($c: self.$c + o.$c),+ }
            }
        }
        impl Sub for $t {
            type Output = $t;
            #[inline(always)]
            fn sub(self, o: $t) -> $t {
                $t { $($c: self.$c - o.$c),+ }
            }
        }
        impl Neg for $t {
            type Output = $t;
            #[inline(always)]
            fn neg(self) -> $t {
                $t { $($c: -self.$c),+ }
            }
        }
        impl Mul<F64s> for $t {
            type Output = $t;
            #[inline(always)]
            fn mul(self, s: F64s) -> $t {
                $t { $($c: self.$c * s),+ }
            }
        }
        impl Lanes for $t {
            type Scalar = $scalar;
            #[inline(always)]
            fn from_lanes(t: Simd, v: &[$scalar; LANES]) -> Self {
                // glam's vectors are `repr(C)` rows of f64: eight rows are $n * 8 f64.
                let rows = v.as_ptr().cast::<[f64; $n * LANES]>();
                // SAFETY: the cast above.
                let [$($c),+] = F64s::columns::<$n, { $n * LANES }>(t, unsafe { &*rows });
                $t { $($c),+ }
            }
            #[inline(always)]
            fn gather(col: &[$scalar], at: Indices) -> Self {
                // glam's vectors are `repr(C)` rows of f64.
                let base = col.as_ptr().cast::<f64>();
                $t { $($c: F64s::gather_strided::<$n>(base, col.len(), at, $k)),+ }
            }
            #[inline(always)]
            fn store(self, out: &mut [$scalar; LANES]) {
                // glam's vectors are `repr(C)` rows of f64: eight rows are $n * 8 f64.
                let rows = out.as_mut_ptr().cast::<[f64; $n * LANES]>();
                // SAFETY: the cast above.
                F64s::rows::<$n, { $n * LANES }>([$(self.$c),+], unsafe { &mut *rows });
            }
            #[inline(always)]
            fn dot(self, o: Self) -> F64s {
                self.dot_in_order(o)
            }
            #[inline(always)]
            fn select(m: Mask, yes: Self, no: Self) -> Self {
                $t { $($c: m.select(yes.$c, no.$c)),+ }
            }
            #[inline(always)]
            fn component(&self, k: usize) -> F64s {
                [$(self.$c),+][k]
            }
            #[inline(always)]
            fn set_component(&mut self, k: usize, v: F64s) {
                let parts = [$(&mut self.$c),+];
                *parts[k] = v;
            }
        }
    };
}
lane_vector!(V2s, DVec2, 2, x 0, y 1);
lane_vector!(V3s, DVec3, 3, x 0, y 1, z 2);

impl V2s {
    /// x x' + y y', as glam sums.
    #[inline(always)]
    fn dot_in_order(self, o: V2s) -> F64s {
        self.x * o.x + self.y * o.y
    }
    /// The 2D cross product per lane, r.x f.y - r.y f.x (as [`crate::D2`]'s).
    #[inline(always)]
    pub fn cross(self, f: V2s) -> F64s {
        self.x * f.y - self.y * f.x
    }
}

impl V3s {
    /// x x' + y y' + z z', as glam sums.
    #[inline(always)]
    fn dot_in_order(self, o: V3s) -> F64s {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// The cross product per lane, in glam's operand order.
    #[inline(always)]
    pub fn cross(self, o: V3s) -> V3s {
        V3s {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(l: usize) -> DVec3 {
        let t = l as f64 + 0.37;
        DVec3::new(t.sin() * 3.1, -t.cos() / 7.0, t * 1e-3 - 0.2)
    }

    #[test]
    fn lane_operations_equal_the_scalar_ones_bit_for_bit() {
        let Some(t) = Simd::detect() else {
            eprintln!("no AVX-512 here: the lane types are not used");
            return;
        };
        let col: Vec<DVec3> = (0..40).map(|l| sample(l) * (1.0 + l as f64)).collect();
        let at = t.indices(std::array::from_fn(|l| (5 * l as u32 + 3) % 40), col.len());
        let a = V3s::gather(&col, at);
        let b = V3s::from_lanes(t, &std::array::from_fn(|l| sample(l + 11) * 1e5));
        let (dot, cross, comb) = (a.dot(b), a.cross(b), a * a.dot(a).sqrt() - b);
        let ratio = (a.x / b.y).max(t.splat(0.0)).min(t.splat(0.5));
        let far = a.dot(b).gt(t.splat(0.0));
        let sel = far.select(a, b);
        let (cross, comb, sel, dot, ratio) = (
            cross.to_lanes(),
            comb.to_lanes(),
            sel.to_lanes(),
            dot.to_array(),
            ratio.to_array(),
        );
        for l in 0..LANES {
            let (x, y) = (col[(5 * l + 3) % 40], sample(l + 11) * 1e5);
            assert_eq!(dot[l].to_bits(), x.dot(y).to_bits());
            assert_eq!(cross[l], x.cross(y));
            assert_eq!(comb[l], x * x.dot(x).sqrt() - y);
            assert_eq!(sel[l], if x.dot(y) > 0.0 { x } else { y });
            // max then min, as the lanes do, not clamp (which treats NaN otherwise).
            #[allow(clippy::manual_clamp)]
            let clamped = (x.x / y.y).max(0.0).min(0.5);
            assert_eq!(ratio[l].to_bits(), clamped.to_bits());
            assert_eq!((-a.x).to_array()[l].to_bits(), (-x.x).to_bits());
        }
        assert!(
            far.any() && (!far).any(),
            "the sample must exercise both sides: {far:?}"
        );
        let a2 = V2s::from_lanes(t, &std::array::from_fn(|l| sample(l).truncate()));
        let b2 = V2s::from_lanes(t, &std::array::from_fn(|l| sample(l + 3).truncate()));
        for l in 0..LANES {
            let (x, y) = (sample(l).truncate(), sample(l + 3).truncate());
            assert_eq!(a2.dot(b2).to_array()[l].to_bits(), x.dot(y).to_bits());
            assert_eq!(a2.cross(b2).to_array()[l].to_bits(), (x.x * y.y - x.y * y.x).to_bits());
        }
        let mut rows = [DVec3::ZERO; LANES];
        b.store(&mut rows);
        assert_eq!(rows, std::array::from_fn(|l| sample(l + 11) * 1e5));
        let mut rows2 = [DVec2::ZERO; LANES];
        a2.store(&mut rows2);
        assert_eq!(rows2, std::array::from_fn(|l| sample(l).truncate()));
        let mut c = a;
        c.set_component(2, t.splat(4.0));
        assert_eq!(c.component(2).to_array(), [4.0; LANES]);
    }

    #[test]
    fn max_and_min_treat_nan_as_f64_does() {
        let Some(t) = Simd::detect() else {
            return;
        };
        let a = t.from_fn(|l| if l == 3 { f64::NAN } else { l as f64 - 4.0 });
        let nan = t.splat(f64::NAN);
        type Case = (F64s, fn(f64) -> f64);
        let cases: [Case; 3] = [
            (a.max(t.splat(0.0)), |v| v.max(0.0)),
            (a.min(t.splat(0.0)), |v| v.min(0.0)),
            (a.max(nan), |v| v.max(f64::NAN)),
        ];
        for (got, want) in cases {
            for (l, g) in got.to_array().into_iter().enumerate() {
                let w = want(a.to_array()[l]);
                assert!(
                    g.to_bits() == w.to_bits() || (g.is_nan() && w.is_nan()),
                    "lane {l}: {g} != {w}"
                );
            }
        }
        assert_eq!(a.max(t.splat(0.0)).to_array()[3], 0.0);
    }

    #[test]
    #[should_panic(expected = "outside a column of 4")]
    fn indices_beyond_the_column_are_refused() {
        let Some(t) = Simd::detect() else {
            panic!("outside a column of 4 (no AVX-512 here; the check is the same)");
        };
        let _ = t.indices([0, 1, 2, 3, 4, 0, 0, 0], 4);
    }

    #[test]
    #[should_panic(expected = "a gather from 3 rows with indices below 5")]
    fn indices_gather_only_from_columns_as_long_as_checked() {
        let Some(t) = Simd::detect() else {
            panic!("a gather from 3 rows with indices below 5 (no AVX-512 here)");
        };
        let at = t.indices([0, 1, 2, 0, 1, 2, 0, 1], 5);
        let _ = V3s::gather(&[DVec3::ONE; 3], at);
    }
}
