//! The cost's support, learning's bound, common start states and certification on nav.

use cce_core::confidence::clopper_pearson_upper;
use cce_core::{BoundMethod, CertifyConfig, Population, Problem, Support};
use cce_rl::{Task, TaskConfig};

fn experiment(k: u32) -> TaskConfig {
    TaskConfig::nav_experiment(k).unwrap()
}

#[test]
fn each_experiments_cost_has_the_support_its_functional_implies() {
    let n = 30.0; // nav's horizon
    let support = |k| Task::new(&experiment(k)).unwrap().cost_support();
    // Z1 = -[visited G], Z4 = -[visited G, never B]: two values. Z3 = -#steps in G.
    assert_eq!(support(1), Support::Binary { lo: -1.0, hi: 0.0 });
    assert_eq!(support(4), Support::Binary { lo: -1.0, hi: 0.0 });
    assert_eq!(support(3), Support::Interval { lo: -n, hi: 0.0 });
    assert_eq!(Task::new(&TaskConfig::lqr_sampled()).unwrap().cost_support(), Support::Unbounded);
    // J2 = 30 min_distance(B) has no finite range; r1's |y| term neither.
    let j2 = cce_rl::Functional::j2().check().unwrap();
    assert_eq!(j2.support(30), Support::Unbounded);
    assert_eq!(cce_rl::Functional::j1().check().unwrap().support(30), Support::Unbounded);
}

#[test]
fn learning_aims_inside_the_bound_by_the_margin() {
    let task = Task::new(&TaskConfig { margin: 0.1, ..experiment(1) }).unwrap();
    assert_eq!((task.bound(), task.learning_bound()), (-0.5, -0.6));
    assert!(Task::new(&TaskConfig { margin: -0.1, ..experiment(1) }).is_err());
}

#[test]
fn common_starts_give_every_policy_the_first_policys_start_states() {
    let task = Task::new(&TaskConfig { common_starts: true, ..experiment(2) }).unwrap();
    let plain = Task::new(&experiment(2)).unwrap();
    let dim = task.architecture().param_count();
    let thetas: Vec<f64> = (0..3).flat_map(|i| task.architecture().init(i)).collect();
    let population = Population { iteration: 1, dim, thetas: thetas.clone() };
    let seeds = [11, 12, 13];
    let common = task.evaluate_population(&population, &seeds).unwrap();
    for (i, e) in common.iter().enumerate() {
        assert_eq!(e, &plain.evaluate(&thetas[i * dim..(i + 1) * dim], 11).unwrap(), "policy {i}");
    }
    // Without it, policy 2 is evaluated on its own start states.
    let own = plain.evaluate_population(&population, &seeds).unwrap();
    assert_eq!(own[2], plain.evaluate(&thetas[2 * dim..], 13).unwrap());
}

/// A certificate by hand: the task's own returns, counted and bounded with
/// Clopper-Pearson at delta / m.
#[test]
fn certification_bounds_each_candidate_on_the_same_fresh_trajectories() {
    let task = Task::new(&experiment(1)).unwrap();
    let a = task.architecture().init(3);
    let b = task.architecture().init(4);
    let config = CertifyConfig { confidence: 0.9, trajectories: 400 };
    let c = task.certify(&[&a, &b], 77, &config).unwrap();
    assert_eq!((c.method, c.trajectories, c.candidates.len()), (BoundMethod::ClopperPearson, 400, 2));
    for (theta, report) in [(&a, &c.candidates[0]), (&b, &c.candidates[1])] {
        let z = task.returns(theta, 77, 400).unwrap().z;
        let zeros = z.iter().filter(|v| **v == 0.0).count() as u64;
        let ucb = -1.0 + clopper_pearson_upper(zeros, 400, 0.05);
        assert!((report.ucb - ucb).abs() < 1e-15);
        assert_eq!(report.certified, ucb <= -0.5);
    }
}
