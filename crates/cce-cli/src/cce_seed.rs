//! One CCE seed: the initial distribution, the run loop (`cce_core::Executor`) with an
//! observer that records the curve, moves the progress bar and checkpoints, then the
//! final estimates, the certificate and the seed's summary entry and policies.

use crate::checkpoint::{Checkpointing, Current};
use crate::curves::CurveRow;
use crate::estimate::estimate;
use crate::experiment::Experiment;
use crate::init::initial_policy;
use crate::progress::progress_bar;
use crate::schema::{PolicyEstimate, PolicyFile, Returned, SeedResult, SeedSummary, Totals};
use anyhow::{Context, Result};
use cce_core::rng::{derive_seed, Purpose};
use cce_core::{BoxError, Branch, Cce, Executor, ExpFamily, IterationReport, Observer, RunState};
use cce_rl::SavedPolicy;
use indicatif::ProgressBar;
use std::borrow::Cow;

/// Stream index (`a` of `Purpose::User`) of the estimates of the initial, final and best
/// policies.
const FINAL_EVAL_STREAM: u64 = cce_core::streams::FINAL_EVALUATION;

/// Run (or continue, from `current`) one CCE seed: its distribution is `make(mean,
/// std)` of the initial policy; the curve rows are recorded, the progress bar moved
/// (unless `quiet`) and the checkpoint written as `checkpointing` says.
pub fn run_seed<D: ExpFamily>(
    exp: &Experiment,
    seed: u64,
    current: Option<Current<RunState<D>>>,
    make: &impl Fn(Vec<f64>, f64) -> Result<D, cce_core::DistributionError>,
    checkpointing: Checkpointing,
    quiet: bool,
) -> Result<SeedResult> {
    let task = &exp.task;
    let stop = exp.config.stop.clone();
    let (initial, executor, mut rows) = match current {
        Some(c) => {
            let state = c.state.into_owned();
            (
                c.initial.into_owned(),
                Executor::resume(task, exp.params.clone(), state, stop)?,
                c.rows.into_owned(),
            )
        }
        None => {
            let mean = initial_policy(exp, seed)?;
            let initial = estimate(exp, &mean, derive_seed(seed, Purpose::User, FINAL_EVAL_STREAM, 0))?;
            let dist = make(mean, exp.config.init.std).context("[init]")?;
            (initial, Executor::new(task, Cce::new(exp.params.clone(), dist, seed), stop)?, Vec::new())
        }
    };
    let (progress, by_trajectories) = progress_bar(exp, seed, quiet);
    let recorder = Recorder {
        algorithm: exp.config.algorithm.name(),
        seed,
        by_trajectories,
        rows: &mut rows,
        progress: &progress,
        checkpointing,
        initial: &initial,
    };
    let result = executor.observe(recorder).run().with_context(|| format!("seed {seed}"))?;
    progress.finish_and_clear();

    let state = &result.state;
    let mean = state.optimizer.distribution.mean().to_vec();
    let final_evaluation = estimate(exp, &mean, derive_seed(seed, Purpose::User, FINAL_EVAL_STREAM, 1))?;
    let best = state.optimizer.archive.first().map(|b| b.theta.clone());
    let best_feasible = match &best {
        Some(theta) => Some(estimate(exp, theta, derive_seed(seed, Purpose::User, FINAL_EVAL_STREAM, 2))?),
        None => None,
    };
    let candidates: Vec<&[f64]> = std::iter::once(mean.as_slice())
        .chain(state.optimizer.archive.iter().map(|b| b.theta.as_slice()))
        .collect();
    let certificate = crate::certify::cce(exp, &candidates, seed)?;
    let returned = certificate.as_ref().map(|c| candidates[c.chosen].to_vec());
    let totals = Totals {
        trajectories: state.trajectories,
        evaluations: state.optimizer.evaluations,
        wall_seconds: state.wall_seconds,
        trajectories_to_first_feasible: state.first_feasible_trajectories,
        stop_reasons: result.stop_reasons.clone(),
    };
    let returned_summary = Returned::new(certificate.clone(), &final_evaluation);
    let summary =
        SeedSummary::new(seed, returned_summary, final_evaluation, best_feasible, initial, &rows, totals)?;
    let architecture = task.architecture().clone();
    let saved = |theta| SavedPolicy { architecture: architecture.clone(), theta };
    let policy = PolicyFile {
        seed,
        algorithm: exp.config.algorithm.name().to_string(),
        returned: returned.map(saved),
        certificate,
        mean: Some(saved(mean)),
        gaussian: None,
        best_feasible: best.map(saved),
    };
    Ok(SeedResult { summary, rows, policy })
}

/// The observer that records curve rows, moves the progress bar and checkpoints.
struct Recorder<'a> {
    algorithm: &'static str,
    seed: u64,
    by_trajectories: bool,
    rows: &'a mut Vec<CurveRow>,
    progress: &'a ProgressBar,
    checkpointing: Checkpointing<'a>,
    initial: &'a PolicyEstimate,
}

impl<D: ExpFamily> Observer<D> for Recorder<'_> {
    fn observe(&mut self, report: &IterationReport, state: &RunState<D>) -> Result<(), BoxError> {
        let row = curve_row(self.algorithm, self.seed, report);
        self.progress.set_position(if self.by_trajectories {
            report.trajectories
        } else {
            report.tell.iteration
        });
        self.progress.set_message(format!(
            "feasible {:>3.0}% | mean E[J] {:.3} H {:.3}",
            100.0 * report.tell.feasible_fraction,
            row.objective,
            row.constraint
        ));
        self.rows.push(row);
        self.checkpointing.after(
            report.tell.iteration,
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

fn curve_row(algorithm: &str, seed: u64, r: &IterationReport) -> CurveRow {
    CurveRow {
        algorithm: algorithm.to_string(),
        seed,
        iteration: r.tell.iteration,
        trajectories: r.trajectories,
        evaluations: r.evaluations,
        objective: r.mean.reported_objective(),
        constraint: r.mean.constraints[0],
        feasible: r.mean_feasible,
        feasible_fraction: Some(r.tell.feasible_fraction),
        best_feasible_objective: r.best_feasible.as_ref().map(|e| e.reported_objective()),
        max_std: r.tell.max_std,
        sampled_objective: None,
        sampled_constraint: None,
        population_objective: Some(r.tell.population_reported),
        population_constraint: r.tell.population_constraints.first().copied(),
        branch: Some(
            match r.tell.branch {
                Branch::ByConstraint => "by_constraint",
                Branch::ByObjective => "by_objective",
            }
            .to_string(),
        ),
        wall_seconds: r.wall_seconds,
    }
}
