//! Same seed, same numbers, whatever the thread count, for every algorithm; and a
//! different seed gives different numbers.

use cce_baselines::algorithm::AlgorithmConfig;
use cce_baselines::cpo::CpoConfig;
use cce_baselines::driver::{IterationReport, RunSpec};
use cce_baselines::ppo_lagrangian::PpoLagrangianConfig;
use cce_baselines::toy::DoubleIntegrator;
use cce_baselines::trpo::TrpoConfig;

fn run(algorithm: &AlgorithmConfig, seed: u64) -> (Vec<IterationReport>, Vec<f64>) {
    let env = DoubleIntegrator { horizon: 20 };
    let spec = RunSpec { seed, bound: 5.0, budget_trajectories: 10 * 8, initial_params: None };
    let result = algorithm.train(&env, &spec, &mut |_: &IterationReport| {}).unwrap();
    let history = result.history.into_iter().map(|r| IterationReport { wall_seconds: 0.0, ..r }).collect();
    (history, result.policy.params().to_vec())
}

#[test]
fn reproducible_across_thread_counts() {
    let algorithms = [
        AlgorithmConfig::Trpo(TrpoConfig {
            hidden: vec![8],
            batch_trajectories: 10,
            ..TrpoConfig::default()
        }),
        AlgorithmConfig::Cpo(CpoConfig { hidden: vec![8], batch_trajectories: 10, ..CpoConfig::default() }),
        AlgorithmConfig::PpoLagrangian(PpoLagrangianConfig {
            hidden: vec![8],
            batch_trajectories: 10,
            ..PpoLagrangianConfig::default()
        }),
    ];
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
    for algorithm in &algorithms {
        let (ha, pa) = one.install(|| run(algorithm, 21));
        let (hb, pb) = three.install(|| run(algorithm, 21));
        assert_eq!(pa, pb, "{}", algorithm.name());
        assert!(ha == hb, "{}: histories differ", algorithm.name());
        assert_eq!(ha.len(), 9);
        let (_, pc) = run(algorithm, 22);
        assert_ne!(pa, pc, "{}", algorithm.name());
    }
}
