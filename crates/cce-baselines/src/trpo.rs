//! Trust Region Policy Optimization (Schulman et al. 2015), on J alone or on the
//! penalised objective J - c Z with a fixed c (the paper's Figure 2: c = 100).
//!
//! Each iteration solves the linearised trust-region problem (Eq. 14, Appendix C)
//!   max_x g^T x  subject to  (1/2) x^T F x <= delta,
//! with g the gradient of the surrogate L (see [`crate::surrogate`]) and F the Fisher
//! matrix of the mean KL: x = sqrt(2 delta / (s^T F s)) s with s = F^-1 g from
//! conjugate gradient, followed by a backtracking line search that accepts the first
//! point whose measured mean KL is at most delta and whose surrogate improves.
//!
//! How d enters: it does not. The constraint H = E\[Z\] <= d is seen only through the
//! fixed penalty c (per-step reward r_t - c * cost_t); c = 0 is TRPO on J alone.

use crate::baseline::LinearBaseline;
use crate::cg::{conjugate_gradient, dot};
use crate::driver::{self, require, LoopParams, Observer, RunSpec, StepInfo, TrainError, TrainResult};
use crate::line_search::{backtrack, within_trust_region};
use crate::policy::GaussianMlp;
use crate::rollout::{batch_actions, batch_advantages, batch_observations, standardize, Trajectory};
use crate::state::TrainState;
pub use crate::state::TrpoState;
use crate::surrogate::{surrogate_grad_at, surrogate_of};
use crate::EpisodicEnv;
use serde::{Deserialize, Serialize};

/// TRPO's hyperparameters (plain data; [`TrpoConfig::check`] validates them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrpoConfig {
    /// Hidden layer sizes of the mean MLP. Default [30, 30] (`docs/nav.md`).
    pub hidden: Vec<usize>,
    /// Initial log standard deviation of every action. Default 0 (sigma = 1, rllab).
    pub init_log_std: f64,
    /// Whether the mean's output layer has a bias; false holds it at 0 (with
    /// `hidden = []`: the linear policy mean = K s of the LQR). Default true.
    #[serde(skip_serializing_if = "crate::driver::is_true")]
    pub output_bias: bool,
    /// Trajectories per batch (the x-axis step). Default 50.
    pub batch_trajectories: usize,
    /// Fresh start states of each iteration's evaluation. Default 10 (the M of `docs/nav.md`).
    pub eval_episodes: usize,
    /// Discount gamma of the advantages, in (0, 1]. Default 0.99.
    pub gamma: f64,
    /// GAE lambda, in [0, 1]. Default 0.97.
    pub gae_lambda: f64,
    /// Trust region delta: bound on the mean KL of a step, > 0. Default 0.01 (rllab).
    pub max_kl: f64,
    /// Fixed penalty c >= 0 on the cost: TRPO maximises J - c Z. Default 0.
    pub penalty: f64,
    /// Conjugate-gradient iterations. Default 10.
    pub cg_iterations: usize,
    /// Damping added to F in conjugate gradient (F + damping I), >= 0. Default 0.1.
    pub cg_damping: f64,
    /// Line search shrink factor beta, in (0, 1). Default 0.8.
    pub backtrack_ratio: f64,
    /// Line search trials. Default 15.
    pub max_backtracks: usize,
}

impl Default for TrpoConfig {
    fn default() -> Self {
        Self {
            hidden: vec![30, 30],
            init_log_std: 0.0,
            output_bias: true,
            batch_trajectories: 50,
            eval_episodes: 10,
            gamma: 0.99,
            gae_lambda: 0.97,
            max_kl: 0.01,
            penalty: 0.0,
            cg_iterations: 10,
            cg_damping: 0.1,
            backtrack_ratio: 0.8,
            max_backtracks: 15,
        }
    }
}

/// Checked TRPO settings.
#[derive(Clone, Debug, PartialEq)]
pub struct TrpoParams {
    config: TrpoConfig,
    lp: LoopParams,
}

