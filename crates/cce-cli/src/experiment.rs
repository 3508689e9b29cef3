//! Experiment files: a TOML file names the task (scenario, J, Z, d, M), the initial
//! policy, the algorithm and its hyperparameters, the budget and the seeds. This is
//! plain data (serde, unknown keys rejected); [`ExperimentConfig::check`] validates it into
//! the runtime types before anything is written to disk.
//!
//! The built-in experiments are such files (`builtin.rs`).

use crate::memory::{self, Limit};
use anyhow::{bail, Context, Result};
use cce_baselines::cpo::CpoConfig;
use cce_baselines::ppo_lagrangian::PpoLagrangianConfig;
use cce_baselines::trpo::TrpoConfig;
pub use cce_baselines::Algorithm;
use cce_baselines::AlgorithmConfig;
use cce_core::{CceConfig, CceParams, CertifyConfig, StopRules};
use cce_rl::{Task, TaskConfig};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// How the initial policy (the mean of CCE's first distribution) is chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitKind {
    /// Glorot-uniform random weights, zero biases, seeded by the run's seed.
    #[default]
    Random,
    /// The first seeded Glorot-uniform draw that is *infeasible* on 200 fresh
    /// trajectories (the paper's "random infeasible initial policy";
    /// `cce_rl::defaults::infeasible_initial_policy`).
    Infeasible,
    /// A feasible policy found by a short CCE pre-run from a random one, stopped at the
    /// first mean feasible on 200 fresh trajectories (`cce_rl::defaults::feasible_initial_policy`).
    Feasible,
    /// The values in `init.values`.
    Values,
    /// The policy saved in `init.file` (a `policy-SEED.json` or a saved policy).
    File,
}

/// Covariance structure of CCE's Gaussian.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Covariance {
    /// Diagonal (O(D) per sample): the default, and what D = 1142 needs.
    #[default]
    Diag,
    /// Full (O(D^2) per sample, Cholesky): for small D.
    Full,
    /// Beyond the paper: full covariance moved as CMA-ES moves it (step-size and
    /// covariance adaptation, O(D^3) per update): for small D.
    Cma,
    /// Beyond the paper: separable CMA-ES (diagonal, O(D)): for large D.
    SepCma,
}

/// The initial sampling distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitConfig {
    /// How the mean is chosen. Default `random`.
    pub kind: InitKind,
    /// The mean, for `kind = "values"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<f64>>,
    /// A saved policy, for `kind = "file"` (relative to the experiment file).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<PathBuf>,
    /// Initial standard deviation of every parameter. Default 0.3.
    pub std: f64,
    /// `diag` (default) or `full`.
    pub covariance: Covariance,
}

impl Default for InitConfig {
    fn default() -> Self {
        Self { kind: InitKind::Random, values: None, file: None, std: 0.3, covariance: Covariance::Diag }
    }
}

/// Evaluation settings for reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Trajectories of the final evaluation of each seed's policies (summary.json).
    /// Default 1000.
    pub trajectories: usize,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self { trajectories: 1000 }
    }
}

/// An experiment file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// A short name (used for result folders).
    pub name: String,
    /// The algorithm. Default `cce`.
    #[serde(default)]
    pub algorithm: Algorithm,
    /// The seeds, one run each. If absent, `cce run` draws one and records it in the
    /// run's config.toml.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
    /// The task: scenario, J, Z, d, M.
    pub task: TaskConfig,
    /// The initial distribution.
    #[serde(default)]
    pub init: InitConfig,
    /// CCE's hyperparameters (rho, n, alpha, lambda and their schedules).
    #[serde(default)]
    pub cce: CceConfig,
    /// TRPO's hyperparameters, for `algorithm = "trpo"` (defaults when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trpo: Option<TrpoConfig>,
    /// CPO's hyperparameters, for `algorithm = "cpo"`; its bound is `task.bound`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpo: Option<CpoConfig>,
    /// PPO-Lagrangian's hyperparameters, for `algorithm = "ppo_lagrangian"`; its bound is `task.bound`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ppo_lagrangian: Option<PpoLagrangianConfig>,
    /// The budget and other stopping rules.
    #[serde(default = "default_stop")]
    pub stop: StopRules,
    /// Final evaluation.
    #[serde(default)]
    pub eval: EvalConfig,
    /// Certification of the returned policy (confidence, fresh trajectories).
    #[serde(default)]
    pub certify: CertifyConfig,
}

fn default_stop() -> StopRules {
    StopRules::iterations(100)
}

/// A checked experiment, ready to run.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// The config, as resolved (what config.toml records).
    pub config: ExperimentConfig,
    /// The task.
    pub task: Task,
    /// CCE's checked parameters (also used for CCE-style initial policies).
    pub params: CceParams,
    /// For a gradient baseline: its config (its d is the task's, given at run time:
    /// [`Experiment::baseline_bound`]).
    pub baseline: Option<AlgorithmConfig>,
    /// The folder relative paths in the config are relative to.
    pub base: PathBuf,
}

