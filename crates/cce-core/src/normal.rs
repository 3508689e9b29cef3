//! Standard normal numbers, bit for bit those of rand_distr's `StandardNormal`, drawn
//! by a function that inlines into the sampling loops.
//!
//! Written by hand for the hot path: `StandardNormal::sample` is not inlined, and at
//! D = 1142 the call per number was a third of `ask` (docs/performance.md). The
//! ziggurat's fast path, taken by about 99% of draws, is rand_distr's, with its tables
//! (`tables.rs`); every other case goes to a cold function that finishes the draw as
//! rand_distr does, consuming the same random words. So a stream gives the same numbers
//! and is left in the same state, and no published result changes (`tests` compares
//! the two on millions of draws, tail cases included).

mod tables;

use rand::distr::Open01;
use rand::Rng;
use rand_distr::StandardNormal;
use tables::{ZIG_NORM_F as F, ZIG_NORM_R as R, ZIG_NORM_X as X};

/// One N(0, 1) number from `rng`: the one `rng.sample(StandardNormal)` would give.
#[inline(always)]
pub fn standard_normal<G: Rng + ?Sized>(rng: &mut G) -> f64 {
    let bits = rng.next_u64();
    // The low 8 bits pick the layer; the high 52 give u in [-1, 1) (from [2, 4) - 3).
    let i = bits as usize & 0xff;
    let u = f64::from_bits((bits >> 12) | (1024 << 52)) - 3.0;
    let x = u * X[i];
    if x.abs() < X[i + 1] {
        return x;
    }
    off_the_fast_path(rng, i, u, x)
}

/// The rest of rand_distr's ziggurat for a draw whose point (i, u) fell outside the
/// layer's core: the tail for the base layer, else the wedge test; a rejected point
/// restarts the loop, which is a fresh draw.
#[cold]
#[inline(never)]
fn off_the_fast_path<G: Rng + ?Sized>(rng: &mut G, i: usize, u: f64, x: f64) -> f64 {
    if i == 0 {
        // The tail beyond R (Marsaglia's method, as rand_distr's `zero_case`).
        let (mut t, mut y) = (1.0f64, 0.0f64);
        while -2.0 * y < t * t {
            let a: f64 = rng.sample(Open01);
            let b: f64 = rng.sample(Open01);
            t = a.ln() / R;
            y = b.ln();
        }
        return if u < 0.0 { t - R } else { R - t };
    }
    if F[i + 1] + (F[i] - F[i + 1]) * rng.random::<f64>() < (-x * x / 2.0).exp() {
        return x;
    }
    rng.sample(StandardNormal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Purpose};
    use rand::RngCore;

    /// Millions of draws from four streams give rand_distr's numbers, bit for bit, and
    /// leave each stream where rand_distr leaves it. The draws include the tail beyond
    /// R, which only the base layer's branch produces, and values within the wedges.
    #[test]
    fn the_same_numbers_as_rand_distr() {
        let mut tails = 0;
        for b in 0..4 {
            let mut ours = stream(11, Purpose::User, 7, b);
            let mut theirs = ours.clone();
            for _ in 0..1_000_000 {
                let x = standard_normal(&mut ours);
                let y: f64 = theirs.sample(StandardNormal);
                assert_eq!(x.to_bits(), y.to_bits());
                tails += usize::from(x.abs() > R);
            }
            assert_eq!(ours.next_u64(), theirs.next_u64());
        }
        // P(|z| > R) = 2.6e-4: about 1,000 of the 4e6 draws.
        assert!(tails > 500, "only {tails} draws in the tail");
    }
}
