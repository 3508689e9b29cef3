//! Sampling distributions from the natural exponential family (`docs/algorithm.md`,
//! "The sampling family"; paper Section 3).
//!
//! `f_v(theta) = exp(v^T Gamma(theta) - K(v))`. CCE works on the moment vector
//! `eta = m(v) = E_v[Gamma(theta)]` and maps back with `v = m^{-1}(eta)`:
//!
//! | family | `Gamma(theta)` | `eta = m(v)` | `m^{-1}(eta)` |
//! |---|---|---|---|
//! | [`DiagGaussian`] | `(theta, theta*theta)` elementwise | `(mu, sigma^2 + mu^2)` | `mu = eta1, sigma^2 = eta2 - eta1^2` |
//! | [`FullGaussian`] | `(theta, theta theta^T)` | `(mu, Sigma + mu mu^T)` | `mu = eta1, Sigma = eta2 - eta1 eta1^T` |
//!
//! The CCE update (Algorithm 1, step 11) is a convex combination of moment vectors:
//! `eta' = sum_i c_i Gamma(theta_i) + c0 eta`, with `c_i, c0 >= 0` summing to one. That is
//! the moment vector of the mixture `sum_i c_i delta(theta_i) + c0 f_v`, and
//! [`ExpFamily::refit`] computes `m^{-1}` of it in centred form,
//! `mu' = sum_i c_i theta_i + c0 mu`,
//! `Sigma' = sum_i c_i (theta_i - mu')(theta_i - mu')^T + c0 (Sigma + (mu - mu')(mu - mu')^T)`,
//! which is algebraically identical to `m^{-1}(eta')` but does not lose digits to the
//! cancellation in `eta2 - eta1^2` when the variance is small against the mean.
//! A variance floor guards against exact collapse; `refit` says how often it bound.

mod cma;
mod diag;
mod full;
pub use cma::{CmaGaussian, CmaParts, SepCmaGaussian, SepCmaParts};
pub use diag::{DiagGaussian, DiagParts};
pub use full::{FullGaussian, FullParts};

use rand::Rng;
use rayon::prelude::*;
use serde::{de::DeserializeOwned, Serialize};

/// Invalid parameters for a sampling distribution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DistributionError {
    /// The distribution would have no dimensions.
    #[error("the distribution needs at least one dimension")]
    Empty,
    /// Two inputs that must have the same length do not.
    #[error("{what} has length {got}, expected {expected}")]
    Length {
        /// Which input.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length it must have.
        expected: usize,
    },
    /// A parameter is NaN or infinite.
    #[error("{what}[{index}] = {value} is not finite")]
    NotFinite {
        /// Which parameter.
        what: &'static str,
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A standard deviation or variance is negative (or zero where it must be positive).
    #[error("{what}[{index}] = {value} must be positive")]
    NotPositive {
        /// Which parameter.
        what: &'static str,
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A covariance matrix is not symmetric positive definite.
    #[error("the covariance matrix is not symmetric positive definite{0}")]
    NotPositiveDefinite(String),
    /// The variance floor is negative or not finite.
    #[error("variance floor ({0}) must be finite and >= 0")]
    Floor(f64),
    /// Mixture weights are negative or do not sum to one.
    #[error("mixture weights must be >= 0 and sum to 1 (they sum to {0})")]
    Weights(f64),
}

/// A sampling distribution of the natural exponential family, as CCE needs it.
pub trait ExpFamily: Clone + Send + Sync + Serialize + DeserializeOwned {
    /// Dimension D of theta.
    fn dim(&self) -> usize;
    /// The mean mu: the distribution's "policy".
    fn mean(&self) -> &[f64];
    /// Marginal standard deviations, one per dimension.
    fn std_devs(&self) -> Vec<f64>;
    /// Draw one theta into `out` (length D).
    fn sample_to_slice<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]);
    /// Draw one theta per generator into the rows of `out` (`rngs.len()` x D, row
    /// major). Row i depends only on `rngs[i]`, so the result does not depend on the
    /// thread count.
    fn sample_rows<R: Rng + Send>(&self, rngs: &mut [R], out: &mut [f64]) {
        let d = self.dim();
        out.par_chunks_mut(d).zip(rngs.par_iter_mut()).for_each(|(row, rng)| self.sample_to_slice(rng, row));
    }
    /// Length of the sufficient statistic Gamma(theta) and of the moment vector.
    fn stat_len(&self) -> usize;
    /// The sufficient statistic Gamma(theta), written into `out` (length `stat_len`).
    fn sufficient_statistic(&self, theta: &[f64], out: &mut [f64]);
    /// The moment vector eta = m(v) = E_v[Gamma(theta)].
    fn moments(&self) -> Vec<f64>;
    /// The distribution with moment vector `eta`: v = m^{-1}(eta), with the variance
    /// floor applied. Returns the distribution and how many variances the floor raised.
    fn inverse_moments(&self, eta: &[f64], floor: f64) -> Result<(Self, usize), DistributionError>;
    /// The update towards the weighted samples (`thetas` holds the theta_i as rows,
    /// `weights` and `c0` are >= 0 and sum to one). For the paper's families it is
    /// m^{-1} of the convex combination `sum_i weights[i] Gamma(theta_i) + c0 m(self)`;
    /// the CMA families ([`CmaGaussian`], [`SepCmaGaussian`]) read the weights as
    /// CMA-ES's recombination weights instead. Returns the distribution and how many
    /// variances the floor raised.
    fn refit(
        &self,
        thetas: &[f64],
        weights: &[f64],
        c0: f64,
        floor: f64,
    ) -> Result<(Self, usize), DistributionError>;
}

