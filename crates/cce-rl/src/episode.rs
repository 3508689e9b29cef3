//! The step-wise episode interface (Gymnasium-like) for stochastic policies: the
//! gradient baselines (`cce-baselines`) and the Python environments drive a task one
//! action at a time through it.
//!
//! A finite-horizon episodic task is split in two so that batches can be rolled out in
//! parallel: an [`EpisodicEnv`] is shared (`Sync`) and only starts episodes; an
//! [`Episode`] owns the state of one trajectory and steps it. Each [`Step`]'s reward
//! and cost are the per-step decomposition of the trajectory functionals:
//! J(tau) = sum_t reward_t and Z(tau) = sum_t cost_t (undiscounted); a functional known
//! only at the end of a trajectory (non-Markovian) is delivered whole at the last step.
//!
//! The scenarios of this crate, behind [`crate::Task`] (which implements
//! [`EpisodicEnv`] and owns their start states):
//! - [`NavEpisode`]: observation o(s_t) (4 numbers); `step(u)` clips u to [-1, 1],
//!   moves the robot and returns the per-step terms of J and Z (see
//!   [`crate::functional`]).
//! - [`LqrEpisode`]: observation x_t (2 numbers), action u_t (1 number), no clipping;
//!   the cost is u_t^2 and the reward is 0 until the last step, which delivers
//!   J(tau) = exp(-c(tau) / 10) (`docs/lqr.md`), with the rollout's rule for
//!   non-finite values ([`LqrConfig::returns`]): the sums equal
//!   [`LqrConfig::rollout`]'s (J, Z) to the bit.
//!
//! `done` is set at t = N; stepping after it is an error.

use crate::functional::{LinearForm, Tracker};
use crate::lqr::{LqrConfig, LqrStep};
use crate::nav::{NavConfig, State};

/// An environment's failure (an invalid action, a scenario that cannot run step by
/// step, an error in a foreign environment).
pub type EnvError = cce_core::BoxError;

/// What one call of [`Episode::step`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The observation of the next state.
    pub observation: Vec<f64>,
    /// This step's share of the trajectory objective J.
    pub reward: f64,
    /// This step's share of the trajectory cost Z.
    pub cost: f64,
    /// Whether the trajectory ended with this step.
    pub done: bool,
}

/// One running trajectory.
pub trait Episode {
    /// The current observation (of length [`EpisodicEnv::obs_dim`]).
    fn observation(&self) -> &[f64];
    /// Applies `action` (of length [`EpisodicEnv::act_dim`]; the environment clips or
    /// otherwise interprets it) and advances one step.
    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError>;
}

/// A finite-horizon task: the start distribution and the dynamics.
pub trait EpisodicEnv: Sync {
    /// The running trajectory type (it may borrow the environment).
    type Episode<'a>: Episode
    where
        Self: 'a;
    /// Length of an observation.
    fn obs_dim(&self) -> usize;
    /// Length of an action.
    fn act_dim(&self) -> usize;
    /// The largest number of steps of a trajectory (it may end earlier with `done`).
    fn horizon(&self) -> usize;
    /// Starts a trajectory; `seed` alone fixes its start state (and any other
    /// randomness of the environment).
    fn reset(&self, seed: u64) -> Result<Self::Episode<'_>, EnvError>;
}

/// An invalid step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeError {
    /// The action has the wrong length.
    #[error("action length ({got}) must be {expected}")]
    ActionLength {
        /// The length given.
        got: usize,
        /// The scenario's action length.
        expected: usize,
    },
    /// The horizon was already reached.
    #[error("step after the episode ended (t = N = {horizon})")]
    Ended {
        /// N.
        horizon: usize,
    },
}

fn check_step(action: &[f64], expected: usize, t: usize, horizon: usize) -> Result<(), EpisodeError> {
    if action.len() != expected {
        return Err(EpisodeError::ActionLength { got: action.len(), expected });
    }
    if t >= horizon {
        return Err(EpisodeError::Ended { horizon });
    }
    Ok(())
}

