//! PPO-Lagrangian: clipped PPO (Schulman et al. 2017) on the Lagrangian of the
//! constrained problem, as in Safety Gym (Ray et al. 2019) and OmniSafe.
//!
//! The problem max E\[J\] s.t. H = E\[Z\] <= d becomes the saddle point of
//! L(theta, lambda) = E\[J\] - lambda (E\[Z\] - d), lambda >= 0. Each iteration
//! 1. updates the multiplier by projected ascent on the violation,
//!    lambda <- max(0, lambda + lr_lambda (H_hat - d)) ([`crate::lagrange`]);
//! 2. forms the per-step advantage A_t = (A^r_t - lambda A^c_t) / (1 + lambda) from
//!    GAE advantages of rewards and costs, each standardised (so lambda weighs them
//!    on a common scale, whatever the policy's current noise level), the division
//!    keeping the step size comparable as lambda grows (OmniSafe);
//! 3. maximises the clipped surrogate (Schulman et al. 2017, Eq. 7)
//!    L^CLIP = mean_t min(rho_t A_t, clip(rho_t, 1 - eps, 1 + eps) A_t),
//!    rho_t = pi_theta(a_t|s_t) / pi_old(a_t|s_t), by Adam over `epochs` passes of
//!    shuffled minibatches, stopping early once the mean KL(pi_old || pi_theta) on the
//!    batch exceeds `target_kl`.
//!
//! How d enters: only through the multiplier update, lambda += lr_lambda (H_hat - d).

use crate::adam::Adam;
use crate::baseline::LinearBaseline;
use crate::driver::{self, require, LoopParams, Observer, RunSpec, StepInfo, TrainError, TrainResult};
use crate::lagrange::update_multiplier;
use crate::policy::GaussianMlp;
use crate::rollout::{batch_actions, batch_advantages, batch_observations, standardize, Trajectory};
pub use crate::state::PpoLagrangianState;
use crate::state::TrainState;
use crate::EpisodicEnv;
use cce_core::rng::{stream, Purpose};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

/// PPO-Lagrangian's hyperparameters (plain data; [`PpoLagrangianConfig::check`]
/// validates them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoLagrangianConfig {
    /// Hidden layer sizes of the mean MLP. Default [30, 30] (`docs/nav.md`).
    pub hidden: Vec<usize>,
    /// Initial log standard deviation of every action. Default 0.
    pub init_log_std: f64,
    /// Whether the mean's output layer has a bias; false holds it at 0 (with
    /// `hidden = []`: the linear policy mean = K s of the LQR). Default true.
    #[serde(skip_serializing_if = "crate::driver::is_true")]
    pub output_bias: bool,
    /// Trajectories per batch (the x-axis step). Default 50.
    pub batch_trajectories: usize,
    /// Fresh start states of each iteration's evaluation. Default 10.
    pub eval_episodes: usize,
    /// Discount gamma of the reward advantages, in (0, 1]. Default 0.99.
    pub gamma: f64,
    /// GAE lambda of the reward advantages, in [0, 1]. Default 0.95.
    pub gae_lambda: f64,
    /// Discount of the cost advantages, in (0, 1]. Default 1 (undiscounted E\[Z\]).
    pub cost_gamma: f64,
    /// GAE lambda of the cost advantages, in [0, 1]. Default 1.
    pub cost_gae_lambda: f64,
    /// Clip range eps of the probability ratio, in (0, 1). Default 0.2.
    pub clip_ratio: f64,
    /// Adam learning rate of the policy, > 0. Default 3e-4.
    pub learning_rate: f64,
    /// Passes over the batch per iteration. Default 10.
    pub epochs: usize,
    /// Minibatches per pass. Default 4.
    pub minibatches: usize,
    /// Early-stopping bound on the mean KL after a pass, > 0. Default 0.02.
    pub target_kl: f64,
    /// Initial multiplier lambda_0 >= 0. Default 0.
    pub lambda_init: f64,
    /// Multiplier learning rate lr_lambda >= 0. Default 0.035 (OmniSafe).
    pub lambda_lr: f64,
}

impl Default for PpoLagrangianConfig {
    fn default() -> Self {
        Self {
            hidden: vec![30, 30],
            init_log_std: 0.0,
            output_bias: true,
            batch_trajectories: 50,
            eval_episodes: 10,
            gamma: 0.99,
            gae_lambda: 0.95,
            cost_gamma: 1.0,
            cost_gae_lambda: 1.0,
            clip_ratio: 0.2,
            learning_rate: 3e-4,
            epochs: 10,
            minibatches: 4,
            target_kl: 0.02,
            lambda_init: 0.0,
            lambda_lr: 0.035,
        }
    }
}

