//! Separable CMA-ES (Ros & Hansen 2008): the diagonal form of [`super::CmaGaussian`],
//! O(D) per sample and per update (see the parent module for the update).

use super::{adapt_step_size, check_state, cumulate_pc, normalise, split_std, step};
use crate::distribution::{
    check_finite, check_floor, check_mixture, diagonal_statistic, DistributionError, ExpFamily,
};
use crate::normal::standard_normal;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The serialized form of a [`SepCmaGaussian`], checked on load.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SepCmaParts {
    /// m.
    pub mean: Vec<f64>,
    /// sigma > 0.
    pub sigma: f64,
    /// C's diagonal, every entry > 0.
    pub c: Vec<f64>,
    /// The step-size path p_sigma.
    pub p_sigma: Vec<f64>,
    /// The covariance path p_c.
    pub p_c: Vec<f64>,
    /// Updates so far.
    pub generation: u64,
}

/// N(m, sigma^2 diag(c)), updated as separable CMA-ES updates it (see the module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SepCmaParts", into = "SepCmaParts")]
pub struct SepCmaGaussian {
    parts: SepCmaParts,
}

impl TryFrom<SepCmaParts> for SepCmaGaussian {
    type Error = DistributionError;
    fn try_from(parts: SepCmaParts) -> Result<Self, DistributionError> {
        check_state(&parts.mean, parts.sigma, &parts.p_sigma, &parts.p_c)?;
        let d = parts.mean.len();
        if parts.c.len() != d {
            return Err(DistributionError::Length { what: "c", got: parts.c.len(), expected: d });
        }
        check_finite("c", &parts.c)?;
        if let Some(index) = parts.c.iter().position(|&c| c <= 0.0) {
            return Err(DistributionError::NotPositive { what: "c", index, value: parts.c[index] });
        }
        Ok(Self { parts })
    }
}

impl From<SepCmaGaussian> for SepCmaParts {
    fn from(g: SepCmaGaussian) -> Self {
        g.parts
    }
}

impl SepCmaGaussian {
    /// CMA's start N(mean, diag(std^2)): sigma = the largest std, c = (std / sigma)^2,
    /// paths zero.
    pub fn from_std(mean: Vec<f64>, std: &[f64]) -> Result<Self, DistributionError> {
        let (sigma, c) = split_std(&mean, std)?;
        let d = mean.len();
        Self::try_from(SepCmaParts {
            mean,
            sigma,
            c,
            p_sigma: vec![0.0; d],
            p_c: vec![0.0; d],
            generation: 0,
        })
    }
    /// The step size sigma.
    pub fn sigma(&self) -> f64 {
        self.parts.sigma
    }
}

