//! Constrained Policy Optimization (Achiam et al. 2017), one constraint
//! H(theta) = E\[Z\] <= d on the undiscounted expected trajectory cost.
//!
//! Each iteration linearises the objective and the constraint around theta_old and
//! solves the trust-region problem (Achiam et al., Sec. 6.1)
//!   max_x g^T x  subject to  c + b^T x <= 0,  (1/2) x^T F x <= delta,
//! with g, b the gradients of the reward and cost surrogates ([`crate::surrogate`],
//! per-trajectory scale, so b^T x estimates the change of E\[Z\]) and c = H_hat - d, the
//! batch's mean trajectory cost minus the bound. With v = F^-1 g, w = F^-1 b,
//! q = g^T v, r = g^T w, s = b^T w (all by conjugate gradient), the Lagrangian
//! g^T x - nu (c + b^T x) - lambda ((1/2) x^T F x - delta) gives
//! x = (v - nu w) / lambda and the dual (to minimise over lambda, nu >= 0)
//!   D(lambda, nu) = (q - 2 nu r + nu^2 s) / (2 lambda) - nu c + lambda delta.
//! Eliminating nu* = max(0, lambda c + r) / s leaves two one-dimensional branches:
//! - nu > 0: -D = -(A / lambda + B lambda) / 2 + r c / s, A = q - r^2 / s,
//!   B = 2 delta - c^2 / s, maximised at lambda = sqrt(A / B);
//! - nu = 0: -D = -(q / lambda + 2 delta lambda) / 2, at lambda = sqrt(q / (2 delta)),
//!
//! each projected on the lambda-interval where its nu-sign holds (Achiam et al.,
//! Theorem 1). [`dual`] sorts each step into one of five cases, numbered and split as
//! safety-starter-agents' `optim_case` (the differences are listed on [`dual`]):
//! - 4, the cost gradient vanishes (s <= 1e-8) at a feasible start (c <= 0): the
//!   linearised constraint holds on the whole trust region, so the step is TRPO's
//!   reward-only x = v / lambda, lambda = sqrt(q / (2 delta)).
//! - 3, c < 0 and B < 0: the constraint boundary lies outside the trust region, which
//!   is all feasible; the same reward-only step.
//! - 2 (c < 0) and 1 (c >= 0), B >= 0: the boundary crosses the trust region; the
//!   better of the two branches above.
//! - 0, c >= 0 and B < 0: the linearised constraint cannot be met inside the trust
//!   region; CPO takes the recovery step x = -sqrt(2 delta / s) w, the largest decrease
//!   of the cost within the trust region (Achiam et al., Sec. 6.2, "feasibility").
//!   An infeasible start whose cost gradient vanishes (c > 0, s <= 1e-8) is this case
//!   too, not case 4: a reward-only step would ignore the violated constraint. There
//!   the scale is sqrt(2 delta / (s + 1e-8)), as in the reference, so the step shrinks
//!   with w, down to no step at all when b = 0 (no cost direction to recover along);
//!   [`update`] reports a zero step as not taken.
//!
//! A backtracking line search then accepts the first point whose measured KL is at most
//! delta, whose cost surrogate rises by at most max(-c, 0), and (cases 2-4) whose reward
//! surrogate does not fall.
//!
//! How d enters: only through c = H_hat - d, the offset of the linearised constraint
//! on the cost surrogate, and through the line search's cost check.

use crate::baseline::LinearBaseline;
use crate::cg::{conjugate_gradient, dot};
use crate::driver::{self, require, LoopParams, Observer, RunSpec, StepInfo, TrainError, TrainResult};
use crate::line_search::{backtrack, within_trust_region};
use crate::policy::GaussianMlp;
use crate::rollout::{batch_actions, batch_advantages, batch_observations, center, standardize, Trajectory};
pub use crate::state::CpoState;
use crate::state::TrainState;
use crate::surrogate::{surrogate_grad_at, surrogate_of};
use crate::EpisodicEnv;
use serde::{Deserialize, Serialize};

