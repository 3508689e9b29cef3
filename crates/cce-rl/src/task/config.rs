//! The task as a config file gives it: scenario, J, Z, d, M ([`TaskConfig`]), and the
//! built-in ones (Table 1 of `docs/nav.md`, `docs/lqr.md`).

use super::TaskError;
use crate::functional::Functional;
use crate::lqr::LqrConfig;
use crate::nav::NavConfig;
use serde::{Deserialize, Serialize};

/// The scenario of a task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ScenarioConfig {
    /// The navigation scenario with an MLP policy.
    Nav {
        /// Geometry and constants. Default: those of `docs/nav.md`.
        #[serde(default)]
        world: NavConfig,
        /// Hidden layer widths of the MLP 4 -> hidden.. -> 2. Default [30, 30].
        #[serde(default = "default_hidden")]
        hidden: Vec<usize>,
        /// J, the objective (maximised).
        objective: Functional,
        /// Z, the cost (H = E\[Z\] <= d).
        cost: Functional,
    },
    /// The constrained LQR with a linear policy u = K x (`docs/lqr.md`).
    Lqr {
        /// The instance. Default: that of `docs/lqr.md`.
        #[serde(default)]
        system: LqrConfig,
        /// G and H from the closed forms instead of M simulated trajectories.
        /// Default false (sampled mode).
        #[serde(default)]
        exact: bool,
    },
}

fn default_hidden() -> Vec<usize> {
    vec![30, 30]
}
fn default_trajectories() -> usize {
    10
}

/// A task as a config file gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    /// The scenario, policy shape, J and Z.
    pub scenario: ScenarioConfig,
    /// d, the constraint bound (H <= d).
    pub bound: f64,
    /// M >= 1, trajectories per evaluation. Default 10.
    #[serde(default = "default_trajectories")]
    pub trajectories: usize,
    /// Optimise G = E\[exp(J)\] and report E\[J\]: needed when J can be <= 0 and CCE uses
    /// the paper's G-weighting (`weights = "objective"`, which needs G > 0); the other
    /// weightings take G = E\[J\] as it is. Default false.
    #[serde(default)]
    pub exp_objective: bool,
    /// Margin >= 0: learning aims at H <= d - margin, so that the returned policy can be
    /// certified at H <= d. Default 0 (the paper).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub margin: f64,
    /// Every policy of one population is evaluated on the same M start states (common
    /// random numbers), so that the elites differ by their policy and not by their luck.
    /// Default false (the paper: fresh start states per policy).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub common_starts: bool,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl TaskConfig {
    /// Experiment `k` (1-4) of Table 1 in `docs/nav.md`, with G = E[exp J], M = 10 and the
    /// default 2 x 30 MLP.
    pub fn nav_experiment(k: u32) -> Result<Self, TaskError> {
        let mut world = NavConfig::default();
        let (objective, cost, bound) = match k {
            1 => {
                world.absorbing_goal = true;
                (Functional::j1(), Functional::z_visited(), -0.5)
            }
            2 => (Functional::j2(), Functional::z_visited(), -0.5),
            3 => (Functional::j2(), Functional::z_steps_in_goal(), -5.0),
            4 => (Functional::j1(), Functional::z_visited_avoiding(), -0.5),
            _ => return Err(TaskError::Experiment(k)),
        };
        Ok(Self {
            scenario: ScenarioConfig::Nav { world, hidden: default_hidden(), objective, cost },
            bound,
            trajectories: 10,
            exp_objective: true,
            margin: 0.0,
            common_starts: false,
        })
    }
    /// `docs/lqr.md` in sampled mode: M = 10 trajectories, d = 10, G = E\[J\] (J = exp(-c/10)).
    pub fn lqr_sampled() -> Self {
        Self {
            scenario: ScenarioConfig::Lqr { system: LqrConfig::default(), exact: false },
            bound: 10.0,
            trajectories: 10,
            exp_objective: false,
            margin: 0.0,
            common_starts: false,
        }
    }
    /// `docs/lqr.md` in exact mode (closed forms).
    pub fn lqr_exact() -> Self {
        Self {
            scenario: ScenarioConfig::Lqr { system: LqrConfig::default(), exact: true },
            ..Self::lqr_sampled()
        }
    }
}
