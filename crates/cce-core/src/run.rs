//! The run loop: the one place that drives a [`Cce`] on a [`Problem`] (argmin's
//! `Executor`). Each iteration: ask, evaluate the population in parallel, tell,
//! evaluate the distribution's mean afresh, check the stopping rules, notify the
//! observers. A caller with its own stopping test calls [`Executor::step`] in a loop;
//! only users who evaluate outside Rust (Python's `ask`/`tell`) drive `Cce` directly.
//!
//! Randomness: sample i of iteration l is evaluated with the seed
//! `derive_seed(seed, Evaluation, l, i)` and the mean with
//! `derive_seed(seed, MeanEvaluation, l, 0)`, so a run is the same bit for bit whatever
//! the thread count, and a resumed run continues exactly.

use crate::distribution::ExpFamily;
use crate::optimizer::{Cce, CceError, CceParams, CceState, Evaluation, Population, TellReport};
use crate::rng::{derive_seed, Purpose};
use crate::stop::{Progress, StopError, StopReason, StopRules};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The error type a [`Problem`] or an [`Observer`] returns.
pub type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// A black-box constrained problem: theta -> (G, H_1..H_m).
pub trait Problem: Sync {
    /// D, the length of theta.
    fn dim(&self) -> usize;
    /// Estimate G and H for theta. `seed` drives any randomness of the estimate
    /// (start states of rollouts), so equal seeds must give equal results.
    fn evaluate(&self, theta: &[f64], seed: u64) -> Result<Evaluation, BoxError>;
    /// Evaluate a whole population (`seeds[i]` for row i). The default runs
    /// [`Problem::evaluate`] in parallel with rayon; override it to batch.
    fn evaluate_population(
        &self,
        population: &Population,
        seeds: &[u64],
    ) -> Result<Vec<Evaluation>, BoxError> {
        population
            .thetas
            .par_chunks_exact(population.dim)
            .zip(seeds.par_iter())
            .map(|(theta, &seed)| self.evaluate(theta, seed))
            .collect()
    }
}

/// A [`Problem`] from a closure `(theta, seed) -> Evaluation`.
pub struct FnProblem<F> {
    dim: usize,
    f: F,
}

impl<F> FnProblem<F>
where
    F: Fn(&[f64], u64) -> Evaluation + Sync,
{
    /// Wrap `f` for parameter vectors of length `dim`.
    pub fn new(dim: usize, f: F) -> Self {
        Self { dim, f }
    }
}

impl<F> Problem for FnProblem<F>
where
    F: Fn(&[f64], u64) -> Evaluation + Sync,
{
    fn dim(&self) -> usize {
        self.dim
    }
    fn evaluate(&self, theta: &[f64], seed: u64) -> Result<Evaluation, BoxError> {
        Ok((self.f)(theta, seed))
    }
}

/// One iteration, as `docs/algorithm.md` ("What a run reports") lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationReport {
    /// What the optimizer did: l, n_l, k_l, branch, feasible fraction, stds.
    pub tell: TellReport,
    /// Fresh evaluation of the updated distribution's mean.
    pub mean: Evaluation,
    /// Whether the mean is feasible.
    pub mean_feasible: bool,
    /// The best feasible sample's evaluation so far.
    pub best_feasible: Option<Evaluation>,
    /// Samples evaluated so far.
    pub evaluations: u64,
    /// Trajectories simulated for the population so far.
    pub trajectories: u64,
    /// Seconds of wall time so far (summed over resumed parts).
    pub wall_seconds: f64,
}

/// Everything a run needs to continue: serialize it to checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct RunState<D: ExpFamily> {
    /// The optimizer's state.
    pub optimizer: CceState<D>,
    /// Trajectories simulated for the population.
    pub trajectories: u64,
    /// Wall time of the run so far.
    pub wall_seconds: f64,
    /// The iteration whose sample last improved the best feasible G.
    pub last_improvement: Option<u64>,
    /// Trajectories simulated when the mean was first evaluated feasible.
    pub first_feasible_trajectories: Option<u64>,
    /// The latest report.
    pub last_report: Option<IterationReport>,
}

/// Receives one report per iteration (progress bars, CSV writers, checkpointers).
pub trait Observer<D: ExpFamily> {
    /// Called after each iteration with its report and the state to continue from.
    fn observe(&mut self, report: &IterationReport, state: &RunState<D>) -> Result<(), BoxError>;
}

