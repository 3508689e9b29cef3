//! One-sided upper confidence bounds on the mean of a cost, from i.i.d. draws: what
//! turns "H looks <= d" into "H <= UCB <= d with confidence 1 - delta".
//!
//! Which bound applies depends on what is known of the cost's values ([`Support`]):
//!
//! | support | bound | why it is valid |
//! |---|---|---|
//! | two values {lo, hi} | Clopper-Pearson | exact: the number of `hi` outcomes is binomial, and the bound inverts its CDF |
//! | an interval [lo, hi] | empirical Bernstein (Maurer & Pontil 2009, Thm. 4) | holds for any distribution on [lo, hi] |
//! | unknown | none | no finite sample bound exists without a range; the point estimate is reported, never certified |
//!
//! Both bounds are conservative: they hold with probability at least 1 - delta for
//! every distribution with that support (tests check the coverage by simulation).

use serde::{Deserialize, Serialize};

/// What is known of the values a cost can take.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Support {
    /// Only `lo` or `hi` (an indicator, up to an affine map).
    Binary {
        /// The smaller value.
        lo: f64,
        /// The larger value.
        hi: f64,
    },
    /// Any value in [lo, hi].
    Interval {
        /// The lower end.
        lo: f64,
        /// The upper end.
        hi: f64,
    },
    /// No finite range is known.
    Unbounded,
}

/// The bound used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundMethod {
    /// Clopper-Pearson on the count of the larger value.
    ClopperPearson,
    /// Maurer and Pontil's empirical Bernstein bound.
    EmpiricalBernstein,
    /// No valid bound (unbounded cost): the "bound" is the sample mean.
    None,
}

/// A mean with its standard error, from `n` draws.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The sample mean.
    pub mean: f64,
    /// Its standard error, sqrt(s^2 / n) with the unbiased s^2 (0 when n < 2).
    pub se: f64,
    /// The number of draws.
    pub n: usize,
}

impl Estimate {
    /// The estimate of `values`' mean (NaN mean when empty).
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        Self { mean, se: (sample_variance(values, mean) / n as f64).sqrt(), n }
    }
}

/// The unbiased sample variance (0 when fewer than two values).
fn sample_variance(values: &[f64], mean: f64) -> f64 {
    if values.len() < 2 {
        return 0.0;
    }
    values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (values.len() - 1) as f64
}

/// Input a bound cannot be computed from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfidenceError {
    /// delta must lie in (0, 1).
    #[error("the confidence 1 - delta must lie in (0, 1): delta = {0}")]
    Delta(f64),
    /// No values, or (for empirical Bernstein) only one.
    #[error("{method:?} needs at least {need} values, got {got}")]
    TooFew {
        /// The bound.
        method: BoundMethod,
        /// Values needed.
        need: usize,
        /// Values given.
        got: usize,
    },
    /// A value lies outside the stated support.
    #[error("value {value} lies outside the cost's support {support:?}")]
    OutsideSupport {
        /// The value.
        value: f64,
        /// The support.
        support: Support,
    },
    /// The support itself is invalid (not finite, or lo > hi).
    #[error("invalid support {0:?}: the ends must be finite with lo <= hi")]
    Support(Support),
}

/// An upper bound on E\[Z\] that holds with probability >= 1 - delta, from i.i.d. draws
/// `values` of Z with the given support, and the method used.
pub fn upper_bound(
    values: &[f64],
    support: Support,
    delta: f64,
) -> Result<(f64, BoundMethod), ConfidenceError> {
    if !(delta > 0.0 && delta < 1.0) {
        return Err(ConfidenceError::Delta(delta));
    }
    let (lo, hi) = match support {
        Support::Binary { lo, hi } | Support::Interval { lo, hi } => (lo, hi),
        Support::Unbounded => {
            let too_few = ConfidenceError::TooFew { method: BoundMethod::None, need: 1, got: 0 };
            return if values.is_empty() {
                Err(too_few)
            } else {
                Ok((Estimate::of(values).mean, BoundMethod::None))
            };
        }
    };
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Err(ConfidenceError::Support(support));
    }
    let outside = |v: f64| match support {
        Support::Binary { .. } => v != lo && v != hi,
        _ => !(lo..=hi).contains(&v),
    };
    if let Some(&value) = values.iter().find(|v| outside(**v)) {
        return Err(ConfidenceError::OutsideSupport { value, support });
    }
    match support {
        Support::Binary { .. } => {
            if values.is_empty() {
                return Err(ConfidenceError::TooFew { method: BoundMethod::ClopperPearson, need: 1, got: 0 });
            }
            let count = if hi > lo { values.iter().filter(|v| **v == hi).count() } else { 0 };
            let p = clopper_pearson_upper(count as u64, values.len() as u64, delta);
            Ok((lo + (hi - lo) * p, BoundMethod::ClopperPearson))
        }
        _ => {
            if values.len() < 2 {
                let got = values.len();
                return Err(ConfidenceError::TooFew {
                    method: BoundMethod::EmpiricalBernstein,
                    need: 2,
                    got,
                });
            }
            Ok((empirical_bernstein_upper(values, lo, hi, delta), BoundMethod::EmpiricalBernstein))
        }
    }
}

