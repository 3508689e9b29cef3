//! Resuming: a run stopped after iteration k and resumed from its saved state ends with
//! the same history (but wall times) and bit for bit the same policy and state as the
//! run that never stopped, for every algorithm; a failing observer stops training with
//! a typed error naming the iteration; a state of another algorithm is refused.

use cce_baselines::algorithm::AlgorithmConfig;
use cce_baselines::cpo::CpoConfig;
use cce_baselines::ppo_lagrangian::PpoLagrangianConfig;
use cce_baselines::state::StateError;
use cce_baselines::toy::DoubleIntegrator;
use cce_baselines::trpo::TrpoConfig;
use cce_baselines::{IterationReport, Observer, RunSpec, TrainError, TrainResult, TrainState};
use cce_core::BoxError;

const BATCH: usize = 10;
const ITERATIONS: u64 = 8;

fn algorithms() -> Vec<AlgorithmConfig> {
    vec![
        AlgorithmConfig::Trpo(TrpoConfig {
            hidden: vec![8],
            batch_trajectories: BATCH,
            ..TrpoConfig::default()
        }),
        // The linear policy of the LQR, its output bias held at 0.
        AlgorithmConfig::Trpo(TrpoConfig {
            hidden: vec![],
            output_bias: false,
            batch_trajectories: BATCH,
            penalty: 1.0,
            ..TrpoConfig::default()
        }),
        AlgorithmConfig::Cpo(CpoConfig {
            hidden: vec![8],
            batch_trajectories: BATCH,
            ..CpoConfig::default()
        }),
        AlgorithmConfig::PpoLagrangian(PpoLagrangianConfig {
            hidden: vec![8],
            batch_trajectories: BATCH,
            lambda_lr: 0.5,
            ..PpoLagrangianConfig::default()
        }),
    ]
}

fn spec(iterations: u64) -> RunSpec {
    // d = 0.5 is violated at first (E[Z] of the initial policy is a few units), so that
    // CPO's and PPO-Lagrangian's constraint machinery runs.
    RunSpec { seed: 5, bound: 0.5, budget_trajectories: iterations * BATCH as u64, initial_params: None }
}

fn env() -> DoubleIntegrator {
    DoubleIntegrator { horizon: 20 }
}

