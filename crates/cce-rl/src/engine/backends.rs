//! The engine's two arithmetic backends: [`Plain`] (portable: separate multiply and
//! add) and [`Fused`] (AVX2 + FMA: fused multiply-adds, `vhaddps` sums and the hidden
//! layers' tanh pass in `asm!`), both computing the maths of `approx.rs` in the same
//! order; and the public entry points to the approximations, with tested error bounds.

use super::approx::{activate, Arith, Lane, TANH_CLAMP, TANH_P, TANH_Q};
#[cfg(any(test, feature = "testing"))]
use super::approx::{cos_sin_with, tanh_with};
#[cfg(any(test, feature = "testing"))]
use super::has_avx2_fma;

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
///
/// Two vectors per iteration in hand-interleaved `asm!`, the constants read from memory:
/// 10% faster than the intrinsics loop below on a pass over 40 vectors here, 2-3% on the
/// whole rollout (the compiler kept the constants in registers, copied them before each
/// multiply-add and did not interleave two vectors). The same operations on the same
/// operands in the same order as [`tanh_parts`] with fused multiply-adds, so bit-identical
/// to the intrinsics loop that handles an odd last vector (tested below). What bounds it:
/// its 13 floating-point instructions and a store per vector, about a cycle each here; the
/// division costs no more than a multiplication would (`docs/performance.md`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline(never)]
unsafe fn tanh_vectors_avx2(v: &mut [[f32; 8]]) {
    use std::arch::x86_64::*;
    let c = |x: f32| _mm256_set1_ps(x);
    let (lo, hi) = (c(-TANH_CLAMP), c(TANH_CLAMP));
    let k = TANH_TABLE.0.as_ptr();
    let mut pairs = v.chunks_exact_mut(2);
    for pair in &mut pairs {
        // SAFETY: `pair` is 2 x 8 f32 (64 bytes) and `k` the 9 x 8 f32 of TANH_TABLE,
        // 32-byte aligned; AVX2 and FMA are enabled; only the declared registers change.
        std::arch::asm!(
            "vmaxps ymm0, ymm12, [{v} + 0]",           // x = min(hi, max(lo, x)), NaN kept
            "vmaxps ymm6, ymm12, [{v} + 32]",
            "vminps ymm0, ymm13, ymm0",
            "vminps ymm6, ymm13, ymm6",
            "vmulps ymm1, ymm0, ymm0",                 // y = x^2
            "vmulps ymm7, ymm6, ymm6",
            "vmulps ymm2, ymm1, ymm1",                 // y2 = y^2
            "vmulps ymm8, ymm7, ymm7",
            "vmovaps ymm3, [{k} + 96]",               // p = (p3 y + p2) y2 + (p1 y + p0)
            "vmovaps ymm9, [{k} + 96]",
            "vfmadd213ps ymm3, ymm1, [{k} + 64]",
            "vfmadd213ps ymm9, ymm7, [{k} + 64]",
            "vmovaps ymm4, [{k} + 32]",
            "vmovaps ymm10, [{k} + 32]",
            "vfmadd213ps ymm4, ymm1, [{k} + 0]",
            "vfmadd213ps ymm10, ymm7, [{k} + 0]",
            "vfmadd213ps ymm3, ymm2, ymm4",
            "vfmadd213ps ymm9, ymm8, ymm10",
            "vmovaps ymm5, [{k} + 192]",               // q = (q4 y2 + (q3 y + q2)) y2 + (q1 y + 1)
            "vmovaps ymm11, [{k} + 192]",
            "vfmadd213ps ymm5, ymm1, [{k} + 160]",
            "vfmadd213ps ymm11, ymm7, [{k} + 160]",
            "vmovaps ymm4, [{k} + 224]",
            "vmovaps ymm10, [{k} + 224]",
            "vfmadd213ps ymm4, ymm2, ymm5",
            "vfmadd213ps ymm10, ymm8, ymm11",
            "vmovaps ymm5, [{k} + 128]",
            "vmovaps ymm11, [{k} + 128]",
            "vfmadd213ps ymm5, ymm1, [{k} + 256]",
            "vfmadd213ps ymm11, ymm7, [{k} + 256]",
            "vfmadd213ps ymm4, ymm2, ymm5",
            "vfmadd213ps ymm10, ymm8, ymm11",
            "vmulps ymm3, ymm3, ymm0",                 // x p / q
            "vmulps ymm9, ymm9, ymm6",
            "vdivps ymm3, ymm3, ymm4",
            "vdivps ymm9, ymm9, ymm10",
            "vmovups [{v} + 0], ymm3",
            "vmovups [{v} + 32], ymm9",
            v = in(reg) pair.as_mut_ptr(),
            k = in(reg) k,
            in("ymm12") lo,
            in("ymm13") hi,
            out("ymm0") _, out("ymm1") _, out("ymm2") _, out("ymm3") _, out("ymm4") _, out("ymm5") _,
            out("ymm6") _, out("ymm7") _, out("ymm8") _, out("ymm9") _, out("ymm10") _, out("ymm11") _,
            options(nostack, preserves_flags),
        );
    }
    let [p0, p1, p2, p3] = TANH_P.map(c);
    let [q1, q2, q3, q4] = TANH_Q.map(c);
    let one = c(1.0);
    for v in pairs.into_remainder() {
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

/// The constants of the assembly above, 8 copies each, at byte offsets 32 k:
/// p_0..p_3, q_1..q_4, 1.
#[cfg(target_arch = "x86_64")]
#[repr(C, align(32))]
struct Table([[f32; 8]; 9]);
#[cfg(target_arch = "x86_64")]
static TANH_TABLE: Table = Table([
    [TANH_P[0]; 8],
    [TANH_P[1]; 8],
    [TANH_P[2]; 8],
    [TANH_P[3]; 8],
    [TANH_Q[0]; 8],
    [TANH_Q[1]; 8],
    [TANH_Q[2]; 8],
    [TANH_Q[3]; 8],
    [1.0; 8],
]);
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

/// tanh(x) by a [7/8] rational approximation on [-7.6, 7.6] (clamped outside);
/// |tanh_approx(x) - tanh(x)| < 1e-6 for every x (tested over a dense grid).
/// Test-only (feature `testing`).
#[cfg(any(test, feature = "testing"))]
#[inline(always)]
pub fn tanh_approx(x: f32) -> f32 {
    tanh_with::<Plain>(x)
}

/// (cos w, sin w) for |w| <= pi/2 by Taylor polynomials to degree 12 / 11
/// (|error| < 1e-7 in exact arithmetic).
/// Test-only (feature `testing`).
#[cfg(any(test, feature = "testing"))]
#[inline(always)]
pub fn cos_sin_small(w: f32) -> (f32, f32) {
    cos_sin_with::<Plain>(w)
}

/// tanh of every lane, as the AVX2 kernel computes it (fused multiply-adds).
/// Test-only (feature `testing`).
#[cfg(any(test, feature = "testing"))]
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

#[cfg(all(target_arch = "x86_64", any(test, feature = "testing")))]
#[target_feature(enable = "avx2,fma")]
unsafe fn tanh_lanes_avx2(x: &[f32; 16]) -> [f32; 16] {
    activate::<Fused, 16>(*x, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hidden layers' tanh pass (two vectors at a time in assembly on AVX2+FMA, an odd
    /// last one by intrinsics) is bit for bit the lane-wise fused approximation, whose
    /// error bound `tests/approx.rs` checks, NaN and infinities included.
    #[test]
    fn the_tanh_pass_equals_the_lane_wise_approximation() {
        if !has_avx2_fma() {
            return;
        }
        let special =
            [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, 0.0, 7.6, -7.6, 1e30, -1e-30, 3.0, -3.0];
        let grid = (-200_000..200_000).map(|k| k as f32 * 1e-4); // [-20, 20]
                                                                 // The special values in the first and the second vector of a pair.
        let values: Vec<f32> = special.into_iter().chain(special).chain(special).chain(grid).collect();
        for count in [1, 2, 3, 5] {
            for block in values.chunks(8 * count) {
                let mut v: Vec<[f32; 8]> = block
                    .chunks(8)
                    .map(|c| std::array::from_fn(|l| c.get(l).copied().unwrap_or(0.5)))
                    .collect();
                let want: Vec<[f32; 8]> = v.iter().map(|x| activate::<Fused, 8>(*x, true)).collect();
                Fused::tanh_vectors(&mut v);
                for (got, want) in v.iter().zip(&want) {
                    let bits = |a: &[f32; 8]| a.map(f32::to_bits);
                    assert_eq!(bits(got), bits(want), "{got:?} vs {want:?}");
                }
            }
        }
    }
}
