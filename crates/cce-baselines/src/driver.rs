//! The training loop shared by every baseline, its inputs and its reports.
//!
//! The loop (`run`) evaluates the initial policy (iteration 0), then repeats while the budget
//! allows another batch: sample `batch_trajectories` trajectories, let the algorithm
//! update the policy, evaluate the new policy on fresh start states, notify the
//! observer with the report and the [`TrainState`] to continue from. The x-axis is the
//! cumulative number of batch trajectories (evaluation episodes are not counted, as for
//! CCE's mean evaluations). A run resumed from the state saved after iteration l goes on
//! with iteration l + 1 exactly as the uninterrupted run does.

use crate::policy::{GaussianMlp, PolicyError};
use crate::rollout::{evaluate, sample_batch, Means, Trajectory};
use crate::state::{Carried, StateError, TrainState};
use crate::EpisodicEnv;
use cce_core::BoxError;
use serde::Serialize;
use std::time::Instant;

/// Errors of training.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    /// A configuration value is out of range.
    #[error("{field} ({value}) must {requirement}")]
    Config {
        /// The config field.
        field: &'static str,
        /// Its value, printed.
        value: String,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// The policy does not fit the environment.
    #[error("policy sizes {sizes:?} must start with obs_dim ({obs_dim}) and end with act_dim ({act_dim})")]
    Shape {
        /// The policy's layer sizes.
        sizes: Vec<usize>,
        /// The environment's observation length.
        obs_dim: usize,
        /// The environment's action length.
        act_dim: usize,
    },
    /// The environment failed.
    #[error("environment failed at iteration {iteration}: {source}")]
    Env {
        /// The iteration (0: the initial evaluation).
        iteration: u64,
        /// The environment's error.
        source: crate::EnvError,
    },
    /// Building the policy failed (bad initial or saved parameters).
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// The observer failed (a full disk, say); training stops there.
    #[error("observer failed at iteration {iteration}: {source}")]
    Observer {
        /// The iteration whose report it failed on (0: the initial evaluation).
        iteration: u64,
        /// The observer's error.
        source: BoxError,
    },
    /// The state to resume from does not fit the run.
    #[error(transparent)]
    State(#[from] StateError),
}

/// Builds a [`TrainError::Config`] unless `ok`.
pub(crate) fn require(
    ok: bool,
    field: &'static str,
    value: impl std::fmt::Display,
    requirement: &'static str,
) -> Result<(), TrainError> {
    if ok {
        Ok(())
    } else {
        Err(TrainError::Config { field, value: value.to_string(), requirement })
    }
}

/// Whether `b` is true (serde's `skip_serializing_if` for fields whose default is true).
pub(crate) fn is_true(b: &bool) -> bool {
    *b
}

/// What a run is asked to do, beyond the algorithm's hyperparameters.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// The master seed of every random stream.
    pub seed: u64,
    /// d, the bound on H = E\[Z\] the constrained algorithms aim at (CPO,
    /// PPO-Lagrangian); it comes from the task, and TRPO ignores it.
    pub bound: f64,
    /// Stop once another batch would exceed this many simulated batch trajectories.
    pub budget_trajectories: u64,
    /// Start from these flat policy parameters (layout in [`crate::policy`]) instead
    /// of a fresh initialisation (e.g. the paper's runs from a feasible policy); unused
    /// when resuming, where the policy is the saved state's.
    pub initial_params: Option<Vec<f64>>,
}

/// What the algorithm's update did, for the report.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StepInfo {
    /// Mean KL(pi_old || pi_new) on the batch states.
    pub kl: f64,
    /// Whether a step was taken (a failed line search keeps the old policy).
    pub accepted: bool,
    /// The cost multiplier in use: CPO's nu, PPO-Lagrangian's lambda, TRPO's fixed c.
    pub multiplier: f64,
    /// CPO's case (0: infeasible recovery, 1-2: constrained step, 3-4: plain trust
    /// region step), 0 for the other algorithms.
    pub case: u8,
}

/// One iteration's report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IterationReport {
    /// Iteration number (0: the initial policy, before any update).
    pub iteration: u64,
    /// Batch trajectories simulated so far.
    pub trajectories: u64,
    /// E\[J\], H of the current policy with sampled actions, on fresh start states.
    pub sampled: Means,
    /// E\[J\], H of the current policy's mean action, on the same start states.
    pub mean: Means,
    /// E\[J\], H over this iteration's batch (the data of the update); none at
    /// iteration 0.
    pub batch: Option<Means>,
    /// The update's diagnostics (zeros at iteration 0).
    pub step: StepInfo,
    /// The current policy's largest action standard deviation, max_j exp(log_std_j).
    pub max_std: f64,
    /// Seconds since the run started.
    pub wall_seconds: f64,
}

/// Receives every iteration's report (progress bars, curve writers, checkpointers).
pub trait Observer {
    /// Called once per iteration, after the evaluation, with its report and the state to
    /// continue from; an error stops training ([`TrainError::Observer`]).
    fn observe(&mut self, report: &IterationReport, state: &TrainState) -> Result<(), BoxError>;
}

/// A closure of the report alone, which cannot fail (printing, collecting).
impl<F: FnMut(&IterationReport)> Observer for F {
    fn observe(&mut self, report: &IterationReport, _: &TrainState) -> Result<(), BoxError> {
        self(report);
        Ok(())
    }
}

