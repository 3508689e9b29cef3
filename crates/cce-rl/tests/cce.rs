//! Integration: CCE reaches feasibility on experiments 1 and 4 from a random infeasible
//! initial policy, with the default hyperparameters and a reduced budget (fixed seeds).

use cce_core::{Cce, DiagGaussian, Executor};
use cce_rl::{defaults, Task, TaskConfig};

fn reaches_feasibility(experiment: u32, seed: u64, iterations: u64) {
    let task = Task::new(&TaskConfig::nav_experiment(experiment).unwrap()).unwrap();
    let (theta0, _, h0) = defaults::infeasible_initial_policy(&task, seed).unwrap();
    assert!(h0 > task.bound(), "the initial policy must be infeasible: H = {h0}");
    let mut d = defaults::nav_cce();
    d.stop = cce_core::StopRules::iterations(iterations);
    let params = d.cce.check(&[task.bound()]).unwrap();
    let cce = Cce::new(params, DiagGaussian::isotropic(theta0, d.initial_std).unwrap(), 1000 + seed);
    let run = Executor::new(&task, cce, d.stop).unwrap().run().unwrap();
    let first = run.state.first_feasible_trajectories;
    assert!(
        first.is_some(),
        "experiment {experiment}, seed {seed}: never feasible in {iterations} iterations"
    );
    assert!(!run.state.optimizer.archive.is_empty());
}

#[test]
fn experiment_1_from_an_infeasible_start() {
    reaches_feasibility(1, 1, 20);
}

#[test]
fn experiment_4_from_an_infeasible_start() {
    reaches_feasibility(4, 2, 20);
}
