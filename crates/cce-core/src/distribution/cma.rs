//! CMA-ES style updates behind the [`ExpFamily`] seam: beyond the paper.
//!
//! The paper's families refit the distribution to the weighted elites by moment
//! matching (Algorithm 1, step 11). The two families here keep CCE's elite rule and
//! its elite weights, but move the distribution as CMA-ES does (Hansen, "The CMA
//! Evolution Strategy: A Tutorial", 2016, Section 4 with positive weights only):
//!
//! - the mean moves by `c_m sigma y_w`, `y_w = sum_i w_i (theta_i - m) / sigma`;
//! - the step size sigma follows cumulative step-size adaptation (the path p_sigma);
//! - the covariance C learns from the evolution path p_c (rank one) and from the
//!   selected steps y_i (rank mu).
//!
//! The distribution is N(m, sigma^2 C). [`CmaGaussian`] keeps a full C (an
//! eigendecomposition per update, O(D^3): for small D); [`SepCmaGaussian`] keeps a
//! diagonal C with the learning rates of separable CMA-ES (Ros & Hansen 2008, c_1 and
//! c_mu times (D + 2) / 3), O(D) per sample and per update: for large D such as the
//! nav policy's.
//!
//! `refit(thetas, c, c0)` reads the optimizer's mixture weights as CMA's: the
//! recombination weights are `w_i = c_i / (1 - c0)` and the mean's learning rate is
//! `c_m = 1 - c0`, which is alpha when lambda = 0; alpha = 1 gives CMA-ES's own update.
//! The variance floor raises any sigma^2 C_jj below it. After each update C is scaled
//! to a largest diagonal entry of 1 and sigma takes the scale (the same distribution),
//! so that sigma is the largest marginal standard deviation, as at the start.

mod sep;
pub use sep::{SepCmaGaussian, SepCmaParts};

use super::{check_finite, check_floor, check_mixture, full_statistic, DistributionError, ExpFamily};
use crate::normal::standard_normal;
use nalgebra::{DMatrix, Dyn, SymmetricEigen};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The largest condition number of C that [`CmaGaussian`] lets an update leave.
const MAX_CONDITION: f64 = 1e14;

/// CMA-ES's learning rates for dimension `d` and variance-effective selection mass
/// `mu_eff` (the tutorial's Table 1, alpha_mu = 2).
#[derive(Clone, Copy, Debug)]
struct Rates {
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    /// E||N(0, I)||.
    chi: f64,
}

impl Rates {
    fn new(d: usize, mu_eff: f64, separable: bool) -> Self {
        let n = d as f64;
        let c_sigma = (mu_eff + 2.0) / (n + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n);
        let mut c_1 = 2.0 / ((n + 1.3).powi(2) + mu_eff);
        let mut c_mu = 2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((n + 2.0).powi(2) + mu_eff);
        if separable {
            c_1 *= (n + 2.0) / 3.0;
            c_mu *= (n + 2.0) / 3.0;
        }
        let c_1 = c_1.min(1.0);
        let c_mu = c_mu.clamp(0.0, 1.0 - c_1);
        let chi = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
        Self { c_sigma, d_sigma, c_c, c_1, c_mu, chi }
    }
}

/// The parts of a CMA update that do not depend on the covariance's form: the
/// recombination weights, the mean step y_w and the new step size.
struct Step {
    /// The selected samples' indices and weights w_i (summing to one).
    selected: Vec<(usize, f64)>,
    /// y_w = (m' - m) / (c_m sigma).
    y_w: Vec<f64>,
    mean: Vec<f64>,
    rates: Rates,
    mu_eff: f64,
}

/// Read `c, c0` as recombination weights and c_m; `None` when c_m = 0 (no update).
fn step(mean: &[f64], sigma: f64, thetas: &[f64], c: &[f64], c0: f64, separable: bool) -> Option<Step> {
    let d = mean.len();
    let c_m = 1.0 - c0;
    if c_m <= 0.0 {
        return None;
    }
    let selected: Vec<(usize, f64)> =
        c.iter().enumerate().filter(|(_, &w)| w > 0.0).map(|(i, &w)| (i, w / c_m)).collect();
    let mu_eff = 1.0 / selected.iter().map(|(_, w)| w * w).sum::<f64>();
    let mut y_w = vec![0.0; d];
    add_weighted_steps(&mut y_w, thetas, mean, sigma, &selected);
    let new_mean = mean.iter().zip(&y_w).map(|(m, y)| m + c_m * sigma * y).collect();
    Some(Step { selected, y_w, mean: new_mean, rates: Rates::new(d, mu_eff, separable), mu_eff })
}