/// The Clopper-Pearson upper bound on p from `successes` of `n` Bernoulli(p) draws:
/// the p at which P(X <= successes) = delta for X ~ Binomial(n, p) (1 when every
/// draw succeeded). Found by bisection on the binomial CDF, which decreases in p; 100
/// halvings of [0, 1] reach f64 resolution. (Written here: it needs only the CDF, and
/// keeps cce-core free of a statistics dependency.)
pub fn clopper_pearson_upper(successes: u64, n: u64, delta: f64) -> f64 {
    if successes >= n {
        return 1.0;
    }
    let (mut below, mut above) = (0.0_f64, 1.0_f64);
    for _ in 0..100 {
        let mid = 0.5 * (below + above);
        if binomial_cdf(successes, n, mid) > delta {
            below = mid;
        } else {
            above = mid;
        }
    }
    above
}

/// P(X <= x) for X ~ Binomial(n, p), summed in log space (no underflow for large n).
fn binomial_cdf(x: u64, n: u64, p: f64) -> f64 {
    if p <= 0.0 {
        return 1.0;
    }
    if p >= 1.0 {
        return if x >= n { 1.0 } else { 0.0 };
    }
    let (ln_p, ln_q) = (p.ln(), (-p).ln_1p());
    // ln P(X = k), from ln P(X = 0) = n ln q by the ratio (n - k) / (k + 1) * p / q.
    let mut ln_pmf = n as f64 * ln_q;
    let mut terms = Vec::with_capacity(x as usize + 1);
    for k in 0..=x {
        terms.push(ln_pmf);
        ln_pmf += ((n - k) as f64 / (k + 1) as f64).ln() + ln_p - ln_q;
    }
    let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (top + terms.iter().map(|t| (t - top).exp()).sum::<f64>().ln()).exp().min(1.0)
}

