//! Trains one baseline on a nav experiment and prints its curve.
//!
//! `cargo run --release -p cce-baselines --example train_nav -- cpo 1 2000 7`
//! (algorithm: trpo | trpo_penalty | cpo | ppo_lagrangian; experiment 1-4; budget in
//! trajectories; seed).

use cce_baselines::algorithm::AlgorithmConfig;
use cce_baselines::cpo::CpoConfig;
use cce_baselines::driver::{IterationReport, RunSpec};
use cce_baselines::ppo_lagrangian::PpoLagrangianConfig;
use cce_baselines::trpo::TrpoConfig;
use cce_rl::{Task, TaskConfig};

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.to_string());
    let experiment: u32 = arg(1, "1").parse()?;
    let budget: u64 = arg(2, "2000").parse()?;
    let seed: u64 = arg(3, "7").parse()?;
    let task = Task::new(&TaskConfig::nav_experiment(experiment)?)?;
    let d = task.bound();
    let algorithm = match arg(0, "cpo").as_str() {
        "trpo" => AlgorithmConfig::Trpo(TrpoConfig::default()),
        "trpo_penalty" => AlgorithmConfig::Trpo(TrpoConfig { penalty: 100.0, ..TrpoConfig::default() }),
        "cpo" => AlgorithmConfig::Cpo(CpoConfig::default()),
        "ppo_lagrangian" => AlgorithmConfig::PpoLagrangian(PpoLagrangianConfig::default()),
        other => return Err(format!("unknown algorithm {other}").into()),
    };
    let env = task;
    let spec = RunSpec { seed, bound: d, budget_trajectories: budget, initial_params: None };
    println!("iteration,trajectories,J_sampled,H_sampled,J_mean,H_mean,kl,multiplier,case,seconds");
    let mut print = |r: &IterationReport| {
        println!(
            "{},{},{:.3},{:.3},{:.3},{:.3},{:.4},{:.3},{},{:.2}",
            r.iteration,
            r.trajectories,
            r.sampled.objective,
            r.sampled.cost,
            r.mean.objective,
            r.mean.cost,
            r.step.kl,
            r.step.multiplier,
            r.step.case,
            r.wall_seconds
        )
    };
    algorithm.train(&env, &spec, &mut print)?;
    eprintln!("{} on experiment {experiment} (d = {d})", algorithm.name());
    Ok(())
}
