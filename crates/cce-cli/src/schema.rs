//! The run folder's files, as types: `summary.json` ([`Summary`], one [`SeedSummary`]
//! per seed), `policy-SEED.json` ([`PolicyFile`]) and what a finished seed keeps
//! ([`SeedResult`]); `curves.csv` rows are [`CurveRow`], `checkpoint.json` is
//! `checkpoint.rs`. Every algorithm writes the same files.
//!
//! | file | what |
//! |---|---|
//! | `config.toml` | the resolved experiment, seeds included (enough to rerun it) |
//! | `curves.csv` | one row per seed and iteration ([`CurveRow`]) |
//! | `summary.json` | per seed: the returned policy, its certificate, estimates, budget, stop reasons |
//! | `policy-SEED.json` | the returned policy, the final mean and the best feasible sample |
//! | `checkpoint.json` | the state to resume from (`cce resume DIR`) |

use crate::curves::{curves_csv, CurveRow};
use crate::experiment::Experiment;
use crate::files::{write_atomic, write_json};
use anyhow::{Context, Result};
use cce_baselines::GaussianMlp;
use cce_core::{Certificate, Estimate, StopReason};
use cce_rl::SavedPolicy;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A policy's E\[J\] and H, estimated on fresh start states, with standard errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyEstimate {
    /// E\[J\] (for lqr: E[exp(-c/10)] = G).
    pub objective: f64,
    /// Its standard error (0 in closed-form mode).
    pub objective_se: f64,
    /// H = E\[Z\].
    pub constraint: f64,
    /// Its standard error.
    pub constraint_se: f64,
    /// H <= d.
    pub feasible: bool,
    /// Trajectories of the estimate (0 in closed-form mode).
    pub trajectories: usize,
}

impl PolicyEstimate {
    /// The estimate from per-trajectory J and Z.
    pub fn from_returns(j: &[f64], z: &[f64], bound: f64) -> Self {
        let (objective, constraint) = (Estimate::of(j), Estimate::of(z));
        Self {
            objective: objective.mean,
            objective_se: objective.se,
            constraint: constraint.mean,
            constraint_se: constraint.se,
            feasible: constraint.mean <= bound,
            trajectories: z.len(),
        }
    }
}

/// The curve's last point, as `curves.csv` has it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LastIteration {
    /// The iteration.
    pub iteration: u64,
    /// E\[J\] of the mean policy (M trajectories).
    pub objective: f64,
    /// Its H.
    pub constraint: f64,
    /// H <= d.
    pub feasible: bool,
}

/// The policy a seed returns, as `summary.json` states it (flattened into the seed's
/// entry).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Returned {
    /// The returned policy's E\[J\] on the certification trajectories (without a
    /// certificate, as in the exact lqr mode: the final mean's, as `final_evaluation`).
    pub objective: f64,
    /// The returned policy's H on the same trajectories.
    pub constraint: f64,
    /// The returned policy's point estimate H <= d.
    pub feasible: bool,
    /// The returned policy is certified: its upper confidence bound on H is <= d.
    pub certified: bool,
    /// The certification: candidates, bound, confidence, trajectories (None in the exact
    /// lqr mode, whose H is exact).
    pub certificate: Option<Certificate>,
    /// Trajectories simulated for certification, apart from the learning budget.
    pub certification_trajectories: u64,
}

impl Returned {
    /// From the certificate when there is one, else from `fallback` (the final mean's
    /// estimate).
    pub fn new(certificate: Option<Certificate>, fallback: &PolicyEstimate) -> Self {
        let (objective, constraint, certified, extra) = match &certificate {
            Some(c) => {
                let r = c.returned();
                (r.objective.mean, r.constraint.mean, c.certified, c.total_trajectories() as u64)
            }
            None => (fallback.objective, fallback.constraint, false, 0),
        };
        let feasible = certificate.as_ref().map_or(fallback.feasible, |c| constraint <= c.bound);
        Self { objective, constraint, feasible, certified, certificate, certification_trajectories: extra }
    }
}

/// What a finished seed counted, as its algorithm keeps it.
#[derive(Clone, Debug, PartialEq)]
pub struct Totals {
    /// Trajectories simulated for learning.
    pub trajectories: u64,
    /// Policies evaluated.
    pub evaluations: u64,
    /// Wall seconds of the seed's run.
    pub wall_seconds: f64,
    /// Trajectories simulated when the current policy was first feasible.
    pub trajectories_to_first_feasible: Option<u64>,
    /// Why the run stopped.
    pub stop_reasons: Vec<StopReason>,
}