/// Maurer & Pontil (2009), Theorem 4, for values in [lo, hi] (n >= 2): with
/// probability >= 1 - delta, E\[Z\] <= mean + sqrt(2 V ln(2/delta) / n) +
/// 7 R ln(2/delta) / (3 (n - 1)), with V the unbiased sample variance and R = hi - lo.
/// Capped at hi, which is always a valid bound.
pub fn empirical_bernstein_upper(values: &[f64], lo: f64, hi: f64, delta: f64) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let v = sample_variance(values, mean);
    let log = (2.0 / delta).ln();
    let bound = mean + (2.0 * v * log / n).sqrt() + 7.0 * (hi - lo) * log / (3.0 * (n - 1.0));
    bound.min(hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Purpose};
    use rand::Rng;

    #[test]
    fn clopper_pearson_matches_closed_forms() {
        // x = 0: P(X <= 0) = (1 - p)^n = delta, so p = 1 - delta^(1/n).
        for (n, delta) in [(1u64, 0.05), (10, 0.05), (1000, 0.01)] {
            let exact = 1.0 - f64::powf(delta, 1.0 / n as f64);
            assert!((clopper_pearson_upper(0, n, delta) - exact).abs() < 1e-12, "n = {n}");
        }
        // x = n - 1: P(X <= n - 1) = 1 - p^n = delta, so p = (1 - delta)^(1/n).
        let exact = f64::powf(0.95, 1.0 / 20.0);
        assert!((clopper_pearson_upper(19, 20, 0.05) - exact).abs() < 1e-12);
        assert_eq!(clopper_pearson_upper(5, 5, 0.05), 1.0);
        // Tabulated: 5 of 10, one-sided 95%: 0.7778 (the two-sided 90% interval's end).
        assert!((clopper_pearson_upper(5, 10, 0.05) - 0.77756).abs() < 1e-4);
    }

    #[test]
    fn binomial_cdf_hand_computed() {
        // n = 3, p = 0.5: P(X <= 1) = (1 + 3) / 8.
        assert!((binomial_cdf(1, 3, 0.5) - 0.5).abs() < 1e-15);
        assert!((binomial_cdf(0, 2, 0.25) - 0.5625).abs() < 1e-15);
        assert_eq!(binomial_cdf(3, 3, 0.7), 1.0);
    }

    #[test]
    fn binary_support_maps_the_bound_affinely() {
        // Z in {-1, 0} (minus an indicator): 3 of 10 draws are 0, i.e. "hi".
        let z = [-1.0, 0.0, -1.0, -1.0, 0.0, -1.0, -1.0, 0.0, -1.0, -1.0];
        let (u, m) = upper_bound(&z, Support::Binary { lo: -1.0, hi: 0.0 }, 0.05).unwrap();
        assert_eq!(m, BoundMethod::ClopperPearson);
        assert!((u - (-1.0 + clopper_pearson_upper(3, 10, 0.05))).abs() < 1e-15);
    }

    #[test]
    fn bad_input_is_an_error() {
        let s = Support::Interval { lo: 0.0, hi: 1.0 };
        assert!(matches!(upper_bound(&[0.5, 2.0], s, 0.05), Err(ConfidenceError::OutsideSupport { .. })));
        assert!(matches!(upper_bound(&[0.5], s, 0.05), Err(ConfidenceError::TooFew { .. })));
        assert!(matches!(upper_bound(&[0.5, 0.2], s, 1.0), Err(ConfidenceError::Delta(_))));
        let b = Support::Binary { lo: 0.0, hi: 1.0 };
        assert!(matches!(upper_bound(&[0.5], b, 0.05), Err(ConfidenceError::OutsideSupport { .. })));
        let bad = Support::Interval { lo: 1.0, hi: 0.0 };
        assert!(matches!(upper_bound(&[0.5, 0.2], bad, 0.05), Err(ConfidenceError::Support(_))));
        assert_eq!(upper_bound(&[1.0, 3.0], Support::Unbounded, 0.05), Ok((2.0, BoundMethod::None)));
    }

    /// The fraction of `reps` repetitions in which the bound from `n` draws is >= the true mean.
    fn coverage(
        support: Support,
        truth: f64,
        n: usize,
        reps: u64,
        draw: impl Fn(&mut rand_chacha::ChaCha8Rng) -> f64,
    ) -> f64 {
        let held = (0..reps)
            .filter(|&r| {
                let mut rng = stream(2018, Purpose::User, crate::streams::COVERAGE_TEST, r);
                let z: Vec<f64> = (0..n).map(|_| draw(&mut rng)).collect();
                upper_bound(&z, support, 0.05).unwrap().0 >= truth
            })
            .count();
        held as f64 / reps as f64
    }

    /// Exact coverage on simulated Bernoulli costs: the bound holds in >= 95% of 10,000
    /// repetitions, for p near the boundaries and in the middle.
    #[test]
    fn clopper_pearson_covers_at_least_95_percent() {
        let support = Support::Binary { lo: -1.0, hi: 0.0 };
        for (p, n) in [(0.5, 30), (0.05, 100), (0.45, 1000), (0.9, 10)] {
            // Z = 0 with probability p, else -1: E[Z] = p - 1.
            let c = coverage(support, p - 1.0, n, 10_000, |r| if r.random::<f64>() < p { 0.0 } else { -1.0 });
            assert!(c >= 0.95, "p = {p}, n = {n}: coverage {c}");
        }
    }

    /// Coverage on bounded, non-binary costs: a skewed discrete cost on [0, 100] (like
    /// the steps spent in a region) and a uniform one.
    #[test]
    fn empirical_bernstein_covers_at_least_95_percent() {
        let support = Support::Interval { lo: 0.0, hi: 100.0 };
        let skewed = |r: &mut rand_chacha::ChaCha8Rng| if r.random::<f64>() < 0.1 { 100.0 } else { 5.0 };
        let c = coverage(support, 0.1 * 100.0 + 0.9 * 5.0, 200, 10_000, skewed);
        assert!(c >= 0.95, "skewed: coverage {c}");
        let c = coverage(support, 50.0, 50, 10_000, |r| 100.0 * r.random::<f64>());
        assert!(c >= 0.95, "uniform: coverage {c}");
    }

    #[test]
    fn empirical_bernstein_shrinks_with_n_and_variance() {
        let wide: Vec<f64> = (0..1000).map(|i| (i % 2) as f64).collect();
        let narrow: Vec<f64> = (0..1000).map(|i| 0.5 + 0.01 * (i % 2) as f64).collect();
        let (w, n) = (
            empirical_bernstein_upper(&wide, 0.0, 1.0, 0.05),
            empirical_bernstein_upper(&narrow, 0.0, 1.0, 0.05),
        );
        // Hand-computed: V = 0.25025, ln 40 = 3.6889: 0.5 + sqrt(2 V ln40 / 1000) + 7 ln40 / 2997.
        let expected =
            0.5 + (2.0 * 0.250_250_250_25 * 40f64.ln() / 1000.0).sqrt() + 7.0 * 40f64.ln() / 2997.0;
        assert!((w - expected).abs() < 1e-9, "{w} vs {expected}");
        assert!(n - 0.505 < w - 0.5);
    }
}
