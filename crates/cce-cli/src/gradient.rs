//! Running the gradient baselines (TRPO, CPO, PPO-Lagrangian, `cce-baselines`) from an
//! experiment file, with the same outputs as CCE: one [`CurveRow`] per iteration, the
//! same summary entry, the same x-axis (trajectories of the learning batches).
//!
//! - The initial policy is the same as CCE's for the same seed and `[init]`: its theta
//!   becomes the Gaussian policy's mean network (linear output, actions clipped by the
//!   environment, where CCE's policy squashes with tanh, so the two act alike only where
//!   the output lies well inside [-1, 1]), with the algorithm's `init_log_std`.
//! - The budget is `[stop] max_trajectories`, or `max_iterations` x the batch size.
//! - `objective` and `constraint` are the mean-action policy's, on fresh start states
//!   (the algorithm's `eval_episodes`); `sampled_*` the sampled-action policy's.
//! - Checkpoints are per seed: a killed run redoes the seed it was in (with the same
//!   numbers, every random stream being named by seed and iteration).

use crate::curves::CurveRow;
use crate::experiment::Experiment;
use crate::run::{LastIteration, PolicyEstimate, Returned, SeedSummary};
use anyhow::{bail, Context, Result};
use cce_baselines::rollout::rollout;
use cce_baselines::{AlgorithmConfig, GaussianMlp, IterationReport, RunSpec};
use cce_core::rng::{derive_seed, Purpose};
use cce_core::streams;
use cce_core::StopReason;
use cce_rl::Task;
use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A Gaussian MLP policy as saved in `policy-SEED.json` (layout: each layer's W
/// row-major (out x in), then b, then the log std per action).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaussianPolicy {
    /// Layer sizes, input first.
    pub sizes: Vec<usize>,
    /// The flat parameters.
    pub params: Vec<f64>,
}

impl GaussianPolicy {
    /// The policy.
    pub fn build(&self) -> Result<GaussianMlp> {
        GaussianMlp::new(self.sizes.clone(), self.params.clone()).map_err(anyhow::Error::new)
    }
}

/// Settings that differ between the algorithms.
fn batch_and_log_std(config: &AlgorithmConfig) -> (usize, f64, Vec<usize>) {
    match config {
        AlgorithmConfig::Trpo(c) => (c.batch_trajectories, c.init_log_std, c.hidden.clone()),
        AlgorithmConfig::Cpo(c) => (c.batch_trajectories, c.init_log_std, c.hidden.clone()),
        AlgorithmConfig::PpoLagrangian(c) => (c.batch_trajectories, c.init_log_std, c.hidden.clone()),
    }
}

/// The trajectory budget of a baseline run.
pub fn budget(exp: &Experiment, config: &AlgorithmConfig) -> Result<u64> {
    let (batch, _, _) = batch_and_log_std(config);
    match (exp.config.stop.max_trajectories, exp.config.stop.max_iterations) {
        (Some(t), _) => Ok(t),
        (None, Some(i)) => Ok(i * batch as u64),
        _ => bail!("[stop] the gradient baselines need max_trajectories or max_iterations"),
    }
}

/// The nav task as the baselines' environment, checked against the algorithm's policy.
pub fn env(exp: &Experiment, config: &AlgorithmConfig) -> Result<Task> {
    exp.task.episode(0).map_err(|e| anyhow::anyhow!("[task] the gradient baselines need a nav task: {e}"))?;
    let env = exp.task.clone();
    let (_, _, hidden) = batch_and_log_std(config);
    let task_sizes = match exp.task.architecture() {
        cce_rl::Architecture::Mlp { sizes } => sizes.clone(),
        _ => bail!("[task] the gradient baselines need an MLP policy"),
    };
    if task_sizes[1..task_sizes.len() - 1] != hidden[..] {
        bail!(
            "[{}] hidden = {hidden:?} differs from [task.scenario.nav] hidden = {:?}: the baselines start from \
             the same initial policy as CCE, so the shapes must agree",
            config.name(),
            &task_sizes[1..task_sizes.len() - 1]
        );
    }
    Ok(env)
}

/// J and Z of the policy's mean action on `n` fresh start states of `seed`.
pub fn returns(env: &Task, policy: &GaussianMlp, seed: u64, n: usize) -> Result<(Vec<f64>, Vec<f64>)> {
    let results: Vec<(f64, f64)> = (0..n as u64)
        .into_par_iter()
        .map(|i| {
            let t = rollout(env, derive_seed(seed, Purpose::User, streams::BASELINE_EPISODE, i), |o| {
                policy.mean(o)
            })
            .map_err(anyhow::Error::from_boxed)?;
            Ok((t.objective(), t.cost()))
        })
        .collect::<Result<_>>()?;
    Ok(results.into_iter().unzip())
}

