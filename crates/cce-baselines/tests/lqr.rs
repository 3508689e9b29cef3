//! CPO on the constrained LQR of `docs/lqr.md`, against its known optimum: from the
//! infeasible start K = (-10, -10) (H = 130, d = 10), with the linear Gaussian policy
//! u ~ Normal(K x, sigma^2) and 30,000 trajectories, the returned mean gain is feasible
//! with G within 5% of G* on at least 4 of 5 seeds (measured: 5 of 5, G / G* 0.964-0.992,
//! `cargo run --release -p cce-baselines --example lqr`). G and H are the closed forms;
//! G* comes from a grid search here, not from the docs' numbers.

use cce_baselines::cpo::CpoConfig;
use cce_baselines::driver::{IterationReport, RunSpec};
use cce_core::testfns::ConstrainedLqr;
use cce_rl::{Task, TaskConfig};

#[test]
fn cpo_gets_within_5_percent_of_the_constrained_optimum() {
    let task = Task::new(&TaskConfig::lqr_sampled()).unwrap();
    let lqr = ConstrainedLqr::default();
    let (_, g_star) = lqr.grid_optimum();
    assert!((g_star - 0.51385).abs() < 1e-3, "the grid's G* {g_star}");
    let config = CpoConfig { hidden: vec![], output_bias: false, gamma: 1.0, ..CpoConfig::default() };
    let mut good = 0;
    for seed in 0..5 {
        let spec = RunSpec {
            seed,
            bound: task.bound(),
            budget_trajectories: 30_000,
            initial_params: Some(vec![-10.0, -10.0, 0.0, 0.0]),
        };
        let result = cce_baselines::cpo::train(&task, &config, &spec, &mut |_: &IterationReport| {}).unwrap();
        let p = result.policy.params();
        assert_eq!(p[2], 0.0, "the output bias is held at 0");
        let (g, h) = lqr.closed_form([p[0], p[1]]);
        eprintln!("seed {seed}: K = ({:.3}, {:.3}), G / G* = {:.4}, H = {h:.3}", p[0], p[1], g / g_star);
        good += usize::from(h <= lqr.bound && g >= 0.95 * g_star);
    }
    assert!(good >= 4, "{good} of 5 seeds feasible and within 5% of G*");
}