crate::dispatched! {
    /// y_w += w_i (theta_i - m) / sigma for each selected (i, w_i), in order: one
    /// division per entry, which AVX2 does four at a time (a third of sep_cma's `tell`).
    fn add_weighted_steps(y_w: &mut [f64], thetas: &[f64], mean: &[f64], sigma: f64, selected: &[(usize, f64)]) {
        let d = mean.len();
        for &(i, w) in selected {
            for ((y, t), m) in y_w.iter_mut().zip(&thetas[i * d..(i + 1) * d]).zip(mean) {
                *y += w * (t - m) / sigma;
            }
        }
    }
}

/// Cumulate p_sigma with the whitened step `z_w = C^{-1/2} y_w`; returns the new path,
/// the new sigma and h_sigma (whether p_c may cumulate).
fn adapt_step_size(
    p_sigma: &[f64],
    z_w: &[f64],
    sigma: f64,
    generation: u64,
    s: &Step,
) -> (Vec<f64>, f64, bool) {
    let r = s.rates;
    let a = (r.c_sigma * (2.0 - r.c_sigma) * s.mu_eff).sqrt();
    let p: Vec<f64> = p_sigma.iter().zip(z_w).map(|(p, z)| (1.0 - r.c_sigma) * p + a * z).collect();
    let norm = p.iter().map(|x| x * x).sum::<f64>().sqrt();
    let g = (generation + 1) as f64;
    let unbiased = norm / (1.0 - (1.0 - r.c_sigma).powf(2.0 * g)).sqrt();
    let h_sigma = unbiased < (1.4 + 2.0 / (p.len() as f64 + 1.0)) * r.chi;
    let sigma = sigma * ((r.c_sigma / r.d_sigma) * (norm / r.chi - 1.0)).exp();
    (p, sigma, h_sigma)
}

/// Cumulate p_c; returns it and the rank-one correction delta(h_sigma).
fn cumulate_pc(p_c: &[f64], s: &Step, h_sigma: bool) -> (Vec<f64>, f64) {
    let r = s.rates;
    let a = if h_sigma { (r.c_c * (2.0 - r.c_c) * s.mu_eff).sqrt() } else { 0.0 };
    let p = p_c.iter().zip(&s.y_w).map(|(p, y)| (1.0 - r.c_c) * p + a * y).collect();
    let delta = if h_sigma { 0.0 } else { r.c_c * (2.0 - r.c_c) };
    (p, delta)
}

/// Move C's scale into sigma so that C's largest diagonal entry is 1: sigma^2 C is
/// unchanged, and so is every later update (CSA and both covariance updates are
/// invariant under sigma -> s sigma, C -> C / s^2). Without it, a variance floor that
/// holds sigma^2 C_jj while CSA keeps shrinking sigma would grow C until it overflows.
/// Returns the new sigma and the factor for C.
fn normalise(sigma: f64, max_diagonal: f64) -> (f64, f64) {
    (sigma * max_diagonal.sqrt(), 1.0 / max_diagonal)
}

fn check_state(mean: &[f64], sigma: f64, p_sigma: &[f64], p_c: &[f64]) -> Result<(), DistributionError> {
    let d = mean.len();
    if d == 0 {
        return Err(DistributionError::Empty);
    }
    for (what, v) in [("p_sigma", p_sigma), ("p_c", p_c)] {
        if v.len() != d {
            return Err(DistributionError::Length { what, got: v.len(), expected: d });
        }
        check_finite(what, v)?;
    }
    check_finite("mean", mean)?;
    if !(sigma.is_finite() && sigma > 0.0) {
        return Err(DistributionError::NotPositive { what: "sigma", index: 0, value: sigma });
    }
    Ok(())
}

// ---------------------------------------------------------------------------------
// Full covariance
// ---------------------------------------------------------------------------------

/// The serialized form of a [`CmaGaussian`]: checked, and its eigendecomposition
/// recomputed, on load.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CmaParts {
    /// m.
    pub mean: Vec<f64>,
    /// sigma > 0.
    pub sigma: f64,
    /// C, row major D x D, symmetric positive definite.
    pub cov: Vec<f64>,
    /// The step-size path p_sigma.
    pub p_sigma: Vec<f64>,
    /// The covariance path p_c.
    pub p_c: Vec<f64>,
    /// Updates so far.
    pub generation: u64,
}

