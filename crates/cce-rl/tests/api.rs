//! Policies, configs and the episode API.

use cce_core::Problem;
use cce_rl::episode::{Episode, EpisodicEnv, TaskEpisode};
use cce_rl::policy::{Architecture, SavedPolicy};
use cce_rl::{Functional, Task, TaskConfig, TaskError};

#[test]
fn mlp_layout_count_and_forward() {
    let arch = Architecture::mlp(4, &[30, 30], 2);
    assert_eq!(arch.param_count(), 1142);
    // A 2 -> 2 -> 1 MLP by hand: W1 = [[1, 2], [3, 4]], b1 = [0.5, -0.5], W2 = [[1, -1]], b2 = [0.25].
    let small = Architecture::mlp(2, &[2], 1);
    let theta = [1.0, 2.0, 3.0, 4.0, 0.5, -0.5, 1.0, -1.0, 0.25];
    assert_eq!(small.param_count(), theta.len());
    let x = [0.1, -0.2];
    let h = [(0.1f64 - 0.4 + 0.5).tanh(), (0.3f64 - 0.8 - 0.5).tanh()];
    let y = small.forward(&theta, &x);
    assert!((y[0] - (h[0] - h[1] + 0.25)).abs() < 1e-15);
    // Linear: u = K x.
    let lin = Architecture::Linear { inputs: 2, outputs: 1 };
    assert_eq!(lin.forward(&[-2.0, 3.0], &[1.0, 0.5]), vec![-0.5]);
}

#[test]
fn glorot_init_has_zero_biases_and_the_right_spread() {
    let arch = Architecture::mlp(4, &[30, 30], 2);
    let theta = arch.init(11);
    assert_eq!(theta, arch.init(11));
    assert_ne!(theta, arch.init(12));
    // Layer 2: W (30 x 30) at 150..1050, U[-a, a] with a = sqrt(6/60): variance a^2/3 = 0.0333.
    let w = &theta[150..1050];
    let var = w.iter().map(|x| x * x).sum::<f64>() / w.len() as f64;
    assert!((var - 0.1 / 3.0 * 1.0).abs() < 0.006, "{var}");
    assert!(w.iter().all(|x| x.abs() <= 0.1f64.sqrt()));
    assert!(theta[1050..1080].iter().all(|&b| b == 0.0) && theta[1140..].iter().all(|&b| b == 0.0));
}

#[test]
fn saved_policy_round_trips_and_is_checked() {
    let arch = Architecture::mlp(4, &[8], 2);
    let saved = SavedPolicy { architecture: arch.clone(), theta: arch.init(1) };
    let text = saved.to_json().unwrap();
    assert_eq!(SavedPolicy::from_json(&text).unwrap(), saved);
    let short = SavedPolicy { architecture: arch, theta: vec![0.0; 3] }.to_json().unwrap();
    assert!(SavedPolicy::from_json(&short).is_err());
}

#[test]
fn configs_round_trip_reject_typos_and_bad_values() {
    for k in 1..=4 {
        let c = TaskConfig::nav_experiment(k).unwrap();
        let text = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<TaskConfig>(&text).unwrap(), c);
    }
    assert!(matches!(TaskConfig::nav_experiment(5), Err(TaskError::Experiment(5))));
    // Defaults fill in, unknown fields are rejected.
    let text = r#"{"scenario": {"nav": {"objective": {"steps_in": {"region": "goal"}},
                  "cost": {"visited": {"region": "bad"}}, "world": {"v_max": 0.3}}}, "bound": 0.1}"#;
    let c: TaskConfig = serde_json::from_str(text).unwrap();
    assert_eq!(c.trajectories, 10);
    let task = Task::new(&c).unwrap();
    assert_eq!(task.dim(), 1142);
    assert!(serde_json::from_str::<TaskConfig>(&text.replace("v_max", "vmax")).is_err());
    let mut bad = TaskConfig::nav_experiment(1).unwrap();
    bad.trajectories = 0;
    assert!(Task::new(&bad).unwrap_err().to_string().contains("trajectories (0)"));
    let mut bad = TaskConfig::nav_experiment(1).unwrap();
    if let cce_rl::ScenarioConfig::Nav { world, objective, .. } = &mut bad.scenario {
        world.goal.radius = -1.0;
        *objective = Functional::Add { terms: vec![] };
    }
    assert!(Task::new(&bad).unwrap_err().to_string().contains("goal.radius (-1)"));
    // Non-finite theta is an error, not a panic.
    let task = Task::new(&TaskConfig::nav_experiment(2).unwrap()).unwrap();
    let mut theta = vec![0.0; 1142];
    theta[7] = f64::NAN;
    assert!(task.evaluate(&theta, 0).is_err());
    assert!(task.evaluate(&theta[..10], 0).is_err());
}