/// One nav episode from a start state.
#[derive(Clone, Debug)]
pub struct NavEpisode {
    world: NavConfig,
    state: State,
    observation: Vec<f64>,
    t: usize,
    objective: Tracker,
    cost: Tracker,
}

impl NavEpisode {
    /// Observation size (4).
    pub const OBSERVATION_DIM: usize = 4;
    /// Action size (2).
    pub const ACTION_DIM: usize = 2;

    /// An episode of `world` from `start`, with J and Z as checked linear forms.
    pub fn new(world: &NavConfig, start: State, objective: &LinearForm, cost: &LinearForm) -> Self {
        Self {
            world: world.clone(),
            state: start,
            observation: world.observe(&start).to_vec(),
            t: 0,
            objective: Tracker::new(objective),
            cost: Tracker::new(cost),
        }
    }

    /// s_t.
    pub fn state(&self) -> State {
        self.state
    }
    /// t, the steps taken.
    pub fn t(&self) -> usize {
        self.t
    }
    /// N.
    pub fn horizon(&self) -> usize {
        self.world.horizon
    }
    /// Whether the episode has ended.
    pub fn is_done(&self) -> bool {
        self.t >= self.world.horizon
    }

    /// Apply the action (clipped to [-1, 1]).
    pub fn advance(&mut self, action: &[f64]) -> Result<Step, EpisodeError> {
        check_step(action, Self::ACTION_DIM, self.t, self.world.horizon)?;
        self.state = self.world.step(&self.state, [action[0], action[1]]);
        self.t += 1;
        let done = self.is_done();
        let f = self.world.features(&self.state);
        let reward = self.objective.step(&f, done);
        let cost = self.cost.step(&f, done);
        self.observation = self.world.observe(&self.state).to_vec();
        Ok(Step { observation: self.observation.clone(), reward, cost, done })
    }
}

impl Episode for NavEpisode {
    fn observation(&self) -> &[f64] {
        &self.observation
    }
    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        Ok(self.advance(action)?)
    }
}

/// One sampled-LQR episode from a start state x_0 (module docs).
#[derive(Clone, Debug)]
pub struct LqrEpisode {
    system: LqrConfig,
    x: [f64; 2],
    t: usize,
    state_cost: f64,
    effort: f64,
}

impl LqrEpisode {
    /// Observation size (2: x).
    pub const OBSERVATION_DIM: usize = 2;
    /// Action size (1: u).
    pub const ACTION_DIM: usize = 1;

    /// An episode of `system` from `x0` (a checked [`LqrConfig`]).
    pub fn new(system: &LqrConfig, x0: [f64; 2]) -> Self {
        Self { system: system.clone(), x: x0, t: 0, state_cost: 0.0, effort: 0.0 }
    }

    /// The instance.
    pub fn system(&self) -> &LqrConfig {
        &self.system
    }
    /// x_t.
    pub fn state(&self) -> [f64; 2] {
        self.x
    }
    /// t, the steps taken.
    pub fn t(&self) -> usize {
        self.t
    }
    /// N.
    pub fn horizon(&self) -> usize {
        self.system.horizon
    }
    /// Whether the episode has ended.
    pub fn is_done(&self) -> bool {
        self.t >= self.system.horizon
    }
    /// (J, Z) of the steps so far, as [`LqrConfig::rollout`] computes them.
    pub fn returns(&self) -> (f64, f64) {
        self.system.returns(self.state_cost, self.effort)
    }

    /// Apply the input u (any f64: non-finite values end in J = 0 or Z = +inf, as in
    /// the rollout) and return what [`LqrConfig::step`] gives.
    pub fn advance(&mut self, u: f64) -> Result<LqrStep, EpisodeError> {
        check_step(&[u], Self::ACTION_DIM, self.t, self.system.horizon)?;
        let s = self.system.step(self.x, u);
        self.effort += s.effort;
        self.x = s.x;
        self.state_cost += s.state_cost;
        self.t += 1;
        Ok(s)
    }
}