/// CPO's hyperparameters (plain data; [`CpoConfig::check`] validates them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CpoConfig {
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
    /// GAE lambda of the reward advantages, in [0, 1]. Default 0.97.
    pub gae_lambda: f64,
    /// Discount of the cost advantages, in (0, 1]. Default 1: the constraint is on the
    /// undiscounted E\[Z\].
    pub cost_gamma: f64,
    /// GAE lambda of the cost advantages, in [0, 1]. Default 1 (Monte-Carlo
    /// cost-to-go minus the baseline: unbiased for the gradient of E\[Z\]).
    pub cost_gae_lambda: f64,
    /// Trust region delta on the mean KL, > 0. Default 0.01.
    pub max_kl: f64,
    /// Conjugate-gradient iterations. Default 10.
    pub cg_iterations: usize,
    /// Damping added to F in conjugate gradient, >= 0. Default 0.1.
    pub cg_damping: f64,
    /// Line search shrink factor, in (0, 1). Default 0.8.
    pub backtrack_ratio: f64,
    /// Line search trials. Default 15.
    pub max_backtracks: usize,
}

impl Default for CpoConfig {
    fn default() -> Self {
        Self {
            hidden: vec![30, 30],
            init_log_std: 0.0,
            output_bias: true,
            batch_trajectories: 50,
            eval_episodes: 10,
            gamma: 0.99,
            gae_lambda: 0.97,
            cost_gamma: 1.0,
            cost_gae_lambda: 1.0,
            max_kl: 0.01,
            cg_iterations: 10,
            cg_damping: 0.1,
            backtrack_ratio: 0.8,
            max_backtracks: 15,
        }
    }
}

/// Checked CPO settings.
#[derive(Clone, Debug, PartialEq)]
pub struct CpoParams {
    config: CpoConfig,
    lp: LoopParams,
    /// d, the bound on H = E\[Z\] (the task's).
    bound: f64,
}

impl CpoConfig {
    /// Validates the config for `env` and the task's bound `d` on H = E\[Z\].
    pub fn check<E: EpisodicEnv>(&self, env: &E, d: f64) -> Result<CpoParams, TrainError> {
        let c = self;
        require(d.is_finite(), "bound", d, "be finite")?;
        require(c.gamma > 0.0 && c.gamma <= 1.0, "gamma", c.gamma, "lie in (0, 1]")?;
        require((0.0..=1.0).contains(&c.gae_lambda), "gae_lambda", c.gae_lambda, "lie in [0, 1]")?;
        require(c.cost_gamma > 0.0 && c.cost_gamma <= 1.0, "cost_gamma", c.cost_gamma, "lie in (0, 1]")?;
        let cl = c.cost_gae_lambda;
        require((0.0..=1.0).contains(&cl), "cost_gae_lambda", cl, "lie in [0, 1]")?;
        require(c.max_kl > 0.0 && c.max_kl.is_finite(), "max_kl", c.max_kl, "be positive and finite")?;
        require(c.cg_iterations > 0, "cg_iterations", c.cg_iterations, "be positive")?;
        require(c.cg_damping >= 0.0 && c.cg_damping.is_finite(), "cg_damping", c.cg_damping, "be >= 0")?;
        let br = c.backtrack_ratio;
        require(br > 0.0 && br < 1.0, "backtrack_ratio", br, "lie in (0, 1)")?;
        require(c.max_backtracks > 0, "max_backtracks", c.max_backtracks, "be positive")?;
        let lp = LoopParams::check(
            env,
            &c.hidden,
            c.init_log_std,
            c.output_bias,
            c.batch_trajectories,
            c.eval_episodes,
        )?;
        Ok(CpoParams { config: c.clone(), lp, bound: d })
    }
}

/// The solution of CPO's dual for one step: x = (v - nu w) / lambda, or the recovery
/// step x = -nu w in case 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual {
    /// 0: infeasible, recovery step (also when the cost gradient vanishes at an
    /// infeasible start); 1: infeasible start, constraint reachable; 2: feasible start,
    /// constraint active; 3: the whole trust region is feasible; 4: the cost gradient
    /// vanishes at a feasible start (module docs).
    pub case: u8,
    /// lambda, the multiplier of the trust region (unused in case 0).
    pub lambda: f64,
    /// nu, the multiplier of the linearised constraint (case 0: the recovery scale,
    /// sqrt(2 delta / s), or sqrt(2 delta / (s + 1e-8)) when s <= 1e-8).
    pub nu: f64,
}

const EPS: f64 = 1e-8;

