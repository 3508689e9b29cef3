//! # cce-rl: the RL layer of cce
//!
//! Finite-horizon environments, trajectory objectives and costs, MLP policies and a
//! fast batched rollout engine, plugged into the core optimizer as a
//! [`cce_core::Problem`].
//!
//! ## Map
//! - [`nav`]: the navigation scenario of `docs/nav.md` ([`NavConfig`], the
//!   unicycle step, local sensing); [`lqr`]: the constrained LQR of `docs/lqr.md`
//!   ([`LqrConfig`], sampled mode).
//! - [`functional`]: J and Z as composable, serde-configurable [`Functional`]s with a
//!   per-step decomposition.
//! - [`policy`]: the MLP / linear policy shapes ([`Architecture`]), the flat parameter
//!   layout, initialisation and JSON save/load.
//! - [`reference`](mod@reference): the plain f64 one-trajectory rollout; [`engine`]: the batched f32
//!   SIMD rollout (runtime AVX2+FMA dispatch).
//! - [`task`]: [`TaskConfig`] -> [`Task`], the `Problem` (G, H over M trajectories)
//!   and an [`EpisodicEnv`]; [`episode`]: the step-wise interface for stochastic
//!   policies ([`EpisodicEnv`] -> [`Episode`] -> [`Step`]) and its nav and LQR episodes.
//! - [`defaults`]: CCE hyperparameters for nav; [`bench`](mod@bench): the rollout and iteration benchmarks.
//!
//! Data flows: `TaskConfig::nav_experiment(1)` -> `Task::new` -> `Executor::new(&task,
//! Cce, StopRules)`: each population goes through `Task::evaluate_population` ->
//! [`engine::nav_returns`] per policy -> (J, Z) per trajectory -> `Evaluation`.
//!
//! ## Example
//! ```
//! use cce_core::{Cce, DiagGaussian, Executor, Problem};
//! use cce_rl::{defaults, Task, TaskConfig};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
//! let task = Task::new(&TaskConfig::nav_experiment(1)?)?;
//! let theta0 = task.architecture().init(7); // Glorot-uniform MLP, 1142 parameters
//! let before = task.evaluate(&theta0, 1)?;
//! println!("E[J] = {:?}, H = {}", before.reported, before.constraints[0]);
//! let d = defaults::nav_cce();
//! let params = d.cce.check(&[task.bound()])?;
//! let cce = Cce::new(params, DiagGaussian::isotropic(theta0, d.initial_std)?, 7);
//! let run = Executor::new(&task, cce, cce_core::StopRules::iterations(2))?.run()?;
//! assert_eq!(run.reports.len(), 2);
//! # Ok(())
//! # }
//! ```

pub mod bench;
pub mod defaults;
pub mod engine;
pub mod episode;
pub mod functional;
pub mod lqr;
pub mod nav;
pub mod policy;
pub mod reference;
pub mod task;

pub use episode::{EnvError, Episode, EpisodicEnv, Step};
pub use functional::{Functional, LinearForm, Region, Reward};
pub use lqr::LqrConfig;
pub use nav::{NavConfig, State};
pub use policy::{Architecture, SavedPolicy};
pub use task::{PolicyReturns, ScenarioConfig, Task, TaskConfig, TaskError};