/// Gamma(theta) = (theta, theta * theta elementwise) of the diagonal families.
fn diagonal_statistic(theta: &[f64], out: &mut [f64]) {
    let d = theta.len();
    out[..d].copy_from_slice(theta);
    for (o, t) in out[d..].iter_mut().zip(theta) {
        *o = t * t;
    }
}

/// Gamma(theta) = (theta, theta theta^T row major) of the full-covariance families.
fn full_statistic(theta: &[f64], out: &mut [f64]) {
    let d = theta.len();
    out[..d].copy_from_slice(theta);
    for i in 0..d {
        for j in 0..d {
            out[d + i * d + j] = theta[i] * theta[j];
        }
    }
}

/// Every entry of `v` finite, or the first that is not. `tell` checks a whole population
/// with it (57,100 numbers for the nav policy at n = 50), so the all-finite case is one
/// branch-free pass in eight lanes, which the compiler vectorises: x * 0 is 0 for a finite
/// x and NaN otherwise, and a NaN stays in its lane's sum. `position` then finds the culprit.
pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<(), DistributionError> {
    if all_finite(v) {
        return Ok(());
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(DistributionError::NotFinite { what, index, value: v[index] }),
        None => Ok(()),
    }
}

crate::dispatched! {
    /// Whether every entry of `v` is finite, in eight lanes (see [`check_finite`]).
    fn all_finite(v: &[f64]) -> bool {
        let chunks = v.chunks_exact(8);
        let rest = chunks.remainder();
        let mut lanes = [0.0f64; 8];
        for chunk in chunks {
            for (lane, x) in lanes.iter_mut().zip(chunk) {
                *lane += x * 0.0;
            }
        }
        lanes.iter().chain(rest).all(|x| x.is_finite())
    }
}

fn check_floor(floor: f64) -> Result<(), DistributionError> {
    if floor.is_finite() && floor >= 0.0 {
        Ok(())
    } else {
        Err(DistributionError::Floor(floor))
    }
}

fn check_mixture(
    n: usize,
    d: usize,
    thetas: &[f64],
    weights: &[f64],
    c0: f64,
) -> Result<(), DistributionError> {
    if weights.len() != n {
        return Err(DistributionError::Length { what: "weights", got: weights.len(), expected: n });
    }
    if thetas.len() != n * d {
        return Err(DistributionError::Length { what: "thetas", got: thetas.len(), expected: n * d });
    }
    let sum: f64 = weights.iter().sum::<f64>() + c0;
    if c0 < 0.0 || weights.iter().any(|&w| w.is_nan() || w < 0.0) || (sum - 1.0).abs() > 1e-9 {
        return Err(DistributionError::Weights(sum));
    }
    Ok(())
}

crate::dispatched! {
    /// The mixture's mean `sum_i c_i theta_i + c0 mu`.
    fn mixture_mean(mu: &[f64], thetas: &[f64], weights: &[f64], c0: f64) -> Vec<f64> {
        let mut mean: Vec<f64> = mu.iter().map(|m| c0 * m).collect();
        for (row, &c) in thetas.chunks_exact(mu.len()).zip(weights) {
            if c != 0.0 {
                for (m, t) in mean.iter_mut().zip(row) {
                    *m += c * t;
                }
            }
        }
        mean
    }
}

#[cfg(test)]
mod tests;