/// The outcome of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainResult {
    /// The final policy (its parameters: `policy.params()`).
    pub policy: GaussianMlp,
    /// Every iteration's report, iteration 0 first (of this part of the run, when
    /// resumed: the iterations after the saved state's).
    pub history: Vec<IterationReport>,
    /// The state after the last iteration (to continue with a larger budget).
    pub state: TrainState,
}

impl TrainResult {
    /// The last report. Panics if there is none, which only a resumed run with no
    /// budget left has.
    pub fn last(&self) -> &IterationReport {
        &self.history[self.history.len() - 1]
    }
}

/// Loop settings every algorithm has (checked).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LoopParams {
    pub sizes: Vec<usize>,
    pub init_log_std: f64,
    pub output_bias: bool,
    pub batch_trajectories: usize,
    pub eval_episodes: usize,
}

impl LoopParams {
    pub(crate) fn check<E: EpisodicEnv>(
        env: &E,
        hidden: &[usize],
        init_log_std: f64,
        output_bias: bool,
        batch_trajectories: usize,
        eval_episodes: usize,
    ) -> Result<Self, TrainError> {
        require(!hidden.contains(&0), "hidden", format!("{hidden:?}"), "hold positive layer sizes")?;
        require(init_log_std.is_finite(), "init_log_std", init_log_std, "be finite")?;
        require(batch_trajectories > 0, "batch_trajectories", batch_trajectories, "be positive")?;
        require(eval_episodes > 0, "eval_episodes", eval_episodes, "be positive")?;
        let mut sizes = vec![env.obs_dim()];
        sizes.extend_from_slice(hidden);
        sizes.push(env.act_dim());
        Ok(Self { sizes, init_log_std, output_bias, batch_trajectories, eval_episodes })
    }

    /// The initial policy: `spec.initial_params`, or a fresh one whose mean network is
    /// CCE's initial MLP for the seed; without `output_bias`, its output bias is held at 0.
    pub(crate) fn initial_policy(&self, spec: &RunSpec) -> Result<GaussianMlp, TrainError> {
        let policy = match &spec.initial_params {
            Some(p) => GaussianMlp::new(self.sizes.clone(), p.clone())?,
            None => GaussianMlp::init(self.sizes.clone(), self.init_log_std, spec.seed)?,
        };
        Ok(if self.output_bias { policy } else { policy.without_output_bias() })
    }

    /// The policy of saved parameters, its output bias held as in `initial_policy`.
    fn saved_policy(&self, params: Vec<f64>) -> Result<GaussianMlp, TrainError> {
        let policy = GaussianMlp::new(self.sizes.clone(), params)?;
        Ok(if self.output_bias { policy } else { policy.without_output_bias() })
    }
}

/// The shared training loop (module docs), from `resume` or afresh (the initial policy
/// and the algorithm's `fresh` state). `update` maps the algorithm's state, the current
/// policy, the iteration's batch and the iteration number to the next policy.
pub(crate) fn run<E, S, U>(
    env: &E,
    spec: &RunSpec,
    params: &LoopParams,
    resume: Option<TrainState>,
    fresh: S,
    observer: &mut dyn Observer,
    mut update: U,
) -> Result<TrainResult, TrainError>
where
    E: EpisodicEnv,
    S: Carried,
    U: FnMut(&mut S, &GaussianMlp, &[Trajectory], u64) -> (GaussianMlp, StepInfo),
{
    let start = Instant::now();
    let wall_before = resume.as_ref().map_or(0.0, |s| s.wall_seconds);
    let batch_size = params.batch_trajectories as u64;
    let mut history = Vec::new();
    let env_error = |iteration| move |source| TrainError::Env { iteration, source };
    let mut report = |policy: &GaussianMlp,
                      carried: &S,
                      iteration,
                      trajectories,
                      batch,
                      step|
     -> Result<TrainState, TrainError> {
        let (sampled, mean) = evaluate(env, policy, spec.seed, iteration, params.eval_episodes)
            .map_err(env_error(iteration))?;
        let wall_seconds = wall_before + start.elapsed().as_secs_f64();
        let max_std = policy.log_std().iter().fold(f64::NEG_INFINITY, |m, &l| m.max(l.exp()));
        let r =
            IterationReport { iteration, trajectories, sampled, mean, batch, step, max_std, wall_seconds };
        let params = policy.params().to_vec();
        let state =
            TrainState { iteration, trajectories, wall_seconds, params, algorithm: carried.clone().into() };
        observer.observe(&r, &state).map_err(|source| TrainError::Observer { iteration, source })?;
        history.push(r);
        Ok(state)
    };
    let (mut policy, mut carried, mut last) = match resume {
        Some(saved) => {
            let policy = params.saved_policy(saved.params.clone())?;
            (policy, S::restore(saved.algorithm.clone(), &params.sizes)?, saved)
        }
        None => {
            let policy = params.initial_policy(spec)?;
            let none = StepInfo { kl: 0.0, accepted: false, multiplier: 0.0, case: 0 };
            let last = report(&policy, &fresh, 0, 0, None, none)?;
            (policy, fresh, last)
        }
    };
    while last.trajectories + batch_size <= spec.budget_trajectories {
        let iteration = last.iteration + 1;
        let batch = sample_batch(env, &policy, spec.seed, iteration, params.batch_trajectories)
            .map_err(env_error(iteration))?;
        let (next, step) = update(&mut carried, &policy, &batch, iteration);
        policy = next;
        let trajectories = last.trajectories + batch_size;
        last = report(&policy, &carried, iteration, trajectories, Some(Means::of(&batch)), step)?;
    }
    Ok(TrainResult { policy, history, state: last })
}