/// N(m, sigma^2 C) with a full C, updated as CMA-ES updates it (see the module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CmaParts", into = "CmaParts")]
pub struct CmaGaussian {
    parts: CmaParts,
    /// C = B diag(eig) B^T; B row major.
    b: Vec<f64>,
    /// sqrt of C's eigenvalues.
    d: Vec<f64>,
}

impl TryFrom<CmaParts> for CmaGaussian {
    type Error = DistributionError;
    fn try_from(parts: CmaParts) -> Result<Self, DistributionError> {
        check_state(&parts.mean, parts.sigma, &parts.p_sigma, &parts.p_c)?;
        let d = parts.mean.len();
        if parts.cov.len() != d * d {
            return Err(DistributionError::Length { what: "cov", got: parts.cov.len(), expected: d * d });
        }
        check_finite("cov", &parts.cov)?;
        let c = DMatrix::from_row_slice(d, d, &parts.cov);
        if (&c - c.transpose()).amax() > 1e-12 * c.amax() {
            return Err(DistributionError::NotPositiveDefinite(": C is not symmetric".into()));
        }
        Self::with_decomposition(parts, SymmetricEigen::new(c))
    }
}

impl CmaGaussian {
    /// The distribution from checked parts and the eigendecomposition of their C;
    /// an error if an eigenvalue is not > 0.
    fn with_decomposition(parts: CmaParts, eig: SymmetricEigen<f64, Dyn>) -> Result<Self, DistributionError> {
        if let Some(v) = eig.eigenvalues.iter().find(|&&v| !(v.is_finite() && v > 0.0)) {
            return Err(DistributionError::NotPositiveDefinite(format!(": C has eigenvalue {v}")));
        }
        let b = eig.eigenvectors.transpose().as_slice().to_vec();
        let sqrt = eig.eigenvalues.iter().map(|v| v.sqrt()).collect();
        Ok(Self { parts, b, d: sqrt })
    }
}

impl From<CmaGaussian> for CmaParts {
    fn from(g: CmaGaussian) -> Self {
        g.parts
    }
}

impl CmaGaussian {
    /// CMA's start N(mean, diag(std^2)): sigma = the largest std, C = diag(std / sigma)^2,
    /// paths zero.
    pub fn from_std(mean: Vec<f64>, std: &[f64]) -> Result<Self, DistributionError> {
        let (sigma, c_diag) = split_std(&mean, std)?;
        let d = mean.len();
        let mut cov = vec![0.0; d * d];
        for (i, c) in c_diag.iter().enumerate() {
            cov[i * d + i] = *c;
        }
        Self::try_from(CmaParts { mean, sigma, cov, p_sigma: vec![0.0; d], p_c: vec![0.0; d], generation: 0 })
    }
    /// The step size sigma.
    pub fn sigma(&self) -> f64 {
        self.parts.sigma
    }
    /// C (not sigma^2 C), row major.
    pub fn cov(&self) -> &[f64] {
        &self.parts.cov
    }
}

/// sigma = max std and C's diagonal (std / sigma)^2, after checking `std`.
fn split_std(mean: &[f64], std: &[f64]) -> Result<(f64, Vec<f64>), DistributionError> {
    if std.len() != mean.len() {
        return Err(DistributionError::Length { what: "std", got: std.len(), expected: mean.len() });
    }
    check_finite("std", std)?;
    if let Some(index) = std.iter().position(|&s| s <= 0.0) {
        return Err(DistributionError::NotPositive { what: "std", index, value: std[index] });
    }
    let sigma = std.iter().copied().fold(0.0, f64::max);
    Ok((sigma, std.iter().map(|s| (s / sigma).powi(2)).collect()))
}

