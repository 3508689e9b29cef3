//! PPO-Lagrangian behaviour: without a binding constraint it improves the objective on
//! the double integrator; with one, the multiplier rises and the cost settles at d.

use cce_baselines::driver::{IterationReport, RunSpec};
use cce_baselines::ppo_lagrangian::{self, PpoLagrangianConfig};
use cce_baselines::toy::{DoubleIntegrator, LinearBandit};

#[test]
fn improves_the_objective_on_the_double_integrator() {
    let env = DoubleIntegrator { horizon: 30 };
    let config = PpoLagrangianConfig {
        hidden: vec![],
        init_log_std: -0.5,
        batch_trajectories: 20,
        learning_rate: 0.01,
        ..PpoLagrangianConfig::default()
    };
    // From no control (K = 0, b = 0, log std -0.5), which lets x drift: a fixed start,
    // not a random draw, some of which are unstable gains PPO cannot recover from in 40
    // iterations at this learning rate.
    let initial_params = Some(vec![0.0, 0.0, 0.0, -0.5]);
    let spec = RunSpec { seed: 3, bound: 1e9, budget_trajectories: 20 * 40, initial_params };
    let result = ppo_lagrangian::train(&env, &config, &spec, &mut |_: &IterationReport| {}).unwrap();
    let (first, last) = (&result.history[0], result.last());
    eprintln!("initial {:?} final {:?}", first.mean, last.mean);
    assert!(last.mean.objective > first.mean.objective + 10.0, "{:?} -> {:?}", first.mean, last.mean);
    assert!(result.history.iter().all(|r| r.step.multiplier == 0.0));
    assert!(result.history[1..].iter().all(|r| r.step.kl.is_finite()));
}

#[test]
fn the_multiplier_drives_the_cost_to_the_bound() {
    // max -|a - (1, 1)|^2 s.t. a0 + 0.5 a1 <= 0.5: unconstrained H = 1.5, constrained
    // optimum (0.2, 0.6) with H* = 0.5. Lagrangian methods oscillate around the
    // saddle point: the time-averaged cost settles at d.
    let env = LinearBandit { target: vec![1.0, 1.0], cost_weights: vec![1.0, 0.5] };
    let config = PpoLagrangianConfig {
        hidden: vec![],
        init_log_std: -0.5,
        batch_trajectories: 100,
        learning_rate: 0.001,
        lambda_lr: 0.5,
        ..PpoLagrangianConfig::default()
    };
    for seed in [5, 6] {
        let spec = RunSpec { seed, bound: 0.5, budget_trajectories: 100 * 200, initial_params: None };
        let result = ppo_lagrangian::train(&env, &config, &spec, &mut |_: &IterationReport| {}).unwrap();
        let tail = &result.history[result.history.len() - 100..];
        let h = tail.iter().map(|r| r.mean.cost).sum::<f64>() / 100.0;
        let lambda = tail.iter().map(|r| r.step.multiplier).sum::<f64>() / 100.0;
        eprintln!("seed {seed}, last 100 iterations: mean H {h}, mean lambda {lambda}");
        assert!((h - 0.5).abs() < 0.1, "H {h}");
        assert!(lambda > 0.1, "lambda {lambda}");
    }
}