/// Checked PPO-Lagrangian settings.
#[derive(Clone, Debug, PartialEq)]
pub struct PpoLagrangianParams {
    config: PpoLagrangianConfig,
    lp: LoopParams,
    /// d, the bound on H = E\[Z\] (the task's).
    bound: f64,
}

impl PpoLagrangianConfig {
    /// Validates the config for `env` and the task's bound `d` on H = E\[Z\].
    pub fn check<E: EpisodicEnv>(&self, env: &E, d: f64) -> Result<PpoLagrangianParams, TrainError> {
        let c = self;
        require(d.is_finite(), "bound", d, "be finite")?;
        let unit = |x: f64| (0.0..=1.0).contains(&x);
        require(c.gamma > 0.0 && c.gamma <= 1.0, "gamma", c.gamma, "lie in (0, 1]")?;
        require(unit(c.gae_lambda), "gae_lambda", c.gae_lambda, "lie in [0, 1]")?;
        require(c.cost_gamma > 0.0 && c.cost_gamma <= 1.0, "cost_gamma", c.cost_gamma, "lie in (0, 1]")?;
        require(unit(c.cost_gae_lambda), "cost_gae_lambda", c.cost_gae_lambda, "lie in [0, 1]")?;
        require(c.clip_ratio > 0.0 && c.clip_ratio < 1.0, "clip_ratio", c.clip_ratio, "lie in (0, 1)")?;
        let lr = c.learning_rate;
        require(lr > 0.0 && lr.is_finite(), "learning_rate", lr, "be positive and finite")?;
        require(c.epochs > 0, "epochs", c.epochs, "be positive")?;
        require(c.minibatches > 0, "minibatches", c.minibatches, "be positive")?;
        require(c.target_kl > 0.0, "target_kl", c.target_kl, "be positive")?;
        require(c.lambda_init >= 0.0 && c.lambda_init.is_finite(), "lambda_init", c.lambda_init, "be >= 0")?;
        require(c.lambda_lr >= 0.0 && c.lambda_lr.is_finite(), "lambda_lr", c.lambda_lr, "be >= 0")?;
        let lp = LoopParams::check(
            env,
            &c.hidden,
            c.init_log_std,
            c.output_bias,
            c.batch_trajectories,
            c.eval_episodes,
        )?;
        Ok(PpoLagrangianParams { config: c.clone(), lp, bound: d })
    }
}

/// Trains a Gaussian MLP policy with PPO-Lagrangian on `env`.
pub fn train<E: EpisodicEnv>(
    env: &E,
    config: &PpoLagrangianConfig,
    spec: &RunSpec,
    observer: &mut dyn Observer,
) -> Result<TrainResult, TrainError> {
    resume(env, config, spec, None, observer)
}

/// Trains as [`train`] does, from `state` if given (a [`TrainState`] that a run of the
/// same config and spec reported): the same numbers as if that run had not stopped.
pub fn resume<E: EpisodicEnv>(
    env: &E,
    config: &PpoLagrangianConfig,
    spec: &RunSpec,
    state: Option<TrainState>,
    observer: &mut dyn Observer,
) -> Result<TrainResult, TrainError> {
    let params = config.check(env, spec.bound)?;
    let n_params = crate::policy::param_count(&params.lp.sizes);
    let fresh = PpoLagrangianState {
        lambda: config.lambda_init,
        adam: Adam::new(n_params, config.learning_rate),
        reward_baseline: LinearBaseline::new(),
        cost_baseline: LinearBaseline::new(),
    };
    driver::run(env, spec, &params.lp, state, fresh, observer, |s, policy, batch, iteration| {
        update(&params, s, policy, batch, spec.seed, iteration)
    })
}

