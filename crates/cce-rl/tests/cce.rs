//! Integration: CCE reaches feasibility on experiments 1 and 4 from a random infeasible
//! initial policy, with the default hyperparameters and a reduced budget (fixed seeds);
//! the feasible pre-run gives what a plain ask/tell loop gives.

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

/// The feasible pre-run as a plain ask/tell loop (what `feasible_initial_policy` was
/// before it went through the `Executor`): the first mean feasible on 200 trajectories.
fn pre_run_by_hand(task: &Task, seed: u64) -> Vec<f64> {
    use cce_core::rng::{derive_seed, Purpose};
    use cce_core::Problem;
    let d = defaults::nav_cce();
    let pre_seed = derive_seed(seed, Purpose::User, cce_core::streams::PRE_RUN, 0);
    let initial = DiagGaussian::isotropic(task.architecture().init(seed), d.initial_std).unwrap();
    let mut cce = Cce::new(d.cce.check(&[task.bound()]).unwrap(), initial, pre_seed);
    for l in 1..=100 {
        let population = cce.ask();
        let seeds: Vec<u64> =
            (0..population.len() as u64).map(|i| derive_seed(pre_seed, Purpose::Evaluation, l, i)).collect();
        cce.tell(&population, &task.evaluate_population(&population, &seeds).unwrap()).unwrap();
        let check =
            task.returns(cce.mean(), derive_seed(pre_seed, Purpose::MeanEvaluation, l, 0), 200).unwrap();
        if check.estimates().1.mean <= task.bound() {
            return cce.mean().to_vec();
        }
    }
    panic!("seed {seed}: no feasible mean in 100 iterations");
}

#[test]
fn the_feasible_pre_run_is_the_plain_ask_tell_loop() {
    let task = Task::new(&TaskConfig::nav_experiment(1).unwrap()).unwrap();
    for seed in 0..3 {
        assert_eq!(defaults::feasible_initial_policy(&task, seed).unwrap(), pre_run_by_hand(&task, seed));
    }
}