impl ExpFamily for CmaGaussian {
    fn dim(&self) -> usize {
        self.parts.mean.len()
    }
    fn mean(&self) -> &[f64] {
        &self.parts.mean
    }
    fn std_devs(&self) -> Vec<f64> {
        let d = self.dim();
        (0..d).map(|i| self.parts.sigma * self.parts.cov[i * d + i].sqrt()).collect()
    }
    /// theta = m + sigma B (D z), z ~ N(0, I).
    fn sample_to_slice<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        let d = self.dim();
        let dz: Vec<f64> = self.d.iter().map(|s| s * standard_normal(rng)).collect();
        for (i, o) in out.iter_mut().enumerate() {
            let row = &self.b[i * d..(i + 1) * d];
            *o = self.parts.mean[i] + self.parts.sigma * row.iter().zip(&dz).map(|(b, z)| b * z).sum::<f64>();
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
        let (d, s2) = (self.dim(), self.parts.sigma.powi(2));
        let m = &self.parts.mean;
        let second = (0..d * d).map(|k| s2 * self.parts.cov[k] + m[k / d] * m[k % d]);
        m.iter().copied().chain(second).collect()
    }
    /// The Gaussian with moment vector `eta` as a fresh CMA state: sigma = 1, C = Sigma
    /// (diagonal raised to the floor), paths zero.
    fn inverse_moments(&self, eta: &[f64], floor: f64) -> Result<(Self, usize), DistributionError> {
        check_floor(floor)?;
        let d = self.dim();
        if eta.len() != d + d * d {
            return Err(DistributionError::Length { what: "eta", got: eta.len(), expected: d + d * d });
        }
        let mean = eta[..d].to_vec();
        let mut cov: Vec<f64> = (0..d * d).map(|k| eta[d + k] - mean[k / d] * mean[k % d]).collect();
        let mut floored = 0;
        for i in 0..d {
            if cov[i * d + i].is_nan() || cov[i * d + i] < floor {
                cov[i * d + i] = floor;
                floored += 1;
            }
        }
        let parts =
            CmaParts { mean, sigma: 1.0, cov, p_sigma: vec![0.0; d], p_c: vec![0.0; d], generation: 0 };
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
        let Some(s) = step(&p.mean, p.sigma, thetas, c, c0, false) else {
            return Ok((self.clone(), 0));
        };
        // z_w = C^{-1/2} y_w = B D^{-1} B^T y_w.
        let b = DMatrix::from_row_slice(d, d, &self.b);
        let bty = b.transpose() * nalgebra::DVector::from_column_slice(&s.y_w);
        let scaled = nalgebra::DVector::from_iterator(d, bty.iter().zip(&self.d).map(|(v, s)| v / s));
        let z_w = (&b * scaled).as_slice().to_vec();
        let (p_sigma, sigma, h_sigma) = adapt_step_size(&p.p_sigma, &z_w, p.sigma, p.generation, &s);
        let (p_c, delta) = cumulate_pc(&p.p_c, &s, h_sigma);
        let r = s.rates;
        // C' = (1 - c_1 - c_mu + c_1 delta) C + c_1 p_c p_c^T + c_mu sum_i w_i y_i y_i^T.
        let keep = 1.0 - r.c_1 - r.c_mu + r.c_1 * delta;
        let mut cov = DMatrix::from_row_slice(d, d, &p.cov) * keep;
        let pc = nalgebra::DVector::from_column_slice(&p_c);
        cov += &pc * pc.transpose() * r.c_1;
        for &(i, w) in &s.selected {
            let y = nalgebra::DVector::from_iterator(
                d,
                thetas[i * d..(i + 1) * d].iter().zip(&p.mean).map(|(t, m)| (t - m) / p.sigma),
            );
            cov += &y * y.transpose() * (r.c_mu * w);
        }
        cov = (&cov + cov.transpose()) * 0.5;
        let mut floored = 0;
        for i in 0..d {
            if sigma * sigma * cov[(i, i)] < floor {
                cov[(i, i)] = floor / (sigma * sigma);
                floored += 1;
            }
        }
        let (sigma, scale) = normalise(sigma, cov.diagonal().iter().copied().fold(0.0, f64::max));
        let mut cov = cov * scale;
        // One eigendecomposition per update, for sampling and the next whitening.
        // Rounding can leave an eigenvalue of an ill-conditioned C at or below zero: add
        // to the diagonal until the condition number is at most 1e14 (as pycma does);
        // C + delta I has the same eigenvectors and eigenvalues raised by delta.
        let mut eig = SymmetricEigen::new(cov.clone());
        let (lo, hi) = (eig.eigenvalues.min(), eig.eigenvalues.max());
        if lo <= hi * MAX_CONDITION.recip() {
            let delta = hi * MAX_CONDITION.recip() - lo;
            cov += DMatrix::identity(d, d) * delta;
            eig.eigenvalues.add_scalar_mut(delta);
        }
        let cov = cov.transpose().as_slice().to_vec();
        let parts = CmaParts { mean: s.mean, sigma, cov, p_sigma, p_c, generation: p.generation + 1 };
        Ok((Self::with_decomposition(parts, eig)?, floored))
    }
}
