//! The known-answer test: the constrained LQR of `docs/lqr.md` in exact mode,
//! started infeasible. The test computes the true constrained optimum itself by grid
//! search with refinement, then asks that at least 18 of 20 seeds end with a feasible
//! mean policy whose G is within 1% of the optimum: with the paper's G-weighting, and
//! with temperature weights told G or log G, and with the CMA-style updates.

use cce_core::testfns::ConstrainedLqr;
use cce_core::{
    Cce, CceConfig, CceParams, CmaGaussian, DiagGaussian, EliteWeights, Evaluation, Executor, ExpFamily,
    FnProblem, Problem, SepCmaGaussian, StopRules,
};

/// argmax G subject to H <= d over a grid on k1 in [-25, 5], k2 in [-15, 5], refined
/// three times around the best feasible point.
fn true_optimum(lqr: &ConstrainedLqr) -> ([f64; 2], f64) {
    let mut best = ([0.0, 0.0], lqr.closed_form([0.0, 0.0]).0);
    let (mut lo, mut hi, mut steps) = ([-25.0, -15.0], [5.0, 5.0], [600usize, 400]);
    for _ in 0..4 {
        for i in 0..=steps[0] {
            for j in 0..=steps[1] {
                let k = [
                    lo[0] + (hi[0] - lo[0]) * i as f64 / steps[0] as f64,
                    lo[1] + (hi[1] - lo[1]) * j as f64 / steps[1] as f64,
                ];
                let (g, h) = lqr.closed_form(k);
                if h <= lqr.bound && g > best.1 {
                    best = (k, g);
                }
            }
        }
        let width = [(hi[0] - lo[0]) / steps[0] as f64 * 2.0, (hi[1] - lo[1]) / steps[1] as f64 * 2.0];
        lo = [best.0[0] - width[0], best.0[1] - width[1]];
        hi = [best.0[0] + width[0], best.0[1] + width[1]];
        steps = [200, 200];
    }
    best
}

/// The default hyperparameters, as documented, with a budget for the test.
pub fn lqr_config() -> CceConfig {
    CceConfig { n: 100, rho: 0.1, alpha: 0.5, ..CceConfig::default() }
}

/// How many of 20 seeds end, after `iterations` iterations of 100 samples from the
/// infeasible start N((-10, -10), 3^2 I), with a mean K that is feasible and within 1% of
/// G* (judged with the closed forms, whatever objective `problem` gives CCE).
fn seeds_at_optimum(problem: &(impl Problem + ?Sized), params: &CceParams, label: &str) -> usize {
    let start = DiagGaussian::isotropic(vec![-10.0, -10.0], 3.0).unwrap();
    seeds_at_optimum_from(problem, params, start, 100, label)
}

/// [`seeds_at_optimum`] from any start distribution with mean (-10, -10).
fn seeds_at_optimum_from<D: ExpFamily>(
    problem: &(impl Problem + ?Sized),
    params: &CceParams,
    start: D,
    iterations: u64,
    label: &str,
) -> usize {
    let lqr = ConstrainedLqr::default();
    let (k_star, g_star) = true_optimum(&lqr);
    let (_, h_star) = lqr.closed_form(k_star);
    eprintln!("{label}: true optimum K* = {k_star:?}, G* = {g_star:.5}, H* = {h_star:.4}");
    assert!((h_star - lqr.bound).abs() < 0.05, "the constraint is active at the optimum");

    let (_, h0) = lqr.closed_form([-10.0, -10.0]);
    assert!(h0 > lqr.bound, "the initial mean is infeasible (H = {h0})");
    let mut good = 0;
    for seed in 0..20 {
        let cce = Cce::new(params.clone(), start.clone(), seed);
        let result = Executor::new(problem, cce, StopRules::iterations(iterations)).unwrap().run().unwrap();
        let k = [result.mean()[0], result.mean()[1]];
        let (g, h) = lqr.closed_form(k);
        let ok = h <= lqr.bound && g >= 0.99 * g_star;
        eprintln!(
            "seed {seed:2}: K = ({:8.4}, {:8.4}), G = {g:.5} ({:+.3}%), H = {h:.4} {}",
            k[0],
            k[1],
            100.0 * (g / g_star - 1.0),
            if ok { "ok" } else { "MISS" }
        );
        good += usize::from(ok);
    }
    let n = params.schedules().n_1();
    eprintln!(
        "{label}: {good} of 20 seeds feasible and within 1% of G* ({iterations} iterations x {n} samples)"
    );
    good
}

