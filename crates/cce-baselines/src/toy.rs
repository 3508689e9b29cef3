//! Small environments with known answers, for tests and examples.
//!
//! - [`LinearBandit`]: one step, constant observation 1, action a in R^k,
//!   reward -|a - a_target|^2, cost w^T a. For a Gaussian policy N(mu, diag(sigma^2)):
//!   E\[J\] = -|mu - a_target|^2 - sum sigma^2 and H = w^T mu, so the constrained
//!   optimum of E\[J\] subject to H <= d is the projection of a_target on the half-space
//!   w^T mu <= d (with sigma -> 0).
//! - [`DoubleIntegrator`]: the `docs/lqr.md` dynamics x' = A x + B u, A = [[1, 0.1], [0, 1]],
//!   B = (0.005, 0.1), x_0 ~ Normal(0, diag(1, 0.25)), observation x, per-step reward
//!   -(x_{t+1}^T x_{t+1} + 0.01 u_t^2) and cost u_t^2.

use crate::{EnvError, Episode, EpisodicEnv, Step};
use cce_core::normal::standard_normal;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The one-step bandit (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct LinearBandit {
    /// a_target, the reward's peak.
    pub target: Vec<f64>,
    /// w, the cost weights (cost = w^T a).
    pub cost_weights: Vec<f64>,
}

/// A running [`LinearBandit`] episode.
#[derive(Clone, Debug)]
pub struct BanditEpisode<'a> {
    env: &'a LinearBandit,
    obs: [f64; 1],
}

impl Episode for BanditEpisode<'_> {
    fn observation(&self) -> &[f64] {
        &self.obs
    }
    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        let reward = -action.iter().zip(&self.env.target).map(|(a, t)| (a - t).powi(2)).sum::<f64>();
        let cost = action.iter().zip(&self.env.cost_weights).map(|(a, w)| a * w).sum();
        Ok(Step { observation: vec![1.0], reward, cost, done: true })
    }
}

impl EpisodicEnv for LinearBandit {
    type Episode<'a> = BanditEpisode<'a>;
    fn obs_dim(&self) -> usize {
        1
    }
    fn act_dim(&self) -> usize {
        self.target.len()
    }
    fn horizon(&self) -> usize {
        1
    }
    fn reset(&self, _seed: u64) -> Result<BanditEpisode<'_>, EnvError> {
        Ok(BanditEpisode { env: self, obs: [1.0] })
    }
}

/// The double integrator of `docs/lqr.md` as an episodic task (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct DoubleIntegrator {
    /// Number of steps N.
    pub horizon: usize,
}

/// A running [`DoubleIntegrator`] episode.
#[derive(Clone, Debug)]
pub struct IntegratorEpisode {
    x: [f64; 2],
}

impl Episode for IntegratorEpisode {
    fn observation(&self) -> &[f64] {
        &self.x
    }
    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        let u = action[0];
        let x = [self.x[0] + 0.1 * self.x[1] + 0.005 * u, self.x[1] + 0.1 * u];
        self.x = x;
        let reward = -(x[0] * x[0] + x[1] * x[1] + 0.01 * u * u);
        Ok(Step { observation: x.to_vec(), reward, cost: u * u, done: false })
    }
}

impl EpisodicEnv for DoubleIntegrator {
    type Episode<'a> = IntegratorEpisode;
    fn obs_dim(&self) -> usize {
        2
    }
    fn act_dim(&self) -> usize {
        1
    }
    fn horizon(&self) -> usize {
        self.horizon
    }
    fn reset(&self, seed: u64) -> Result<IntegratorEpisode, EnvError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (a, b) = (standard_normal(&mut rng), standard_normal(&mut rng));
        Ok(IntegratorEpisode { x: [a, 0.5 * b] })
    }
}