impl ExpFamily for SepCmaGaussian {
    fn dim(&self) -> usize {
        self.parts.mean.len()
    }
    fn mean(&self) -> &[f64] {
        &self.parts.mean
    }
    fn std_devs(&self) -> Vec<f64> {
        self.parts.c.iter().map(|c| self.parts.sigma * c.sqrt()).collect()
    }
    fn sample_to_slice<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        sample_scaled(rng, &self.parts.mean, &self.std_devs(), out);
    }
    /// As the default, but with the standard deviations sigma sqrt(c_j) worked out once
    /// per population rather than once per sample (the same products, so the same bits).
    fn sample_rows<R: Rng + Send>(&self, rngs: &mut [R], out: &mut [f64]) {
        let std = self.std_devs();
        out.par_chunks_mut(self.dim())
            .zip(rngs.par_iter_mut())
            .for_each(|(row, rng)| sample_scaled(rng, &self.parts.mean, &std, row));
    }
    fn stat_len(&self) -> usize {
        2 * self.dim()
    }
    fn sufficient_statistic(&self, theta: &[f64], out: &mut [f64]) {
        diagonal_statistic(theta, out);
    }
    fn moments(&self) -> Vec<f64> {
        let p = &self.parts;
        let second = p.mean.iter().zip(&p.c).map(|(m, c)| p.sigma * p.sigma * c + m * m);
        p.mean.iter().copied().chain(second).collect()
    }
    /// The Gaussian with moment vector `eta` as a fresh CMA state: sigma = 1, c = the
    /// variances (raised to the floor), paths zero.
    fn inverse_moments(&self, eta: &[f64], floor: f64) -> Result<(Self, usize), DistributionError> {
        check_floor(floor)?;
        let d = self.dim();
        if eta.len() != 2 * d {
            return Err(DistributionError::Length { what: "eta", got: eta.len(), expected: 2 * d });
        }
        let mean = eta[..d].to_vec();
        let mut floored = 0;
        let c = eta[d..]
            .iter()
            .zip(&mean)
            .map(|(e2, m)| {
                let v = e2 - m * m;
                if v.is_nan() || v < floor {
                    floored += 1;
                    floor
                } else {
                    v
                }
            })
            .collect();
        let parts =
            SepCmaParts { mean, sigma: 1.0, c, p_sigma: vec![0.0; d], p_c: vec![0.0; d], generation: 0 };
        Ok((Self::try_from(parts)?, floored))
    }
    fn refit(
        &self,
        thetas: &[f64],
        c: &[f64],
        c0: f64,
        floor: f64,
    ) -> Result<(Self, usize), DistributionError> {
        let d = self.dim();
        check_mixture(c.len(), d, thetas, c, c0)?;
        check_floor(floor)?;
        let p = &self.parts;
        let Some(s) = step(&p.mean, p.sigma, thetas, c, c0, true) else {
            return Ok((self.clone(), 0));
        };
        let z_w: Vec<f64> = s.y_w.iter().zip(&p.c).map(|(y, c)| y / c.sqrt()).collect();
        let (p_sigma, sigma, h_sigma) = adapt_step_size(&p.p_sigma, &z_w, p.sigma, p.generation, &s);
        let (p_c, delta) = cumulate_pc(&p.p_c, &s, h_sigma);
        let r = s.rates;
        let keep = 1.0 - r.c_1 - r.c_mu + r.c_1 * delta;
        let mut cov: Vec<f64> = p.c.iter().zip(&p_c).map(|(c, pc)| keep * c + r.c_1 * pc * pc).collect();
        add_rank_mu(&mut cov, thetas, &p.mean, p.sigma, r.c_mu, &s.selected);
        let mut floored = 0;
        for v in &mut cov {
            if sigma * sigma * *v < floor {
                *v = floor / (sigma * sigma);
                floored += 1;
            }
        }
        let (sigma, scale) = normalise(sigma, cov.iter().copied().fold(0.0, f64::max));
        cov.iter_mut().for_each(|v| *v *= scale);
        let parts = SepCmaParts { mean: s.mean, sigma, c: cov, p_sigma, p_c, generation: p.generation + 1 };
        Ok((Self::try_from(parts)?, floored))
    }
}

crate::dispatched! {
    /// The rank-mu update of C's diagonal: cov_j += c_mu w_i y_ij^2 with
    /// y_i = (theta_i - m) / sigma, for each selected (i, w_i) in order.
    fn add_rank_mu(cov: &mut [f64], thetas: &[f64], mean: &[f64], sigma: f64, c_mu: f64, selected: &[(usize, f64)]) {
        let d = mean.len();
        for &(i, w) in selected {
            for ((v, t), m) in cov.iter_mut().zip(&thetas[i * d..(i + 1) * d]).zip(mean) {
                let y = (t - m) / sigma;
                *v += c_mu * w * y * y;
            }
        }
    }
}

/// out_j = mean_j + std_j z_j with z_j ~ N(0, 1) drawn in order.
fn sample_scaled<R: Rng + ?Sized>(rng: &mut R, mean: &[f64], std: &[f64], out: &mut [f64]) {
    for ((o, m), s) in out.iter_mut().zip(mean).zip(std) {
        let z = standard_normal(rng);
        *o = m + s * z;
    }
}