/// One seed's entry of `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedSummary {
    /// The seed.
    pub seed: u64,
    /// The returned policy and its certificate.
    #[serde(flatten)]
    pub returned: Returned,
    /// The final mean policy on `eval.trajectories` fresh trajectories.
    pub final_evaluation: PolicyEstimate,
    /// The last row of `curves.csv` for this seed.
    pub last_iteration: LastIteration,
    /// The best feasible sample of the run, re-estimated like the mean (None if no
    /// sample was ever feasible).
    pub best_feasible: Option<PolicyEstimate>,
    /// The initial policy (the first distribution's mean), estimated the same way.
    pub initial: PolicyEstimate,
    /// Iterations run.
    pub iterations: u64,
    /// Trajectories simulated for learning.
    pub trajectories: u64,
    /// Policies evaluated.
    pub evaluations: u64,
    /// Wall seconds of the seed's run.
    pub wall_seconds: f64,
    /// Trajectories simulated when the mean policy was first feasible (null if never).
    pub trajectories_to_first_feasible: Option<u64>,
    /// Why the run stopped.
    pub stop_reasons: Vec<StopReason>,
}

impl SeedSummary {
    /// The entry of a seed whose curve is `rows` (the last row gives the iterations and
    /// `last_iteration`); every algorithm builds its entry here.
    pub fn new(
        seed: u64,
        returned: Returned,
        final_evaluation: PolicyEstimate,
        best_feasible: Option<PolicyEstimate>,
        initial: PolicyEstimate,
        rows: &[CurveRow],
        totals: Totals,
    ) -> Result<Self> {
        let last = rows.last().context("the run did no iteration")?;
        Ok(Self {
            seed,
            returned,
            final_evaluation,
            last_iteration: LastIteration {
                iteration: last.iteration,
                objective: last.objective,
                constraint: last.constraint,
                feasible: last.feasible,
            },
            best_feasible,
            initial,
            iterations: last.iteration,
            trajectories: totals.trajectories,
            evaluations: totals.evaluations,
            wall_seconds: totals.wall_seconds,
            trajectories_to_first_feasible: totals.trajectories_to_first_feasible,
            stop_reasons: totals.stop_reasons,
        })
    }
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The experiment's name.
    pub experiment: String,
    /// The algorithm.
    pub algorithm: String,
    /// The label in plots: the algorithm, with TRPO's penalty when it has one.
    pub label: String,
    /// The bound d.
    pub bound: f64,
    /// The conditions of Assumption 2b (paper) that the schedules do not meet.
    pub assumption_2b_unmet: Vec<String>,
    /// Per seed.
    pub seeds: Vec<SeedSummary>,
}

/// `policy-SEED.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyFile {
    /// The seed.
    pub seed: u64,
    /// The algorithm.
    pub algorithm: String,
    /// CCE: the returned policy (the certified candidate, see `certificate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub returned: Option<SavedPolicy>,
    /// The returned policy's certificate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub certificate: Option<Certificate>,
    /// CCE: the final distribution's mean (a deterministic policy).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean: Option<SavedPolicy>,
    /// Gradient baselines: the final Gaussian policy (its mean action is returned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gaussian: Option<GaussianPolicy>,
    /// The best feasible sample, if any.
    pub best_feasible: Option<SavedPolicy>,
}

/// A finished seed, as the checkpoint keeps it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedResult {
    /// Its summary entry.
    pub summary: SeedSummary,
    /// Its curve rows.
    pub rows: Vec<CurveRow>,
    /// Its policies.
    pub policy: PolicyFile,
}

/// A Gaussian MLP policy as saved in `policy-SEED.json` (layout: each layer's W
/// row-major (out x in), then b, then the log std per action).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaussianPolicy {
    /// Layer sizes, input first.
    pub sizes: Vec<usize>,
    /// The flat parameters.
    pub params: Vec<f64>,
}

impl GaussianPolicy {
    /// The policy.
    pub fn build(&self) -> Result<GaussianMlp> {
        GaussianMlp::new(self.sizes.clone(), self.params.clone()).map_err(anyhow::Error::new)
    }
}

/// Read a saved policy: a `policy-SEED.json` (the policy it returns, else its mean) or a
/// bare saved policy.
pub fn read_policy(path: &Path) -> Result<SavedPolicy> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    if let Ok(file) = serde_json::from_str::<PolicyFile>(&text) {
        return file.returned.or(file.mean).with_context(|| {
            format!(
                "{}: a {} policy (Gaussian), not a deterministic CCE policy",
                path.display(),
                file.algorithm
            )
        });
    }
    SavedPolicy::from_json(&text).with_context(|| format!("{}: not a saved policy", path.display()))
}

/// Write curves.csv, summary.json and policy-SEED.json.
pub fn write_results(exp: &Experiment, dir: &Path, results: &[SeedResult]) -> Result<()> {
    let rows: Vec<CurveRow> = results.iter().flat_map(|r| r.rows.iter().cloned()).collect();
    write_atomic(&dir.join("curves.csv"), &curves_csv(&rows)?)?;
    for r in results {
        write_json(&dir.join(format!("policy-{}.json", r.summary.seed)), &r.policy)?;
    }
    let summary = Summary {
        experiment: exp.config.name.clone(),
        algorithm: exp.config.algorithm.name().to_string(),
        bound: exp.task.bound(),
        label: exp.label(),
        assumption_2b_unmet: if exp.baseline.is_none() {
            exp.params.schedules().assumption_2b()
        } else {
            Vec::new()
        },
        seeds: results.iter().map(|r| r.summary.clone()).collect(),
    };
    write_json(&dir.join("summary.json"), &summary)
}
