//! The engine's arithmetic: multiply-add, division and horizontal sums per dispatch
//! path, and the approximations of tanh (a [7/8] rational) and of (cos w, sin w) for
//! |w| <= pi/2 (Taylor polynomials), with tested error bounds.

use super::has_avx2_fma;

/// Multiply-add (fused or not), lane-wise division and horizontal sums.
pub(super) trait Arith {
    fn fmadd(a: f32, b: f32, c: f32) -> f32;
    fn div<const L: usize>(p: &Lane<L>, q: &Lane<L>) -> Lane<L>;
    /// The lane sums of four vectors, in the order of two rounds of `vhaddps` and a
    /// final add of the two 128-bit halves (the same order on every path).
    fn reduce4(a: &[[f32; 8]; 4]) -> [f32; 4];
    /// tanh of every lane of every vector, in place.
    fn tanh_vectors(v: &mut [[f32; 8]]);
}

/// `vhaddps` of two vectors: pairwise sums, interleaved per 128-bit half.
#[inline(always)]
fn hadd(x: &[f32; 8], y: &[f32; 8]) -> [f32; 8] {
    [x[0] + x[1], x[2] + x[3], y[0] + y[1], y[2] + y[3], x[4] + x[5], x[6] + x[7], y[4] + y[5], y[6] + y[7]]
}

#[inline(always)]
fn reduce4_generic(a: &[[f32; 8]; 4]) -> [f32; 4] {
    let v = hadd(&hadd(&a[0], &a[1]), &hadd(&a[2], &a[3]));
    [v[0] + v[4], v[1] + v[5], v[2] + v[6], v[3] + v[7]]
}

pub(super) struct Fused;
pub(super) struct Plain;
/// Only ever instantiated inside `returns_avx2`, that is on a CPU with AVX2 and FMA.
impl Arith for Fused {
    #[inline(always)]
    fn fmadd(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }
    /// p / q exactly (`vdivps`): measured a little faster here than the reciprocal
    /// estimate plus a Newton step, which costs 3 more multiply-adds per vector.
    #[inline(always)]
    fn div<const L: usize>(p: &Lane<L>, q: &Lane<L>) -> Lane<L> {
        Plain::div(p, q)
    }
    #[inline(always)]
    fn reduce4(a: &[[f32; 8]; 4]) -> [f32; 4] {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{
                _mm256_castps256_ps128, _mm256_extractf128_ps, _mm256_hadd_ps, _mm256_loadu_ps, _mm_add_ps,
                _mm_storeu_ps,
            };
            let mut out = [0.0f32; 4];
            // SAFETY: `Fused` runs only where AVX2 and FMA were detected (see
            // `nav_returns`); every pointer is to 8 (or, for the store, 4) f32s.
            unsafe {
                let l = |k: usize| _mm256_loadu_ps(a[k].as_ptr());
                let v = _mm256_hadd_ps(_mm256_hadd_ps(l(0), l(1)), _mm256_hadd_ps(l(2), l(3)));
                let s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
                _mm_storeu_ps(out.as_mut_ptr(), s);
            }
            out
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            reduce4_generic(a)
        }
    }
    #[inline(always)]
    fn tanh_vectors(v: &mut [[f32; 8]]) {
        // SAFETY: as above, `Fused` runs only where AVX2 and FMA were detected.
        unsafe { tanh_vectors_avx2(v) }
    }
}

