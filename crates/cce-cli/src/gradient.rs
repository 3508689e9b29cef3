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
//! - Checkpoints are mid-seed, as CCE's: every K iterations the observer that records the
//!   curve writes the training state (`cce_baselines::TrainState`: policy, baselines,
//!   multiplier, Adam moments) to `checkpoint.json`, and a killed run resumes from it
//!   with the same numbers (every random stream being named by seed and iteration).

use crate::checkpoint::{Checkpointing, Current};
use crate::curves::CurveRow;
use crate::estimate::gaussian_estimate;
use crate::experiment::{baseline_settings, Experiment};
use crate::init::initial_policy;
use crate::progress::new_bar;
use crate::schema::{GaussianPolicy, PolicyEstimate, PolicyFile, Returned, SeedResult, SeedSummary, Totals};
use anyhow::{Context, Result};
use cce_baselines::{AlgorithmConfig, GaussianMlp, IterationReport, Observer, RunSpec, TrainState};
use cce_core::rng::{derive_seed, Purpose};
use cce_core::{BoxError, StopReason};
use indicatif::ProgressBar;
use std::borrow::Cow;

/// One seed of a baseline (or its continuation, from `current`), from the seed's initial
/// policy ([`crate::init`]): its summary entry, curve rows and final policy; a progress
/// bar unless `quiet`, and the checkpoint written as `checkpointing` says.
pub fn run_seed(
    exp: &Experiment,
    config: &AlgorithmConfig,
    seed: u64,
    current: Option<Current<TrainState>>,
    checkpointing: Checkpointing,
    quiet: bool,
) -> Result<SeedResult> {
    let label = format!("{} {} seed {seed}", exp.config.name, config.name());
    let budget = exp.baseline_budget(config)?;
    let progress = new_bar(&label, budget, "traj", quiet);
    let env = exp.baseline_env(config)?;
    let d = exp.task.bound();
    let (_, log_std, hidden) = baseline_settings(config);
    let sizes: Vec<usize> = std::iter::once(4).chain(hidden).chain(std::iter::once(2)).collect();
    let eval_n = exp.config.eval.trajectories;
    let (initial, resume, mut rows, initial_params) = match current {
        Some(c) => (c.initial.into_owned(), Some(c.state.into_owned()), c.rows.into_owned(), None),
        None => {
            let theta0 = initial_policy(exp, seed)?;
            let initial_policy =
                GaussianMlp::from_mean_params(sizes.clone(), &theta0, log_std).map_err(anyhow::Error::new)?;
            let initial = gaussian_estimate(
                &env,
                &initial_policy,
                d,
                derive_seed(seed, Purpose::User, cce_core::streams::BASELINE_ESTIMATE, 0),
                eval_n,
            )?;
            (initial, None, Vec::new(), Some(initial_policy.params().to_vec()))
        }
    };
    let spec = RunSpec { seed, bound: exp.baseline_bound(), budget_trajectories: budget, initial_params };
    let name = config.name();
    let mut recorder = Recorder {
        algorithm: name,
        seed,
        d,
        best: rows.last().and_then(|r| r.best_feasible_objective),
        rows: &mut rows,
        progress: &progress,
        checkpointing,
        initial: &initial,
    };
    let result =
        config.resume(&env, &spec, resume, &mut recorder).with_context(|| format!("{name}, seed {seed}"))?;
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

/// The observer that records curve rows, moves the progress bar and checkpoints.
struct Recorder<'a> {
    algorithm: &'static str,
    seed: u64,
    /// d, the task's bound on H (a row is feasible when H <= d).
    d: f64,
    /// The best feasible mean-action E\[J\] so far.
    best: Option<f64>,
    rows: &'a mut Vec<CurveRow>,
    progress: &'a ProgressBar,
    checkpointing: Checkpointing<'a>,
    initial: &'a PolicyEstimate,
}

impl Observer for Recorder<'_> {
    fn observe(&mut self, r: &IterationReport, state: &TrainState) -> Result<(), BoxError> {
        if r.iteration == 0 {
            return Ok(()); // the initial policy: in the summary, not on the curve
        }
        let feasible = r.mean.cost <= self.d;
        if feasible {
            self.best = Some(self.best.map_or(r.mean.objective, |b| b.max(r.mean.objective)));
        }
        self.progress.set_position(r.trajectories);
        self.progress.set_message(format!("mean-action E[J] {:.3} H {:.3}", r.mean.objective, r.mean.cost));
        self.rows.push(CurveRow {
            algorithm: self.algorithm.to_string(),
            seed: self.seed,
            iteration: r.iteration,
            trajectories: r.trajectories,
            evaluations: r.iteration,
            objective: r.mean.objective,
            constraint: r.mean.cost,
            feasible,
            feasible_fraction: None,
            best_feasible_objective: self.best,
            max_std: r.max_std,
            sampled_objective: Some(r.sampled.objective),
            sampled_constraint: Some(r.sampled.cost),
            population_objective: None,
            population_constraint: None,
            branch: None,
            wall_seconds: r.wall_seconds,
        });
        self.checkpointing.after(
            r.iteration,
            Current {
                seed: self.seed,
                initial: Cow::Borrowed(self.initial),
                state: Cow::Borrowed(state),
                rows: Cow::Borrowed(&self.rows[..]),
            },
        )?;
        Ok(())
    }
}
