//! The benchmarks behind `cce bench`:
//! - [`rollout`]: experiment 1, P random policies (Glorot-uniform 2 x 30 MLPs) x M
//!   trajectories x N = 30 steps, timed through [`Problem::evaluate_population`] on the
//!   global rayon pool;
//! - [`iteration`]: whole CCE iterations on experiment 1 with the defaults of
//!   [`crate::defaults::nav_cce`], each split into sampling (`ask`), rollout and update
//!   (`tell`).

use crate::defaults::nav_cce;
use crate::task::{Task, TaskConfig, TaskError};
use cce_core::rng::{derive_seed, Purpose};
use cce_core::{BoxError, Cce, CceError, DiagGaussian, DistributionError, Population, Problem};
use std::time::Instant;

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// The task could not be built.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The optimizer rejected its settings or a tell.
    #[error(transparent)]
    Cce(#[from] CceError),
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

/// Time `iterations` CCE iterations on experiment 1 with [`nav_cce`]'s settings (n = 100,
/// M = 10, diagonal Gaussian over the 1142 parameters, std 0.5 around a Glorot policy),
/// after one warm-up iteration; the mean seconds of sampling, rollout and update.
pub fn iteration(iterations: u64, seed: u64) -> Result<IterationBench, BenchError> {
    let task = Task::new(&TaskConfig::nav_experiment(1)?)?;
    let defaults = nav_cce();
    let params = defaults.cce.check(&[task.bound()])?;
    let theta0 = task.architecture().init(seed);
    let mut cce = Cce::new(params, DiagGaussian::isotropic(theta0, defaults.initial_std)?, seed);
    let (mut sampling, mut rollout, mut update) = (0.0, 0.0, 0.0);
    let mut policies = 0;
    for l in 0..=iterations {
        let t0 = Instant::now();
        let population = cce.ask();
        let t1 = Instant::now();
        let seeds: Vec<u64> = (0..population.len() as u64)
            .map(|i| derive_seed(seed, Purpose::Evaluation, cce.iteration(), i))
            .collect();
        let evaluations = task.evaluate_population(&population, &seeds).map_err(BenchError::Evaluation)?;
        let t2 = Instant::now();
        cce.tell(&population, &evaluations)?;
        let t3 = Instant::now();
        if l > 0 {
            sampling += (t1 - t0).as_secs_f64();
            rollout += (t2 - t1).as_secs_f64();
            update += (t3 - t2).as_secs_f64();
        }
        policies = population.len();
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
