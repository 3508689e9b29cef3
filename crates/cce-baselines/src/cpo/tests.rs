//! CPO's dual against a brute-force solve, and its edge cases.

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
            let x =
                [rho * (2.0 * delta / f[0]).sqrt() * th.cos(), rho * (2.0 * delta / f[1]).sqrt() * th.sin()];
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
    let result =
        train(&env, &config, &spec, &mut |_: &crate::driver::IterationReport| {}).expect("the bandit run");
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
