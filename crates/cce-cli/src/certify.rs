//! Which policy a seed returns, certified on fresh trajectories (`cce_core::certify`):
//! for CCE the final mean and the optimizer's archive of the best feasible samples, for
//! a gradient baseline its final mean-action policy, so every algorithm is judged alike.
//! The certification trajectories come from their own stream, which learning never
//! uses, and are counted apart from the learning budget.

use crate::estimate::gaussian_returns;
use crate::experiment::Experiment;
use anyhow::Result;
use cce_baselines::GaussianMlp;
use cce_core::rng::{derive_seed, Purpose};
use cce_core::{certify, CandidateReturns, Certificate};
use cce_rl::{ScenarioConfig, Task};

/// Stream index (`a` of `Purpose::User`) of the certification start states.
const CERTIFY_STREAM: u64 = cce_core::streams::CERTIFICATION;

/// The seed of a run seed's certification trajectories.
pub fn certification_seed(seed: u64) -> u64 {
    derive_seed(seed, Purpose::User, CERTIFY_STREAM, 0)
}

/// Certify CCE's candidates: `candidates[0]` is the final mean, the rest the archive.
/// None in the exact lqr mode, where H is known in closed form.
pub fn cce(exp: &Experiment, candidates: &[&[f64]], seed: u64) -> Result<Option<Certificate>> {
    if let ScenarioConfig::Lqr { exact: true, .. } = exp.task.config().scenario {
        return Ok(None);
    }
    Ok(Some(exp.task.certify(candidates, certification_seed(seed), &exp.config.certify)?))
}

/// Certify a Gaussian policy's mean action on `trajectories` fresh start states of `seed`.
pub fn gaussian(
    exp: &Experiment,
    env: &Task,
    policy: &GaussianMlp,
    seed: u64,
    trajectories: usize,
    confidence: f64,
) -> Result<Certificate> {
    let (j, z) = gaussian_returns(env, policy, seed, trajectories)?;
    let support = exp.task.cost_support();
    Ok(certify(&[CandidateReturns { j, z }], support, exp.task.bound(), confidence)?)
}
