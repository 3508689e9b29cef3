//! A task: a scenario, an objective J, a cost Z, a bound d and M trajectories per
//! evaluation, as a [`cce_core::Problem`]:
//!
//! ```text
//! G(theta) = (1/M) sum_j exp(J(tau_j))   (exp_objective; reported E[J])  or  (1/M) sum_j J(tau_j)
//! H(theta) = (1/M) sum_j Z(tau_j)        feasible when H <= d
//! ```
//!
//! The M start states of an evaluation come from the stream
//! (seed, `Purpose::User`, [`START_STREAM`], 0) of the seed the optimizer gives each
//! policy, so a policy's estimate depends on nothing else (not the thread count).
//! [`TaskConfig::nav_experiment`] gives Table 1 of `docs/nav.md`; a config file can write any
//! other combination of [`Functional`](crate::Functional)s.

use crate::engine::{nav_returns_batch, nav_returns_with, NavModel, Returns, Scratch};
use crate::episode::{EnvError, EpisodicEnv, LqrEpisode, NavEpisode, TaskEpisode};
use crate::functional::LinearForm;
use crate::lqr::LqrConfig;
use crate::nav::{NavConfig, State};
use crate::policy::Architecture;
use crate::reference::{rollout, Trajectory};
use cce_core::rng::{stream, Purpose};
use cce_core::testfns::ConstrainedLqr;
use cce_core::{
    certify, BoxError, CandidateReturns, Certificate, CertifyConfig, Estimate, Evaluation, Population,
    Problem, Support,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Stream index (`a` of `Purpose::User`) of the start states of an evaluation.
pub const START_STREAM: u64 = cce_core::streams::START_STATES;

mod config;
mod error;

pub use config::{ScenarioConfig, TaskConfig};
pub use error::TaskError;

/// The checked scenario.
#[derive(Clone, Debug)]
enum Kind {
    Nav { world: NavConfig, sizes: Vec<usize>, objective: LinearForm, cost: LinearForm },
    Lqr { system: LqrConfig, exact: Option<ConstrainedLqr> },
}

/// A checked task: a [`Problem`] for CCE, and per-trajectory evaluation for reports.
#[derive(Clone, Debug)]
pub struct Task {
    config: TaskConfig,
    kind: Kind,
    policy: Architecture,
}

/// Per-trajectory returns of one policy on fresh start states.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyReturns {
    /// J(tau_j).
    pub j: Vec<f64>,
    /// Z(tau_j).
    pub z: Vec<f64>,
}

impl PolicyReturns {
    /// E\[J\] and H = E\[Z\], each a mean with its standard error ([`Estimate::of`]).
    pub fn estimates(&self) -> (Estimate, Estimate) {
        (Estimate::of(&self.j), Estimate::of(&self.z))
    }
}

impl Task {
    /// Check a config into a task.
    pub fn new(config: &TaskConfig) -> Result<Self, TaskError> {
        let field = |field, value: f64, ok: bool, rule| {
            if ok {
                Ok(())
            } else {
                Err(TaskError::Field { field, value, rule })
            }
        };
        field("bound", config.bound, config.bound.is_finite(), "be finite")?;
        field("trajectories", config.trajectories as f64, config.trajectories >= 1, "be at least 1")?;
        let margin_ok = config.margin.is_finite() && config.margin >= 0.0;
        field("margin", config.margin, margin_ok, "be finite and >= 0")?;
        let (kind, policy) = match &config.scenario {
            ScenarioConfig::Nav { world, hidden, objective, cost } => {
                world.check()?;
                let objective = objective
                    .check()
                    .map_err(|source| TaskError::Functional { which: "objective", source })?;
                let cost = cost.check().map_err(|source| TaskError::Functional { which: "cost", source })?;
                let policy = Architecture::mlp(4, hidden, 2);
                policy.check()?;
                let Architecture::Mlp { sizes } = policy.clone() else {
                    return Err(TaskError::Unsupported("a non-MLP nav policy"));
                };
                (Kind::Nav { world: world.clone(), sizes, objective, cost }, policy)
            }
            ScenarioConfig::Lqr { system, exact } => {
                system.check()?;
                let exact = exact.then(|| system.closed_form(config.bound));
                (Kind::Lqr { system: system.clone(), exact }, Architecture::Linear { inputs: 2, outputs: 1 })
            }
        };
        Ok(Self { config: config.clone(), kind, policy })
    }

