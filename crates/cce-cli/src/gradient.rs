//! Running the gradient baselines (TRPO, CPO, PPO-Lagrangian, `cce-baselines`) from an
//! experiment file, with the same outputs as CCE: one [`CurveRow`] per iteration, the
//! same summary entry, the same x-axis (trajectories of the learning batches).
//!
//! - The initial policy is the same as CCE's for the same seed and `[init]`: its theta
//!   becomes the Gaussian policy's mean network (linear output, actions clipped by the
//!   environment, where CCE's policy squashes with tanh, so the two act alike only where
//!   the output lies well inside [-1, 1]), with the algorithm's `init_log_std`.
//! - The budget is `[stop] max_trajectories`, or `max_iterations` x the batch size
//!   ([`Experiment::baseline_budget`]).
//! - `objective` and `constraint` are the mean-action policy's, on fresh start states
//!   (the algorithm's `eval_episodes`); `sampled_*` the sampled-action policy's.
//! - Checkpoints are per seed: a killed run redoes the seed it was in (with the same
//!   numbers, every random stream being named by seed and iteration).

use crate::curves::CurveRow;
use crate::estimate::gaussian_estimate;
use crate::experiment::{baseline_settings, Experiment};
use crate::init::initial_policy;
use crate::progress::new_bar;
use crate::schema::{GaussianPolicy, PolicyFile, Returned, SeedResult, SeedSummary, Totals};
use anyhow::{Context, Result};
use cce_baselines::{AlgorithmConfig, GaussianMlp, IterationReport, RunSpec};
use cce_core::rng::{derive_seed, Purpose};
use cce_core::StopReason;

/// One seed of a baseline, from the seed's initial policy ([`crate::init`]): its summary
/// entry, curve rows and final policy; a progress bar unless `quiet`.
pub fn run_seed(exp: &Experiment, config: &AlgorithmConfig, seed: u64, quiet: bool) -> Result<SeedResult> {
    let theta0 = initial_policy(exp, seed)?;
    let label = format!("{} {} seed {seed}", exp.config.name, config.name());
    let progress = new_bar(&label, exp.baseline_budget(config)?, "traj", quiet);
    let env = exp.baseline_env(config)?;
    let d = exp.task.bound();
    let (_, log_std, hidden) = baseline_settings(config);
    let sizes: Vec<usize> = std::iter::once(4).chain(hidden).chain(std::iter::once(2)).collect();
    let initial_policy =
        GaussianMlp::from_mean_params(sizes.clone(), &theta0, log_std).map_err(anyhow::Error::new)?;
    let eval_n = exp.config.eval.trajectories;
    let initial = gaussian_estimate(
        &env,
        &initial_policy,
        d,
        derive_seed(seed, Purpose::User, cce_core::streams::BASELINE_ESTIMATE, 0),
        eval_n,
    )?;
    let spec = RunSpec {
        seed,
        bound: exp.baseline_bound(),
        budget_trajectories: exp.baseline_budget(config)?,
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
    progress.finish_and_clear();
    let last = rows.last().context("the budget allowed no iteration")?.clone();
    let final_evaluation = gaussian_estimate(
        &env,
        &result.policy,
        d,
        derive_seed(seed, Purpose::User, cce_core::streams::BASELINE_ESTIMATE, 1),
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
    let totals = Totals {
        trajectories: last.trajectories,
        evaluations: last.iteration,
        wall_seconds: last.wall_seconds,
        trajectories_to_first_feasible: rows.iter().find(|r| r.feasible).map(|r| r.trajectories),
        stop_reasons: vec![StopReason::MaxTrajectories { trajectories: last.trajectories }],
    };
    let returned = Returned::new(Some(certificate), &final_evaluation);
    let summary = SeedSummary::new(seed, returned, final_evaluation, None, initial, &rows, totals)?;
    let policy = PolicyFile {
        seed,
        algorithm: config.name().to_string(),
        returned: None,
        certificate: summary.returned.certificate.clone(),
        mean: None,
        gaussian: Some(GaussianPolicy { sizes, params: result.policy.params().to_vec() }),
        best_feasible: None,
    };
    Ok(SeedResult { summary, rows, policy })
}
