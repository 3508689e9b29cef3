//! The Gaussian MLP policy of the gradient baselines (`docs/nav.md`, "Policy").
//!
//! pi_theta(a | s) = Normal(mu_theta(s), diag(exp(2 * log_std))), where mu_theta is a
//! tanh MLP with a linear output layer (4 -> 30 -> 30 -> 2 in the paper) and log_std
//! is a state-independent vector. The flat parameter vector theta holds, for each
//! layer, W row-major (out x in) then b, and finally log_std.
//! [`GaussianMlp::without_output_bias`] holds the output layer's b at 0 (it stays in
//! theta, and every gradient and Fisher product is 0 there, so that no update moves
//! it): with no hidden layer that is the linear Gaussian policy mean = K s.
//!
//! - log-likelihood: log pi(a|s) = sum_j [-((a_j - mu_j) / sigma_j)^2 / 2 -
//!   log sigma_j - log(2 pi) / 2], with d/dmu_j = (a_j - mu_j) / sigma_j^2 and
//!   d/dlog_std_j = ((a_j - mu_j) / sigma_j)^2 - 1, pushed through the MLP by
//!   hand-written backpropagation;
//! - KL(p || q) = sum_j log(sigma_q,j / sigma_p,j)
//!   + (sigma_p,j^2 + (mu_p,j - mu_q,j)^2) / (2 sigma_q,j^2) - 1/2;
//! - the Fisher matrix of the mean KL at theta_old = theta (Schulman et al. 2015,
//!   Appendix C): F = (1/n) sum_s J_s^T M J_s with J_s the Jacobian of
//!   (mu(s), log_std) and M = diag(1 / sigma^2, 2). [`GaussianMlp::fvp`] computes F v
//!   exactly with one forward-mode pass (J_s v) and one backward pass (J_s^T ...) per
//!   state, never forming F.
//!
//! The batch functions ([`GaussianMlp::fvp`], [`GaussianMlp::mean_kl`], ...) split
//! the rows into fixed chunks evaluated in parallel and add the chunks' results in
//! order: the numbers do not depend on the thread count.
//!
//! Performance: [`GaussianMlp::forward`] runs the network once over a batch of rows
//! and keeps every layer's activations ([`Forward`]); log-likelihoods, gradients, KLs
//! and the Fisher operator of the same rows then reuse them instead of recomputing
//! the forward pass (and its tanh) row by row. The kernels run over contiguous
//! buffers without allocating per row, and on x86-64 they are compiled a second time
//! for AVX2, chosen at run time; they never fuse a multiply and an add, so both
//! versions, and the row-by-row functions ([`GaussianMlp::mean`],
//! [`GaussianMlp::log_prob`], ...), give the same bits.

use cce_core::normal::standard_normal;
use cce_rl::Architecture;
use rand::Rng;
use rayon::prelude::*;
use std::borrow::Cow;

/// Errors of the policy.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum PolicyError {
    /// A layer has no units.
    #[error("layer sizes ({sizes:?}) must all be positive")]
    EmptyLayer {
        /// The sizes given, input first.
        sizes: Vec<usize>,
    },
    /// The parameter vector has the wrong length.
    #[error("parameter vector length ({got}) must be {expected} for layer sizes {sizes:?}")]
    ParamLength {
        /// Expected length.
        expected: usize,
        /// Length given.
        got: usize,
        /// The layer sizes, input first.
        sizes: Vec<usize>,
    },
    /// A parameter is NaN or infinite.
    #[error("parameter {index} ({value}) must be finite")]
    NonFinite {
        /// Index in the flat vector.
        index: usize,
        /// The value.
        value: f64,
    },
}

/// A diagonal Gaussian policy whose mean is a tanh MLP (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct GaussianMlp {
    sizes: Vec<usize>,
    params: Vec<f64>,
    /// Every layer's weights transposed (in x out, padded), concatenated: the forward
    /// kernels run over contiguous output units.
    wt: Vec<f64>,
    /// Every layer's weights (out x in, padded), for the backward kernels.
    wp: Vec<f64>,
    /// Whether the output layer's bias is free (true) or held at 0.
    output_bias: bool,
}

/// The number of parameters for layer sizes `sizes` (input, hidden..., output): the
/// mean network's, laid out as cce-rl's MLP ([`Architecture`]), plus one log std per output.
pub fn param_count(sizes: &[usize]) -> usize {
    let outputs = sizes.last().copied().unwrap_or(0);
    Architecture::Mlp { sizes: sizes.to_vec() }.param_count() + outputs
}