    /// The config it was built from.
    pub fn config(&self) -> &TaskConfig {
        &self.config
    }
    /// The policy's shape (theta's layout).
    pub fn architecture(&self) -> &Architecture {
        &self.policy
    }
    /// d.
    pub fn bound(&self) -> f64 {
        self.config.bound
    }
    /// d - margin, the bound learning aims at.
    pub fn learning_bound(&self) -> f64 {
        self.config.bound - self.config.margin
    }
    /// The values Z can take: what a confidence bound on H = E\[Z\] needs.
    pub fn cost_support(&self) -> Support {
        match &self.kind {
            Kind::Nav { world, cost, .. } => cost.support(world.horizon),
            Kind::Lqr { .. } => Support::Unbounded,
        }
    }
    /// M.
    pub fn trajectories(&self) -> usize {
        self.config.trajectories
    }
    /// The policy's input size (4 for nav: o0..o3; 2 for lqr: x).
    pub fn observation_dim(&self) -> usize {
        self.policy.inputs()
    }
    /// The policy's output size (2 for nav: u0, u1; 1 for lqr: u).
    pub fn action_dim(&self) -> usize {
        self.policy.outputs()
    }
    /// N, the horizon.
    pub fn horizon(&self) -> usize {
        match &self.kind {
            Kind::Nav { world, .. } => world.horizon,
            Kind::Lqr { system, .. } => system.horizon,
        }
    }

    /// The `count` start states of the evaluation with `seed` (nav only).
    pub fn start_states(&self, seed: u64, count: usize) -> Result<Vec<State>, TaskError> {
        let Kind::Nav { world, .. } = &self.kind else {
            return Err(TaskError::Unsupported("start_states (nav only)"));
        };
        let mut starts = Vec::with_capacity(count);
        fill_start_states(world, seed, count, &mut starts);
        Ok(starts)
    }

    /// J and Z of `count` trajectories from the start states of `seed`, with the batched
    /// engine (nav) or the sampled lqr rollout.
    pub fn returns(&self, theta: &[f64], seed: u64, count: usize) -> Result<PolicyReturns, TaskError> {
        self.check_theta(theta)?;
        let mut buffers = Buffers::default();
        self.returns_into(theta, seed, count, &mut buffers)?;
        let out = &buffers.returns;
        Ok(PolicyReturns { j: out.iter().map(|r| r.j).collect(), z: out.iter().map(|r| r.z).collect() })
    }

    fn returns_into(
        &self,
        theta: &[f64],
        seed: u64,
        count: usize,
        buffers: &mut Buffers,
    ) -> Result<(), TaskError> {
        let Buffers { returns: out, starts, engine } = buffers;
        match &self.kind {
            Kind::Nav { world, sizes, objective, cost } => {
                fill_start_states(world, seed, count, starts);
                nav_returns_with(&NavModel { world, sizes, objective, cost }, theta, starts, out, engine);
            }
            Kind::Lqr { exact: Some(_), .. } => {
                return Err(TaskError::Unsupported("trajectories in exact mode"))
            }
            Kind::Lqr { system, exact: None } => {
                let mut rng = stream(seed, Purpose::User, START_STREAM, 0);
                out.clear();
                for _ in 0..count {
                    let x0 = system.start_state(&mut rng);
                    let (j, z) = system.rollout([theta[0], theta[1]], x0);
                    out.push(Returns { j, z });
                }
            }
        }
        Ok(())
    }

    /// Certify candidate policies against H <= d ([`cce_core::certify()`]): each is run on
    /// the same `config.trajectories` fresh start states of `seed`, a stream learning
    /// never uses. Not available in the exact lqr mode, whose H is known.
    pub fn certify(
        &self,
        thetas: &[&[f64]],
        seed: u64,
        config: &CertifyConfig,
    ) -> Result<Certificate, TaskError> {
        config.check()?;
        let candidates = thetas
            .iter()
            .map(|theta| {
                let r = self.returns(theta, seed, config.trajectories)?;
                Ok(CandidateReturns { j: r.j, z: r.z })
            })
            .collect::<Result<Vec<_>, TaskError>>()?;
        Ok(certify(&candidates, self.cost_support(), self.bound(), config.confidence)?)
    }

