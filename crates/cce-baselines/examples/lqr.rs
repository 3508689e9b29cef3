//! The baselines and CCE on the constrained LQR of `docs/lqr.md`, whose optimum is
//! known: how close each returned policy gets to G* and K* at equal trajectory budgets.
//!
//! `cargo run --release -p cce-baselines --example lqr -- 10000,100000 5`
//! (budgets in trajectories, comma-separated; seeds 0..S).
//!
//! Everything starts infeasible at K = (-10, -10) (H = 130, d = 10). The baselines use
//! the linear Gaussian policy u ~ Normal(K x, sigma^2) (no bias, learned log sigma,
//! initially 0), the sampled LQR task as environment (reward J = exp(-c / 10) at the
//! last step, cost u^2 per step), gamma = 1; their returned policy is the final mean
//! gain K. CCE runs the library defaults of `docs/lqr.md` (n = 100, rho = 0.1,
//! alpha = 0.5, diagonal Gaussian of std 3) on M = 10 sampled trajectories per policy;
//! its returned policy is the final mean. Every G and H printed is the closed form of
//! the returned K (no Monte-Carlo noise); G* and K* come from the grid search of
//! `docs/lqr.md`.

use cce_baselines::algorithm::AlgorithmConfig;
use cce_baselines::cpo::CpoConfig;
use cce_baselines::driver::{IterationReport, RunSpec};
use cce_baselines::ppo_lagrangian::PpoLagrangianConfig;
use cce_baselines::trpo::TrpoConfig;
use cce_core::testfns::ConstrainedLqr;
use cce_core::{Cce, CceConfig, DiagGaussian, Executor, StopRules};
use cce_rl::{Task, TaskConfig};

type Error = Box<dyn std::error::Error + Send + Sync>;

/// The start of every algorithm.
const K0: [f64; 2] = [-10.0, -10.0];

/// The baselines' configs on the LQR: linear policy without bias, gamma 1, d = 10.
fn baseline(name: &str) -> Result<AlgorithmConfig, Error> {
    Ok(match name {
        "trpo_penalty" => AlgorithmConfig::Trpo(TrpoConfig {
            hidden: vec![],
            output_bias: false,
            gamma: 1.0,
            penalty: 0.005,
            ..TrpoConfig::default()
        }),
        "cpo" => AlgorithmConfig::Cpo(CpoConfig {
            hidden: vec![],
            output_bias: false,
            gamma: 1.0,
            ..CpoConfig::default()
        }),
        "ppo_lagrangian" => AlgorithmConfig::PpoLagrangian(PpoLagrangianConfig {
            hidden: vec![],
            output_bias: false,
            gamma: 1.0,
            ..PpoLagrangianConfig::default()
        }),
        other => return Err(format!("unknown algorithm {other}").into()),
    })
}

/// The returned gain K of one algorithm, seed and budget, and the trajectories used.
fn returned_gain(task: &Task, name: &str, seed: u64, budget: u64) -> Result<([f64; 2], u64), Error> {
    if name == "cce" {
        let params =
            CceConfig { n: 100, rho: 0.1, alpha: 0.5, ..CceConfig::default() }.check(&[task.bound()])?;
        let per_iteration = 100 * task.trajectories() as u64;
        let iterations = (budget / per_iteration).max(1);
        let cce = Cce::new(params, DiagGaussian::isotropic(K0.to_vec(), 3.0)?, seed);
        let run = Executor::new(task, cce, StopRules::iterations(iterations))?.run()?;
        return Ok(([run.mean()[0], run.mean()[1]], iterations * per_iteration));
    }
    let spec = RunSpec {
        seed,
        bound: task.bound(),
        budget_trajectories: budget,
        initial_params: Some(vec![K0[0], K0[1], 0.0, 0.0]),
    };
    let result = baseline(name)?.train(task, &spec, &mut |_: &IterationReport| {})?;
    let p = result.policy.params();
    Ok(([p[0], p[1]], result.last().trajectories))
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 { v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (m, var.sqrt())
}

fn main() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let budgets: Vec<u64> = args
        .first()
        .map_or("10000,100000", String::as_str)
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let seeds: u64 = args.get(1).map_or(Ok(5), |s| s.parse())?;
    let task = Task::new(&TaskConfig::lqr_sampled())?;
    let lqr = ConstrainedLqr::default();
    let (k_star, g_star) = lqr.grid_optimum();
    let h_start = lqr.closed_form(K0).1;
    println!(
        "G* = {g_star:.5} at K* = ({:.3}, {:.3}), d = {}; start K = {K0:?} (H = {h_start:.1})",
        k_star[0], k_star[1], lqr.bound
    );
    println!();
    println!("| algorithm | budget | seeds | G (mean ± sd) | G / G* (min-max) | ‖K − K*‖ (mean) | H (mean; max) vs d = 10 | feasible | feasible, G within 1% / 5% of G* |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for &budget in &budgets {
        for name in ["cce", "cpo", "trpo_penalty", "ppo_lagrangian"] {
            let (mut g, mut h, mut dist, mut used) = (vec![], vec![], vec![], 0);
            for seed in 0..seeds {
                let (k, t) = returned_gain(&task, name, seed, budget)?;
                let (gk, hk) = lqr.closed_form(k);
                g.push(gk);
                h.push(hk);
                dist.push(((k[0] - k_star[0]).powi(2) + (k[1] - k_star[1]).powi(2)).sqrt());
                used = t;
            }
            let (gm, gs) = mean_sd(&g);
            let ratio = |f: fn(f64, f64) -> f64| g.iter().map(|x| x / g_star).fold(f64::NAN, f);
            let feasible: Vec<bool> = h.iter().map(|&x| x <= lqr.bound).collect();
            let close =
                |tol: f64| g.iter().zip(&feasible).filter(|(x, &f)| f && **x >= (1.0 - tol) * g_star).count();
            println!(
                "| {name} | {used} | {seeds} | {gm:.4} ± {gs:.4} | {:.3}-{:.3} | {:.3} | {:.2}; {:.2} | {}/{seeds} | {} / {} |",
                ratio(f64::min),
                ratio(f64::max),
                mean_sd(&dist).0,
                mean_sd(&h).0,
                h.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                feasible.iter().filter(|&&f| f).count(),
                close(0.01),
                close(0.05),
            );
        }
    }
    Ok(())
}