#[test]
fn constrained_lqr_reaches_the_true_optimum() {
    let lqr = ConstrainedLqr::default();
    let params = lqr_config().check(&[lqr.bound]).unwrap();
    let good = seeds_at_optimum(&lqr, &params, "G-weighting");
    assert!(good >= 18, "only {good} of 20 seeds reached the optimum");
}

/// The same known answer with temperature weights (tau = 1), told G itself and told
/// log G (negative: G < 1). An unstable gain has G = 0, told as ln of the smallest
/// positive normal f64 (about -708), finite as `tell` requires.
#[test]
fn constrained_lqr_reaches_the_true_optimum_with_temperature_weights() {
    let lqr = ConstrainedLqr::default();
    let config = CceConfig { weights: EliteWeights::Temperature, temperature: 1.0, ..lqr_config() };
    let params = config.check(&[lqr.bound]).unwrap();
    let good = seeds_at_optimum(&lqr, &params, "temperature weights, objective G");
    assert!(good >= 18, "objective G: only {good} of 20 seeds reached the optimum");
    let log_g = FnProblem::new(2, |theta: &[f64], _seed| {
        let (g, h) = lqr.closed_form([theta[0], theta[1]]);
        Evaluation::new(g.max(f64::MIN_POSITIVE).ln(), h)
    });
    let good = seeds_at_optimum(&log_g, &params, "temperature weights, objective log G");
    assert!(good >= 18, "objective log G: only {good} of 20 seeds reached the optimum");
}

/// The CMA-style families at CMA-ES's own settings (n = 6 for D = 2, the better half
/// with log-rank weights, alpha = c_m = 1), told G, from the same infeasible start:
/// 300 iterations of 6 samples, 1,800 evaluations against the paper's 10,000.
#[test]
fn constrained_lqr_reaches_the_true_optimum_with_cma_updates() {
    let lqr = ConstrainedLqr::default();
    let config =
        CceConfig { n: 6, rho: 0.5, alpha: 1.0, weights: EliteWeights::Rank, ..CceConfig::default() };
    let params = config.check(&[lqr.bound]).unwrap();
    let full = CmaGaussian::from_std(vec![-10.0, -10.0], &[3.0, 3.0]).unwrap();
    let good = seeds_at_optimum_from(&lqr, &params, full, 300, "CMA, full covariance");
    assert!(good >= 18, "full: only {good} of 20 seeds reached the optimum");
    let sep = SepCmaGaussian::from_std(vec![-10.0, -10.0], &[3.0, 3.0]).unwrap();
    let good = seeds_at_optimum_from(&lqr, &params, sep, 300, "CMA, separable");
    assert!(good >= 18, "separable: only {good} of 20 seeds reached the optimum");
}

// The two grids differ in resolution, so their G* agree to about 1e-5, not to rounding.
#[test]
fn the_library_grid_optimum_agrees_with_this_files_own_grid() {
    let lqr = ConstrainedLqr::default();
    let (k_mine, g_mine) = true_optimum(&lqr);
    let (k_lib, g_lib) = lqr.grid_optimum();
    assert!(lqr.closed_form(k_lib).1 <= lqr.bound, "the library's K* is infeasible");
    assert!((g_lib - g_mine).abs() <= 1e-4 * g_mine, "G*: library {g_lib}, this test's grid {g_mine}");
    assert!(
        (k_lib[0] - k_mine[0]).abs() < 0.05 && (k_lib[1] - k_mine[1]).abs() < 0.05,
        "{k_lib:?} vs {k_mine:?}"
    );
}
