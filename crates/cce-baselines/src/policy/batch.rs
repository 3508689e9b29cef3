//! The batched operators of the policy: the forward pass over a batch with every
//! layer's activations kept ([`Forward`]), the Fisher-vector product ([`Fisher`]), and
//! the row kernels' work space.

use super::*;
use cce_core::dispatched;

/// Rows backpropagated together (they share each weight-gradient load and store).
pub(super) const TILE: usize = 4;

/// Work space of the row kernels: three vectors as long as the widest layer.
pub(super) struct Scratch {
    pub(super) a: Vec<f64>,
    pub(super) b: Vec<f64>,
    pub(super) c: Vec<f64>,
}

impl Scratch {
    pub(super) fn new(sizes: &[usize]) -> Self {
        let width = sizes.iter().copied().max().unwrap_or(0);
        Self { a: vec![0.0; width], b: vec![0.0; width], c: vec![0.0; width] }
    }
}

dispatched! {
    /// Every layer's activations for the rows of `input` ([`GaussianMlp::forward_rows`]).
    pub(super) fn forward_kernel(p: &GaussianMlp, input: &[f64]) -> Vec<Vec<f64>> {
        p.forward_rows(input)
    }
}

dispatched! {
    /// Adds `weights_k * d log pi(a_k | s_(rows_k)) / d theta` to `grad` for each listed
    /// row in turn; row r lives in `chunks[r / CHUNK_ROWS]`.
    pub(super) fn grad_kernel(
        p: &GaussianMlp,
        chunks: &[Vec<Vec<f64>>],
        rows: &[usize],
        actions: &[f64],
        weights: &[f64],
        grad: &mut [f64],
    ) {
        let ad = p.act_dim();
        let width = p.sizes.iter().copied().max().unwrap_or(0);
        let (mut g, mut g_in) = (vec![vec![0.0; width]; TILE], vec![vec![0.0; width]; TILE]);
        let items: Vec<((usize, &[f64]), f64)> =
            rows.iter().copied().zip(actions.chunks_exact(ad)).zip(weights.iter().copied()).collect();
        for tile in items.chunks(TILE) {
            let mut at: [(&[Vec<f64>], usize); TILE] = [(&[], 0); TILE];
            for (t, &((r, a), w)) in tile.iter().enumerate() {
                let (acts, i) = (&chunks[r / CHUNK_ROWS], r % CHUNK_ROWS);
                let mu = &acts[acts.len() - 1][i * ad..(i + 1) * ad];
                p.grad_log_prob_head(mu, a, w, &mut g[t], grad);
                at[t] = (acts.as_slice(), i);
            }
            let t = tile.len();
            p.backward_rows(&at[..t], &mut g[..t], &mut g_in[..t], grad);
        }
    }
}

dispatched! {
    /// Adds sum_r J_r^T (J_r v / divisors) over the rows of the chunk activations
    /// `acts` to `out` (the mean part of F v).
    fn fvp_kernel(
        p: &GaussianMlp,
        acts: &[Vec<f64>],
        v: &[f64],
        vt: &[f64],
        divisors: &[f64],
        out: &mut [f64],
    ) {
        let ad = p.act_dim();
        let width = p.sizes.iter().copied().max().unwrap_or(0);
        let (mut g, mut g_in) = (vec![vec![0.0; width]; TILE], vec![vec![0.0; width]; TILE]);
        let mut scratch = Scratch::new(&p.sizes);
        let rows = acts[0].len() / p.obs_dim();
        for start in (0..rows).step_by(TILE) {
            let end = (start + TILE).min(rows);
            let mut at: [(&[Vec<f64>], usize); TILE] = [(acts, 0); TILE];
            for (t, r) in (start..end).enumerate() {
                p.jvp_row(acts, r, v, vt, &mut scratch);
                for ((x, d), gt) in scratch.a[..ad].iter().zip(divisors).zip(g[t].iter_mut()) {
                    *gt = x / d;
                }
                at[t] = (acts, r);
            }
            let t = end - start;
            p.backward_rows(&at[..t], &mut g[..t], &mut g_in[..t], out);
        }
    }
}