    /// The reference (f64, one at a time) trajectory from the first start state of
    /// `seed`: states, observations, actions, per-step terms, J and Z (nav only).
    pub fn trajectory(&self, theta: &[f64], seed: u64) -> Result<Trajectory, TaskError> {
        self.check_theta(theta)?;
        let Kind::Nav { world, objective, cost, .. } = &self.kind else {
            return Err(TaskError::Unsupported("trajectory (nav only)"));
        };
        let start = self.start_states(seed, 1)?[0];
        Ok(rollout(world, &self.policy, theta, start, objective, cost))
    }

    /// A step-wise nav episode from the first start state of `seed` (nav only; the
    /// episode of any scenario: [`EpisodicEnv::reset`]).
    pub fn episode(&self, seed: u64) -> Result<NavEpisode, TaskError> {
        let Kind::Nav { world, objective, cost, .. } = &self.kind else {
            return Err(TaskError::Unsupported("episode (nav only)"));
        };
        let start = self.start_states(seed, 1)?[0];
        Ok(NavEpisode::new(world, start, objective, cost))
    }

    /// A step-wise LQR episode from the first start state of `seed`, the start of
    /// `returns(theta, seed, 1)` (lqr only; in the exact mode too, whose episodes
    /// simulate the same system).
    pub fn lqr_episode(&self, seed: u64) -> Result<LqrEpisode, TaskError> {
        let Kind::Lqr { system, .. } = &self.kind else {
            return Err(TaskError::Unsupported("lqr_episode (lqr only)"));
        };
        let x0 = system.start_state(&mut stream(seed, Purpose::User, START_STREAM, 0));
        Ok(LqrEpisode::new(system, x0))
    }

    /// The estimate (G, H, E\[J\]) from per-trajectory returns.
    pub fn aggregate(&self, returns: &[Returns]) -> Result<Evaluation, TaskError> {
        let m = returns.len().max(1) as f64;
        let mean_j = returns.iter().map(|r| r.j).sum::<f64>() / m;
        let h = returns.iter().map(|r| r.z).sum::<f64>() / m;
        let h = if h.is_nan() { f64::INFINITY } else { h };
        let (objective, reported) = if self.config.exp_objective {
            let g = returns.iter().map(|r| r.j.exp()).sum::<f64>() / m;
            if !(g.is_finite() && g > 0.0) {
                let j_min = returns.iter().map(|r| r.j).fold(f64::INFINITY, f64::min);
                let j_max = returns.iter().map(|r| r.j).fold(f64::NEG_INFINITY, f64::max);
                return Err(TaskError::ObjectiveRange { g, j_min, j_max });
            }
            (g, Some(mean_j))
        } else {
            (mean_j, None)
        };
        Ok(Evaluation { objective, constraints: vec![h], reported, trajectories: returns.len() as u64 })
    }

    fn check_theta(&self, theta: &[f64]) -> Result<(), TaskError> {
        self.policy.check_theta(theta)?;
        // A fold without early exit vectorises; the scan for the index runs only on failure.
        if theta.iter().fold(true, |ok, t| ok & t.is_finite()) {
            return Ok(());
        }
        match theta.iter().position(|t| !t.is_finite()) {
            Some(index) => Err(TaskError::Theta { index, value: theta[index] }),
            None => Ok(()),
        }
    }

    fn evaluate_with(
        &self,
        theta: &[f64],
        seed: u64,
        buffers: &mut Buffers,
    ) -> Result<Evaluation, TaskError> {
        self.check_theta(theta)?;
        if let Kind::Lqr { exact: Some(lqr), .. } = &self.kind {
            let (g, h) = lqr.closed_form([theta[0], theta[1]]);
            // One closed-form evaluation counts as one simulation (as in cce-core's testfns).
            return Ok(Evaluation { objective: g, constraints: vec![h], reported: None, trajectories: 1 });
        }
        self.returns_into(theta, seed, self.config.trajectories, buffers)?;
        self.aggregate(&buffers.returns)
    }