mod batch;
mod kernels;
use batch::*;
pub use batch::{Fisher, Forward};
use kernels::*;

impl GaussianMlp {
    /// A policy with the given layer sizes (input, hidden..., output) and flat
    /// parameters (layout in the module docs).
    pub fn new(sizes: Vec<usize>, params: Vec<f64>) -> Result<Self, PolicyError> {
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(PolicyError::EmptyLayer { sizes });
        }
        let expected = param_count(&sizes);
        if params.len() != expected {
            return Err(PolicyError::ParamLength { expected, got: params.len(), sizes });
        }
        check_finite(&params)?;
        let wt = transpose_weights(&sizes, &params);
        let wp = pad_weights(&sizes, &params);
        Ok(Self { sizes, params, wt, wp, output_bias: true })
    }

    /// The same policy with the output layer's bias held at 0 (module docs): the
    /// bias is set to 0 now and every gradient and Fisher product is 0 there.
    pub fn without_output_bias(mut self) -> Self {
        self.output_bias = false;
        let mut params = std::mem::take(&mut self.params);
        self.hold_output_bias(&mut params);
        self.wt = transpose_weights(&self.sizes, &params);
        self.wp = pad_weights(&self.sizes, &params);
        self.params = params;
        self
    }

    /// Whether the output layer's bias is free (not held at 0).
    pub fn has_output_bias(&self) -> bool {
        self.output_bias
    }

    /// Zeroes the output bias entries of `v` (a vector in parameter space) if the
    /// bias is held at 0.
    pub(crate) fn hold_output_bias(&self, v: &mut [f64]) {
        if !self.output_bias {
            let (len, ad) = (v.len(), self.act_dim());
            v[len - 2 * ad..len - ad].iter_mut().for_each(|b| *b = 0.0);
        }
    }

    /// A freshly initialised policy: its mean network is CCE's initial MLP for `seed`
    /// (cce-rl's [`Architecture::init`]: Glorot-uniform weights, as rllab, zero biases),
    /// and its log std is `log_std` everywhere.
    pub fn init(sizes: Vec<usize>, log_std: f64, seed: u64) -> Result<Self, PolicyError> {
        let mean_params = Architecture::Mlp { sizes: sizes.clone() }.init(seed);
        Self::from_mean_params(sizes, &mean_params, log_std)
    }

    /// A policy whose mean network has the flat parameters `mean_params` (every
    /// layer, without log std) and whose log std is `log_std` for every action: e.g.
    /// a CCE policy's theta as a starting point. Note that CCE squashes its output
    /// with tanh while this mean is linear and clipped by the environment, so the two
    /// policies act alike only where the output lies well inside [-1, 1].
    pub fn from_mean_params(
        sizes: Vec<usize>,
        mean_params: &[f64],
        log_std: f64,
    ) -> Result<Self, PolicyError> {
        let act_dim = sizes.last().copied().unwrap_or(0);
        let mut params = mean_params.to_vec();
        params.extend(std::iter::repeat_n(log_std, act_dim));
        Self::new(sizes, params)
    }

    /// Layer sizes, input first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Observation length.
    pub fn obs_dim(&self) -> usize {
        self.sizes[0]
    }

    /// Action length.
    pub fn act_dim(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// The flat parameter vector.
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// The same architecture with other parameters.
    pub fn with_params(&self, params: Vec<f64>) -> Result<Self, PolicyError> {
        let p = Self::new(self.sizes.clone(), params)?;
        Ok(if self.output_bias { p } else { p.without_output_bias() })
    }

    /// The state-independent log standard deviations.
    pub fn log_std(&self) -> &[f64] {
        &self.params[self.params.len() - self.act_dim()..]
    }

    /// The mean action mu(obs).
    pub fn mean(&self, obs: &[f64]) -> Vec<f64> {
        self.activations(obs).pop().unwrap_or_default()
    }

    /// A sampled action mu(obs) + sigma * eps, eps ~ Normal(0, I) (unclipped).
    pub fn sample<R: Rng>(&self, obs: &[f64], rng: &mut R) -> Vec<f64> {
        let mut a = self.mean(obs);
        for (a, ls) in a.iter_mut().zip(self.log_std()) {
            let eps = standard_normal(rng);
            *a += ls.exp() * eps;
        }
        a
    }

    /// log pi(act | obs).
    pub fn log_prob(&self, obs: &[f64], act: &[f64]) -> f64 {
        row_log_prob(&self.mean(obs), act, self.log_std())
    }

    /// Adds `weight * d log pi(act | obs) / d theta` to `grad`.
    pub fn add_grad_log_prob(&self, obs: &[f64], act: &[f64], weight: f64, grad: &mut [f64]) {
        let acts = self.activations(obs);
        grad_kernel(self, std::slice::from_ref(&acts), &[0], act, &[weight], grad);
        self.hold_output_bias(grad);
    }

    /// KL(self(.|obs) || other(.|obs)).
    pub fn kl(&self, other: &Self, obs: &[f64]) -> f64 {
        row_kl(&self.mean(obs), &other.mean(obs), &KlTerms::new(self, other))
    }

    /// The mean over the observations (rows of `observations`) of KL(self || other).
    pub fn mean_kl(&self, other: &Self, observations: &[f64]) -> f64 {
        self.forward(observations).mean_kl(&other.forward(observations))
    }

    /// F v, the Fisher matrix of the mean KL over the rows of `observations` times `v`
    /// (module docs). To apply F repeatedly, build [`GaussianMlp::fisher`] once.
    pub fn fvp(&self, observations: &[f64], v: &[f64]) -> Vec<f64> {
        self.fisher(observations).apply(v)
    }

    /// The Fisher matrix of the mean KL over the rows of `observations`, as an
    /// operator: the forward activations are computed once, each
    /// [`Fisher::apply`] costs one forward-mode and one backward pass per row.
    pub fn fisher(&self, observations: &[f64]) -> Fisher<'_> {
        Fisher { forward: Cow::Owned(self.forward(observations)) }
    }

    /// sum_i weights_i * d log pi(a_i | s_i) / d theta over the rows of `observations`
    /// and `actions`.
    pub fn weighted_grad_log_prob(&self, observations: &[f64], actions: &[f64], weights: &[f64]) -> Vec<f64> {
        self.forward(observations).weighted_grad_log_prob(actions, weights)
    }

    /// log pi(a_i | s_i) for every row of `observations` and `actions`.
    pub fn log_probs(&self, observations: &[f64], actions: &[f64]) -> Vec<f64> {
        self.forward(observations).log_probs(actions)
    }

    /// The forward pass over every row of `observations`, kept for reuse (see
    /// [`Forward`]).
    pub fn forward(&self, observations: &[f64]) -> Forward {
        let od = self.obs_dim();
        let chunks = observations
            .par_chunks(CHUNK_ROWS * od)
            .map(|chunk| {
                let n = chunk.len() / od;
                forward_kernel(self, &chunk[..n * od])
            })
            .collect();
        Forward { policy: self.clone(), rows: observations.len() / od, chunks }
    }

    /// The activations of every layer for `obs`: the input, the tanh of each hidden
    /// layer, and the linear output mu.
    fn activations(&self, obs: &[f64]) -> Vec<Vec<f64>> {
        forward_kernel(self, obs)
    }

    /// Adds (d mu / d theta)^T g_mu to `grad` (backpropagation through the layers).
    #[cfg(test)]
    fn backward(&self, acts: &[Vec<f64>], g_out: Vec<f64>, grad: &mut [f64]) {
        let width = self.sizes.iter().copied().max().unwrap_or(0);
        let (mut g, mut g_in) = (vec![vec![0.0; width]], vec![vec![0.0; width]]);
        g[0][..g_out.len()].copy_from_slice(&g_out);
        self.backward_rows(&[(acts, 0)], &mut g, &mut g_in, grad);
    }

    /// The activations of every layer (input first) for the rows of `input`, each
    /// layer a row-major buffer (rows x units). Per unit: bias + (the products of the
    /// weights and inputs, added in input order), tanh on the hidden layers.
    #[inline(always)]
    fn forward_rows(&self, input: &[f64]) -> Vec<Vec<f64>> {
        let n_layers = self.sizes.len() - 1;
        let rows = input.len() / self.obs_dim();
        let mut acts = Vec::with_capacity(n_layers + 1);
        acts.push(input.to_vec());
        for (l, layer) in layers(&self.sizes).enumerate() {
            let Layer { n_in, n_out, off, wt_off, .. } = layer;
            let stride = round4(n_out);
            let wt = &self.wt[wt_off..wt_off + n_in * stride];
            let bias = &self.params[off + n_in * n_out..off + n_in * n_out + n_out];
            let mut out = vec![0.0; rows * n_out];
            for (x, z) in acts[l].chunks_exact(n_in).zip(out.chunks_exact_mut(n_out)) {
                mat_vec(wt, stride, x, -0.0, z);
                for (zi, bi) in z.iter_mut().zip(bias) {
                    *zi += bi; // = bias + sum (addition commutes exactly)
                }
                if l + 1 < n_layers {
                    for zi in z.iter_mut() {
                        *zi = zi.tanh();
                    }
                }
            }
            acts.push(out);
        }
        acts
    }

    /// d log pi(act | s) / d mu times `weight` into `g_mu`, and its log-std part added
    /// to `grad`, given mu(s).
    #[inline(always)]
    fn grad_log_prob_head(&self, mu: &[f64], act: &[f64], weight: f64, g_mu: &mut [f64], grad: &mut [f64]) {
        let ad = self.act_dim();
        let ls_off = self.params.len() - ad;
        for j in 0..ad {
            let var = (2.0 * self.params[ls_off + j]).exp();
            let diff = act[j] - mu[j];
            g_mu[j] = weight * diff / var;
            grad[ls_off + j] += weight * (diff * diff / var - 1.0);
        }
    }

    /// Adds (d mu / d theta)^T g_t to `grad` for the rows `rows` (a chunk's
    /// activations and a row index in it), in their order, g_t = `g[t][..act_dim]`
    /// on entry (backpropagation through the layers; `g` and `g_in` are work space of
    /// the widest layer per row).
    #[inline(always)]
    fn backward_rows(
        &self,
        rows: &[(&[Vec<f64>], usize)],
        g: &mut [Vec<f64>],
        g_in: &mut [Vec<f64>],
        grad: &mut [f64],
    ) {
        let (mut off, mut wp_off) = (self.params.len() - self.act_dim(), self.wp.len());
        for l in (0..self.sizes.len() - 1).rev() {
            let (n_in, n_out) = (self.sizes[l], self.sizes[l + 1]);
            off -= n_in * n_out + n_out;
            wp_off -= n_out * round4(n_in);
            let mut inputs: [&[f64]; TILE] = [&[]; TILE];
            for (x, (acts, r)) in inputs.iter_mut().zip(rows) {
                *x = &acts[l][r * n_in..(r + 1) * n_in];
            }
            let inputs = &inputs[..rows.len()];
            let (gw, gb) = grad[off..off + n_in * n_out + n_out].split_at_mut(n_in * n_out);
            // Weight and bias gradients, each entry adding the rows in order.
            if let ([x0, x1, x2, x3], [g0, g1, g2, g3]) = (inputs, &g[..]) {
                for (i, (row, b)) in gw.chunks_exact_mut(n_in).zip(gb.iter_mut()).enumerate() {
                    let (a0, a1, a2, a3) = (g0[i], g1[i], g2[i], g3[i]);
                    let (x0, x1, x2, x3) = (&x0[..n_in], &x1[..n_in], &x2[..n_in], &x3[..n_in]);
                    for ((((w, y0), y1), y2), y3) in row.iter_mut().zip(x0).zip(x1).zip(x2).zip(x3) {
                        let mut acc = *w;
                        acc += a0 * y0;
                        acc += a1 * y1;
                        acc += a2 * y2;
                        acc += a3 * y3;
                        *w = acc;
                    }
                    *b += a0;
                    *b += a1;
                    *b += a2;
                    *b += a3;
                }
            } else {
                for (x, gt) in inputs.iter().zip(g.iter()) {
                    for ((row, &a), b) in gw.chunks_exact_mut(n_in).zip(&gt[..n_out]).zip(gb.iter_mut()) {
                        for (w, x) in row.iter_mut().zip(*x) {
                            *w += a * x;
                        }
                        *b += a;
                    }
                }
            }
            if l == 0 {
                break;
            }
            let stride = round4(n_in);
            let wp = &self.wp[wp_off..wp_off + n_out * stride];
            for ((x, gt), gi) in inputs.iter().zip(g.iter_mut()).zip(g_in.iter_mut()) {
                mat_vec(wp, stride, &gt[..n_out], 0.0, &mut gi[..n_in]);
                // input = tanh(z) of the previous layer: d tanh = 1 - tanh^2.
                for (g, h) in gi[..n_in].iter_mut().zip(*x) {
                    *g *= 1.0 - h * h;
                }
                std::mem::swap(gt, gi);
            }
        }
    }

    /// (d mu / d theta) v for row `r` of the chunk activations `acts` (forward-mode
    /// differentiation through the layers), left in `scratch.a[..act_dim]`; `vt`
    /// holds the weight blocks of v transposed (as `self.wt`).
    #[inline(always)]
    fn jvp_row(&self, acts: &[Vec<f64>], r: usize, v: &[f64], vt: &[f64], scratch: &mut Scratch) {
        let n_layers = self.sizes.len() - 1;
        let Scratch { a: d_in, b: d_z, c: d_w } = scratch;
        for (l, layer) in layers(&self.sizes).enumerate() {
            let Layer { n_in, n_out, off, wt_off, .. } = layer;
            let stride = round4(n_out);
            let wt = &self.wt[wt_off..wt_off + n_in * stride];
            let dwt = &vt[wt_off..wt_off + n_in * stride];
            let d_bias = &v[off + n_in * n_out..off + n_in * n_out + n_out];
            let input = &acts[l][r * n_in..(r + 1) * n_in];
            let (dz, dw) = (&mut d_z[..n_out], &mut d_w[..n_out]);
            if l > 0 {
                mat_vec(wt, stride, &d_in[..n_in], -0.0, dz);
            } else {
                dz.fill(-0.0);
            }
            mat_vec(dwt, stride, input, -0.0, dw);
            for ((z, w), b) in dz.iter_mut().zip(dw.iter()).zip(d_bias) {
                *z = b + *z + w;
            }
            if l + 1 < n_layers {
                let h = &acts[l + 1][r * n_out..(r + 1) * n_out];
                for (d, h) in dz.iter_mut().zip(h) {
                    *d *= 1.0 - h * h;
                }
            }
            std::mem::swap(d_in, d_z);
        }
    }
}