/// Solves the dual of max g^T x s.t. c + b^T x <= 0, x^T F x / 2 <= delta, given
/// q = g^T F^-1 g, r = g^T F^-1 b, s = b^T F^-1 b (module docs).
///
/// The case split follows safety-starter-agents (`safe_rl/pg/agents.py`,
/// `CPOAgent.update_pi`: the `optim_case` block and the step after it, about lines
/// 268-320). There the reward-only shortcut (case 4) needs both a vanishing cost
/// gradient (b^T b <= 1e-8) and a feasible start (c < 0). An infeasible start with a
/// vanishing b goes on to the general branch, where B = 2 delta - c^2 / s is hugely
/// negative for s ~ 0, so it becomes case 0: the recovery step along -w, scaled by
/// nu = sqrt(2 delta / (s + 1e-8)). The regularised s keeps nu finite, and the step's
/// size in the F-norm, sqrt(2 delta s / (s + 1e-8)), goes to 0 with s (exactly 0 when
/// b = 0). This function does the same, with three deliberate differences, all at
/// s <= 1e-8:
/// - the test is on s, the quantity the dual divides by, not on b^T b;
/// - c = 0 is feasible (case 4): the linearised constraint reads 0 <= 0 on the whole
///   trust region, so the reward-only step solves the problem exactly, where the
///   reference's general branch divides by c = 0 or by s ~ 0;
/// - every c > 0 is case 0, including 0 < c <= sqrt(2 delta s) (at most 1.4e-5 for
///   delta = 0.01), where the reference finds B >= 0 and solves case 1 by dividing by
///   s ~ 0.
pub fn dual(q: f64, r: f64, s: f64, c: f64, delta: f64) -> Dual {
    let lambda_free = (q / (2.0 * delta)).sqrt();
    if s <= EPS {
        if c <= 0.0 {
            return Dual { case: 4, lambda: lambda_free, nu: 0.0 };
        }
        // Infeasible without a cost signal: the reference's regularised recovery scale.
        return Dual { case: 0, lambda: 0.0, nu: (2.0 * delta / (s.max(0.0) + EPS)).sqrt() };
    }
    let b_term = 2.0 * delta - c * c / s;
    if c < 0.0 && b_term < 0.0 {
        return Dual { case: 3, lambda: lambda_free, nu: 0.0 };
    }
    if c >= 0.0 && b_term < 0.0 {
        return Dual { case: 0, lambda: 0.0, nu: (2.0 * delta / s).sqrt() };
    }
    let a_term = (q - r * r / s).max(0.0);
    // nu* = max(0, lambda c + r) / s is positive for lambda on one side of -r / c.
    let (nu_pos, nu_zero) = if c > 0.0 {
        ((-r / c).max(0.0)..f64::INFINITY, 0.0..(-r / c).max(0.0))
    } else if c < 0.0 {
        (0.0..(-r / c).max(0.0), (-r / c).max(0.0)..f64::INFINITY)
    } else if r > 0.0 {
        (0.0..f64::INFINITY, 0.0..0.0)
    } else {
        (0.0..0.0, 0.0..f64::INFINITY)
    };
    let proj = |x: f64, i: &std::ops::Range<f64>| x.clamp(i.start, i.end.max(i.start));
    let lambda_a = proj((a_term / b_term.max(EPS)).sqrt(), &nu_pos);
    let lambda_b = proj(lambda_free, &nu_zero);
    let f_a = |l: f64| -0.5 * (a_term / (l + EPS) + b_term * l) + r * c / s;
    let f_b = |l: f64| -0.5 * (q / (l + EPS) + 2.0 * delta * l);
    let lambda = if f_a(lambda_a) >= f_b(lambda_b) { lambda_a } else { lambda_b };
    let nu = (lambda * c + r).max(0.0) / s;
    Dual { case: if c >= 0.0 { 1 } else { 2 }, lambda, nu }
}

/// The step of a dual solution: (v - nu w) / lambda, or -nu w in case 0.
pub fn step_of(dual: &Dual, v: &[f64], w: &[f64]) -> Vec<f64> {
    if dual.case == 0 {
        return w.iter().map(|w| -dual.nu * w).collect();
    }
    v.iter().zip(w).map(|(v, w)| (v - dual.nu * w) / (dual.lambda + EPS)).collect()
}

/// Trains a Gaussian MLP policy with CPO on `env`.
pub fn train<E: EpisodicEnv>(
    env: &E,
    config: &CpoConfig,
    spec: &RunSpec,
    observer: &mut dyn Observer,
) -> Result<TrainResult, TrainError> {
    resume(env, config, spec, None, observer)
}

/// Trains as [`train`] does, from `state` if given (a [`TrainState`] that a run of the
/// same config and spec reported): the same numbers as if that run had not stopped.
pub fn resume<E: EpisodicEnv>(
    env: &E,
    config: &CpoConfig,
    spec: &RunSpec,
    state: Option<TrainState>,
    observer: &mut dyn Observer,
) -> Result<TrainResult, TrainError> {
    let params = config.check(env, spec.bound)?;
    driver::run(env, spec, &params.lp, state, CpoState::default(), observer, |s, policy, batch, _| {
        update(&params, &mut s.reward_baseline, &mut s.cost_baseline, policy, batch)
    })
}

