//! The benchmarks behind `cce bench`:
//! - [`rollout`]: experiment 1, P random policies (Glorot-uniform 2 x 30 MLPs) x M
//!   trajectories x N = 30 steps, timed through [`Problem::evaluate_population`] on the
//!   global rayon pool;
//! - [`iteration`]: whole CCE iterations ([`Executor::step`]) on experiment 1 with the
//!   defaults of [`crate::defaults::nav_cce`], each split into sampling (`ask`), rollout
//!   and update (`tell`).

use crate::defaults::NavCce;
use crate::task::{Task, TaskConfig, TaskError};
use cce_core::{
    BoxError, Cce, CceError, DiagGaussian, DistributionError, Executor, Population, Problem, RunError,
    StopRules,
};
use std::time::Instant;

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// The task could not be built.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The optimizer rejected its settings.
    #[error(transparent)]
    Cce(#[from] CceError),
    /// An iteration failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The initial distribution could not be built.
    #[error(transparent)]
    Distribution(#[from] DistributionError),
    /// A population evaluation failed.
    #[error("evaluation failed: {0}")]
    Evaluation(BoxError),
}

/// What one benchmark measured.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchReport {
    /// P, policies.
    pub policies: usize,
    /// M, trajectories per policy.
    pub trajectories: usize,
    /// N, steps per trajectory.
    pub horizon: usize,
    /// P M N / seconds (best of the timed repetitions).
    pub env_steps_per_sec: f64,
    /// Seconds of the best repetition.
    pub seconds: f64,
    /// Seconds of each timed repetition.
    pub repetitions: Vec<f64>,
    /// The kernel that ran ([`crate::engine::path`]).
    pub path: &'static str,
    /// Rayon threads.
    pub threads: usize,
}

/// Time the experiment-1 rollout of P policies x M trajectories: one warm-up, then
/// five timed repetitions.
pub fn rollout(policies: usize, trajectories: usize, seed: u64) -> Result<BenchReport, BenchError> {
    let mut config = TaskConfig::nav_experiment(1)?;
    config.trajectories = trajectories;
    let task = Task::new(&config)?;
    let arch = task.architecture();
    let dim = arch.param_count();
    let thetas: Vec<f64> = (0..policies as u64).flat_map(|i| arch.init(seed.wrapping_add(i))).collect();
    let population = Population { iteration: 1, dim, thetas };
    let seeds: Vec<u64> = (0..policies as u64).map(|i| seed ^ (i << 20)).collect();
    let run = || -> Result<f64, BenchError> {
        let started = Instant::now();
        task.evaluate_population(&population, &seeds).map_err(BenchError::Evaluation)?;
        Ok(started.elapsed().as_secs_f64())
    };
    run()?;
    let repetitions = (0..5).map(|_| run()).collect::<Result<Vec<f64>, _>>()?;
    let seconds = repetitions.iter().copied().fold(f64::INFINITY, f64::min);
    let horizon = task.horizon();
    Ok(BenchReport {
        policies,
        trajectories,
        horizon,
        env_steps_per_sec: (policies * trajectories * horizon) as f64 / seconds,
        seconds,
        repetitions,
        path: crate::engine::path(),
        threads: rayon::current_num_threads(),
    })
}

/// What [`iteration`] measured: mean seconds per iteration of each phase.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationBench {
    /// Timed iterations (after one untimed warm-up iteration).
    pub iterations: u64,
    /// n, policies per iteration.
    pub policies: usize,
    /// M, trajectories per policy.
    pub trajectories: usize,
    /// The policies' dimension.
    pub dim: usize,
    /// `ask`: drawing the n policies from the sampling distribution.
    pub sampling: f64,
    /// `evaluate_population`: the n M trajectories.
    pub rollout: f64,
    /// `tell`: elites, the moment update and the refit.
    pub update: f64,
    /// The kernel that ran ([`crate::engine::path`]).
    pub path: &'static str,
    /// Rayon threads.
    pub threads: usize,
}

/// Time `iterations` CCE iterations ([`Executor::step`]) on experiment 1 with the
/// given settings (`cce bench`: [`crate::defaults::nav_cce`], n = 100, a diagonal
/// Gaussian over the 1142 parameters around a Glorot policy), after one warm-up
/// iteration; the mean seconds of sampling, rollout and update
/// ([`cce_core::StepTimes`]; the step's fresh evaluation of the mean is left out).
pub fn iteration(settings: &NavCce, iterations: u64, seed: u64) -> Result<IterationBench, BenchError> {
    let task = Task::new(&TaskConfig::nav_experiment(1)?)?;
    let params = settings.cce.check(&[task.bound()])?;
    let theta0 = task.architecture().init(seed);
    let cce = Cce::new(params, DiagGaussian::isotropic(theta0, settings.initial_std)?, seed);
    let mut run = Executor::new(&task, cce, StopRules::iterations(iterations + 1))?;
    let mut policies = run.step()?.tell.n; // the warm-up
    let (mut sampling, mut rollout, mut update) = (0.0, 0.0, 0.0);
    for _ in 0..iterations {
        policies = run.step()?.tell.n;
        let t = run.step_times();
        (sampling, rollout, update) = (sampling + t.ask, rollout + t.evaluate, update + t.tell);
    }
    let k = iterations.max(1) as f64;
    Ok(IterationBench {
        iterations,
        policies,
        trajectories: task.trajectories(),
        dim: task.dim(),
        sampling: sampling / k,
        rollout: rollout / k,
        update: update / k,
        path: crate::engine::path(),
        threads: rayon::current_num_threads(),
    })
}
