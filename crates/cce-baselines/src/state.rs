//! What a baseline run carries from one iteration to the next, serialisable, so that a
//! run saved after iteration l and resumed ([`crate::AlgorithmConfig::resume`]) goes on
//! exactly as if it had never stopped.
//!
//! [`TrainState`] holds the loop's part (iteration, trajectories, wall time, the
//! policy's parameters) and [`AlgorithmState`] the algorithm's: TRPO's value baseline,
//! CPO's reward and cost baselines, PPO-Lagrangian's multiplier, Adam moments and
//! baselines. No random generator is carried: every stream is named by (seed,
//! iteration, index) ([`crate::rollout`]), so there is no generator state to save.

use crate::adam::Adam;
use crate::baseline::LinearBaseline;
use crate::name::Algorithm;
use crate::policy::param_count;
use serde::{Deserialize, Serialize};

/// Everything the training loop needs to continue a run after an iteration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainState {
    /// The last finished iteration (0: only the initial policy's evaluation).
    pub iteration: u64,
    /// Batch trajectories simulated so far.
    pub trajectories: u64,
    /// Seconds of wall time so far (summed over resumed parts).
    pub wall_seconds: f64,
    /// The current policy's flat parameters (layout in [`crate::policy`]).
    pub params: Vec<f64>,
    /// The algorithm's own state.
    pub algorithm: AlgorithmState,
}

/// The state an algorithm carries between iterations, tagged by its name
/// (`{"cpo": {...}}`, as [`crate::AlgorithmConfig`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum AlgorithmState {
    /// TRPO's.
    Trpo(TrpoState),
    /// CPO's.
    Cpo(CpoState),
    /// PPO-Lagrangian's.
    PpoLagrangian(PpoLagrangianState),
}

impl AlgorithmState {
    /// Whose state this is.
    pub fn algorithm(&self) -> Algorithm {
        match self {
            Self::Trpo(_) => Algorithm::Trpo,
            Self::Cpo(_) => Algorithm::Cpo,
            Self::PpoLagrangian(_) => Algorithm::PpoLagrangian,
        }
    }
}

/// What TRPO carries between iterations: the value baseline, refitted every batch.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrpoState {
    pub(crate) baseline: LinearBaseline,
}

/// What CPO carries between iterations: the reward and cost baselines.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CpoState {
    pub(crate) reward_baseline: LinearBaseline,
    pub(crate) cost_baseline: LinearBaseline,
}

/// What PPO-Lagrangian carries between iterations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoLagrangianState {
    /// The multiplier lambda.
    pub lambda: f64,
    pub(crate) adam: Adam,
    pub(crate) reward_baseline: LinearBaseline,
    pub(crate) cost_baseline: LinearBaseline,
}

/// A saved state that does not fit the run it is to continue.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StateError {
    /// The state is another algorithm's.
    #[error("the saved state is {found}'s, not {expected}'s")]
    WrongAlgorithm {
        /// The algorithm that resumes.
        expected: Algorithm,
        /// The state's.
        found: Algorithm,
    },
    /// A part of the state has the wrong length for the policy.
    #[error(
        "the saved state's {part} has {got} entries, not {expected} (the policy's layer sizes are {sizes:?})"
    )]
    Length {
        /// Which part.
        part: &'static str,
        /// Its length.
        got: usize,
        /// The length the policy needs.
        expected: usize,
        /// The policy's layer sizes.
        sizes: Vec<usize>,
    },
    /// PPO-Lagrangian's multiplier is negative or not finite.
    #[error("the saved state's lambda ({0}) must be >= 0 and finite")]
    Multiplier(f64),
}

/// An algorithm's own state: saved as an [`AlgorithmState`], restored from one.
pub(crate) trait Carried: Clone + Into<AlgorithmState> {
    /// This algorithm's state in `saved`, checked against a policy of layer `sizes`.
    fn restore(saved: AlgorithmState, sizes: &[usize]) -> Result<Self, StateError>;
}

/// Checks that a baseline's coefficients (if fitted) fit observations of `sizes[0]`.
fn check_baseline(part: &'static str, b: &LinearBaseline, sizes: &[usize]) -> Result<(), StateError> {
    let expected = 2 * sizes[0] + 4;
    match b.coeffs() {
        Some(w) if w.len() != expected => {
            Err(StateError::Length { part, got: w.len(), expected, sizes: sizes.to_vec() })
        }
        _ => Ok(()),
    }
}

