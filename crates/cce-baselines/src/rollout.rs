//! Rollouts of a [`GaussianMlp`] on an [`EpisodicEnv`], batch advantages, and the
//! fresh-start evaluation reported every iteration.
//!
//! Random streams (all [`cce_core::rng::stream`]s keyed by the run's seed), so that a
//! run's numbers depend on nothing but its seed, whatever the thread count:
//!
//! | what                                  | key                          |
//! |---------------------------------------|------------------------------|
//! | start state of batch trajectory i, l  | `derive_seed(Evaluation, l, i)` |
//! | action noise of batch trajectory i, l | `stream(Sample, l, i)`       |
//! | start state of evaluation episode i   | `derive_seed(MeanEvaluation, l, i)` |
//! | action noise of evaluation episode i  | `stream(User, l, i)`         |
//! | a fresh initial policy                | CCE's: `Architecture::init(seed)` (cce-rl) |
//! | PPO minibatch shuffles, epoch e       | `stream(User, u64::MAX - 1 - l, e)` |
//!
//! Batch trajectories are rolled out in parallel (rayon) and collected in index order.

use crate::baseline::LinearBaseline;
use crate::policy::GaussianMlp;
use crate::returns::{discounted_returns, gae};
use crate::{EnvError, Episode, EpisodicEnv};
use cce_core::rng::{derive_seed, stream, Purpose};
use cce_core::Estimate;
use rayon::prelude::*;
use serde::Serialize;

/// One simulated trajectory; rows of `observations` and `actions` are the steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// The observation before each step (len x obs_dim).
    pub observations: Vec<f64>,
    /// The (unclipped) action of each step (len x act_dim).
    pub actions: Vec<f64>,
    /// Per-step rewards; their sum is J(tau).
    pub rewards: Vec<f64>,
    /// Per-step costs; their sum is Z(tau).
    pub costs: Vec<f64>,
}

impl Trajectory {
    /// Number of steps.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether it has no step.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// J(tau) = sum of the rewards.
    pub fn objective(&self) -> f64 {
        self.rewards.iter().sum()
    }

    /// Z(tau) = sum of the costs.
    pub fn cost(&self) -> f64 {
        self.costs.iter().sum()
    }
}

/// Monte-Carlo means of E\[J\] and H = E\[Z\] (the point estimates of
/// [`cce_core::Estimate`], without their standard errors).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Means {
    /// Mean trajectory objective E\[J\].
    pub objective: f64,
    /// Mean trajectory cost H = E\[Z\].
    pub cost: f64,
}

impl Means {
    /// The means over `trajectories` (0 for an empty slice).
    pub fn of(trajectories: &[Trajectory]) -> Self {
        let mean = |values: Vec<f64>| if values.is_empty() { 0.0 } else { Estimate::of(&values).mean };
        Self {
            objective: mean(trajectories.iter().map(Trajectory::objective).collect()),
            cost: mean(trajectories.iter().map(Trajectory::cost).collect()),
        }
    }
}

/// Runs one trajectory from the start state fixed by `env_seed`, acting with `act`.
pub fn rollout<E: EpisodicEnv>(
    env: &E,
    env_seed: u64,
    mut act: impl FnMut(&[f64]) -> Vec<f64>,
) -> Result<Trajectory, EnvError> {
    let mut episode = env.reset(env_seed)?;
    let horizon = env.horizon();
    let mut traj = Trajectory {
        observations: Vec::with_capacity(horizon * env.obs_dim()),
        actions: Vec::with_capacity(horizon * env.act_dim()),
        rewards: Vec::with_capacity(horizon),
        costs: Vec::with_capacity(horizon),
    };
    for _ in 0..horizon {
        let obs = episode.observation().to_vec();
        if obs.len() != env.obs_dim() {
            return Err(
                format!("observation length ({}) must be obs_dim ({})", obs.len(), env.obs_dim()).into()
            );
        }
        let action = act(&obs);
        let step = episode.step(&action)?;
        traj.observations.extend(obs);
        traj.actions.extend(action);
        traj.rewards.push(step.reward);
        traj.costs.push(step.cost);
        if step.done {
            break;
        }
    }
    Ok(traj)
}