/// A loop of its own (not inlined into the kernel, where it would share the 16 ymm
/// registers with the layer's accumulators and spill).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline(never)]
unsafe fn tanh_vectors_avx2(v: &mut [[f32; 8]]) {
    use std::arch::x86_64::*;
    // Intrinsics, not a lane loop: LLVM's loop vectoriser would vectorise across the
    // vectors of `v` (transposing them) instead of within each.
    let c = |x: f32| _mm256_set1_ps(x);
    let [p0, p1, p2, p3] = TANH_P.map(c);
    let [q1, q2, q3, q4] = TANH_Q.map(c);
    let (lo, hi, one) = (c(-TANH_CLAMP), c(TANH_CLAMP), c(1.0));
    for v in v {
        let x = _mm256_loadu_ps(v.as_ptr());
        // max(lo, x) then min(hi, .) keep a NaN x (the second operand), as f32::clamp does.
        let x = _mm256_min_ps(hi, _mm256_max_ps(lo, x));
        let y = _mm256_mul_ps(x, x);
        let y2 = _mm256_mul_ps(y, y);
        let p = _mm256_fmadd_ps(_mm256_fmadd_ps(p3, y, p2), y2, _mm256_fmadd_ps(p1, y, p0));
        let q = _mm256_fmadd_ps(
            _mm256_fmadd_ps(q4, y2, _mm256_fmadd_ps(q3, y, q2)),
            y2,
            _mm256_fmadd_ps(q1, y, one),
        );
        _mm256_storeu_ps(v.as_mut_ptr(), _mm256_div_ps(_mm256_mul_ps(x, p), q));
    }
}
impl Arith for Plain {
    #[inline(always)]
    fn fmadd(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
    #[inline(always)]
    fn div<const L: usize>(p: &Lane<L>, q: &Lane<L>) -> Lane<L> {
        let mut out = [0.0f32; L];
        for l in 0..L {
            out[l] = p[l] / q[l];
        }
        out
    }
    #[inline(always)]
    fn reduce4(a: &[[f32; 8]; 4]) -> [f32; 4] {
        reduce4_generic(a)
    }
    #[inline(always)]
    fn tanh_vectors(v: &mut [[f32; 8]]) {
        for x in v {
            *x = activate::<Plain, 8>(*x, true);
        }
    }
}

/// Clamp of the rational tanh approximation: 1 - tanh(7.6) = 5.0e-7.
const TANH_CLAMP: f32 = 7.6;
/// Numerator coefficients p_0 .. p_3 of x P(x^2) (a [7/8] rational fitted to tanh on
/// [0, 7.6] by Lawson's iteration; max |error| 8.3e-8 in exact arithmetic).
const TANH_P: [f32; 4] = [0.999_999_6, 0.129_497_33, 2.977_649e-3, 1.173_418_4e-5];
/// Denominator coefficients q_1 .. q_4 of Q(x^2) = 1 + q_1 x^2 + .. + q_4 x^8.
const TANH_Q: [f32; 4] = [0.462_829_1, 2.392_242e-2, 2.425_366_4e-4, 2.560_653_7e-7];

/// tanh(x) by a [7/8] rational approximation on [-7.6, 7.6] (clamped outside);
/// |tanh_approx(x) - tanh(x)| < 1e-6 for every x (tested over a dense grid).
#[inline(always)]
pub fn tanh_approx(x: f32) -> f32 {
    tanh_with::<Plain>(x)
}

#[inline(always)]
pub(super) fn tanh_with<A: Arith>(x: f32) -> f32 {
    let (p, q) = tanh_parts::<A>(x);
    p / q
}

/// The numerator x P(x^2) and the denominator Q(x^2) >= 1 of the approximation.
#[inline(always)]
pub(super) fn tanh_parts<A: Arith>(x: f32) -> (f32, f32) {
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    // Estrin's scheme (short dependency chains) in y = x^2.
    let y = x * x;
    let y2 = y * y;
    let [p0, p1, p2, p3] = TANH_P;
    let p = A::fmadd(A::fmadd(p3, y, p2), y2, A::fmadd(p1, y, p0));
    let [q1, q2, q3, q4] = TANH_Q;
    let q = A::fmadd(A::fmadd(q4, y2, A::fmadd(q3, y, q2)), y2, A::fmadd(q1, y, 1.0));
    (x * p, q)
}

/// tanh of every lane, as the AVX2 kernel computes it (fused multiply-adds).
pub fn tanh_lanes_fast(x: &[f32; 16]) -> [f32; 16] {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx2_fma() {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            return unsafe { tanh_lanes_avx2(x) };
        }
    }
    activate::<Plain, 16>(*x, true)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tanh_lanes_avx2(x: &[f32; 16]) -> [f32; 16] {
    activate::<Fused, 16>(*x, true)
}

/// (cos w, sin w) for |w| <= pi/2 by Taylor polynomials to degree 12 / 11
/// (|error| < 1e-7 in exact arithmetic).
#[inline(always)]
pub fn cos_sin_small(w: f32) -> (f32, f32) {
    cos_sin_with::<Plain>(w)
}

#[inline(always)]
pub(super) fn cos_sin_with<A: Arith>(w: f32) -> (f32, f32) {
    let w2 = w * w;
    // cos: 1 - w^2/2! + w^4/4! - ... + w^12/12!
    let mut c = 1.0 / 479_001_600.0;
    for k in [-1.0 / 3_628_800.0, 1.0 / 40_320.0, -1.0 / 720.0, 1.0 / 24.0, -0.5, 1.0] {
        c = A::fmadd(w2, c, k);
    }
    // sin: w - w^3/3! + ... - w^11/11!
    let mut s = -1.0 / 39_916_800.0;
    for k in [1.0 / 362_880.0, -1.0 / 5_040.0, 1.0 / 120.0, -1.0 / 6.0, 1.0] {
        s = A::fmadd(w2, s, k);
    }
    (c, w * s)
}

pub(super) type Lane<const L: usize> = [f32; L];

#[inline(always)]
pub(super) fn activate<A: Arith, const L: usize>(v: Lane<L>, hidden: bool) -> Lane<L> {
    if !hidden {
        return v;
    }
    let (mut p, mut q) = ([0.0; L], [0.0; L]);
    for l in 0..L {
        (p[l], q[l]) = tanh_parts::<A>(v[l]);
    }
    A::div(&p, &q)
}