fn no_wall(history: &[IterationReport]) -> Vec<IterationReport> {
    history.iter().map(|r| IterationReport { wall_seconds: 0.0, ..r.clone() }).collect()
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// The resumed part equals the uninterrupted run's tail, and both end in the same
/// policy and state, bit for bit.
fn assert_same_end(name: &str, full: &TrainResult, k: u64, resumed: &TrainResult) {
    assert_eq!(no_wall(&full.history[k as usize + 1..]), no_wall(&resumed.history), "{name}: history");
    assert_eq!(bits(full.policy.params()), bits(resumed.policy.params()), "{name}: final params");
    let state = |s: &TrainState| TrainState { wall_seconds: 0.0, ..s.clone() };
    assert_eq!(state(&full.state), state(&resumed.state), "{name}: final state");
    assert_eq!(full.state.params, full.policy.params(), "{name}: the state holds the policy");
}

#[test]
fn a_run_stopped_and_resumed_ends_as_the_uninterrupted_run() {
    let env = env();
    for algorithm in algorithms() {
        let name = algorithm.name();
        let full = algorithm.train(&env, &spec(ITERATIONS), &mut |_: &IterationReport| {}).unwrap();
        assert_eq!(full.history.len(), ITERATIONS as usize + 1);
        assert!(full.history.iter().skip(1).any(|r| r.step.accepted), "{name}: some step is taken");
        for k in [0, 3, ITERATIONS - 1] {
            // Stopped by its budget after iteration k.
            let part = algorithm.train(&env, &spec(k), &mut |_: &IterationReport| {}).unwrap();
            assert_eq!(part.state.iteration, k);
            assert_eq!(no_wall(&part.history), no_wall(&full.history[..=k as usize]), "{name}");
            // Saved as a checkpoint is: through JSON.
            let saved = serde_json::to_string(&part.state).unwrap();
            let state: TrainState = serde_json::from_str(&saved).unwrap();
            assert_eq!(state, part.state, "{name}: the state survives JSON");
            let resumed = algorithm
                .resume(&env, &spec(ITERATIONS), Some(state), &mut |_: &IterationReport| {})
                .unwrap();
            assert_eq!(resumed.history[0].iteration, k + 1);
            assert!(resumed.history[0].wall_seconds >= part.state.wall_seconds, "wall time adds up");
            assert_same_end(name, &full, k, &resumed);
        }
    }
}

/// Keeps the state an observer is given after `at`, as a checkpointing observer would.
struct Keep {
    at: u64,
    state: Option<TrainState>,
}

impl Observer for Keep {
    fn observe(&mut self, report: &IterationReport, state: &TrainState) -> Result<(), BoxError> {
        assert_eq!(state.iteration, report.iteration);
        assert_eq!((state.trajectories, state.wall_seconds), (report.trajectories, report.wall_seconds));
        if report.iteration == self.at {
            self.state = Some(state.clone());
        }
        Ok(())
    }
}

#[test]
fn the_state_an_observer_is_given_resumes_mid_run() {
    let env = env();
    for algorithm in algorithms() {
        let mut keep = Keep { at: 4, state: None };
        let full = algorithm.train(&env, &spec(ITERATIONS), &mut keep).unwrap();
        let state = keep.state.unwrap();
        let resumed = algorithm.resume(&env, &spec(ITERATIONS), Some(state), &mut |_: &IterationReport| {});
        assert_same_end(algorithm.name(), &full, 4, &resumed.unwrap());
    }
}

/// Fails on iteration `at`, counting its calls.
struct FailAt {
    at: u64,
    calls: u64,
}

impl Observer for FailAt {
    fn observe(&mut self, report: &IterationReport, _: &TrainState) -> Result<(), BoxError> {
        self.calls += 1;
        if report.iteration == self.at {
            return Err("disk full".into());
        }
        Ok(())
    }
}

#[test]
fn a_failing_observer_stops_training_with_the_iteration() {
    let env = env();
    for algorithm in algorithms() {
        for at in [0, 2] {
            let mut observer = FailAt { at, calls: 0 };
            let err = algorithm.train(&env, &spec(ITERATIONS), &mut observer).unwrap_err();
            assert!(matches!(err, TrainError::Observer { iteration, .. } if iteration == at), "{err:?}");
            assert_eq!(err.to_string(), format!("observer failed at iteration {at}: disk full"));
            assert_eq!(observer.calls, at + 1, "training stops at the failure");
        }
    }
}

#[test]
fn a_state_of_another_algorithm_or_policy_is_refused() {
    let env = env();
    let algorithms = algorithms();
    let [trpo, _, cpo, ppo] = &algorithms[..] else { unreachable!() };
    let state = trpo.train(&env, &spec(2), &mut |_: &IterationReport| {}).unwrap().state;
    let err = cpo.resume(&env, &spec(4), Some(state.clone()), &mut |_: &IterationReport| {}).unwrap_err();
    assert!(matches!(err, TrainError::State(StateError::WrongAlgorithm { .. })), "{err:?}");
    assert_eq!(err.to_string(), "the saved state is trpo's, not cpo's");
    let state = ppo.train(&env, &spec(2), &mut |_: &IterationReport| {}).unwrap().state;
    let mut short = state.clone();
    short.params.pop();
    let err = ppo.resume(&env, &spec(4), Some(short), &mut |_: &IterationReport| {}).unwrap_err();
    assert!(matches!(err, TrainError::Policy(_)), "{err:?}");
    // The same state on a wider policy: its Adam moments do not fit.
    let wide = AlgorithmConfig::PpoLagrangian(PpoLagrangianConfig {
        hidden: vec![9],
        batch_trajectories: BATCH,
        ..PpoLagrangianConfig::default()
    });
    let mut params = state.params.clone();
    params.resize(2 * 9 + 9 + 9 + 1 + 1, 0.0); // 2 -> 9 -> 1, then log_std
    let err =
        wide.resume(&env, &spec(4), Some(TrainState { params, ..state }), &mut |_: &IterationReport| {});
    assert!(matches!(err, Err(TrainError::State(StateError::Length { .. }))), "{err:?}");
}