/// The `n` batch trajectories of iteration `iteration`, sampled from `policy`.
pub fn sample_batch<E: EpisodicEnv>(
    env: &E,
    policy: &GaussianMlp,
    seed: u64,
    iteration: u64,
    n: usize,
) -> Result<Vec<Trajectory>, EnvError> {
    (0..n as u64)
        .into_par_iter()
        .map(|i| {
            let mut rng = stream(seed, Purpose::Sample, iteration, i);
            rollout(env, derive_seed(seed, Purpose::Evaluation, iteration, i), |o| policy.sample(o, &mut rng))
        })
        .collect()
}

/// E\[J\] and H of `policy` after iteration `iteration` on `episodes` fresh start
/// states: (sampled actions, mean actions), both on the same start states.
pub fn evaluate<E: EpisodicEnv>(
    env: &E,
    policy: &GaussianMlp,
    seed: u64,
    iteration: u64,
    episodes: usize,
) -> Result<(Means, Means), EnvError> {
    let pairs: Vec<(Trajectory, Trajectory)> = (0..episodes as u64)
        .into_par_iter()
        .map(|i| {
            let env_seed = derive_seed(seed, Purpose::MeanEvaluation, iteration, i);
            let mut rng = stream(seed, Purpose::User, iteration, i);
            let sampled = rollout(env, env_seed, |o| policy.sample(o, &mut rng))?;
            let mean = rollout(env, env_seed, |o| policy.mean(o))?;
            Ok((sampled, mean))
        })
        .collect::<Result<_, EnvError>>()?;
    let (sampled, mean): (Vec<_>, Vec<_>) = pairs.into_iter().unzip();
    Ok((Means::of(&sampled), Means::of(&mean)))
}

/// GAE(gamma, lambda) advantages of the per-step `signals` (rewards, costs, or a
/// combination; one vector per trajectory of `batch`), concatenated in batch order. The values come from `baseline` as fitted
/// on earlier batches; it is then refitted on this batch's returns-to-go (rllab's
/// order, so the advantages of a batch never use a fit to its own returns).
pub fn batch_advantages(
    batch: &[Trajectory],
    signals: &[Vec<f64>],
    baseline: &mut LinearBaseline,
    obs_dim: usize,
    gamma: f64,
    lambda: f64,
) -> Vec<f64> {
    let mut adv = Vec::new();
    let mut returns = Vec::with_capacity(batch.len());
    for (traj, signal) in batch.iter().zip(signals) {
        let values = baseline.predict(&traj.observations, obs_dim);
        adv.extend(gae(signal, &values, gamma, lambda));
        returns.push(discounted_returns(signal, gamma));
    }
    let data: Vec<(&[f64], &[f64])> =
        batch.iter().zip(&returns).map(|(t, r)| (t.observations.as_slice(), r.as_slice())).collect();
    baseline.fit(&data, obs_dim);
    adv
}

/// Subtracts the mean (summed in order).
pub fn center(x: &mut [f64]) {
    let mean = x.iter().sum::<f64>() / x.len().max(1) as f64;
    x.iter_mut().for_each(|v| *v -= mean);
}

/// Subtracts the mean and divides by the standard deviation (+1e-8).
pub fn standardize(x: &mut [f64]) {
    center(x);
    let std = (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
    x.iter_mut().for_each(|v| *v /= std + 1e-8);
}

/// All observation rows of a batch, concatenated.
pub fn batch_observations(batch: &[Trajectory]) -> Vec<f64> {
    batch.iter().flat_map(|t| t.observations.iter().copied()).collect()
}

/// All action rows of a batch, concatenated.
pub fn batch_actions(batch: &[Trajectory]) -> Vec<f64> {
    batch.iter().flat_map(|t| t.actions.iter().copied()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalisers() {
        let mut x = [1.0, 2.0, 3.0, 6.0];
        center(&mut x);
        assert_eq!(x, [-2.0, -1.0, 0.0, 3.0]);
        standardize(&mut x); // std of the centred values: sqrt(14 / 4)
        let s = 3.5f64.sqrt() + 1e-8;
        assert!(x.iter().zip([-2.0, -1.0, 0.0, 3.0]).all(|(a, b)| (a - b / s).abs() < 1e-12));
    }
}
