//! TRPO behaviour: it improves the objective on the double integrator, every accepted
//! step stays in the trust region, and a seed fixes every number.

use cce_baselines::driver::{IterationReport, RunSpec};
use cce_baselines::toy::{DoubleIntegrator, LinearBandit};
use cce_baselines::trpo::{self, TrpoConfig};

fn config() -> TrpoConfig {
    TrpoConfig {
        hidden: vec![],
        init_log_std: -0.5,
        batch_trajectories: 20,
        max_kl: 0.02,
        ..TrpoConfig::default()
    }
}

fn run(seed: u64) -> (Vec<IterationReport>, Vec<f64>) {
    let env = DoubleIntegrator { horizon: 30 };
    // From no control (K = 0, b = 0, log std -0.5): a fixed start, not a random draw.
    let initial_params = Some(vec![0.0, 0.0, 0.0, -0.5]);
    let spec = RunSpec { seed, bound: 0.0, budget_trajectories: 20 * 40, initial_params };
    let result = trpo::train(&env, &config(), &spec, &mut |_: &IterationReport| {}).unwrap();
    (result.history, result.policy.params().to_vec())
}

#[test]
fn improves_the_objective_within_the_trust_region() {
    let (history, params) = run(3);
    let first = &history[0];
    let last = history.last().unwrap();
    assert_eq!(last.trajectories, 800);
    assert_eq!(history.len(), 41);
    // The zero-gain start lets x drift: E[J] = -sum_t E|x_t|^2 (about -45 for N = 30).
    // A stabilising gain roughly halves it.
    eprintln!("initial {:?} final {:?} params {params:?}", first.mean, last.mean);
    assert!(last.mean.objective > first.mean.objective + 10.0, "{:?} -> {:?}", first.mean, last.mean);
    for r in &history[1..] {
        assert!(r.step.kl <= 0.02 + 1e-12, "iteration {}: KL {}", r.iteration, r.step.kl);
    }
    assert!(history.iter().filter(|r| r.step.accepted).count() > 20);
}

#[test]
fn penalised_objective_reaches_its_known_optimum() {
    // One step, reward -|a - t|^2, cost w^T a: E[J - c Z] = -|mu - t|^2 - sum sigma^2
    // - c w^T mu, maximised at mu = t - c w / 2 (and sigma -> 0).
    let (t, w, c) = ([1.0, 1.0], [1.0, 0.5], 0.5);
    let want = [t[0] - c * w[0] / 2.0, t[1] - c * w[1] / 2.0];
    let env = LinearBandit { target: t.to_vec(), cost_weights: w.to_vec() };
    let config = TrpoConfig { penalty: c, batch_trajectories: 100, max_kl: 0.02, ..config() };
    let spec = RunSpec { seed: 4, bound: 0.0, budget_trajectories: 100 * 100, initial_params: None };
    let result = trpo::train(&env, &config, &spec, &mut |_: &IterationReport| {}).unwrap();
    let p = result.policy.params(); // layout W (2 x 1), b, log std: mean = W + b
    let mu = [p[0] + p[2], p[1] + p[3]];
    assert!((mu[0] - want[0]).abs() < 0.05 && (mu[1] - want[1]).abs() < 0.05, "{mu:?} vs {want:?}");
}