/// One CPO update on a batch sampled from `policy`.
pub fn update(
    params: &CpoParams,
    reward_baseline: &mut LinearBaseline,
    cost_baseline: &mut LinearBaseline,
    policy: &GaussianMlp,
    batch: &[Trajectory],
) -> (GaussianMlp, StepInfo) {
    let cfg = &params.config;
    let (obs, act, n) = (batch_observations(batch), batch_actions(batch), batch.len());
    let obs_dim = policy.obs_dim();

    // --- Advantages: rewards standardised, costs only centred (their scale is E[Z]'s) ---
    let rewards: Vec<Vec<f64>> = batch.iter().map(|t| t.rewards.clone()).collect();
    let costs: Vec<Vec<f64>> = batch.iter().map(|t| t.costs.clone()).collect();
    let mut adv = batch_advantages(batch, &rewards, reward_baseline, obs_dim, cfg.gamma, cfg.gae_lambda);
    let mut cadv =
        batch_advantages(batch, &costs, cost_baseline, obs_dim, cfg.cost_gamma, cfg.cost_gae_lambda);
    standardize(&mut adv);
    center(&mut cadv);

    // --- Linearisation: g, b, and c = H_hat - d (Sec. 6.1) ---
    // One forward pass over the batch serves both gradients, F and the line search.
    let forward = policy.forward(&obs);
    let old_lp = forward.log_probs(&act);
    let g = surrogate_grad_at(&forward, &act, &adv, n);
    let b = surrogate_grad_at(&forward, &act, &cadv, n);
    let h_hat = batch.iter().map(Trajectory::cost).sum::<f64>() / n as f64;
    let c = h_hat - params.bound;

    // --- v = F^-1 g, w = F^-1 b by conjugate gradient; q, r, s ---
    let fisher = forward.fisher();
    let fvp = |x: &[f64]| {
        let mut f = fisher.apply(x);
        f.iter_mut().zip(x).for_each(|(f, x)| *f += cfg.cg_damping * x);
        f
    };
    let v = conjugate_gradient(fvp, &g, cfg.cg_iterations, 1e-10);
    let w = conjugate_gradient(fvp, &b, cfg.cg_iterations, 1e-10);
    let (q, r, s) = (dot(&v, &fvp(&v)), dot(&g, &w), dot(&w, &fvp(&w)));
    let no_step = StepInfo { kl: 0.0, accepted: false, multiplier: 0.0, case: 0 };
    if ![q, r, s, c].iter().all(|x| x.is_finite()) {
        return (policy.clone(), no_step);
    }

    // --- Dual solution (Theorem 1) or recovery step (Sec. 6.2) ---
    let sol = dual(q, r, s, c, cfg.max_kl);
    let full = step_of(&sol, &v, &w);
    let info = StepInfo { kl: 0.0, accepted: false, multiplier: sol.nu, case: sol.case };
    // A zero step (e.g. case 0 with b = 0: no cost direction to recover along) is no
    // update, and is reported as such rather than as an accepted line search.
    if full.iter().all(|x| *x == 0.0) {
        return (policy.clone(), info);
    }

    // --- Line search: KL <= delta, cost surrogate rise <= max(-c, 0), reward not worse ---
    let (l_old, lc_old) = (surrogate_of(&old_lp, &old_lp, &adv, n), surrogate_of(&old_lp, &old_lp, &cadv, n));
    let mut kl = 0.0;
    let accepted = backtrack(policy.params(), &full, cfg.backtrack_ratio, cfg.max_backtracks, |theta| {
        let Ok(new) = policy.with_params(theta.to_vec()) else { return false };
        let new_forward = new.forward(&obs);
        kl = forward.mean_kl(&new_forward);
        let new_lp = new_forward.log_probs(&act);
        let cost_ok = surrogate_of(&new_lp, &old_lp, &cadv, n) - lc_old <= (-c).max(0.0);
        let reward_ok = sol.case <= 1 || surrogate_of(&new_lp, &old_lp, &adv, n) >= l_old;
        within_trust_region(kl, cfg.max_kl) && cost_ok && reward_ok
    });
    match accepted.and_then(|a| policy.with_params(a.params).ok()) {
        Some(new) => (new, StepInfo { kl, accepted: true, ..info }),
        None => (policy.clone(), info),
    }
}

#[cfg(test)]
mod tests;