/// Why a run could not go on.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The optimizer rejected the evaluations.
    #[error("iteration {iteration}: {source}")]
    Cce {
        /// The iteration.
        iteration: u64,
        /// The optimizer's error.
        source: CceError,
    },
    /// The problem failed to evaluate.
    #[error("iteration {iteration}: evaluation failed: {source}")]
    Problem {
        /// The iteration.
        iteration: u64,
        /// The problem's error.
        source: BoxError,
    },
    /// An observer failed (a full disk, say).
    #[error("iteration {iteration}: observer failed: {source}")]
    Observer {
        /// The iteration.
        iteration: u64,
        /// The observer's error.
        source: BoxError,
    },
    /// The stopping rules are invalid.
    #[error(transparent)]
    Stop(#[from] StopError),
    /// The problem and the distribution disagree on D.
    #[error("the problem has dimension {problem} but the distribution {distribution}")]
    Dimension {
        /// The problem's D.
        problem: usize,
        /// The distribution's D.
        distribution: usize,
    },
}

/// What a finished run returns.
#[derive(Clone, Debug)]
pub struct RunResult<D: ExpFamily> {
    /// Every iteration's report (of this part of the run, when resumed).
    pub reports: Vec<IterationReport>,
    /// Why it stopped.
    pub stop_reasons: Vec<StopReason>,
    /// The final state (the final distribution, its mean, the best feasible sample).
    pub state: RunState<D>,
}

impl<D: ExpFamily> RunResult<D> {
    /// The final distribution's mean.
    pub fn mean(&self) -> &[f64] {
        self.state.optimizer.distribution.mean()
    }
    /// The last fresh evaluation of the mean.
    pub fn mean_evaluation(&self) -> Option<&Evaluation> {
        self.state.last_report.as_ref().map(|r| &r.mean)
    }
}

/// Seconds each phase of the last [`Executor::step`] took (wall time, so kept out of
/// the reports and checkpoints; `cce bench iteration` prints them).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTimes {
    /// `ask`: drawing the population.
    pub ask: f64,
    /// Evaluating the population, re-evaluations included.
    pub evaluate: f64,
    /// `tell`: the elites, the moment update and the refit.
    pub tell: f64,
    /// The fresh evaluation of the mean.
    pub mean: f64,
}

/// Drives a [`Cce`] on a [`Problem`] until a stopping rule holds.
pub struct Executor<'a, P: Problem + ?Sized, D: ExpFamily> {
    problem: &'a P,
    cce: Cce<D>,
    stop: StopRules,
    state: RunState<D>,
    observers: Vec<Box<dyn Observer<D> + 'a>>,
    times: StepTimes,
}

impl<'a, P: Problem + ?Sized, D: ExpFamily> Executor<'a, P, D> {
    /// A new run of `cce` on `problem`.
    pub fn new(problem: &'a P, cce: Cce<D>, stop: StopRules) -> Result<Self, RunError> {
        let state = RunState {
            optimizer: cce.state().clone(),
            trajectories: 0,
            wall_seconds: 0.0,
            last_improvement: None,
            first_feasible_trajectories: None,
            last_report: None,
        };
        Self::resume(problem, cce.params().clone(), state, stop)
    }

    /// Continue a run from a saved [`RunState`].
    pub fn resume(
        problem: &'a P,
        params: CceParams,
        state: RunState<D>,
        stop: StopRules,
    ) -> Result<Self, RunError> {
        stop.validate()?;
        let distribution = state.optimizer.distribution.dim();
        if problem.dim() != distribution {
            return Err(RunError::Dimension { problem: problem.dim(), distribution });
        }
        let cce = Cce::from_state(params, state.optimizer.clone());
        Ok(Self { problem, cce, stop, state, observers: Vec::new(), times: StepTimes::default() })
    }

    /// Add an observer; observers are called in the order added.
    pub fn observe(mut self, observer: impl Observer<D> + 'a) -> Self {
        self.observers.push(Box::new(observer));
        self
    }

    /// The current distribution's mean.
    pub fn mean(&self) -> &[f64] {
        self.cce.mean()
    }

    /// The phase times of the last [`Executor::step`] (zeros before the first).
    pub fn step_times(&self) -> StepTimes {
        self.times
    }

    /// The stopping reasons that hold now (before any iteration: none, unless a
    /// resumed run had already finished).
    pub fn stop_reasons(&self) -> Vec<StopReason> {
        let Some(report) = &self.state.last_report else { return Vec::new() };
        let since_improvement = self.state.last_improvement.map(|l| report.tell.iteration - l);
        self.stop.check(&Progress {
            iterations: report.tell.iteration,
            evaluations: report.evaluations,
            trajectories: report.trajectories,
            max_std: report.tell.max_std,
            since_improvement,
        })
    }