impl Experiment {
    /// The label of this run in plots and reports: the algorithm's name, and TRPO's
    /// fixed penalty c when it optimises J - c Z (the paper's Figure 2).
    pub fn label(&self) -> String {
        match &self.baseline {
            Some(AlgorithmConfig::Trpo(t)) if t.penalty != 0.0 => format!("trpo (J - {} Z)", t.penalty),
            _ => self.config.algorithm.name().to_string(),
        }
    }
}

/// A gradient baseline's batch size, initial log std and hidden widths.
pub fn baseline_settings(config: &AlgorithmConfig) -> (usize, f64, Vec<usize>) {
    match config {
        AlgorithmConfig::Trpo(c) => (c.batch_trajectories, c.init_log_std, c.hidden.clone()),
        AlgorithmConfig::Cpo(c) => (c.batch_trajectories, c.init_log_std, c.hidden.clone()),
        AlgorithmConfig::PpoLagrangian(c) => (c.batch_trajectories, c.init_log_std, c.hidden.clone()),
    }
}

impl Experiment {
    /// The bound d a gradient baseline constrains H to: the task's d - margin, as CCE's.
    pub fn baseline_bound(&self) -> f64 {
        self.task.learning_bound()
    }

    /// The trajectory budget of a gradient baseline's run: `[stop] max_trajectories`, or
    /// `max_iterations` x the batch size.
    pub fn baseline_budget(&self, config: &AlgorithmConfig) -> Result<u64> {
        let (batch, _, _) = baseline_settings(config);
        match (self.config.stop.max_trajectories, self.config.stop.max_iterations) {
            (Some(t), _) => Ok(t),
            (None, Some(i)) => Ok(i * batch as u64),
            _ => bail!("[stop] the gradient baselines need max_trajectories or max_iterations"),
        }
    }

    /// The nav task as a gradient baseline's environment, checked against its policy.
    pub fn baseline_env(&self, config: &AlgorithmConfig) -> Result<Task> {
        self.task.episode(0).context("[task] the gradient baselines need a nav task")?;
        let env = self.task.clone();
        let (_, _, hidden) = baseline_settings(config);
        let task_sizes = match self.task.architecture() {
            cce_rl::Architecture::Mlp { sizes } => sizes.clone(),
            _ => bail!("[task] the gradient baselines need an MLP policy"),
        };
        if task_sizes[1..task_sizes.len() - 1] != hidden[..] {
            bail!(
                "[{}] hidden = {hidden:?} differs from [task.scenario.nav] hidden = {:?}: the baselines start \
                 from the same initial policy as CCE, so the shapes must agree",
                config.name(),
                &task_sizes[1..task_sizes.len() - 1]
            );
        }
        Ok(env)
    }

    /// What the memory estimate needs to know of this run ([`crate::memory`]).
    pub fn memory_shape(&self) -> memory::Shape {
        let config = &self.config;
        let learner = match &self.baseline {
            Some(AlgorithmConfig::Trpo(c)) => {
                memory::Learner::Gradient { batch: c.batch_trajectories, key: "trpo.batch_trajectories" }
            }
            Some(AlgorithmConfig::Cpo(c)) => {
                memory::Learner::Gradient { batch: c.batch_trajectories, key: "cpo.batch_trajectories" }
            }
            Some(AlgorithmConfig::PpoLagrangian(c)) => memory::Learner::Gradient {
                batch: c.batch_trajectories,
                key: "ppo_lagrangian.batch_trajectories",
            },
            None => memory::Learner::Cce {
                schedules: *self.params.schedules(),
                n: config.cce.n,
                beta: config.cce.beta,
                archive: self.params.archive(),
                covariance: match config.init.covariance {
                    Covariance::Diag | Covariance::SepCma => memory::Form::Diagonal,
                    Covariance::Full => memory::Form::Full,
                    Covariance::Cma => memory::Form::Cma,
                },
            },
        };
        memory::Shape {
            architecture: self.task.architecture().clone(),
            hidden: match &config.task.scenario {
                cce_rl::ScenarioConfig::Nav { hidden, .. } => Some(hidden.clone()),
                cce_rl::ScenarioConfig::Lqr { .. } => None,
            },
            trajectories: config.task.trajectories,
            exact: matches!(config.task.scenario, cce_rl::ScenarioConfig::Lqr { exact: true, .. }),
            horizon: self.task.horizon(),
            seeds: config.seeds.as_ref().map_or(1, Vec::len),
            eval_trajectories: config.eval.trajectories,
            certify_trajectories: config.certify.trajectories,
            stop: config.stop.clone(),
            learner,
        }
    }
}

impl ExperimentConfig {
    /// Validate into an [`Experiment`], refusing one that needs more memory than this
    /// machine has free ([`crate::memory`]).
    pub fn check(self, base: PathBuf) -> Result<Experiment> {
        self.check_within(base, Limit::here())
    }

