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
    let params = config.check(env, spec.bound)?;
    let (mut reward_baseline, mut cost_baseline) = (LinearBaseline::new(), LinearBaseline::new());
    driver::run(env, spec, &params.lp, observer, |policy, batch, _| {
        update(&params, &mut reward_baseline, &mut cost_baseline, policy, batch)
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
mod tests {
    use super::*;

    /// Brute force over a polar grid of the trust region {x^T F x / 2 <= delta} for
    /// F = diag(f0, f1): the feasible point with the largest g^T x, or (none feasible)
    /// the point with the smallest b^T x.
    fn brute_force(g: [f64; 2], b: [f64; 2], c: f64, f: [f64; 2], delta: f64) -> [f64; 2] {
        let mut best: Option<(f64, [f64; 2])> = None;
        let mut least_cost = (f64::INFINITY, [0.0; 2]);
        for i in 0..=400 {
            let rho = i as f64 / 400.0;
            for j in 0..3600 {
                let th = j as f64 * std::f64::consts::TAU / 3600.0;
                let x = [
                    rho * (2.0 * delta / f[0]).sqrt() * th.cos(),
                    rho * (2.0 * delta / f[1]).sqrt() * th.sin(),
                ];
                let cost = c + b[0] * x[0] + b[1] * x[1];
                if cost < least_cost.0 {
                    least_cost = (cost, x);
                }
                let val = g[0] * x[0] + g[1] * x[1];
                if cost <= 0.0 && best.is_none_or(|(v, _)| val > v) {
                    best = Some((val, x));
                }
            }
        }
        best.map_or(least_cost.1, |(_, x)| x)
    }

    fn cpo_step(g: [f64; 2], b: [f64; 2], c: f64, f: [f64; 2], delta: f64) -> (Dual, Vec<f64>) {
        let v = [g[0] / f[0], g[1] / f[1]];
        let w = [b[0] / f[0], b[1] / f[1]];
        let (q, r, s) = (dot(&g, &v), dot(&g, &w), dot(&b, &w));
        let d = dual(q, r, s, c, delta);
        (d, step_of(&d, &v, &w))
    }

    #[test]
    fn dual_solution_matches_a_brute_force_solve_in_every_case() {
        let f = [2.0, 0.5];
        let delta = 0.1;
        // (g, b, c, expected case): trust region radius along b is about 0.3-0.6.
        let cases = [
            ([1.0, 0.5], [1.0, 0.0], -10.0, 3), // constraint far away
            ([1.0, 0.5], [1.0, 0.0], -0.1, 2),  // feasible start, constraint active
            ([1.0, 0.5], [-1.0, 0.0], -0.1, 2), // feasible start, constraint inactive
            ([1.0, 0.5], [1.0, 1.0], 0.2, 1),   // infeasible, reachable
            ([-1.0, 0.3], [1.0, -0.5], 0.1, 1), // infeasible, reachable, g against b
            ([1.0, 0.5], [1.0, 0.0], 5.0, 0),   // infeasible, unreachable: recovery
        ];
        for (g, b, c, case) in cases {
            let (d, x) = cpo_step(g, b, c, f, delta);
            assert_eq!(d.case, case, "{g:?} {b:?} {c}: {d:?}");
            let want = brute_force(g, b, c, f, delta);
            let err = ((x[0] - want[0]).powi(2) + (x[1] - want[1]).powi(2)).sqrt();
            assert!(err < 5e-3, "{g:?} {b:?} {c}: dual {x:?} vs brute force {want:?} ({d:?})");
        }
    }

    #[test]
    fn vanishing_cost_gradient_is_a_trust_region_step() {
        let d = dual(2.0, 0.0, 0.0, -1.0, 0.01);
        assert_eq!(d, Dual { case: 4, lambda: 10.0, nu: 0.0 });
    }

    fn assert_close(got: f64, want: f64) {
        assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0), "{got} vs {want}");
    }

    #[test]
    fn vanishing_cost_gradient_at_a_feasible_start_is_the_reward_only_step() {
        // c = 0 counts as feasible: the linearised constraint reads 0 <= 0 everywhere.
        for c in [-0.5, 0.0] {
            assert_eq!(dual(2.0, 0.0, 0.0, c, 0.01), Dual { case: 4, lambda: 10.0, nu: 0.0 });
            // b = (1e-5, 0), F = diag(2, 0.5): s = 5e-11. v = (0.5, 1), q = 1, so
            // lambda = sqrt(1 / 0.02) = sqrt(50) and x = v / (sqrt(50) + 1e-8) (step_of's
            // guard), whatever b is.
            let (d, x) = cpo_step([1.0, 0.5], [1e-5, 0.0], c, [2.0, 0.5], 0.01);
            assert_eq!((d.case, d.nu), (4, 0.0), "c = {c}: {d:?}");
            assert_close(d.lambda, 50f64.sqrt());
            assert_close(x[0], 0.5 / (50f64.sqrt() + 1e-8));
            assert_close(x[1], 1.0 / (50f64.sqrt() + 1e-8));
        }
    }

    #[test]
    fn vanishing_cost_gradient_at_an_infeasible_start_is_the_recovery_case() {
        // b = 0, c = 0.5 > 0: not the reward-only step (v / lambda = (0.1, 0.05) for
        // g = (1, 0.5), F = I) but case 0 with the reference's regularised scale
        // nu = sqrt(2 delta / (0 + 1e-8)) = sqrt(2e6), and a zero step: no cost direction.
        let d = dual(1.25, 0.0, 0.0, 0.5, 0.01);
        assert_eq!((d.case, d.lambda), (0, 0.0));
        assert_close(d.nu, 2e6f64.sqrt());
        let (d, x) = cpo_step([1.0, 0.5], [0.0, 0.0], 0.5, [1.0, 1.0], 0.01);
        assert_eq!(d.case, 0);
        assert_eq!(x, vec![0.0, 0.0]);
        // b = (1e-5, 0), F = I: s = 1e-10, nu = sqrt(0.02 / 1.01e-8) = 1407.195...,
        // x = -nu b: a small cost decrease (x^T F x / 2 = 0.02 s / (s + 1e-8) / 2 =
        // 9.90e-5, inside delta), nothing along g's second component.
        let (d, x) = cpo_step([1.0, 0.5], [1e-5, 0.0], 0.5, [1.0, 1.0], 0.01);
        assert_eq!(d.case, 0);
        assert_close(d.nu, (0.02f64 / 1.01e-8).sqrt());
        assert_close(x[0], -1e-5 * (0.02f64 / 1.01e-8).sqrt());
        assert_eq!(x[1], 0.0);
        assert_close(0.5 * (x[0] * x[0] + x[1] * x[1]), 0.01 * 1e-10 / 1.01e-8);
    }

    /// One CPO update on the one-step bandit with a zero cost (so b = 0 exactly) and the
    /// bound `bound`: the first iteration's step report and whether the policy moved.
    fn one_update_with_zero_cost(bound: f64) -> (StepInfo, bool) {
        let env = crate::toy::LinearBandit { target: vec![1.0, 1.0], cost_weights: vec![0.0, 0.0] };
        let config = CpoConfig { hidden: vec![], batch_trajectories: 20, ..CpoConfig::default() };
        // A linear policy on the constant observation 1: W (2), b (2), log std (2).
        let start = vec![0.0; 6];
        let spec = RunSpec { seed: 3, bound, budget_trajectories: 20, initial_params: Some(start.clone()) };
        let result = train(&env, &config, &spec, &mut |_: &crate::driver::IterationReport| {})
            .expect("the bandit run");
        assert_eq!(result.history.len(), 2, "one update");
        (result.history[1].step, result.policy.params() != start.as_slice())
    }

    #[test]
    fn update_without_cost_signal_takes_the_reward_step_only_when_feasible() {
        // H = 0 <= d = 1: case 4, the reward-only step is taken.
        let (step, moved) = one_update_with_zero_cost(1.0);
        assert_eq!((step.case, step.accepted, moved), (4, true, true), "{step:?}");
        assert!(step.kl > 0.0 && step.kl <= 0.01, "{step:?}");
        // H = 0 > d = -1: case 0 with w = 0, a zero step: no update, reported as none.
        let (step, moved) = one_update_with_zero_cost(-1.0);
        assert_eq!((step.case, step.accepted, moved), (0, false, false), "{step:?}");
        assert_eq!(step.kl, 0.0);
    }
}
