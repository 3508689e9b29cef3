//! lqr sampled mode against the closed forms of `docs/lqr.md`.

use cce_core::testfns::ConstrainedLqr;
use cce_core::Problem;
use cce_rl::{Task, TaskConfig};

#[test]
fn monte_carlo_g_and_h_agree_with_the_closed_forms() {
    let task = Task::new(&TaskConfig::lqr_sampled()).unwrap();
    let lqr = ConstrainedLqr::default();
    for (i, k) in [[-1.5, -2.5], [0.0, 0.0], [-5.0, -6.0], [-10.0, -10.0]].into_iter().enumerate() {
        let (g, h) = lqr.closed_form(k);
        let r = task.returns(&k, 40 + i as u64, 20_000).unwrap();
        let (g_hat, h_hat) = r.estimates();
        let ((gm, gse), (hm, hse)) = ((g_hat.mean, g_hat.se), (h_hat.mean, h_hat.se));
        assert!((gm - g).abs() < 4.0 * gse, "K = {k:?}: G {gm} +- {gse} vs {g}");
        assert!((hm - h).abs() < 4.0 * hse.max(1e-12), "K = {k:?}: H {hm} +- {hse} vs {h}");
    }
    // The Problem interface averages M = 10 trajectories of one seed's stream.
    let e = task.evaluate(&[-1.5, -2.5], 3).unwrap();
    let r = task.returns(&[-1.5, -2.5], 3, 10).unwrap();
    assert_eq!(e.objective, r.j.iter().sum::<f64>() / 10.0);
    assert_eq!(e.trajectories, 10);
}

#[test]
fn exact_mode_is_the_closed_form() {
    let task = Task::new(&TaskConfig::lqr_exact()).unwrap();
    let (g, h) = ConstrainedLqr::default().closed_form([-1.583, -2.757]);
    let e = task.evaluate(&[-1.583, -2.757], 0).unwrap();
    assert_eq!((e.objective, e.constraints[0]), (g, h));
    assert!(task.returns(&[0.0, 0.0], 0, 5).is_err());
}