impl Episode for LqrEpisode {
    fn observation(&self) -> &[f64] {
        &self.x
    }
    /// Reward 0 until the last step, then J; cost u^2 (+inf for a NaN, so that the
    /// costs sum to the rollout's Z).
    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        check_step(action, Self::ACTION_DIM, self.t, self.system.horizon)?;
        let s = self.advance(action[0])?;
        let done = self.is_done();
        let reward = if done { self.returns().0 } else { 0.0 };
        let cost = if s.effort.is_nan() { f64::INFINITY } else { s.effort };
        Ok(Step { observation: s.x.to_vec(), reward, cost, done })
    }
}

/// An episode of a [`crate::Task`]: its scenario's episode.
#[derive(Clone, Debug)]
pub enum TaskEpisode {
    /// The navigation scenario.
    Nav(NavEpisode),
    /// The sampled LQR.
    Lqr(LqrEpisode),
}

impl Episode for TaskEpisode {
    fn observation(&self) -> &[f64] {
        match self {
            Self::Nav(e) => e.observation(),
            Self::Lqr(e) => e.observation(),
        }
    }
    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        match self {
            Self::Nav(e) => e.step(action),
            Self::Lqr(e) => e.step(action),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lqr_episode_by_hand() {
        // x0 = (1, 0), u = -1: x1 = (1 - 0.005, -0.1), c += x1^T x1 + 0.01, Z += 1.
        let system = LqrConfig { horizon: 2, ..LqrConfig::default() };
        let mut e = LqrEpisode::new(&system, [1.0, 0.0]);
        let s = e.step(&[-1.0]).unwrap();
        assert_eq!(s.observation, vec![0.995, -0.1]);
        assert_eq!((s.reward, s.cost, s.done), (0.0, 1.0, false));
        // x2 = (0.995 - 0.01, -0.1) under u = 0.
        let s = e.step(&[0.0]).unwrap();
        let c = 0.995f64.powi(2) + 0.01 + 0.01 + (0.995f64 - 0.01).powi(2) + 0.01;
        assert!((s.reward - (-c / 10.0).exp()).abs() < 1e-15 && s.done && s.cost == 0.0);
        assert!(matches!(e.advance(0.0), Err(EpisodeError::Ended { horizon: 2 })));
        let mut e = LqrEpisode::new(&system, [1.0, 0.0]);
        assert_eq!(e.step(&[1.0, 2.0]).unwrap_err().to_string(), "action length (2) must be 1");
    }

    /// The rollout's rule for non-finite values: a NaN input makes J = 0 (not NaN) and
    /// Z = +inf, per step and over the episode, as [`LqrConfig::rollout`] does for a NaN
    /// gain.
    #[test]
    fn lqr_episode_nan_follows_the_rollout() {
        let system = LqrConfig::default();
        let mut e = LqrEpisode::new(&system, [1.0, 0.5]);
        let (mut reward, mut cost) = (0.0, 0.0);
        for t in 0..system.horizon {
            let s = e.step(&[if t == 3 { f64::NAN } else { -1.0 }]).unwrap();
            reward += s.reward;
            cost += s.cost;
        }
        assert_eq!((reward, cost), (0.0, f64::INFINITY));
        assert_eq!(e.returns(), (0.0, f64::INFINITY));
        assert_eq!(system.rollout([f64::NAN, 0.0], [1.0, 0.5]), (0.0, f64::INFINITY));
        // Overflow (a huge unstable gain, whose states reach inf and then NaN) ends alike.
        let (j, z) = system.rollout([1e200, 1e200], [1.0, 0.5]);
        assert_eq!((j, z), (0.0, f64::INFINITY));
    }
}