impl TrpoConfig {
    /// Validates the config for `env`.
    pub fn check<E: EpisodicEnv>(&self, env: &E) -> Result<TrpoParams, TrainError> {
        let c = self;
        require(c.gamma > 0.0 && c.gamma <= 1.0, "gamma", c.gamma, "lie in (0, 1]")?;
        require((0.0..=1.0).contains(&c.gae_lambda), "gae_lambda", c.gae_lambda, "lie in [0, 1]")?;
        require(c.max_kl > 0.0 && c.max_kl.is_finite(), "max_kl", c.max_kl, "be positive and finite")?;
        require(c.penalty >= 0.0 && c.penalty.is_finite(), "penalty", c.penalty, "be >= 0 and finite")?;
        require(c.cg_iterations > 0, "cg_iterations", c.cg_iterations, "be positive")?;
        require(c.cg_damping >= 0.0 && c.cg_damping.is_finite(), "cg_damping", c.cg_damping, "be >= 0")?;
        require(
            c.backtrack_ratio > 0.0 && c.backtrack_ratio < 1.0,
            "backtrack_ratio",
            c.backtrack_ratio,
            "lie in (0, 1)",
        )?;
        require(c.max_backtracks > 0, "max_backtracks", c.max_backtracks, "be positive")?;
        let lp = LoopParams::check(
            env,
            &c.hidden,
            c.init_log_std,
            c.output_bias,
            c.batch_trajectories,
            c.eval_episodes,
        )?;
        Ok(TrpoParams { config: c.clone(), lp })
    }
}

/// Trains a Gaussian MLP policy with TRPO on `env`.
pub fn train<E: EpisodicEnv>(
    env: &E,
    config: &TrpoConfig,
    spec: &RunSpec,
    observer: &mut dyn Observer,
) -> Result<TrainResult, TrainError> {
    resume(env, config, spec, None, observer)
}

/// Trains as [`train`] does, from `state` if given (a [`TrainState`] that a run of the
/// same config and spec reported): the same numbers as if that run had not stopped.
pub fn resume<E: EpisodicEnv>(
    env: &E,
    config: &TrpoConfig,
    spec: &RunSpec,
    state: Option<TrainState>,
    observer: &mut dyn Observer,
) -> Result<TrainResult, TrainError> {
    let params = config.check(env)?;
    driver::run(env, spec, &params.lp, state, TrpoState::default(), observer, |s, policy, batch, _| {
        update(&params, &mut s.baseline, policy, batch)
    })
}

/// One TRPO update on a batch sampled from `policy`.
pub fn update(
    params: &TrpoParams,
    baseline: &mut LinearBaseline,
    policy: &GaussianMlp,
    batch: &[Trajectory],
) -> (GaussianMlp, StepInfo) {
    let c = &params.config;
    let no_step = StepInfo { kl: 0.0, accepted: false, multiplier: c.penalty, case: 0 };
    let (obs, act) = (batch_observations(batch), batch_actions(batch));

    // --- Advantages of the (penalised) reward r_t - c * cost_t, GAE (Schulman 2016) ---
    let signals: Vec<Vec<f64>> = batch
        .iter()
        .map(|t| t.rewards.iter().zip(&t.costs).map(|(r, z)| r - c.penalty * z).collect())
        .collect();
    let mut adv = batch_advantages(batch, &signals, baseline, policy.obs_dim(), c.gamma, c.gae_lambda);
    standardize(&mut adv);

    // --- Surrogate gradient g (Eq. 14 at theta_old) ---
    // One forward pass over the batch serves the gradient, F and the line search.
    let forward = policy.forward(&obs);
    let old_lp = forward.log_probs(&act);
    let g = surrogate_grad_at(&forward, &act, &adv, batch.len());

    // --- Search direction s = F^-1 g by conjugate gradient (Appendix C) ---
    let fisher = forward.fisher();
    let fvp = |v: &[f64]| {
        let mut f = fisher.apply(v);
        f.iter_mut().zip(v).for_each(|(f, v)| *f += c.cg_damping * v);
        f
    };
    let s = conjugate_gradient(fvp, &g, c.cg_iterations, 1e-10);

    // --- Full step scaled to the trust-region boundary: (1/2) x^T F x = delta ---
    let sfs = dot(&s, &fvp(&s));
    if !(sfs > 0.0 && sfs.is_finite()) {
        return (policy.clone(), no_step);
    }
    let scale = (2.0 * c.max_kl / sfs).sqrt();
    let full: Vec<f64> = s.iter().map(|x| scale * x).collect();

    // --- Backtracking line search: KL <= delta and the surrogate improves ---
    let l_old = surrogate_of(&old_lp, &old_lp, &adv, batch.len());
    let mut kl = 0.0;
    let accepted = backtrack(policy.params(), &full, c.backtrack_ratio, c.max_backtracks, |theta| {
        let Ok(new) = policy.with_params(theta.to_vec()) else { return false };
        let new_forward = new.forward(&obs);
        kl = forward.mean_kl(&new_forward);
        within_trust_region(kl, c.max_kl)
            && surrogate_of(&new_forward.log_probs(&act), &old_lp, &adv, batch.len()) > l_old
    });
    match accepted.and_then(|a| policy.with_params(a.params).ok()) {
        Some(new) => (new, StepInfo { kl, accepted: true, ..no_step }),
        None => (policy.clone(), no_step),
    }
}
