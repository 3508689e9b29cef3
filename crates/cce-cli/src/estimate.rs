//! Estimates of a policy on fresh start states: E\[J\] and H with standard errors, for
//! CCE's deterministic policies (theta on the task) and for the gradient baselines'
//! Gaussian policies (their mean action).

use crate::experiment::Experiment;
use crate::schema::PolicyEstimate;
use anyhow::Result;
use cce_baselines::rollout::rollout;
use cce_baselines::GaussianMlp;
use cce_core::rng::{derive_seed, Purpose};
use cce_core::Problem;
use cce_rl::{ScenarioConfig, Task};
use rayon::prelude::*;

/// E\[J\], H and standard errors of `theta` on `eval.trajectories` fresh trajectories.
pub fn estimate(exp: &Experiment, theta: &[f64], seed: u64) -> Result<PolicyEstimate> {
    estimate_with(exp, theta, seed, exp.config.eval.trajectories)
}

/// [`estimate`] with `n` trajectories.
pub fn estimate_with(exp: &Experiment, theta: &[f64], seed: u64, n: usize) -> Result<PolicyEstimate> {
    let task: &Task = &exp.task;
    let d = task.bound();
    if let ScenarioConfig::Lqr { exact: true, .. } = task.config().scenario {
        let e = task.evaluate(theta, seed).map_err(anyhow::Error::from_boxed)?;
        let h = e.constraints[0];
        return Ok(PolicyEstimate {
            objective: e.reported_objective(),
            objective_se: 0.0,
            constraint: h,
            constraint_se: 0.0,
            feasible: h <= d,
            trajectories: 0,
        });
    }
    let returns = task.returns(theta, seed, n)?;
    Ok(PolicyEstimate::from_returns(&returns.j, &returns.z, d))
}

/// J and Z of the policy's mean action on `n` fresh start states of `seed`.
pub fn gaussian_returns(
    env: &Task,
    policy: &GaussianMlp,
    seed: u64,
    n: usize,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let results: Vec<(f64, f64)> = (0..n as u64)
        .into_par_iter()
        .map(|i| {
            let t =
                rollout(env, derive_seed(seed, Purpose::User, cce_core::streams::BASELINE_EPISODE, i), |o| {
                    policy.mean(o)
                })
                .map_err(anyhow::Error::from_boxed)?;
            Ok((t.objective(), t.cost()))
        })
        .collect::<Result<_>>()?;
    Ok(results.into_iter().unzip())
}

/// E\[J\] and H of the policy's mean action on `n` fresh start states, with standard errors.
pub fn gaussian_estimate(
    env: &Task,
    policy: &GaussianMlp,
    bound: f64,
    seed: u64,
    n: usize,
) -> Result<PolicyEstimate> {
    let (j, z) = gaussian_returns(env, policy, seed, n)?;
    Ok(PolicyEstimate::from_returns(&j, &z, bound))
}
