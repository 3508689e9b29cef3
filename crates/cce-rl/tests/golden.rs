//! Golden fixed-seed values: whole numbers pinned as exact f64 literals, so that any
//! change of results (a reordered sum, another random stream, a new default, a changed
//! kernel) fails here loudly instead of drifting silently (in the spirit of
//! rand_distr's value-stability tests).
//!
//! What is pinned:
//! 1. a short CCE run on nav experiment 1 (3 iterations of n = 20, M = 1, seed 7): the
//!    final mean's first parameters and the last report's estimate of the mean (G, H);
//! 2. one batched engine evaluation of three fixed policies (G and H of each), on the
//!    dispatched kernel and on the portable one;
//! 3. short CCE runs on the constrained LQR (5 iterations, diagonal and full Gaussian):
//!    the final mean;
//! 4. per-trajectory (J, Z) of the sampled LQR rollout for three gains.
//!
//! Kernels: the nav engine runs an AVX2+FMA kernel where the CPU has both and a
//! portable one elsewhere (`cce_rl::engine::path`). Fused multiply-adds round
//! differently, and a trajectory passing near a threshold can switch an indicator, so
//! the two kernels do not give the same f64 values; a tolerance would not help either
//! (one switched indicator changes the elites and the whole run after it). So engine
//! values are pinned per kernel: the portable kernel's batch values are checked on
//! every machine (`nav_returns_portable` forces it), the dispatched ones against the
//! pins of the kernel that runs. The nav CCE run goes through the dispatched kernel
//! only; its pins are the AVX2+FMA kernel's, and on a machine without AVX2+FMA that
//! part is skipped (with a message) rather than compared. The LQR runs are pure f64
//! without the engine: pinned exactly on every machine (they, like the portable values,
//! assume the platform's libm and IEEE arithmetic; a failure on an exotic platform
//! with the same code means that platform differs, not that results changed).
//!
//! When a change of results is intended (and explained in its commit): run
//! `cargo test -p cce-rl --test golden -- --nocapture`, check that the printed new
//! values are plausible, paste them over the old literals below (they print with
//! `{:?}`, which round-trips exactly), and say in the commit message which pins moved
//! and why. Pins for a kernel that is not on the machine at hand cannot be refreshed
//! there: mark them in the commit message as stale until someone reruns them on such
//! a machine.

use cce_core::testfns::ConstrainedLqr;
use cce_core::{
    Cce, CceConfig, DiagGaussian, Evaluation, Executor, ExpFamily, FullGaussian, Population, Problem,
    StopRules,
};
use cce_rl::engine::{nav_returns_portable, path, NavModel};
use cce_rl::{defaults, Architecture, ScenarioConfig, Task, TaskConfig};

const AVX2_FMA: &str = "avx2+fma";

fn nav_task(trajectories: usize) -> (TaskConfig, Task) {
    let mut config = TaskConfig::nav_experiment(1).unwrap();
    config.trajectories = trajectories;
    let task = Task::new(&config).unwrap();
    (config, task)
}

/// Compare, printing the values first so that they can be pasted when intended.
fn check(what: &str, got: &[f64], pinned: &[f64]) {
    println!("{what}: {got:?}");
    assert_eq!(got, pinned, "{what} changed (see the module doc for how to update the pins)");
}

// ---------------------------------------------------------------------------------
// 1. A short nav CCE run
// ---------------------------------------------------------------------------------

/// The final mean's first 6 parameters, then the last report's mean estimate (G, H),
/// from the AVX2+FMA kernel.
const NAV_RUN_AVX2_FMA: [f64; 8] = [
    0.22060747796255215,
    0.2994980878630488,
    0.149434182219598,
    0.06595678431763871,
    0.1448808668937322,
    -0.5565814409532303,
    176164115324.74725,
    0.0,
];

#[test]
fn nav_run_is_unchanged() {
    let (_, task) = nav_task(1);
    let mut d = defaults::nav_cce();
    d.cce.n = 20;
    let params = d.cce.check(&[task.bound()]).unwrap();
    let theta0 = task.architecture().init(7);
    let cce = Cce::new(params, DiagGaussian::isotropic(theta0, d.initial_std).unwrap(), 7);
    let run = Executor::new(&task, cce, StopRules::iterations(3)).unwrap().run().unwrap();
    assert_eq!(run.reports.len(), 3);
    let last = run.reports.last().unwrap();
    let mut got = run.mean()[..6].to_vec();
    got.extend([last.mean.objective, last.mean.constraints[0]]);
    if path() == AVX2_FMA {
        check("nav run (avx2+fma)", &got, &NAV_RUN_AVX2_FMA);
    } else {
        println!("nav run ({}): {got:?}", path());
        eprintln!("skipped: the nav run's pins are the avx2+fma kernel's, this machine runs {}", path());
    }
}

// ---------------------------------------------------------------------------------
// 2. One engine batch
// ---------------------------------------------------------------------------------

/// Three fixed policies: Glorot-uniform draws (`Architecture::init`, itself pinned
/// through them).
fn fixed_policies(task: &Task) -> Vec<f64> {
    [1, 2, 3].iter().flat_map(|&seed| task.architecture().init(seed)).collect()
}

