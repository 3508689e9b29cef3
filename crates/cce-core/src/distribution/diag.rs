//! The paper's diagonal Gaussian: N(mu, diag(sigma^2)), sampled in O(D).

use super::{
    check_finite, check_floor, check_mixture, diagonal_statistic, mixture_mean, DistributionError, ExpFamily,
};
use crate::normal::standard_normal;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The serialized form of a [`DiagGaussian`]: checked as [`DiagGaussian::new`] checks
/// on load.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiagParts {
    /// mu.
    pub mean: Vec<f64>,
    /// sigma, every entry finite and > 0.
    pub std: Vec<f64>,
}

/// Gaussian with diagonal covariance: theta_j ~ N(mu_j, sigma_j^2) independently.
/// Sampling costs O(D) per sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "DiagParts", into = "DiagParts")]
pub struct DiagGaussian {
    mean: Vec<f64>,
    std: Vec<f64>,
}

impl TryFrom<DiagParts> for DiagGaussian {
    type Error = DistributionError;
    fn try_from(parts: DiagParts) -> Result<Self, DistributionError> {
        Self::new(parts.mean, parts.std)
    }
}

impl From<DiagGaussian> for DiagParts {
    fn from(g: DiagGaussian) -> Self {
        Self { mean: g.mean, std: g.std }
    }
}

impl DiagGaussian {
    /// N(mean, diag(std^2)). Every std must be finite and > 0.
    pub fn new(mean: Vec<f64>, std: Vec<f64>) -> Result<Self, DistributionError> {
        if mean.is_empty() {
            return Err(DistributionError::Empty);
        }
        if std.len() != mean.len() {
            return Err(DistributionError::Length { what: "std", got: std.len(), expected: mean.len() });
        }
        check_finite("mean", &mean)?;
        check_finite("std", &std)?;
        if let Some(index) = std.iter().position(|&s| s <= 0.0) {
            return Err(DistributionError::NotPositive { what: "std", index, value: std[index] });
        }
        Ok(Self { mean, std })
    }

    /// N(mean, std^2 I).
    pub fn isotropic(mean: Vec<f64>, std: f64) -> Result<Self, DistributionError> {
        let n = mean.len();
        Self::new(mean, vec![std; n])
    }

    fn from_mean_var(
        mean: Vec<f64>,
        mut var: Vec<f64>,
        floor: f64,
    ) -> Result<(Self, usize), DistributionError> {
        check_floor(floor)?;
        let mut floored = 0;
        for v in &mut var {
            if v.is_nan() || *v < floor {
                *v = floor;
                floored += 1;
            }
        }
        let std: Vec<f64> = var.iter().map(|v| v.sqrt()).collect();
        Ok((Self::new(mean, std)?, floored))
    }
}

impl ExpFamily for DiagGaussian {
    fn dim(&self) -> usize {
        self.mean.len()
    }
    fn mean(&self) -> &[f64] {
        &self.mean
    }
    fn std_devs(&self) -> Vec<f64> {
        self.std.clone()
    }
    fn sample_to_slice<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        for ((o, m), s) in out.iter_mut().zip(&self.mean).zip(&self.std) {
            let z = standard_normal(rng);
            *o = m + s * z;
        }
    }
    fn stat_len(&self) -> usize {
        2 * self.dim()
    }
    fn sufficient_statistic(&self, theta: &[f64], out: &mut [f64]) {
        diagonal_statistic(theta, out);
    }
    fn moments(&self) -> Vec<f64> {
        let second = self.mean.iter().zip(&self.std).map(|(m, s)| s * s + m * m);
        self.mean.iter().copied().chain(second).collect()
    }
    fn inverse_moments(&self, eta: &[f64], floor: f64) -> Result<(Self, usize), DistributionError> {
        let d = self.dim();
        if eta.len() != 2 * d {
            return Err(DistributionError::Length { what: "eta", got: eta.len(), expected: 2 * d });
        }
        let mean = eta[..d].to_vec();
        let var = eta[d..].iter().zip(&mean).map(|(e2, m)| e2 - m * m).collect();
        Self::from_mean_var(mean, var, floor)
    }
    fn refit(
        &self,
        thetas: &[f64],
        weights: &[f64],
        c0: f64,
        floor: f64,
    ) -> Result<(Self, usize), DistributionError> {
        let d = self.dim();
        check_mixture(weights.len(), d, thetas, weights, c0)?;
        let mean = mixture_mean(&self.mean, thetas, weights, c0);
        let mut var: Vec<f64> = (0..d)
            .map(|j| {
                let e = self.mean[j] - mean[j];
                c0 * (self.std[j] * self.std[j] + e * e)
            })
            .collect();
        add_spreads(&mut var, thetas, &mean, weights);
        Self::from_mean_var(mean, var, floor)
    }
}

crate::dispatched! {
    /// var_j += c_i (theta_ij - mean_j)^2 for each sample i with c_i != 0, in order.
    fn add_spreads(var: &mut [f64], thetas: &[f64], mean: &[f64], weights: &[f64]) {
        for (row, &c) in thetas.chunks_exact(mean.len()).zip(weights) {
            if c != 0.0 {
                for ((v, t), m) in var.iter_mut().zip(row).zip(mean) {
                    let e = t - m;
                    *v += c * e * e;
                }
            }
        }
    }
}
