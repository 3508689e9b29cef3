//! # cce-core: the Constrained Cross-Entropy method
//!
//! CCE (Wen & Topcu, *Constrained Cross-Entropy Method for Safe Reinforcement
//! Learning*, NeurIPS 2018) maximises an objective G(theta) subject to constraints
//! H_j(theta) <= d_j, using only (noisy) evaluations of G and H: a black-box optimizer.
//! The paper weights the elites by G, which needs G > 0 (the default,
//! [`EliteWeights::Objective`]); the other weightings (`uniform`, `rank`, `temperature`)
//! accept any finite G. This crate knows nothing of reinforcement learning; `cce-rl`
//! builds on it.
//!
//! ## Map
//! - [`distribution`]: the sampling distributions, [`DiagGaussian`] and
//!   [`FullGaussian`], with their moment maps m and m^-1 ([`ExpFamily`]); beyond the
//!   paper, [`CmaGaussian`] and [`SepCmaGaussian`], which move as CMA-ES does.
//! - [`elite`]: the elite rule of Algorithm 1, steps 7-10 ([`select_elites`]), and
//!   the elites' weights in step 11 ([`EliteWeights`]).
//! - [`optimizer`]: [`Cce`], the ask/tell state machine; [`CceConfig`] (plain data)
//!   checked into [`CceParams`]; its [`CceState`] serializes for checkpoints.
//! - [`run`]: the [`Executor`] that drives a [`Cce`] on a [`Problem`], with
//!   [`StopRules`] and [`Observer`]s; [`rng`]: the named random streams;
//!   [`streams`]: the table of their `Purpose::User` indices.
//! - [`confidence`]: upper confidence bounds on a cost's mean (Clopper-Pearson,
//!   empirical Bernstein); [`mod@certify`]: which candidate a run returns, with a
//!   statement "feasible with confidence 1 - delta" (Bonferroni over candidates).
//! - [`search_box`]: a box on the parameters, kept by clipping each sample onto it
//!   ([`SearchBox`]; beyond the paper).
//! - [`testfns`]: problems with known optima (the constrained LQR of `docs/lqr.md`).
//!
//! Data flows: `Cce::ask` -> [`Population`] -> `Problem::evaluate_population` ->
//! [`Evaluation`]s -> `Cce::tell` -> [`TellReport`]; the executor adds a fresh
//! evaluation of the mean and emits an [`IterationReport`] per iteration.
//!
//! ## Example
//! ```
//! use cce_core::{Cce, CceConfig, DiagGaussian, Executor, StopRules, testfns::ConstrainedLqr};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let lqr = ConstrainedLqr::default(); // G, H in closed form; feasible when H <= 10
//! let params = CceConfig { n: 100, rho: 0.1, ..CceConfig::default() }.check(&[lqr.bound])?;
//! let initial = DiagGaussian::isotropic(vec![-10.0, -10.0], 3.0)?;
//! let result = Executor::new(&lqr, Cce::new(params, initial, 42), StopRules::iterations(60))?.run()?;
//! let best = result.mean_evaluation().expect("at least one iteration");
//! assert!(best.constraints[0] <= lqr.bound);
//! println!("K = {:?}, G = {:.4}, H = {:.3}", result.mean(), best.objective, best.constraints[0]);
//! # Ok(())
//! # }
//! ```
//!
//! ## Reproducibility
//! Every random number comes from a stream named by (seed, purpose, iteration, index)
//! ([`rng`]): the same seed gives the same numbers bit for bit, whatever the thread
//! count, and a run resumed from a checkpoint continues exactly.

pub mod certify;
pub mod confidence;
pub mod dispatch;
pub mod distribution;
pub mod elite;
pub mod normal;
pub mod optimizer;
pub mod rng;
pub mod run;
pub mod schedule;
pub mod search_box;
pub mod stop;
pub mod streams;
pub mod testfns;

pub use certify::{certify, CandidateReport, CandidateReturns, Certificate, CertifyConfig, CertifyError};
pub use confidence::{upper_bound, BoundMethod, ConfidenceError, Estimate, Support};
pub use distribution::{
    CmaGaussian, DiagGaussian, DistributionError, ExpFamily, FullGaussian, SepCmaGaussian,
};
pub use elite::{select_elites, select_elites_multi, Branch, EliteWeights, Elites};
pub use optimizer::{
    Cce, CceConfig, CceError, CceParams, CceParamsParts, CceState, Evaluation, Incumbent, Population,
    TellReport,
};
pub use run::{
    BoxError, Executor, FnProblem, IterationReport, Observer, Problem, RunError, RunResult, RunState,
    StepTimes,
};
pub use schedule::{Schedules, SchedulesParts};
pub use search_box::{SearchBox, SearchBoxError, SearchBoxParts};
pub use stop::{StopError, StopReason, StopRules};

/// The README's Rust example, compiled and run as a doc test.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
