//! Behaviour on nav experiment 1 (`docs/nav.md`) over a short budget, fixed seeds: TRPO and
//! PPO-Lagrangian improve the objective; CPO reaches a feasible mean-action policy.

use cce_baselines::algorithm::AlgorithmConfig;
use cce_baselines::cpo::CpoConfig;
use cce_baselines::driver::{IterationReport, RunSpec, TrainResult};
use cce_baselines::ppo_lagrangian::PpoLagrangianConfig;
use cce_baselines::trpo::TrpoConfig;
use cce_rl::{Task, TaskConfig};

fn train(algorithm: AlgorithmConfig, budget: u64) -> TrainResult {
    let task = Task::new(&TaskConfig::nav_experiment(1).unwrap()).unwrap();
    let spec = RunSpec { seed: 7, bound: task.bound(), budget_trajectories: budget, initial_params: None };
    let env = task;
    let result = algorithm.train(&env, &spec, &mut |_: &IterationReport| {}).unwrap();
    let (first, last) = (&result.history[0], result.last());
    eprintln!("{}: {:?} -> {:?} (sampled {:?})", algorithm.name(), first.mean, last.mean, last.sampled);
    result
}

#[test]
fn trpo_improves_the_objective() {
    let r = train(AlgorithmConfig::Trpo(TrpoConfig::default()), 500);
    assert_eq!(r.last().trajectories, 500);
    // J1 counts steps in G (1 each) and |y| bonuses: the initial policy scores a few.
    assert!(r.last().mean.objective > r.history[0].mean.objective + 20.0);
    assert!(r.last().sampled.objective > r.history[0].sampled.objective + 20.0);
    assert!(r.history[1..].iter().all(|h| h.step.kl <= 0.01 + 1e-12));
}

#[test]
fn ppo_lagrangian_improves_the_objective() {
    let r = train(AlgorithmConfig::PpoLagrangian(PpoLagrangianConfig::default()), 500);
    assert!(r.last().mean.objective > r.history[0].mean.objective + 20.0);
    // Infeasible batches (H = 0 > d = -0.5) raise the multiplier.
    assert!(r.last().step.multiplier > 0.0);
}

#[test]
fn cpo_reaches_a_feasible_policy() {
    let r = train(AlgorithmConfig::Cpo(CpoConfig::default()), 500);
    assert!(r.history[0].mean.cost > -0.5, "the initial policy is infeasible");
    assert!(r.history.iter().any(|h| h.mean.cost <= -0.5));
    assert!(r.last().mean.cost <= -0.5 && r.last().mean.objective > r.history[0].mean.objective);
    assert!(r.history[1..].iter().all(|h| h.step.kl <= 0.01 + 1e-12));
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
