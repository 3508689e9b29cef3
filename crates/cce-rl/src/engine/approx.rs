//! The approximation maths of the engine: tanh by a [7/8] rational and (cos w, sin w)
//! for |w| <= pi/2 by Taylor polynomials, written once over the [`Arith`] a backend
//! provides (how it rounds a multiply-add, divides lanes and sums them). The backends
//! themselves, and the error-bounded public entry points, are in `backends.rs`.

/// What the maths needs of a machine: multiply-add (fused or not), lane-wise division,
/// horizontal sums and the hidden layers' tanh pass (`backends.rs` has the two paths).
pub(super) trait Arith {
    fn fmadd(a: f32, b: f32, c: f32) -> f32;
    fn div<const L: usize>(p: &Lane<L>, q: &Lane<L>) -> Lane<L>;
    /// The lane sums of four vectors, in the order of two rounds of `vhaddps` and a
    /// final add of the two 128-bit halves (the same order on every path).
    fn reduce4(a: &[[f32; 8]; 4]) -> [f32; 4];
    /// tanh of every lane of every vector, in place.
    fn tanh_vectors(v: &mut [[f32; 8]]);
}

/// A vector of `L` f32 lanes.
pub(super) type Lane<const L: usize> = [f32; L];

/// tanh of every lane when `hidden` (the hidden layers), else the lanes unchanged.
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

/// Clamp of the rational tanh approximation: 1 - tanh(7.6) = 5.0e-7.
pub(super) const TANH_CLAMP: f32 = 7.6;
/// Numerator coefficients p_0 .. p_3 of x P(x^2) (a [7/8] rational fitted to tanh on
/// [0, 7.6] by Lawson's iteration; max |error| 8.3e-8 in exact arithmetic).
pub(super) const TANH_P: [f32; 4] = [0.999_999_6, 0.129_497_33, 2.977_649e-3, 1.173_418_4e-5];
/// Denominator coefficients q_1 .. q_4 of Q(x^2) = 1 + q_1 x^2 + .. + q_4 x^8.
pub(super) const TANH_Q: [f32; 4] = [0.462_829_1, 2.392_242e-2, 2.425_366_4e-4, 2.560_653_7e-7];

/// The approximation of tanh(x) with `A`'s multiply-add: x P(x^2) / Q(x^2).
#[cfg(any(test, feature = "testing"))]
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

/// (cos w, sin w) with `A`'s multiply-add, by Horner's scheme in w^2.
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
