//! The importance-sampled surrogate of Schulman et al. 2015 (Eq. 14), shared by TRPO
//! and CPO.
//!
//! For a batch of n trajectories with steps (s_i, a_i) and advantages A_i:
//! L(theta) = (1/n) sum_i [pi_theta(a_i|s_i) / pi_old(a_i|s_i)] A_i, whose gradient
//! at theta = theta_old is g = (1/n) sum_i A_i grad log pi(a_i|s_i). Dividing by the
//! number of trajectories (not of steps) makes L - L(theta_old) estimate the change
//! of the expected trajectory total, E\[J\] or E\[Z\], so that CPO can compare the cost
//! surrogate with the bound d directly.

use crate::policy::{Forward, GaussianMlp};

/// log pi(a_i | s_i) for every row.
pub fn log_probs(policy: &GaussianMlp, observations: &[f64], actions: &[f64]) -> Vec<f64> {
    policy.log_probs(observations, actions)
}

/// L(theta) = (1/n) sum_i exp(log pi_theta - log pi_old) A_i.
pub fn surrogate(
    policy: &GaussianMlp,
    observations: &[f64],
    actions: &[f64],
    old_log_probs: &[f64],
    advantages: &[f64],
    n_trajectories: usize,
) -> f64 {
    surrogate_of(&policy.log_probs(observations, actions), old_log_probs, advantages, n_trajectories)
}

/// L(theta) from log pi_theta(a_i|s_i) (`log_probs`, e.g. [`Forward::log_probs`]):
/// the same number as [`surrogate`].
pub fn surrogate_of(
    log_probs: &[f64],
    old_log_probs: &[f64],
    advantages: &[f64],
    n_trajectories: usize,
) -> f64 {
    let total: f64 =
        log_probs.iter().zip(old_log_probs).zip(advantages).map(|((l, o), a)| (l - o).exp() * a).sum();
    total / n_trajectories.max(1) as f64
}

/// g = (1/n) sum_i A_i grad log pi(a_i | s_i), the gradient of the surrogate at the
/// policy that sampled the batch.
pub fn surrogate_grad(
    policy: &GaussianMlp,
    observations: &[f64],
    actions: &[f64],
    advantages: &[f64],
    n_trajectories: usize,
) -> Vec<f64> {
    surrogate_grad_at(&policy.forward(observations), actions, advantages, n_trajectories)
}

/// [`surrogate_grad`] from the policy's forward pass over the batch observations.
pub fn surrogate_grad_at(
    forward: &Forward,
    actions: &[f64],
    advantages: &[f64],
    n_trajectories: usize,
) -> Vec<f64> {
    let scale = 1.0 / n_trajectories.max(1) as f64;
    let weights: Vec<f64> = advantages.iter().map(|a| a * scale).collect();
    forward.weighted_grad_log_prob(actions, &weights)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_is_the_derivative_of_the_surrogate() {
        let p = GaussianMlp::init(vec![2, 3, 1], -0.3, 5).unwrap();
        let obs = [0.1, 0.2, -0.5, 1.0, 0.7, -0.3];
        let act = [0.4, -1.0, 0.2];
        let adv = [1.0, -2.0, 0.5];
        let old = log_probs(&p, &obs, &act);
        assert!((surrogate(&p, &obs, &act, &old, &adv, 2) - (-0.25)).abs() < 1e-12); // ratios 1
        let g = surrogate_grad(&p, &obs, &act, &adv, 2);
        let eps = 1e-6;
        for i in 0..g.len() {
            let shift = |s: f64| {
                let mut q = p.params().to_vec();
                q[i] += s;
                surrogate(&p.with_params(q).unwrap(), &obs, &act, &old, &adv, 2)
            };
            let fd = (shift(eps) - shift(-eps)) / (2.0 * eps);
            assert!((fd - g[i]).abs() < 1e-6, "{i}: {fd} vs {}", g[i]);
        }
    }
}
