//! The paper's full-covariance Gaussian: N(mu, Sigma), sampled through its Cholesky
//! factor in O(D^2).

use super::{
    check_finite, check_floor, check_mixture, full_statistic, mixture_mean, DistributionError, ExpFamily,
};
use crate::normal::standard_normal;
use nalgebra::DMatrix;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The serialized form of a [`FullGaussian`]. On load, mean and cov are checked as
/// [`FullGaussian::new`] checks them and the factor is recomputed from cov; the stored
/// factor is kept (a resumed run samples with the very same factor), but only when it
/// is finite, lower triangular with a positive diagonal, and reproduces cov
/// (`L L^T = Sigma` to a relative 1e-9).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FullParts {
    /// mu.
    pub mean: Vec<f64>,
    /// Sigma, row major D x D, symmetric positive definite.
    pub cov: Vec<f64>,
    /// The lower Cholesky factor L of Sigma, row major D x D.
    pub chol: Vec<f64>,
}

/// How far `L L^T` may be from Sigma, relative to Sigma's largest entry, for a stored
/// factor to be accepted on load.
const CHOL_TOLERANCE: f64 = 1e-9;

impl TryFrom<FullParts> for FullGaussian {
    type Error = DistributionError;
    fn try_from(parts: FullParts) -> Result<Self, DistributionError> {
        let FullParts { mean, cov, chol } = parts;
        let checked = Self::new(mean, cov)?;
        if checked.chol == chol {
            return Ok(checked);
        }
        let d = checked.dim();
        if chol.len() != d * d {
            return Err(DistributionError::Length { what: "chol", got: chol.len(), expected: d * d });
        }
        check_finite("chol", &chol)?;
        for i in 0..d {
            if let Some(j) = (i + 1..d).find(|&j| chol[i * d + j] != 0.0) {
                return Err(DistributionError::NotPositiveDefinite(format!(
                    ": the stored factor chol is not lower triangular (chol[{i}][{j}] = {})",
                    chol[i * d + j]
                )));
            }
            if chol[i * d + i] <= 0.0 {
                return Err(DistributionError::NotPositive {
                    what: "chol diagonal",
                    index: i,
                    value: chol[i * d + i],
                });
            }
        }
        let scale = checked.cov.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for i in 0..d {
            for j in 0..=i {
                let llt: f64 = (0..=j).map(|k| chol[i * d + k] * chol[j * d + k]).sum();
                let c = checked.cov[i * d + j];
                if (llt - c).abs() > CHOL_TOLERANCE * scale {
                    return Err(DistributionError::NotPositiveDefinite(format!(
                        ": the stored factor chol does not reproduce cov ((L L^T)[{i}][{j}] = {llt} \
                         but cov[{i}][{j}] = {c})"
                    )));
                }
            }
        }
        Ok(Self { chol, ..checked })
    }
}

impl From<FullGaussian> for FullParts {
    fn from(g: FullGaussian) -> Self {
        Self { mean: g.mean, cov: g.cov, chol: g.chol }
    }
}

/// Gaussian with full covariance, sampled through its Cholesky factor:
/// theta = mu + L z, z ~ N(0, I), Sigma = L L^T. Sampling costs O(D^2) per sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FullParts", into = "FullParts")]
pub struct FullGaussian {
    mean: Vec<f64>,
    /// Sigma, row major, D x D.
    cov: Vec<f64>,
    /// Lower Cholesky factor of Sigma, row major (kept so that sampling is cheap and a
    /// resumed run samples with the very same factor).
    pub(super) chol: Vec<f64>,
}

impl FullGaussian {
    /// N(mean, cov), `cov` row major D x D, symmetric positive definite.
    pub fn new(mean: Vec<f64>, cov: Vec<f64>) -> Result<Self, DistributionError> {
        let d = mean.len();
        if d == 0 {
            return Err(DistributionError::Empty);
        }
        if cov.len() != d * d {
            return Err(DistributionError::Length { what: "cov", got: cov.len(), expected: d * d });
        }
        check_finite("mean", &mean)?;
        check_finite("cov", &cov)?;
        if let Some(index) = (0..d).find(|&i| cov[i * d + i] <= 0.0) {
            return Err(DistributionError::NotPositive {
                what: "cov diagonal (variance)",
                index,
                value: cov[index * d + index],
            });
        }
        for i in 0..d {
            for j in 0..i {
                let (a, b) = (cov[i * d + j], cov[j * d + i]);
                if (a - b).abs() > 1e-12 * (a.abs() + b.abs()).max(f64::MIN_POSITIVE) {
                    return Err(DistributionError::NotPositiveDefinite(format!(
                        ": cov[{i}][{j}] = {a} but cov[{j}][{i}] = {b}"
                    )));
                }
            }
        }
        let m = DMatrix::from_row_slice(d, d, &cov);
        let chol = m.cholesky().ok_or_else(|| DistributionError::NotPositiveDefinite(String::new()))?;
        let chol = row_major(&chol.l());
        Ok(Self { mean, cov, chol })
    }