fn wrong(expected: Algorithm, saved: &AlgorithmState) -> StateError {
    StateError::WrongAlgorithm { expected, found: saved.algorithm() }
}

impl From<TrpoState> for AlgorithmState {
    fn from(s: TrpoState) -> Self {
        Self::Trpo(s)
    }
}

impl Carried for TrpoState {
    fn restore(saved: AlgorithmState, sizes: &[usize]) -> Result<Self, StateError> {
        let AlgorithmState::Trpo(s) = saved else { return Err(wrong(Algorithm::Trpo, &saved)) };
        check_baseline("baseline", &s.baseline, sizes)?;
        Ok(s)
    }
}

impl From<CpoState> for AlgorithmState {
    fn from(s: CpoState) -> Self {
        Self::Cpo(s)
    }
}

impl Carried for CpoState {
    fn restore(saved: AlgorithmState, sizes: &[usize]) -> Result<Self, StateError> {
        let AlgorithmState::Cpo(s) = saved else { return Err(wrong(Algorithm::Cpo, &saved)) };
        check_baseline("reward_baseline", &s.reward_baseline, sizes)?;
        check_baseline("cost_baseline", &s.cost_baseline, sizes)?;
        Ok(s)
    }
}

impl From<PpoLagrangianState> for AlgorithmState {
    fn from(s: PpoLagrangianState) -> Self {
        Self::PpoLagrangian(s)
    }
}

impl Carried for PpoLagrangianState {
    fn restore(saved: AlgorithmState, sizes: &[usize]) -> Result<Self, StateError> {
        let AlgorithmState::PpoLagrangian(s) = saved else {
            return Err(wrong(Algorithm::PpoLagrangian, &saved));
        };
        if !(s.lambda >= 0.0 && s.lambda.is_finite()) {
            return Err(StateError::Multiplier(s.lambda));
        }
        let expected = param_count(sizes);
        for (part, got) in ["adam's m", "adam's v"].into_iter().zip(s.adam.lengths()) {
            if got != expected {
                return Err(StateError::Length { part, got, expected, sizes: sizes.to_vec() });
            }
        }
        check_baseline("reward_baseline", &s.reward_baseline, sizes)?;
        check_baseline("cost_baseline", &s.cost_baseline, sizes)?;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_that_does_not_fit_is_refused_by_name() {
        let sizes = [2, 1];
        let trpo = AlgorithmState::Trpo(TrpoState::default());
        let err = CpoState::restore(trpo.clone(), &sizes).unwrap_err();
        assert_eq!(err.to_string(), "the saved state is trpo's, not cpo's");
        assert!(TrpoState::restore(trpo, &sizes).is_ok());
        // obs_dim 2: 8 coefficients; 3 is a state of another policy.
        let coeffs = LinearBaseline::from_coeffs(vec![0.0; 3]);
        let cpo = CpoState { reward_baseline: LinearBaseline::new(), cost_baseline: coeffs };
        let err = CpoState::restore(cpo.into(), &sizes).unwrap_err();
        assert_eq!(
            err.to_string(),
            "the saved state's cost_baseline has 3 entries, not 8 (the policy's layer sizes are [2, 1])"
        );
        let ppo = |lambda, n| PpoLagrangianState {
            lambda,
            adam: Adam::new(n, 0.1),
            reward_baseline: LinearBaseline::new(),
            cost_baseline: LinearBaseline::new(),
        };
        // sizes [2, 1]: W (2) + b (1) + log_std (1) = 4 parameters.
        assert!(PpoLagrangianState::restore(ppo(0.5, 4).into(), &sizes).is_ok());
        let err = PpoLagrangianState::restore(ppo(0.5, 5).into(), &sizes).unwrap_err();
        assert!(err.to_string().starts_with("the saved state's adam's m has 5 entries, not 4"), "{err}");
        let err = PpoLagrangianState::restore(ppo(-1.0, 4).into(), &sizes).unwrap_err();
        assert_eq!(err, StateError::Multiplier(-1.0));
    }
}
