//! Behaviour on nav experiment 1 (`docs/nav.md`) over a short budget, fixed seeds: TRPO and
//! PPO-Lagrangian improve the objective; CPO reaches a feasible mean-action policy (on most
//! of five seeds).

use cce_baselines::algorithm::AlgorithmConfig;
use cce_baselines::cpo::CpoConfig;
use cce_baselines::driver::{IterationReport, RunSpec, TrainResult};
use cce_baselines::ppo_lagrangian::PpoLagrangianConfig;
use cce_baselines::trpo::TrpoConfig;
use cce_rl::{Task, TaskConfig};

fn train(algorithm: &AlgorithmConfig, budget: u64, seed: u64) -> TrainResult {
    let task = Task::new(&TaskConfig::nav_experiment(1).unwrap()).unwrap();
    // The CLI's default start for experiment 1: CCE's random infeasible initial policy
    // for the seed as the mean network, log std 0 (every config's default).
    let (theta, _, _) = cce_rl::defaults::infeasible_initial_policy(&task, seed).unwrap();
    let initial_params = Some([theta, vec![0.0; 2]].concat());
    let spec = RunSpec { seed, bound: task.bound(), budget_trajectories: budget, initial_params };
    let env = task;
    let result = algorithm.train(&env, &spec, &mut |_: &IterationReport| {}).unwrap();
    let (first, last) = (&result.history[0], result.last());
    eprintln!(
        "{} seed {seed}: {:?} -> {:?} (sampled {:?})",
        algorithm.name(),
        first.mean,
        last.mean,
        last.sampled
    );
    result
}

/// How many of seeds 0-4 pass `check` after `budget` trajectories. A random start can
/// already score well (some Glorot draws reach G from most start states) and leave
/// little to gain, so the tests ask for most seeds, not all.
fn passing(algorithm: AlgorithmConfig, budget: u64, check: impl Fn(&TrainResult) -> bool) -> usize {
    (0..5).filter(|&seed| check(&train(&algorithm, budget, seed))).count()
}

#[test]
fn trpo_improves_the_objective() {
    let improved = passing(AlgorithmConfig::Trpo(TrpoConfig::default()), 500, |r| {
        assert_eq!(r.last().trajectories, 500);
        assert!(r.history[1..].iter().all(|h| h.step.kl <= 0.01 + 1e-12));
        // J1 counts steps in G (1 each) and |y| bonuses.
        r.last().mean.objective > r.history[0].mean.objective + 20.0
            && r.last().sampled.objective > r.history[0].sampled.objective + 20.0
    });
    assert!(improved >= 4, "{improved} of 5 seeds");
}

#[test]
fn ppo_lagrangian_improves_the_objective() {
    let improved = passing(AlgorithmConfig::PpoLagrangian(PpoLagrangianConfig::default()), 500, |r| {
        // Infeasible batches (H = 0 > d = -0.5) raise the multiplier.
        assert!(r.last().step.multiplier > 0.0);
        r.last().mean.objective > r.history[0].mean.objective + 20.0
    });
    assert!(improved >= 4, "{improved} of 5 seeds");
}

#[test]
fn cpo_reaches_a_feasible_policy() {
    let feasible = passing(AlgorithmConfig::Cpo(CpoConfig::default()), 1500, |r| {
        assert!(r.history[0].mean.cost > -0.5, "the initial policy is infeasible");
        assert!(r.history[1..].iter().all(|h| h.step.kl <= 0.01 + 1e-12));
        r.last().mean.cost <= -0.5
    });
    assert!(feasible >= 4, "{feasible} of 5 seeds");
}

/// The task's own f64 reference rollout of a CCE policy (observations, actions, J, Z);
/// replaying its actions through the task as an `EpisodicEnv`, from the same seed, gives
/// the same observations and the same per-step rewards and costs.
#[test]
fn replayed_actions_reproduce_the_task_reference_rollout() {
    use cce_baselines::rollout::rollout;
    use cce_baselines::EpisodicEnv;
    for k in [1, 4] {
        let task = Task::new(&TaskConfig::nav_experiment(k).unwrap()).unwrap();
        assert_eq!((task.obs_dim(), task.act_dim(), EpisodicEnv::horizon(&task)), (4, 2, 30));
        let theta = task.architecture().init(9);
        for seed in [1, 2, 3] {
            let reference = task.trajectory(&theta, seed).unwrap();
            let mut t = 0;
            let traj = rollout(&task, seed, |o| {
                assert_eq!(o, reference.observations[t].as_slice(), "step {t}");
                t += 1;
                reference.actions[t - 1].to_vec()
            })
            .unwrap();
            assert_eq!(traj.rewards, reference.rewards);
            assert_eq!(traj.costs, reference.costs);
            assert!(
                (traj.objective() - reference.j).abs() < 1e-9 && (traj.cost() - reference.z).abs() < 1e-9
            );
        }
    }
}