#[cfg(test)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn check_finite(params: &[f64]) -> Result<(), PolicyError> {
    match params.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(PolicyError::NonFinite { index, value: params[index] }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cce_core::rng::{stream, Purpose};

    fn tiny() -> GaussianMlp {
        let p = GaussianMlp::init(vec![3, 4, 5, 2], 0.0, 1).unwrap();
        // Non-trivial biases and log stds so every term of the gradient matters.
        let params: Vec<f64> =
            p.params().iter().enumerate().map(|(i, x)| x + 0.1 * ((i as f64) * 0.7).sin()).collect();
        p.with_params(params).unwrap()
    }

    fn perturbed(p: &GaussianMlp, dir: &[f64], eps: f64) -> GaussianMlp {
        p.with_params(p.params().iter().zip(dir).map(|(x, d)| x + eps * d).collect()).unwrap()
    }

    const OBS: [f64; 6] = [0.3, -1.2, 0.5, 1.0, 0.2, -0.4];

    #[test]
    fn param_count_matches_nav() {
        assert_eq!(param_count(&[4, 30, 30, 2]), 4 * 30 + 30 + 30 * 30 + 30 + 30 * 2 + 2 + 2);
        let p = GaussianMlp::init(vec![4, 30, 30, 2], -0.5, 7).unwrap();
        assert_eq!(p.params().len(), 1144);
        // The mean network is CCE's initial policy for the same seed; then the log stds.
        let theta = Architecture::mlp(4, &[30, 30], 2).init(7);
        assert_eq!(&p.params()[..1142], &theta[..]);
        assert_eq!(p.log_std(), &[-0.5, -0.5]);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(GaussianMlp::new(vec![2, 0, 1], vec![]), Err(PolicyError::EmptyLayer { .. })));
        assert!(matches!(
            GaussianMlp::new(vec![1, 1], vec![0.0; 2]),
            Err(PolicyError::ParamLength { expected: 3, got: 2, .. })
        ));
        assert_eq!(
            GaussianMlp::new(vec![1, 1], vec![0.0, f64::NAN, 0.0]).unwrap_err().to_string(),
            "parameter 1 (NaN) must be finite"
        );
    }

    #[test]
    fn from_mean_params_appends_the_log_std() {
        let p = GaussianMlp::from_mean_params(vec![2, 1], &[2.0, -1.0, 0.5], -1.0).unwrap();
        assert_eq!(p.params(), &[2.0, -1.0, 0.5, -1.0]);
        assert!(GaussianMlp::from_mean_params(vec![2, 1], &[2.0], 0.0).is_err());
    }

    /// A linear policy (no hidden layer) computed by hand.
    #[test]
    fn linear_policy_by_hand() {
        // mu = 2 * o0 - o1 + 0.5, log std = ln 2.
        let p = GaussianMlp::new(vec![2, 1], vec![2.0, -1.0, 0.5, 2f64.ln()]).unwrap();
        assert_eq!(p.mean(&[1.0, 3.0]), vec![-0.5]);
        let want = -0.5 * (1.5f64 / 2.0).powi(2) - 2f64.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln();
        assert!((p.log_prob(&[1.0, 3.0], &[1.0]) - want).abs() < 1e-12);
        let q = GaussianMlp::new(vec![2, 1], vec![2.0, -1.0, 1.5, 0.0]).unwrap();
        // KL(N(-0.5, 4) || N(0.5, 1)) = ln(1/2) + (4 + 1) / 2 - 1/2.
        assert!((p.kl(&q, &[1.0, 3.0]) - (0.5f64.ln() + 2.0)).abs() < 1e-12);
    }

    #[test]
    fn grad_log_prob_matches_finite_differences() {
        let p = tiny();
        let (obs, act) = ([0.3, -1.2, 0.5], [0.7, -0.4]);
        let mut grad = vec![0.0; p.params().len()];
        p.add_grad_log_prob(&obs, &act, 1.0, &mut grad);
        let eps = 1e-6;
        for i in 0..grad.len() {
            let mut e = vec![0.0; grad.len()];
            e[i] = 1.0;
            let fd = (perturbed(&p, &e, eps).log_prob(&obs, &act)
                - perturbed(&p, &e, -eps).log_prob(&obs, &act))
                / (2.0 * eps);
            assert!((fd - grad[i]).abs() < 1e-6 * (1.0 + fd.abs()), "param {i}: fd {fd} vs {}", grad[i]);
        }
    }

    /// d/dtheta_new of the mean KL(old || new), by backpropagation of its mu and log
    /// std derivatives; its own correctness is checked against differences of `mean_kl`.
    fn grad_mean_kl(old: &GaussianMlp, new: &GaussianMlp, observations: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; new.params().len()];
        let n = (observations.len() / new.obs_dim()) as f64;
        let ls_off = g.len() - new.act_dim();
        for obs in observations.chunks_exact(new.obs_dim()) {
            let (mp, acts) = (old.mean(obs), new.activations(obs));
            let mq = &acts[acts.len() - 1];
            let mut g_mu = vec![0.0; mq.len()];
            for j in 0..mq.len() {
                let (vp, vq) = ((2.0 * old.log_std()[j]).exp(), (2.0 * new.log_std()[j]).exp());
                let d = mq[j] - mp[j];
                g_mu[j] = d / vq / n;
                g[ls_off + j] += (1.0 - (vp + d * d) / vq) / n;
            }
            new.backward(&acts, g_mu, &mut g);
        }
        g
    }

    #[test]
    fn fvp_matches_finite_differences_of_the_kl_gradient() {
        let p = tiny();
        let q = perturbed(&p, &vec![0.05; p.params().len()], 1.0);
        // The analytic KL gradient agrees with differences of the KL itself...
        let g = grad_mean_kl(&p, &q, &OBS);
        let v: Vec<f64> = (0..g.len()).map(|i| ((i * 7 % 11) as f64 - 5.0) / 5.0).collect();
        let eps = 1e-6;
        let fd = (p.mean_kl(&perturbed(&q, &v, eps), &OBS) - p.mean_kl(&perturbed(&q, &v, -eps), &OBS))
            / (2.0 * eps);
        assert!((fd - dot(&g, &v)).abs() < 1e-7, "{fd} vs {}", dot(&g, &v));
        // ... and F v is the derivative of that gradient at theta_new = theta_old.
        let fv = p.fvp(&OBS, &v);
        let eps = 1e-5;
        let (gp, gm) = (
            grad_mean_kl(&p, &perturbed(&p, &v, eps), &OBS),
            grad_mean_kl(&p, &perturbed(&p, &v, -eps), &OBS),
        );
        for i in 0..fv.len() {
            let fd = (gp[i] - gm[i]) / (2.0 * eps);
            assert!((fd - fv[i]).abs() < 1e-6 * (1.0 + fd.abs()), "param {i}: fd {fd} vs {}", fv[i]);
        }
        // F is positive semi-definite: v^T F v >= 0, and equals twice the KL curvature.
        let curvature = 2.0 * p.mean_kl(&perturbed(&p, &v, 1e-4), &OBS) / 1e-8;
        assert!((dot(&v, &fv) - curvature).abs() < 1e-3 * curvature, "{} vs {curvature}", dot(&v, &fv));
    }

    #[test]
    fn chunked_batch_functions_equal_row_by_row_sums() {
        let p = tiny();
        let rows = 300; // more than two chunks
        let obs: Vec<f64> = (0..rows * 3).map(|i| (i as f64 * 0.37).sin()).collect();
        let act: Vec<f64> = (0..rows * 2).map(|i| (i as f64 * 0.11).cos()).collect();
        let w: Vec<f64> = (0..rows).map(|i| (i as f64 * 0.05).sin()).collect();
        let v: Vec<f64> = (0..p.params().len()).map(|i| ((i % 5) as f64 - 2.0) / 3.0).collect();
        let mut g = vec![0.0; v.len()];
        let mut fv = vec![0.0; v.len()];
        let ls_off = v.len() - 2;
        for i in 0..rows {
            let (o, a) = (&obs[i * 3..i * 3 + 3], &act[i * 2..i * 2 + 2]);
            p.add_grad_log_prob(o, a, w[i], &mut g);
            // One row's F v, minus its log-std part (2 v), averaged over the rows.
            let f1 = p.fvp(o, &v);
            for j in 0..v.len() {
                fv[j] += (f1[j] - if j >= ls_off { 2.0 * v[j] } else { 0.0 }) / rows as f64;
            }
            assert_eq!(p.log_probs(&obs, &act)[i], p.log_prob(o, a));
        }
        (ls_off..v.len()).for_each(|j| fv[j] += 2.0 * v[j]);
        let close =
            |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-10 * (1.0 + y.abs()));
        assert!(close(&p.weighted_grad_log_prob(&obs, &act, &w), &g));
        assert!(close(&p.fvp(&obs, &v), &fv));
        let q = perturbed(&p, &v, 0.1);
        let kl = (0..rows).map(|i| p.kl(&q, &obs[i * 3..i * 3 + 3])).sum::<f64>() / rows as f64;
        assert!((p.mean_kl(&q, &obs) - kl).abs() < 1e-12);
    }

    /// Without the output bias, the linear policy's bias stays 0: zero in the
    /// gradient, in F v (input and output), and through `with_params`.
    #[test]
    fn held_output_bias_is_never_moved() {
        let p = GaussianMlp::new(vec![2, 1], vec![2.0, -1.0, 0.5, 0.0]).unwrap().without_output_bias();
        assert_eq!(p.params(), &[2.0, -1.0, 0.0, 0.0]);
        assert_eq!(p.mean(&[1.0, 3.0]), vec![-1.0]); // K x, no bias
        let (obs, act) = ([1.0, 3.0, -0.5, 0.2], [0.3, -0.7]);
        let g = p.weighted_grad_log_prob(&obs, &act, &[1.0, 1.0]);
        let free = GaussianMlp::new(vec![2, 1], vec![2.0, -1.0, 0.0, 0.0]).unwrap();
        let g_free = free.weighted_grad_log_prob(&obs, &act, &[1.0, 1.0]);
        assert_eq!((g[2], g_free[2] != 0.0), (0.0, true));
        assert_eq!([g[0], g[1], g[3]], [g_free[0], g_free[1], g_free[3]]);
        let fv = p.fvp(&obs, &[0.0, 0.0, 1.0, 0.0]);
        assert_eq!(fv, vec![0.0; 4]);
        assert_eq!(p.with_params(vec![1.0, 1.0, 9.0, 0.0]).unwrap().params()[2], 0.0);
    }

    #[test]
    fn sample_moments() {
        let p = GaussianMlp::new(vec![1, 1], vec![0.0, 1.5, (0.5f64).ln()]).unwrap();
        let mut rng = stream(3, Purpose::User, 0, 0);
        let xs: Vec<f64> = (0..20_000).map(|_| p.sample(&[1.0], &mut rng)[0]).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        // Standard error of the mean 0.5 / sqrt(20000) = 0.0035; of the variance ~0.0025.
        assert!((mean - 1.5).abs() < 0.02 && (var - 0.25).abs() < 0.02, "{mean} {var}");
    }
}