    /// One iteration: ask, evaluate, tell, evaluate the mean, notify observers.
    pub fn step(&mut self) -> Result<IterationReport, RunError> {
        let started = Instant::now();
        let population = self.cce.ask();
        let asked = Instant::now();
        let l = population.iteration;
        let seed = self.cce.state().seed;
        let seeds: Vec<u64> =
            (0..population.len() as u64).map(|i| derive_seed(seed, Purpose::Evaluation, l, i)).collect();
        let mut evaluations = self
            .problem
            .evaluate_population(&population, &seeds)
            .map_err(|source| RunError::Problem { iteration: l, source })?;
        self.reevaluate(&population, &mut evaluations)?;
        let evaluated = Instant::now();
        let tell = self
            .cce
            .tell(&population, &evaluations)
            .map_err(|source| RunError::Cce { iteration: l, source })?;
        let told = Instant::now();
        let mean = self
            .problem
            .evaluate(self.cce.mean(), derive_seed(seed, Purpose::MeanEvaluation, l, 0))
            .map_err(|source| RunError::Problem { iteration: l, source })?;
        self.times = StepTimes {
            ask: (asked - started).as_secs_f64(),
            evaluate: (evaluated - asked).as_secs_f64(),
            tell: (told - evaluated).as_secs_f64(),
            mean: told.elapsed().as_secs_f64(),
        };

        let s = &mut self.state;
        s.trajectories += evaluations.iter().map(|e| e.trajectories).sum::<u64>();
        if tell.improved {
            s.last_improvement = Some(l);
        }
        let mean_feasible = mean.is_feasible(self.cce.params().bounds());
        if mean_feasible && s.first_feasible_trajectories.is_none() {
            s.first_feasible_trajectories = Some(s.trajectories);
        }
        s.wall_seconds += started.elapsed().as_secs_f64();
        s.optimizer = self.cce.state().clone();
        let report = IterationReport {
            tell,
            mean,
            mean_feasible,
            best_feasible: s.optimizer.archive.first().map(|b| b.evaluation.clone()),
            evaluations: s.optimizer.evaluations,
            trajectories: s.trajectories,
            wall_seconds: s.wall_seconds,
        };
        s.last_report = Some(report.clone());
        for observer in &mut self.observers {
            observer
                .observe(&report, &self.state)
                .map_err(|source| RunError::Observer { iteration: l, source })?;
        }
        Ok(report)
    }

    /// Give the samples the optimizer asks about (`cce.reevaluate` = R) their extra
    /// estimates and pool them in: R more populations of those samples, repeat j with
    /// the seeds (seed, Reevaluation, l, j n + i), so that a problem sharing random
    /// numbers across a population shares them within each repeat, not across repeats.
    fn reevaluate(&self, population: &Population, evaluations: &mut [Evaluation]) -> Result<(), RunError> {
        let l = population.iteration;
        let asked = self
            .cce
            .reevaluation_request(population, evaluations)
            .map_err(|source| RunError::Cce { iteration: l, source })?;
        if asked.is_empty() {
            return Ok(());
        }
        let (n, seed) = (population.len(), self.cce.state().seed);
        let thetas = asked.iter().flat_map(|&i| population.get(i).iter().copied()).collect();
        let again = Population { iteration: l, dim: population.dim, thetas };
        for j in 0..self.cce.params().reevaluate() {
            let seeds: Vec<u64> = asked
                .iter()
                .map(|&i| derive_seed(seed, Purpose::Reevaluation, l, (j * n + i) as u64))
                .collect();
            let extra = self
                .problem
                .evaluate_population(&again, &seeds)
                .map_err(|source| RunError::Problem { iteration: l, source })?;
            for (&i, e) in asked.iter().zip(&extra) {
                evaluations[i].pool(e);
            }
        }
        Ok(())
    }

    /// Iterate until a stopping rule holds.
    pub fn run(mut self) -> Result<RunResult<D>, RunError> {
        let mut reports = Vec::new();
        loop {
            let reasons = self.stop_reasons();
            if !reasons.is_empty() {
                return Ok(RunResult { reports, stop_reasons: reasons, state: self.state });
            }
            reports.push(self.step()?);
        }
    }
}

#[cfg(test)]
mod tests;