const BATCH_SEEDS: [u64; 3] = [11, 12, 13];

/// (G, H) of each policy, M = 10: the dispatched batch on the AVX2+FMA kernel.
const BATCH_AVX2_FMA: [f64; 6] = [5410.663699178115, -1.0, 1.0, 0.0, 1489.9046886969268, -1.0];
/// (G, H) of each policy, M = 10: the portable kernel.
const BATCH_PORTABLE: [f64; 6] = [5410.663699178115, -1.0, 1.0, 0.0, 1489.9046840488177, -1.0];

fn g_h(evaluations: &[Evaluation]) -> Vec<f64> {
    evaluations.iter().flat_map(|e| [e.objective, e.constraints[0]]).collect()
}

#[test]
fn engine_batch_is_unchanged() {
    let (config, task) = nav_task(10);
    let dim = task.dim();
    let thetas = fixed_policies(&task);
    let population = Population { iteration: 1, dim, thetas: thetas.clone() };

    // The portable kernel, policy by policy, on the start states the batch uses.
    let ScenarioConfig::Nav { world, objective, cost, .. } = &config.scenario else { panic!() };
    let (objective, cost) = (objective.check().unwrap(), cost.check().unwrap());
    let Architecture::Mlp { sizes } = task.architecture() else { panic!("nav uses an MLP") };
    let model = NavModel { world, sizes, objective: &objective, cost: &cost };
    let mut portable = Vec::new();
    for (theta, &seed) in thetas.chunks_exact(dim).zip(&BATCH_SEEDS) {
        let starts = task.start_states(seed, 10).unwrap();
        let mut out = Vec::new();
        nav_returns_portable(&model, theta, &starts, &mut out);
        portable.push(task.aggregate(&out).unwrap());
    }
    let portable = g_h(&portable);

    // The dispatched batch: one engine call for the three policies.
    let dispatched = g_h(&task.evaluate_population(&population, &BATCH_SEEDS).unwrap());
    println!("engine batch (portable): {portable:?}");
    println!("engine batch ({}): {dispatched:?}", path());
    check("engine batch (portable)", &portable, &BATCH_PORTABLE);
    if path() == AVX2_FMA {
        check("engine batch (avx2+fma)", &dispatched, &BATCH_AVX2_FMA);
    } else {
        check(&format!("engine batch ({})", path()), &dispatched, &BATCH_PORTABLE);
    }
}

// ---------------------------------------------------------------------------------
// 3. Short LQR runs
// ---------------------------------------------------------------------------------

/// The final mean K after 5 iterations, diagonal Gaussian.
const LQR_DIAG: [f64; 2] = [-1.2388642710423765, -4.623531707222509];
/// The final mean K after 5 iterations, full Gaussian.
const LQR_FULL: [f64; 2] = [-1.1258861496061643, -4.547931626130891];

fn lqr_run<D: ExpFamily>(start: D) -> Vec<f64> {
    let lqr = ConstrainedLqr::default();
    let params =
        CceConfig { n: 100, rho: 0.1, alpha: 0.5, ..CceConfig::default() }.check(&[lqr.bound]).unwrap();
    let cce = Cce::new(params, start, 7);
    let run = Executor::new(&lqr, cce, StopRules::iterations(5)).unwrap().run().unwrap();
    assert_eq!(run.reports.len(), 5);
    run.mean().to_vec()
}

#[test]
fn lqr_runs_are_unchanged() {
    let diag = lqr_run(DiagGaussian::isotropic(vec![-10.0, -10.0], 3.0).unwrap());
    let full = lqr_run(FullGaussian::from_std(vec![-10.0, -10.0], &[3.0, 3.0]).unwrap());
    println!("lqr run (full): {full:?}");
    check("lqr run (diagonal)", &diag, &LQR_DIAG);
    check("lqr run (full)", &full, &LQR_FULL);
}

// ---------------------------------------------------------------------------------
// 4. Sampled LQR returns
// ---------------------------------------------------------------------------------

/// (J, Z) of 3 trajectories of three gains (stable, zero, near-unstable), the start
/// states of evaluation seed 5: `Task::returns` on the sampled LQR.
const LQR_SAMPLED: &[f64] = &[
    0.1527347447759436,
    17.31058957247377,
    0.11791392075103728,
    6.399589756750367,
    0.6304603677609789,
    2.148668017653365,
    7.038833171176464e-5,
    0.0,
    0.02222420697602566,
    0.0,
    0.3041816315912594,
    0.0,
    4.433556484226623e-9,
    4721.82507729612,
    3.716745694437852e-12,
    6267.809705959154,
    0.004666173534198299,
    1290.5573900182198,
];

#[test]
fn lqr_sampled_returns_are_unchanged() {
    let task = Task::new(&TaskConfig::lqr_sampled()).unwrap();
    let mut got = Vec::new();
    for k in [[-1.583, -2.756], [0.0, 0.0], [-30.0, -3.0]] {
        let r = task.returns(&k, 5, 3).unwrap();
        got.extend(r.j.iter().zip(&r.z).flat_map(|(j, z)| [*j, *z]));
    }
    check("lqr sampled returns", &got, LQR_SAMPLED);
}