/// log pi(act | s) given mu(s).
#[inline(always)]
pub(super) fn row_log_prob(mu: &[f64], act: &[f64], log_std: &[f64]) -> f64 {
    let half_log_2pi = 0.5 * (2.0 * std::f64::consts::PI).ln();
    mu.iter()
        .zip(act)
        .zip(log_std)
        .map(|((m, a), ls)| {
            let z = (a - m) / ls.exp();
            -0.5 * z * z - ls - half_log_2pi
        })
        .sum()
}

/// The state-independent terms of KL(p || q): per action, (log std p, log std q,
/// sigma_p^2, sigma_q^2).
pub(super) struct KlTerms(Vec<(f64, f64, f64, f64)>);

impl KlTerms {
    pub(super) fn new(p: &GaussianMlp, q: &GaussianMlp) -> Self {
        Self(
            p.log_std()
                .iter()
                .zip(q.log_std())
                .map(|(&lp, &lq)| (lp, lq, (2.0 * lp).exp(), (2.0 * lq).exp()))
                .collect(),
        )
    }
}

/// KL(p(.|s) || q(.|s)) given their means at s.
#[inline(always)]
pub(super) fn row_kl(mp: &[f64], mq: &[f64], terms: &KlTerms) -> f64 {
    let mut kl = 0.0;
    for ((a, b), &(lp, lq, vp, vq)) in mp.iter().zip(mq).zip(&terms.0) {
        let d = a - b;
        kl += lq - lp + (vp + d * d) / (2.0 * vq) - 0.5;
    }
    kl
}

/// A policy's forward pass over a fixed batch of rows (from [`GaussianMlp::forward`]):
/// every layer's activations, in the fixed chunks of the batch functions. The
/// log-likelihoods, their gradients, the KL to another policy and the Fisher operator
/// of these rows all start from it, so one forward pass serves a whole update.
#[derive(Clone, Debug)]
pub struct Forward {
    pub(super) policy: GaussianMlp,
    pub(super) rows: usize,
    /// Per chunk of `CHUNK_ROWS` rows: each layer's activations (rows x units).
    pub(super) chunks: Vec<Vec<Vec<f64>>>,
}

impl Forward {
    /// The policy evaluated (a copy).
    pub fn policy(&self) -> &GaussianMlp {
        &self.policy
    }

    /// The number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The mean actions mu(s_i) of the chunk of rows starting at `CHUNK_ROWS * c`.
    fn chunk_means(&self, c: usize) -> &[f64] {
        let acts = &self.chunks[c];
        &acts[acts.len() - 1]
    }