/// Driving an episode with the deterministic policy's actions reproduces the
/// reference trajectory, and the per-step rewards and costs sum to J and Z.
#[test]
fn episode_reproduces_the_reference_trajectory() {
    for k in 1..=4 {
        let task = Task::new(&TaskConfig::nav_experiment(k).unwrap()).unwrap();
        let theta = task.architecture().init(k as u64);
        let reference = task.trajectory(&theta, 9).unwrap();
        let mut episode = task.episode(9).unwrap();
        let (mut j, mut z) = (0.0, 0.0);
        for t in 0..episode.horizon() {
            let o = episode.observation().to_vec();
            assert_eq!(o, reference.observations[t].to_vec());
            let y = task.architecture().forward(&theta, &o);
            let step = episode.step(&[y[0].tanh(), y[1].tanh()]).unwrap();
            assert_eq!(episode.state(), reference.states[t + 1]);
            j += step.reward;
            z += step.cost;
            assert_eq!(step.done, t + 1 == episode.horizon());
        }
        assert!((j - reference.j).abs() < 1e-9 && (z - reference.z).abs() < 1e-9);
        assert!(episode.step(&[0.0, 0.0]).is_err());
    }
    // Actions are clipped: 5 acts as 1.
    let task = Task::new(&TaskConfig::nav_experiment(2).unwrap()).unwrap();
    let (mut a, mut b) = (task.episode(1).unwrap(), task.episode(1).unwrap());
    a.step(&[5.0, -7.0]).unwrap();
    b.step(&[1.0, -1.0]).unwrap();
    assert_eq!(a.state(), b.state());
    assert!(a.step(&[1.0]).is_err());
}

/// The task's LQR episodes, stepped with u = K x, reproduce `Task::returns` to the bit
/// (the same start states and the same shared step), and the task as an
/// `EpisodicEnv` hands out nav or LQR episodes by scenario.
#[test]
fn lqr_episode_reproduces_the_rollout() {
    let task = Task::new(&TaskConfig::lqr_sampled()).unwrap();
    assert_eq!((task.obs_dim(), task.act_dim(), EpisodicEnv::horizon(&task)), (2, 1, 30));
    for k in [[-1.583, -2.756], [0.0, 0.0], [-30.0, -3.0]] {
        let r = task.returns(&k, 5, 1).unwrap();
        let mut episode = task.reset(5).unwrap();
        assert!(matches!(episode, TaskEpisode::Lqr(_)));
        let (mut j, mut z, mut steps) = (0.0, 0.0, 0);
        loop {
            let x = episode.observation();
            let step = episode.step(&[k[0] * x[0] + k[1] * x[1]]).unwrap();
            (j, z, steps) = (j + step.reward, z + step.cost, steps + 1);
            if step.done {
                break;
            }
        }
        assert_eq!((j, z, steps), (r.j[0], r.z[0], 30), "K = {k:?}");
        assert!(episode.step(&[0.0]).is_err());
    }
    // The exact mode's episodes simulate the same system from the same start.
    let exact = Task::new(&TaskConfig::lqr_exact()).unwrap();
    assert_eq!(exact.lqr_episode(5).unwrap().state(), task.lqr_episode(5).unwrap().state());
    // Each scenario's own episode only.
    let nav = Task::new(&TaskConfig::nav_experiment(1).unwrap()).unwrap();
    assert!(matches!(nav.reset(2).unwrap(), TaskEpisode::Nav(_)));
    assert_eq!((nav.obs_dim(), nav.act_dim()), (4, 2));
    assert!(nav.lqr_episode(2).is_err() && task.episode(2).is_err());
}
