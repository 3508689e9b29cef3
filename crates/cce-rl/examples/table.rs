//! The paper study: CCE on nav experiments 1-4 from a random infeasible initial policy,
//! and experiment 1 from a feasible one, 5 seeds each, with the defaults of
//! `cce_rl::defaults`. Prints one row per run and the time split of one iteration.
//!
//! `cargo run --release -p cce-rl --example table [seeds]`

use cce_core::rng::derive_seed;
use cce_core::rng::Purpose;
use cce_core::streams;
use cce_core::{Cce, DiagGaussian, Executor};
use cce_rl::{defaults, Task, TaskConfig};
use std::time::Instant;

type Error = Box<dyn std::error::Error + Send + Sync>;

/// Mean J, mean Z and the standard error of Z of a policy on K = 200 fresh trajectories.
fn assess(task: &Task, theta: &[f64], seed: u64) -> Result<(f64, f64, f64), Error> {
    let r = task.returns(theta, derive_seed(seed, Purpose::User, streams::TABLE_ASSESSMENT, 0), 200)?;
    let (j, z) = r.estimates();
    Ok((j.mean, z.mean, z.se))
}

fn main() -> Result<(), Error> {
    let seeds: u64 = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(5);
    let mut d = defaults::nav_cce();
    // Tuning knobs (environment overrides of the defaults).
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(v) = env("CCE_N") {
        d.cce.n = v as usize;
    }
    if let Some(v) = env("CCE_RHO") {
        d.cce.rho = v;
    }
    if let Some(v) = env("CCE_ALPHA") {
        d.cce.alpha = v;
    }
    if let Some(v) = env("CCE_STD") {
        d.initial_std = v;
    }
    if let Some(v) = env("CCE_ITERS") {
        d.stop.max_iterations = Some(v as u64);
    }
    if env("CCE_UNIFORM").is_some() {
        d.cce.weights = cce_core::EliteWeights::Uniform;
    }
    println!(
        "CCE n = {}, rho = {}, alpha = {}, lambda = {}, initial std = {}, budget {:?} iterations; kernel {}",
        d.cce.n,
        d.cce.rho,
        d.cce.alpha,
        d.cce.lambda,
        d.initial_std,
        d.stop.max_iterations,
        cce_rl::engine::path()
    );
    println!("| exp | start | seed | initial E[J] | initial H | final E[J] | final H +- se | d | feasible | traj. to 1st feasible | wall s |");
    println!("|-----|-------|------|--------------|-----------|------------|---------|---|----------|-----------------------|--------|");
    let started = Instant::now();
    for (experiment, feasible_start) in [(1, false), (2, false), (3, false), (4, false), (1, true)] {
        let task = Task::new(&TaskConfig::nav_experiment(experiment)?)?;
        for seed in 0..seeds {
            let t0 = Instant::now();
            let theta0 = if feasible_start {
                defaults::feasible_initial_policy(&task, seed)?
            } else {
                defaults::infeasible_initial_policy(&task, seed)?.0
            };
            let (j0, z0, _) = assess(&task, &theta0, seed)?;
            let params = d.cce.check(&[task.bound()])?;
            let cce = Cce::new(params, DiagGaussian::isotropic(theta0, d.initial_std)?, 1000 + seed);
            let run = Executor::new(&task, cce, d.stop.clone())?.run()?;
            let (j, z, se) = assess(&task, run.mean(), seed)?;
            let first = run.state.first_feasible_trajectories.map_or("never".to_string(), |t| t.to_string());
            println!(
                "| {experiment} | {} | {seed} | {j0:.2} | {z0:.2} | {j:.2} | {z:.2} +- {se:.2} | {} | {} | {first} | {:.1} |",
                if feasible_start { "feasible" } else { "random" },
                task.bound(),
                if z <= task.bound() { "yes" } else { "no" },
                t0.elapsed().as_secs_f64()
            );
        }
    }
    println!("total wall time {:.1} s", started.elapsed().as_secs_f64());

    // One CCE iteration's time split (experiment 1, these settings), averaged over 20.
    let b = cce_rl::bench::iteration(&d, 20, 5)?;
    println!(
        "one iteration (n = {}, M = {}): sampling {:.2} ms, rollout {:.2} ms, update {:.2} ms",
        b.policies,
        b.trajectories,
        1e3 * b.sampling,
        1e3 * b.rollout,
        1e3 * b.update
    );
    Ok(())
}
