//! CPO known-answer test: a one-step constrained problem with a Gaussian policy whose
//! constrained optimum is a projection (see `cce_baselines::toy::LinearBandit`).

use cce_baselines::cpo::{self, CpoConfig};
use cce_baselines::driver::{IterationReport, RunSpec};
use cce_baselines::toy::LinearBandit;

/// The constrained optimum of -|mu - t|^2 subject to w^T mu <= d: t projected on the
/// half-space.
fn projection(t: &[f64], w: &[f64], d: f64) -> Vec<f64> {
    let excess = (t.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() - d).max(0.0);
    let ww: f64 = w.iter().map(|x| x * x).sum();
    t.iter().zip(w).map(|(a, b)| a - excess / ww * b).collect()
}

fn run(initial_params: Option<Vec<f64>>, seed: u64) -> (Vec<IterationReport>, Vec<f64>) {
    let env = LinearBandit { target: vec![1.0, 1.0], cost_weights: vec![1.0, 0.5] };
    let config = CpoConfig {
        hidden: vec![],
        init_log_std: -0.5,
        batch_trajectories: 100,
        max_kl: 0.02,
        ..CpoConfig::default()
    };
    let spec = RunSpec { seed, bound: 0.5, budget_trajectories: 100 * 150, initial_params };
    let result = cpo::train(&env, &config, &spec, &mut |_: &IterationReport| {}).unwrap();
    // Linear policy on the constant observation 1: mean = W + b (layout W, b, log std).
    let p = result.policy.params();
    (result.history, vec![p[0] + p[2], p[1] + p[3]])
}

#[test]
fn converges_to_the_constrained_optimum_and_stays_in_the_trust_region() {
    let want = projection(&[1.0, 1.0], &[1.0, 0.5], 0.5); // (0.2, 0.6)
                                                          // From a fresh (feasible) start and from an infeasible one (H = 3 > d = 0.5).
    let infeasible = vec![0.0, 0.0, 2.0, 2.0, -0.5, -0.5];
    for (init, seed) in [(None, 1), (Some(infeasible), 2)] {
        let (history, mu) = run(init, seed);
        let h = 1.0 * mu[0] + 0.5 * mu[1];
        eprintln!("mu {mu:?} (want {want:?}), H {h}, last {:?}", history.last().unwrap().mean);
        assert!((mu[0] - want[0]).abs() < 0.05 && (mu[1] - want[1]).abs() < 0.05, "{mu:?} vs {want:?}");
        assert!(h <= 0.5 + 0.02, "H = {h}");
        // The noise shrinks towards the optimum's sigma = 0 (from exp(-0.5) = 0.61).
        assert!(history.last().unwrap().max_std < 0.5 * history[0].max_std);
        for r in &history[1..] {
            assert!(r.step.kl <= 0.02 + 1e-12, "iteration {}: KL {}", r.iteration, r.step.kl);
        }
        // Far from feasible (c = 2.5, more than the trust region can remove), the first
        // step is the recovery step, and it lowers the cost.
        if seed == 2 {
            assert_eq!(history[1].step.case, 0);
            assert!(history[1].mean.cost < history[0].mean.cost - 0.05);
        }
    }
}
