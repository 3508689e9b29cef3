//! # cce-baselines: the gradient baselines of the paper
//!
//! TRPO (Schulman et al. 2015) and CPO (Achiam et al. 2017), the baselines Wen & Topcu
//! (NeurIPS 2018) compare CCE with, plus PPO-Lagrangian (Ray et al. 2019), all on a
//! Gaussian MLP policy and the same x-axis as CCE: simulated trajectories.
//!
//! ## Map
//! - The environment interface is `cce-rl`'s ([`cce_rl::episode`], re-exported here):
//!   [`EpisodicEnv`] -> [`Episode`] -> [`Step`]; `cce_rl::Task` implements it for the
//!   nav scenario and the sampled LQR; [`toy`]: a bandit and
//!   the double integrator with known answers.
//! - [`policy`]: [`GaussianMlp`], hand-written backpropagation, KL and the exact
//!   Fisher-vector product.
//! - Shared pure pieces: [`returns`] (returns, GAE), [`baseline`] (rllab's linear
//!   feature baseline), [`cg`] (conjugate gradient), [`line_search`], [`lagrange`]
//!   (multiplier update), [`surrogate`], [`adam`]; [`rollout`] (batches, evaluation,
//!   random streams).
//! - One file per algorithm: [`trpo`], [`cpo`], [`ppo_lagrangian`], each with its
//!   serde config; [`algorithm::AlgorithmConfig`] dispatches to them, [`Algorithm`]
//!   names them (and CCE).
//! - [`driver`]: the loop they share, [`RunSpec`] in, [`IterationReport`]s and
//!   [`TrainState`]s to an [`Observer`], [`TrainResult`] out; [`state`]: what a run
//!   carries between iterations, serialisable, which `resume` continues from.
//!
//! Data flows: `*Config::check(env)` (CPO, PPO-Lagrangian: `check(env, d)`, d from [`RunSpec::bound`]) -> `train(env, config, spec, observer)`: per
//! iteration [`rollout::sample_batch`] -> the algorithm's `update` (advantages,
//! gradients, step) -> [`rollout::evaluate`] on fresh start states -> report.
//!
//! ## Example
//! ```
//! use cce_baselines::cpo::{self, CpoConfig};
//! use cce_baselines::toy::LinearBandit;
//! use cce_baselines::{IterationReport, RunSpec};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // max E[-|a - (1, 1)|^2] subject to E[a0 + 0.5 a1] <= 0.5: optimum mean (0.2, 0.6).
//! let env = LinearBandit { target: vec![1.0, 1.0], cost_weights: vec![1.0, 0.5] };
//! let config = CpoConfig { hidden: vec![], batch_trajectories: 100, ..CpoConfig::default() };
//! let spec = RunSpec { seed: 1, bound: 0.5, budget_trajectories: 5_000, initial_params: None };
//! let result = cpo::train(&env, &config, &spec, &mut |r: &IterationReport| {
//!     println!("{} trajectories: E[J] {:.3}, H {:.3}", r.trajectories, r.mean.objective, r.mean.cost);
//! })?;
//! assert!(result.last().mean.cost <= 0.5 + 0.05);
//! # Ok(())
//! # }
//! ```
//!
//! ## Reproducibility
//! Every random number comes from a `cce_core::rng` stream named by (seed, purpose,
//! iteration, index) (table in [`rollout`]); batch trajectories run in parallel but
//! are collected, and every sum is taken, in a fixed order, so a seed fixes every
//! number whatever the thread count.

pub mod adam;
pub mod algorithm;
pub mod baseline;
pub mod cg;
pub mod cpo;
pub mod driver;
pub mod lagrange;
pub mod line_search;
mod name;
pub mod policy;
pub mod ppo_lagrangian;
pub mod returns;
pub mod rollout;
pub mod state;
pub mod surrogate;
pub mod toy;
pub mod trpo;

pub use algorithm::{Algorithm, AlgorithmConfig, UnknownAlgorithm};
pub use cce_rl::episode::{EnvError, Episode, EpisodicEnv, Step};
pub use driver::{IterationReport, Observer, RunSpec, StepInfo, TrainError, TrainResult};
pub use policy::{Fisher, GaussianMlp};
pub use state::{AlgorithmState, TrainState};