    /// N(mean, diag(std^2)) as a full-covariance Gaussian.
    pub fn from_std(mean: Vec<f64>, std: &[f64]) -> Result<Self, DistributionError> {
        let d = mean.len();
        if std.len() != d {
            return Err(DistributionError::Length { what: "std", got: std.len(), expected: d });
        }
        check_finite("std", std)?;
        if let Some(index) = std.iter().position(|&s| s <= 0.0) {
            return Err(DistributionError::NotPositive { what: "std", index, value: std[index] });
        }
        let mut cov = vec![0.0; d * d];
        for (i, s) in std.iter().enumerate() {
            cov[i * d + i] = s * s;
        }
        Self::new(mean, cov)
    }

    /// The covariance Sigma, row major.
    pub fn cov(&self) -> &[f64] {
        &self.cov
    }

    /// Symmetrise, raise diagonal entries below `floor` to it, and if the matrix is
    /// still not numerically positive definite, add a growing multiple of the identity
    /// (each addition counts as D floored variances).
    fn from_mean_cov(
        mean: Vec<f64>,
        mut cov: DMatrix<f64>,
        floor: f64,
    ) -> Result<(Self, usize), DistributionError> {
        check_floor(floor)?;
        let d = mean.len();
        let mut floored = 0;
        cov = (&cov + cov.transpose()) * 0.5;
        for i in 0..d {
            if cov[(i, i)].is_nan() || cov[(i, i)] < floor {
                cov[(i, i)] = floor;
                floored += 1;
            }
        }
        let scale = (cov.trace() / d as f64).max(f64::MIN_POSITIVE);
        let mut jitter = floor.max(1e-14 * scale);
        for _ in 0..60 {
            if let Some(chol) = cov.clone().cholesky() {
                let chol = row_major(&chol.l());
                let cov = row_major(&cov);
                check_finite("mean", &mean)?;
                check_finite("cov", &cov)?;
                return Ok((Self { mean, cov, chol }, floored));
            }
            for i in 0..d {
                cov[(i, i)] += jitter;
            }
            floored += d;
            jitter *= 4.0;
        }
        Err(DistributionError::NotPositiveDefinite(" even after adding jitter".into()))
    }
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

impl ExpFamily for FullGaussian {
    fn dim(&self) -> usize {
        self.mean.len()
    }
    fn mean(&self) -> &[f64] {
        &self.mean
    }
    fn std_devs(&self) -> Vec<f64> {
        let d = self.dim();
        (0..d).map(|i| self.cov[i * d + i].sqrt()).collect()
    }
    fn sample_to_slice<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        let d = self.dim();
        let z: Vec<f64> = (0..d).map(|_| standard_normal(rng)).collect();
        for (i, o) in out.iter_mut().enumerate() {
            let row = &self.chol[i * d..i * d + i + 1];
            *o = self.mean[i] + row.iter().zip(&z).map(|(l, z)| l * z).sum::<f64>();
        }
    }
    /// Batched: draws every z first (row i from `rngs[i]`), then one matrix product.
    fn sample_rows<R: Rng + Send>(&self, rngs: &mut [R], out: &mut [f64]) {
        let d = self.dim();
        let n = rngs.len();
        // Column-major D x n: column i is sample i's z.
        let mut z = vec![0.0; d * n];
        z.par_chunks_mut(d).zip(rngs.par_iter_mut()).for_each(|(col, rng)| {
            for x in col {
                *x = standard_normal(rng);
            }
        });
        let z = DMatrix::from_vec(d, n, z);
        let l = DMatrix::from_row_slice(d, d, &self.chol);
        let x = l * z; // D x n, column i = L z_i
        for (i, row) in out.chunks_exact_mut(d).enumerate() {
            for (j, o) in row.iter_mut().enumerate() {
                *o = self.mean[j] + x[(j, i)];
            }
        }
    }
    fn stat_len(&self) -> usize {
        let d = self.dim();
        d + d * d
    }
    fn sufficient_statistic(&self, theta: &[f64], out: &mut [f64]) {
        full_statistic(theta, out);
    }
    fn moments(&self) -> Vec<f64> {
        let d = self.dim();
        let mut eta = self.mean.clone();
        for i in 0..d {
            for j in 0..d {
                eta.push(self.cov[i * d + j] + self.mean[i] * self.mean[j]);
            }
        }
        eta
    }
    fn inverse_moments(&self, eta: &[f64], floor: f64) -> Result<(Self, usize), DistributionError> {
        let d = self.dim();
        if eta.len() != d + d * d {
            return Err(DistributionError::Length { what: "eta", got: eta.len(), expected: d + d * d });
        }
        let mean = eta[..d].to_vec();
        let cov = DMatrix::from_fn(d, d, |i, j| eta[d + i * d + j] - mean[i] * mean[j]);
        Self::from_mean_cov(mean, cov, floor)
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
        // Only samples with weight > 0 contribute: columns sqrt(c_i) (theta_i - mu').
        let used: Vec<usize> = (0..weights.len()).filter(|&i| weights[i] > 0.0).collect();
        let x = DMatrix::from_fn(d, used.len(), |j, k| {
            let i = used[k];
            weights[i].sqrt() * (thetas[i * d + j] - mean[j])
        });
        let e: Vec<f64> = self.mean.iter().zip(&mean).map(|(a, b)| a - b).collect();
        let old = DMatrix::from_row_slice(d, d, &self.cov);
        let cov = &x * x.transpose() + DMatrix::from_fn(d, d, |i, j| c0 * (old[(i, j)] + e[i] * e[j]));
        Self::from_mean_cov(mean, cov, floor)
    }
}