    /// log pi(a_i | s_i) for every row and the matching row of `actions`.
    pub fn log_probs(&self, actions: &[f64]) -> Vec<f64> {
        let p = &self.policy;
        let ad = p.act_dim();
        (0..self.chunks.len())
            .into_par_iter()
            .zip(actions.par_chunks(CHUNK_ROWS * ad))
            .flat_map_iter(|(c, act)| {
                self.chunk_means(c)
                    .chunks_exact(ad)
                    .zip(act.chunks_exact(ad))
                    .map(|(mu, a)| row_log_prob(mu, a, p.log_std()))
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    /// log pi(a | s_r) for row `r` and the action `act`.
    pub fn log_prob(&self, r: usize, act: &[f64]) -> f64 {
        let ad = self.policy.act_dim();
        let (c, i) = (r / CHUNK_ROWS, r % CHUNK_ROWS);
        row_log_prob(&self.chunk_means(c)[i * ad..(i + 1) * ad], act, self.policy.log_std())
    }

    /// Adds `weights_k * d log pi(a_k | s_(rows_k)) / d theta` to `grad` for each
    /// listed row in turn, a_k the k-th row of `actions` (the same numbers as
    /// [`GaussianMlp::add_grad_log_prob`] on those rows' observations, in that order).
    pub fn add_grad_log_probs(&self, rows: &[usize], actions: &[f64], weights: &[f64], grad: &mut [f64]) {
        grad_kernel(&self.policy, &self.chunks, rows, actions, weights, grad);
        self.policy.hold_output_bias(grad);
    }

    /// sum_i weights_i * d log pi(a_i | s_i) / d theta over the rows and the matching
    /// rows of `actions` and `weights`.
    pub fn weighted_grad_log_prob(&self, actions: &[f64], weights: &[f64]) -> Vec<f64> {
        let p = &self.policy;
        let (ad, len) = (p.act_dim(), p.params.len());
        let partial: Vec<Vec<f64>> = (0..self.chunks.len())
            .into_par_iter()
            .zip(actions.par_chunks(CHUNK_ROWS * ad))
            .zip(weights.par_chunks(CHUNK_ROWS))
            .map(|((c, act), w)| {
                let mut g = vec![0.0; len];
                let rows: Vec<usize> = (0..w.len()).collect();
                grad_kernel(p, std::slice::from_ref(&self.chunks[c]), &rows, act, w, &mut g);
                g
            })
            .collect();
        let mut g = sum_in_order(partial, len);
        p.hold_output_bias(&mut g);
        g
    }

    /// The mean over the rows of KL(self.policy || other.policy); `other` must be a
    /// forward pass over the same rows.
    pub fn mean_kl(&self, other: &Forward) -> f64 {
        let ad = self.policy.act_dim();
        let terms = KlTerms::new(&self.policy, &other.policy);
        let n = self.rows.max(1) as f64;
        let partial: Vec<f64> = (0..self.chunks.len())
            .into_par_iter()
            .map(|c| {
                self.chunk_means(c)
                    .chunks_exact(ad)
                    .zip(other.chunk_means(c).chunks_exact(ad))
                    .map(|(mp, mq)| row_kl(mp, mq, &terms))
                    .sum()
            })
            .collect();
        partial.iter().sum::<f64>() / n
    }

    /// The Fisher matrix of the mean KL over these rows (see [`GaussianMlp::fisher`]).
    pub fn fisher(&self) -> Fisher<'_> {
        Fisher { forward: Cow::Borrowed(self) }
    }
}

/// The Fisher matrix of a policy's mean KL on a fixed set of states (see
/// [`GaussianMlp::fisher`]).
#[derive(Clone, Debug)]
pub struct Fisher<'a> {
    pub(super) forward: Cow<'a, Forward>,
}

impl Fisher<'_> {
    /// F v (module docs).
    pub fn apply(&self, v: &[f64]) -> Vec<f64> {
        let fwd = &*self.forward;
        let p = &fwd.policy;
        let len = p.params.len();
        let ad = p.act_dim();
        let n = fwd.rows.max(1) as f64;
        let ls_off = len - ad;
        let mut held = v.to_vec();
        p.hold_output_bias(&mut held);
        let v = &held[..];
        let vt = transpose_weights(&p.sizes, v);
        let divisors: Vec<f64> = (0..ad).map(|j| n * (2.0 * p.params[ls_off + j]).exp()).collect();
        let partial: Vec<Vec<f64>> = fwd
            .chunks
            .par_iter()
            .map(|acts| {
                let mut out = vec![0.0; len];
                fvp_kernel(p, acts, v, &vt, &divisors, &mut out);
                out
            })
            .collect();
        let mut out = sum_in_order(partial, len);
        for j in ls_off..len {
            out[j] += 2.0 * v[j];
        }
        p.hold_output_bias(&mut out);
        out
    }
}

/// Rows per parallel work item of the batch functions. Fixed, so that every sum is
/// taken in the same order whatever the number of threads.
pub const CHUNK_ROWS: usize = 128;

/// The element-wise sum of `parts`, accumulated in their order.
pub(super) fn sum_in_order(parts: Vec<Vec<f64>>, len: usize) -> Vec<f64> {
    let mut out = vec![0.0; len];
    for p in parts {
        out.iter_mut().zip(p).for_each(|(o, x)| *o += x);
    }
    out
}