/// One PPO-Lagrangian update on a batch sampled from `policy` at `iteration`.
pub fn update(
    params: &PpoLagrangianParams,
    state: &mut PpoLagrangianState,
    policy: &GaussianMlp,
    batch: &[Trajectory],
    seed: u64,
    iteration: u64,
) -> (GaussianMlp, StepInfo) {
    let cfg = &params.config;
    let (obs, act) = (batch_observations(batch), batch_actions(batch));
    let (obs_dim, act_dim) = (policy.obs_dim(), policy.act_dim());

    // --- 1. Multiplier: lambda <- max(0, lambda + lr (H_hat - d)) ---
    let h_hat = batch.iter().map(Trajectory::cost).sum::<f64>() / batch.len() as f64;
    state.lambda = update_multiplier(state.lambda, cfg.lambda_lr, h_hat, params.bound);
    let lambda = state.lambda;

    // --- 2. Advantages: A = (A^r - lambda A^c) / (1 + lambda) ---
    let rewards: Vec<Vec<f64>> = batch.iter().map(|t| t.rewards.clone()).collect();
    let costs: Vec<Vec<f64>> = batch.iter().map(|t| t.costs.clone()).collect();
    let mut adv_r =
        batch_advantages(batch, &rewards, &mut state.reward_baseline, obs_dim, cfg.gamma, cfg.gae_lambda);
    let mut adv_c = batch_advantages(
        batch,
        &costs,
        &mut state.cost_baseline,
        obs_dim,
        cfg.cost_gamma,
        cfg.cost_gae_lambda,
    );
    standardize(&mut adv_r);
    standardize(&mut adv_c);
    let adv: Vec<f64> = adv_r.iter().zip(&adv_c).map(|(r, c)| (r - lambda * c) / (1.0 + lambda)).collect();

    // --- 3. Clipped surrogate (Eq. 7), Adam over shuffled minibatches, KL early stop ---
    let old_forward = policy.forward(&obs);
    let old_lp = old_forward.log_probs(&act);
    let n = old_lp.len();
    let mut theta = policy.params().to_vec();
    let mut current = policy.clone();
    let mut kl = 0.0;
    let mut order: Vec<usize> = (0..n).collect();
    let size = n.div_ceil(cfg.minibatches).max(1);
    let mut mb_obs = Vec::with_capacity(size * obs_dim);
    // The forward pass over the whole batch at `current` (the old policy's at first,
    // then the one of the last KL check): it serves the next minibatch as is.
    let mut at_current = old_forward.clone();
    for epoch in 0..cfg.epochs {
        order.shuffle(&mut stream(seed, Purpose::User, u64::MAX - 1 - iteration, epoch as u64));
        for (m, mb) in order.chunks(size).enumerate() {
            // One forward pass over the minibatch's rows gives both the ratios and the
            // activations their gradients backpropagate through (row `row(r)` of
            // `mb_forward` is the minibatch's r-th).
            let minibatch_forward;
            let (mb_forward, whole) = if m == 0 {
                (&at_current, true)
            } else {
                mb_obs.clear();
                mb.iter().for_each(|&i| mb_obs.extend_from_slice(&obs[i * obs_dim..(i + 1) * obs_dim]));
                minibatch_forward = current.forward(&mb_obs);
                (&minibatch_forward, false)
            };
            let row = |r: usize| if whole { mb[r] } else { r };
            let (mut rows, mut actions, mut weights) = (Vec::new(), Vec::new(), Vec::new());
            for (r, &i) in mb.iter().enumerate() {
                let r = row(r);
                let a = &act[i * act_dim..(i + 1) * act_dim];
                let ratio = (mb_forward.log_prob(r, a) - old_lp[i]).exp();
                let clipped = (adv[i] > 0.0 && ratio > 1.0 + cfg.clip_ratio)
                    || (adv[i] < 0.0 && ratio < 1.0 - cfg.clip_ratio);
                if !clipped {
                    rows.push(r);
                    actions.extend_from_slice(a);
                    weights.push(adv[i] * ratio / mb.len() as f64);
                }
            }
            let mut g = vec![0.0; theta.len()];
            mb_forward.add_grad_log_probs(&rows, &actions, &weights, &mut g);
            state.adam.ascend(&mut theta, &g);
            match current.with_params(theta.clone()) {
                Ok(p) => current = p,
                Err(_) => {
                    return (
                        policy.clone(),
                        StepInfo { kl: 0.0, accepted: false, multiplier: lambda, case: 0 },
                    )
                }
            }
        }
        at_current = current.forward(&obs);
        kl = old_forward.mean_kl(&at_current);
        if kl > cfg.target_kl {
            break;
        }
    }
    (current, StepInfo { kl, accepted: true, multiplier: lambda, case: 0 })
}