    /// [`Self::evaluate_with`] of consecutive policies (rows of `thetas`, of length
    /// `dim`), on nav in one engine call, so that their trajectories share lane groups.
    fn evaluate_group(
        &self,
        thetas: &[f64],
        dim: usize,
        seeds: &[u64],
        buffers: &mut Buffers,
    ) -> Result<Vec<Evaluation>, TaskError> {
        let Kind::Nav { world, sizes, objective, cost } = &self.kind else {
            return thetas
                .chunks_exact(dim)
                .zip(seeds)
                .map(|(t, &s)| self.evaluate_with(t, s, buffers))
                .collect();
        };
        let m = self.config.trajectories;
        let Buffers { returns, starts, engine } = buffers;
        starts.clear();
        for (theta, &seed) in thetas.chunks_exact(dim).zip(seeds) {
            self.check_theta(theta)?;
            extend_start_states(world, seed, m, starts);
        }
        let policies: Vec<(&[f64], &[State])> =
            thetas.chunks_exact(dim).zip(starts.chunks_exact(m)).collect();
        nav_returns_batch(&NavModel { world, sizes, objective, cost }, &policies, returns, engine);
        returns.chunks_exact(m).map(|r| self.aggregate(r)).collect()
    }
}

/// Policies per engine call in [`Task::evaluate_population`]: up to 8 (so that the
/// trajectories of several policies fill the engine's lane groups), fewer when that
/// would leave under 4 calls per thread to balance the load.
fn group_size(policies: usize, threads: usize) -> usize {
    (policies / (4 * threads.max(1))).clamp(1, 8)
}

/// What one worker reuses from one policy to the next.
#[derive(Default)]
struct Buffers {
    returns: Vec<Returns>,
    starts: Vec<State>,
    engine: Scratch,
}

/// `starts` = the first `count` start states of `seed`'s stream.
fn fill_start_states(world: &NavConfig, seed: u64, count: usize, starts: &mut Vec<State>) {
    starts.clear();
    extend_start_states(world, seed, count, starts);
}

/// Append the first `count` start states of `seed`'s stream to `starts`.
fn extend_start_states(world: &NavConfig, seed: u64, count: usize, starts: &mut Vec<State>) {
    let mut rng = stream(seed, Purpose::User, START_STREAM, 0);
    starts.extend((0..count).map(|_| world.start_state(&mut rng)));
}

/// The task step by step: nav ([`NavEpisode`]) or lqr ([`LqrEpisode`]), episode `seed`
/// starting from the first start state of the evaluation seed `seed`.
impl EpisodicEnv for Task {
    type Episode<'a> = TaskEpisode;
    fn obs_dim(&self) -> usize {
        self.observation_dim()
    }
    fn act_dim(&self) -> usize {
        self.action_dim()
    }
    fn horizon(&self) -> usize {
        Task::horizon(self)
    }
    fn reset(&self, seed: u64) -> Result<TaskEpisode, EnvError> {
        Ok(match &self.kind {
            Kind::Nav { .. } => TaskEpisode::Nav(self.episode(seed)?),
            Kind::Lqr { .. } => TaskEpisode::Lqr(self.lqr_episode(seed)?),
        })
    }
}

impl Problem for Task {
    fn dim(&self) -> usize {
        self.policy.param_count()
    }

    fn evaluate(&self, theta: &[f64], seed: u64) -> Result<Evaluation, BoxError> {
        Ok(self.evaluate_with(theta, seed, &mut Buffers::default())?)
    }

    /// The whole population, in parallel over groups of policies (one reusable buffer
    /// per rayon job); policy i depends only on its row and `seeds[i]` (`seeds[0]` for
    /// every policy with `common_starts`), not on the grouping (hence not on the thread
    /// count).
    fn evaluate_population(
        &self,
        population: &Population,
        seeds: &[u64],
    ) -> Result<Vec<Evaluation>, BoxError> {
        if seeds.len() != population.len() {
            return Err(TaskError::Field {
                field: "seeds",
                value: seeds.len() as f64,
                rule: "have one entry per policy",
            }
            .into());
        }
        let common;
        let seeds = if self.config.common_starts {
            common = vec![seeds.first().copied().unwrap_or(0); seeds.len()];
            &common
        } else {
            seeds
        };
        let dim = population.dim.max(1);
        let group = group_size(seeds.len(), rayon::current_num_threads());
        let evaluations: Result<Vec<Vec<Evaluation>>, TaskError> = population
            .thetas
            .par_chunks(dim * group)
            .zip(seeds.par_chunks(group))
            .map_init(Buffers::default, |buffers, (thetas, seeds)| {
                self.evaluate_group(thetas, dim, seeds, buffers)
            })
            .collect();
        Ok(evaluations?.concat())
    }
}
