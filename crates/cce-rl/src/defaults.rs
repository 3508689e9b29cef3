//! Default CCE hyperparameters for the nav experiments ([`nav_cce`]) and the two kinds
//! of initial policy the paper starts from: a random infeasible one
//! ([`infeasible_initial_policy`]) and a feasible one for experiment 1
//! ([`feasible_initial_policy`], a short CCE pre-run).

use crate::task::{Task, TaskError};
use cce_core::rng::{derive_seed, Purpose};
use cce_core::streams;
use cce_core::{
    Cce, CceConfig, CceError, DiagGaussian, DistributionError, EliteWeights, Executor, RunError, StopRules,
};

/// CCE's config, M, the initial standard deviation and the stopping rules for nav.
#[derive(Clone, Debug, PartialEq)]
pub struct NavCce {
    /// The CCE hyperparameters.
    pub cce: CceConfig,
    /// M, trajectories per evaluation (the task's `trajectories`).
    pub trajectories: usize,
    /// The initial distribution's standard deviation (isotropic around theta_0).
    pub initial_std: f64,
    /// The budget.
    pub stop: StopRules,
}

/// The defaults for every nav experiment: n = 100 policies per iteration, M = 1
/// trajectory each, rho = 0.2 (20 elites), alpha = 0.8 constant, lambda = 0, uniform
/// elite weights, isotropic initial std 0.3 around theta_0, 10,000 learning
/// trajectories. One set for all experiments, chosen with `cce sweep` over n, M, rho,
/// alpha and the std on the paper's five runs and two worlds of our own, by the worst
/// certified count over the tasks, then the mean E\[J\]: `docs/tuning.md` has the study
/// and how to rerun it.
pub fn nav_cce() -> NavCce {
    NavCce {
        cce: CceConfig {
            n: 100,
            rho: 0.2,
            alpha: 0.8,
            weights: EliteWeights::Uniform,
            ..CceConfig::default()
        },
        trajectories: 1,
        initial_std: 0.3,
        stop: StopRules { max_trajectories: Some(10_000), ..StopRules::default() },
    }
}

/// Why no feasible initial policy was found.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PreRunError {
    /// The optimizer failed.
    #[error(transparent)]
    Cce(#[from] CceError),
    /// The initial distribution could not be built.
    #[error(transparent)]
    Distribution(#[from] DistributionError),
    /// An evaluation failed.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The pre-run failed (an evaluation, say).
    #[error(transparent)]
    Run(#[from] RunError),
    /// The pre-run's budget ran out.
    #[error("no feasible policy within {0} pre-run iterations")]
    NotFound(u64),
}

/// Iterations of the feasible pre-run at most.
const PRE_RUN_ITERATIONS: u64 = 100;

/// Trajectories a pre-run's candidate is checked on.
const CHECK_TRAJECTORIES: usize = 200;

/// A feasible initial policy (experiment 1 from a feasible start, Figure 1e): a short
/// CCE pre-run ([`Executor::step`]) with [`nav_cce`]'s settings from the random policy
/// `init(seed)`, stopped at the first iteration whose distribution mean is feasible on
/// 200 fresh trajectories; returns that mean. At most 100 iterations.
pub fn feasible_initial_policy(task: &Task, seed: u64) -> Result<Vec<f64>, PreRunError> {
    let d = nav_cce();
    let params = d.cce.check(&[task.bound()])?;
    let theta0 = task.architecture().init(seed);
    let pre_seed = derive_seed(seed, Purpose::User, streams::PRE_RUN, 0);
    let cce = Cce::new(params, DiagGaussian::isotropic(theta0, d.initial_std)?, pre_seed);
    let mut run = Executor::new(task, cce, StopRules::iterations(PRE_RUN_ITERATIONS))?;
    while run.stop_reasons().is_empty() {
        let l = run.step()?.tell.iteration;
        let check_seed = derive_seed(pre_seed, Purpose::MeanEvaluation, l, 0);
        let check = task.returns(run.mean(), check_seed, CHECK_TRAJECTORIES)?;
        if check.estimates().1.mean <= task.bound() {
            return Ok(run.mean().to_vec());
        }
    }
    Err(PreRunError::NotFound(PRE_RUN_ITERATIONS))
}

/// A random *infeasible* initial policy: the first of `init(seed)`, `init(seed + 1000)`,
/// `init(seed + 2000)`, ... (Glorot-uniform MLPs, [`crate::Architecture::init`]) whose H
/// on 200 fresh trajectories exceeds d. Some Glorot draws already reach G from most
/// start states, so the draw is checked. Returns the policy and its (E\[J\], H).
pub fn infeasible_initial_policy(task: &Task, seed: u64) -> Result<(Vec<f64>, f64, f64), PreRunError> {
    for k in 0..100u64 {
        let theta = task.architecture().init(seed + 1000 * k);
        let check = task.returns(
            &theta,
            derive_seed(seed, Purpose::User, streams::INFEASIBLE_CHECK, k),
            CHECK_TRAJECTORIES,
        )?;
        let (j, h) = check.estimates();
        let (j, h) = (j.mean, h.mean);
        if h > task.bound() {
            return Ok((theta, j, h));
        }
    }
    Err(PreRunError::NotFound(100))
}