/// E\[J\] and H of the policy's mean action on `n` fresh start states, with standard errors.
pub fn estimate(env: &Task, policy: &GaussianMlp, bound: f64, seed: u64, n: usize) -> Result<PolicyEstimate> {
    let (j, z) = returns(env, policy, seed, n)?;
    Ok(PolicyEstimate::from_returns(&j, &z, bound))
}

/// One seed of a baseline: its summary entry, curve rows and final policy.
pub fn run_seed(
    exp: &Experiment,
    config: &AlgorithmConfig,
    seed: u64,
    theta0: Vec<f64>,
    progress: &ProgressBar,
) -> Result<(SeedSummary, Vec<CurveRow>, GaussianPolicy)> {
    let env = env(exp, config)?;
    let d = exp.task.bound();
    let (_, log_std, hidden) = batch_and_log_std(config);
    let sizes: Vec<usize> = std::iter::once(4).chain(hidden).chain(std::iter::once(2)).collect();
    let initial_policy =
        GaussianMlp::from_mean_params(sizes.clone(), &theta0, log_std).map_err(anyhow::Error::new)?;
    let eval_n = exp.config.eval.trajectories;
    let initial = estimate(
        &env,
        &initial_policy,
        d,
        derive_seed(seed, Purpose::User, streams::BASELINE_ESTIMATE, 0),
        eval_n,
    )?;
    let spec = RunSpec {
        seed,
        budget_trajectories: budget(exp, config)?,
        initial_params: Some(initial_policy.params().to_vec()),
    };
    let name = config.name().to_string();
    let mut rows: Vec<CurveRow> = Vec::new();
    let mut best: Option<f64> = None;
    let mut observer = |r: &IterationReport| {
        if r.iteration == 0 {
            return; // the initial policy: in the summary, not on the curve
        }
        let feasible = r.mean.cost <= d;
        if feasible {
            best = Some(best.map_or(r.mean.objective, |b: f64| b.max(r.mean.objective)));
        }
        progress.set_position(r.trajectories);
        progress.set_message(format!("mean-action E[J] {:.3} H {:.3}", r.mean.objective, r.mean.cost));
        rows.push(CurveRow {
            algorithm: name.clone(),
            seed,
            iteration: r.iteration,
            trajectories: r.trajectories,
            evaluations: r.iteration,
            objective: r.mean.objective,
            constraint: r.mean.cost,
            feasible,
            feasible_fraction: None,
            best_feasible_objective: best,
            max_std: r.max_std,
            sampled_objective: Some(r.sampled.objective),
            sampled_constraint: Some(r.sampled.cost),
            population_objective: None,
            population_constraint: None,
            branch: None,
            wall_seconds: r.wall_seconds,
        });
    };
    let result = config.train(&env, &spec, &mut observer).with_context(|| format!("{name}, seed {seed}"))?;
    let last = rows.last().context("the budget allowed no iteration")?.clone();
    let final_evaluation = estimate(
        &env,
        &result.policy,
        d,
        derive_seed(seed, Purpose::User, streams::BASELINE_ESTIMATE, 1),
        eval_n,
    )?;
    let certify = &exp.config.certify;
    let certificate = crate::certify::gaussian(
        exp,
        &env,
        &result.policy,
        crate::certify::certification_seed(seed),
        certify.trajectories,
        certify.confidence,
    )?;
    let summary = SeedSummary {
        seed,
        returned: Returned::new(Some(certificate), &final_evaluation),
        final_evaluation,
        last_iteration: LastIteration {
            iteration: last.iteration,
            objective: last.objective,
            constraint: last.constraint,
            feasible: last.feasible,
        },
        best_feasible: None,
        initial,
        iterations: last.iteration,
        trajectories: last.trajectories,
        evaluations: last.iteration,
        wall_seconds: last.wall_seconds,
        trajectories_to_first_feasible: rows.iter().find(|r| r.feasible).map(|r| r.trajectories),
        stop_reasons: vec![StopReason::MaxTrajectories { trajectories: last.trajectories }],
    };
    let policy = GaussianPolicy { sizes, params: result.policy.params().to_vec() };
    Ok((summary, rows, policy))
}