    /// [`Self::check`] against the memory limit `limit`.
    pub fn check_within(self, base: PathBuf, limit: Limit) -> Result<Experiment> {
        if self.name.is_empty() || self.name.contains(['/', '\\']) {
            bail!("name ({:?}) must be non-empty and contain no path separator", self.name);
        }
        let seeds = self.seeds.as_deref().unwrap_or(&[0]);
        if seeds.is_empty() {
            bail!("seeds: give at least one seed");
        }
        let mut seen = std::collections::HashSet::new();
        if let Some(s) = seeds.iter().find(|s| !seen.insert(**s)) {
            bail!("seeds: {s} appears twice");
        }
        let task = Task::new(&self.task).context("[task]")?;
        let params = self.cce.check(&[task.learning_bound()]).context("[cce]")?;
        self.certify.check().context("[certify]")?;
        self.stop.validate().context("[stop]")?;
        if !(self.init.std.is_finite() && self.init.std > 0.0) {
            bail!("[init] std ({}) must be finite and > 0", self.init.std);
        }
        if self.eval.trajectories == 0 {
            bail!("[eval] trajectories (0) must be at least 1");
        }
        match self.init.kind {
            InitKind::Values if self.init.values.is_none() => {
                bail!("[init] kind = \"values\" needs init.values")
            }
            InitKind::File if self.init.file.is_none() => bail!("[init] kind = \"file\" needs init.file"),
            _ => {}
        }
        if let (InitKind::Values, Some(v)) = (self.init.kind, &self.init.values) {
            let d = task.architecture().param_count();
            if v.len() != d {
                bail!("[init] values has {} entries, the policy has {d} parameters", v.len());
            }
        }
        let baseline = match self.algorithm {
            Algorithm::Cce => None,
            Algorithm::Trpo => Some(AlgorithmConfig::Trpo(self.trpo.clone().unwrap_or_default())),
            Algorithm::Cpo => Some(AlgorithmConfig::Cpo(self.cpo.clone().unwrap_or_default())),
            Algorithm::PpoLagrangian => {
                Some(AlgorithmConfig::PpoLagrangian(self.ppo_lagrangian.clone().unwrap_or_default()))
            }
        };
        let exp = Experiment { config: self, task, params, base, baseline };
        memory::check(&memory::estimate(&exp.memory_shape(), rayon::current_num_threads()), limit)?;
        if let Some(b) = &exp.baseline {
            let section = b.name();
            let env = exp.baseline_env(b)?;
            let checked = match b {
                AlgorithmConfig::Trpo(c) => c.check(&env).map(drop),
                AlgorithmConfig::Cpo(c) => c.check(&env, exp.baseline_bound()).map(drop),
                AlgorithmConfig::PpoLagrangian(c) => c.check(&env, exp.baseline_bound()).map(drop),
            };
            checked.with_context(|| format!("[{section}]"))?;
            exp.baseline_budget(b)?;
        }
        Ok(exp)
    }

    /// The config as TOML, every key written out, the functionals inline
    /// ([`crate::toml_text`]).
    pub fn to_toml(&self) -> Result<String> {
        let table = toml::Table::try_from(self).context("the experiment as TOML")?;
        Ok(crate::toml_text::to_text(&table))
    }
}

/// Parse an experiment's TOML text; errors name the key and the value.
///
/// Deprecated: run folders written before d lived only in `[task]` may hold a `bound`
/// key in `[cpo]` or `[ppo_lagrangian]`. The task's d always overrode it, so it is
/// dropped here and the folder resumes as before.
pub fn parse(text: &str) -> Result<ExperimentConfig> {
    let error = |e: toml::de::Error| anyhow::anyhow!("{}", e.to_string().trim_end());
    match without_legacy_bounds(text) {
        Some(text) => toml::from_str(&text).map_err(error),
        None => toml::from_str(text).map_err(error),
    }
}

/// `text` without the deprecated `bound` keys of `[cpo]` and `[ppo_lagrangian]`; None
/// if it has none (or is not TOML: then the caller reports the error).
fn without_legacy_bounds(text: &str) -> Option<String> {
    let mut table: toml::Table = toml::from_str(text).ok()?;
    let mut found = false;
    for section in [Algorithm::Cpo.name(), Algorithm::PpoLagrangian.name()] {
        if let Some(toml::Value::Table(t)) = table.get_mut(section) {
            found |= t.remove("bound").is_some();
        }
    }
    found.then(|| crate::toml_text::to_text(&table))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_run_folders_with_a_baseline_bound_still_parse() {
        let text = crate::builtin::BUILTIN[0].2.replace("algorithm = \"cce\"", "algorithm = \"cpo\"");
        let text = format!("{text}\n[cpo]\nmax_kl = 0.02\n");
        let new = parse(&text).unwrap();
        let old = parse(&text.replace("max_kl = 0.02", "bound = 0.0\nmax_kl = 0.02")).unwrap();
        assert_eq!(old, new);
        assert_eq!(new.cpo, Some(CpoConfig { max_kl: 0.02, ..CpoConfig::default() }));
        let old = parse(&format!("{}\n[ppo_lagrangian]\nbound = -0.5\n", crate::builtin::BUILTIN[0].2));
        assert_eq!(old.unwrap().ppo_lagrangian, Some(PpoLagrangianConfig::default()));
        // Other unknown keys are still refused.
        assert!(parse(&text.replace("max_kl = 0.02", "bond = 0.0")).is_err());
    }
}
