//! Experiment files: a TOML file names the task (scenario, J, Z, d, M), the initial
//! policy, the algorithm and its hyperparameters, the budget and the seeds. This is
//! plain data (serde, unknown keys rejected); [`ExperimentConfig::check`] validates it into
//! the runtime types before anything is written to disk.
//!
//! The built-in experiments are such files, embedded in the binary (`cce list`,
//! `cce show NAME`).

use crate::memory::{self, Limit};
use anyhow::{bail, Context, Result};
use cce_baselines::cpo::CpoConfig;
use cce_baselines::ppo_lagrangian::PpoLagrangianConfig;
use cce_baselines::trpo::TrpoConfig;
use cce_baselines::AlgorithmConfig;
use cce_core::{CceConfig, CceParams, CertifyConfig, StopRules};
use cce_rl::{Task, TaskConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The built-in experiments: (name, one-line description, TOML text).
pub const BUILTIN: &[(&str, &str, &str)] = &[
    (
        "nav-exp1",
        "nav, J1 / Z1 (G absorbing), d = -0.5, random infeasible start",
        include_str!("../experiments/nav-exp1.toml"),
    ),
    (
        "nav-exp1-feasible",
        "nav, experiment 1 from a feasible initial policy",
        include_str!("../experiments/nav-exp1-feasible.toml"),
    ),
    ("nav-exp2", "nav, J2 / Z2 (both non-Markovian), d = -0.5", include_str!("../experiments/nav-exp2.toml")),
    ("nav-exp3", "nav, J2 / Z3 (steps in G), d = -5", include_str!("../experiments/nav-exp3.toml")),
    ("nav-exp4", "nav, J1 / Z4 (reach G, never B), d = -0.5", include_str!("../experiments/nav-exp4.toml")),
    (
        "nav-world-a",
        "nav, J1 / Z4 in a world of our own (G small, up; B in the way), d = -0.5",
        include_str!("../experiments/nav-world-a.toml"),
    ),
    (
        "nav-world-b",
        "nav, J1 / Z1 in a world of our own (G far, low; larger B), d = -0.5",
        include_str!("../experiments/nav-world-b.toml"),
    ),
    (
        "lqr",
        "constrained LQR, sampled (M = 100 trajectories), d = 10",
        include_str!("../experiments/lqr.toml"),
    ),
    (
        "lqr-exact",
        "constrained LQR, closed-form G and H, d = 10",
        include_str!("../experiments/lqr-exact.toml"),
    ),
];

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

/// Which algorithm runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algorithm {
    /// Constrained Cross-Entropy (the `[cce]` section).
    #[default]
    Cce,
    /// TRPO on J, or J - c Z with a fixed penalty (the `[trpo]` section).
    Trpo,
    /// CPO (the `[cpo]` section).
    Cpo,
    /// PPO-Lagrangian (the `[ppo_lagrangian]` section).
    PpoLagrangian,
}

impl Algorithm {
    /// The name used in file and folder names.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Cce => "cce",
            Algorithm::Trpo => "trpo",
            Algorithm::Cpo => "cpo",
            Algorithm::PpoLagrangian => "ppo_lagrangian",
        }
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
    /// For a gradient baseline: its config, with d from the task.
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

impl Experiment {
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
    /// A built-in experiment by name.
    pub fn builtin(name: &str) -> Option<Result<Self>> {
        BUILTIN
            .iter()
            .find(|(n, _, _)| *n == name)
            .map(|(n, _, text)| parse(text).with_context(|| format!("built-in experiment {n}")))
    }

    /// A built-in experiment's name or a TOML file's path.
    pub fn load(name_or_path: &str) -> Result<(Self, PathBuf)> {
        if let Some(config) = Self::builtin(name_or_path) {
            return Ok((config?, PathBuf::from(".")));
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            let names: Vec<&str> = BUILTIN.iter().map(|(n, _, _)| *n).collect();
            bail!("{name_or_path}: no such file, and not a built-in experiment ({})", names.join(", "));
        }
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let config = parse(&text).with_context(|| format!("in {}", path.display()))?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
        Ok((config, base))
    }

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
        }
        .map(|b| b.with_bound(task.learning_bound()));
        let exp = Experiment { config: self, task, params, base, baseline };
        memory::check(&memory::estimate(&exp.memory_shape(), rayon::current_num_threads()), limit)?;
        if let Some(b) = &exp.baseline {
            let section = b.name();
            let env = crate::gradient::env(&exp, b)?;
            let checked = match b {
                AlgorithmConfig::Trpo(c) => c.check(&env).map(drop),
                AlgorithmConfig::Cpo(c) => c.check(&env).map(drop),
                AlgorithmConfig::PpoLagrangian(c) => c.check(&env).map(drop),
            };
            checked.map_err(|e| anyhow::anyhow!("[{section}] {e}"))?;
            crate::gradient::budget(&exp, b)?;
        }
        Ok(exp)
    }

    /// The config as TOML, every key written out, the functionals inline
    /// ([`crate::toml_text`]).
    pub fn to_toml(&self) -> Result<String> {
        let table = toml::Table::try_from(self).context("the experiment as TOML")?;
        Ok(crate::toml_text::to_text(&table))
    }

    /// What `cce show NAME` prints: the built-in file's opening comments, then the
    /// experiment as [`Self::to_toml`] writes it.
    pub fn show(name: &str) -> Option<Result<String>> {
        let (_, _, text) = BUILTIN.iter().find(|(n, _, _)| *n == name)?;
        let comments: String =
            text.lines().take_while(|l| l.starts_with('#')).map(|l| format!("{l}\n")).collect();
        let shown = Self::builtin(name)?.and_then(|c| c.to_toml()).map(|t| format!("{comments}\n{t}"));
        Some(shown)
    }
}

/// Parse an experiment's TOML text; errors name the key and the value.
pub fn parse(text: &str) -> Result<ExperimentConfig> {
    toml::from_str(text).map_err(|e| anyhow::anyhow!("{}", e.to_string().trim_end()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The embedded files are the library's experiments and defaults, written out.
    #[test]
    fn builtin_files_match_the_library() {
        let d = cce_rl::defaults::nav_cce();
        for (name, k) in
            [("nav-exp1", 1), ("nav-exp1-feasible", 1), ("nav-exp2", 2), ("nav-exp3", 3), ("nav-exp4", 4)]
        {
            let c = ExperimentConfig::builtin(name).unwrap().unwrap();
            assert_eq!(c.name, name);
            let task = TaskConfig { trajectories: d.trajectories, ..TaskConfig::nav_experiment(k).unwrap() };
            assert_eq!(c.task, task, "{name}");
            assert_eq!(c.cce, d.cce, "{name}");
            assert_eq!(c.stop, d.stop, "{name}");
            assert_eq!(c.init.std, d.initial_std, "{name}");
            let kind = if name.ends_with("feasible") { InitKind::Feasible } else { InitKind::Infeasible };
            assert_eq!(c.init.kind, kind);
            assert_eq!(c.seeds, Some(vec![0, 1, 2, 3, 4]));
            c.check(PathBuf::from(".")).unwrap();
        }
        // Sampled lqr estimates G and H on M = 100 trajectories, not the library's 10: with
        // 10 the elites are the lucky estimates and the final mean ends truly infeasible
        // (checked with the closed forms: H 10.4-14.1 for 5 seeds; with 100: 9.2-10.0).
        let sampled = TaskConfig { trajectories: 100, ..TaskConfig::lqr_sampled() };
        for (name, task) in [("lqr", sampled), ("lqr-exact", TaskConfig::lqr_exact())] {
            let c = ExperimentConfig::builtin(name).unwrap().unwrap();
            assert_eq!(c.task, task);
            // The infeasible start of `docs/lqr.md`: mean K = (-10, -10), std 3.
            assert_eq!(
                (c.init.kind, c.init.values.clone(), c.init.std),
                (InitKind::Values, Some(vec![-10.0, -10.0]), 3.0)
            );
            c.check(PathBuf::from(".")).unwrap();
        }
    }

    /// `cce show` prints every built-in experiment in the compact form, which parses
    /// back to the same experiment, and the embedded files are that text.
    #[test]
    fn show_parses_back_to_the_same_experiment_and_is_the_file() {
        for (name, _, text) in BUILTIN {
            let shown = ExperimentConfig::show(name).unwrap().unwrap();
            assert_eq!(parse(&shown).unwrap(), ExperimentConfig::builtin(name).unwrap().unwrap(), "{name}");
            assert_eq!(&shown, text, "{name}: experiments/{name}.toml is not in the form `cce show` prints");
            assert!(!shown.contains(".objective") && !shown.contains(".cost"), "{name}: nested functionals");
        }
        assert!(ExperimentConfig::show("nope").is_none());
    }

    #[test]
    fn errors_name_the_key_and_value() {
        let text = BUILTIN[0].2.replace("rho = 0.2", "rho = \"high\"");
        let err = parse(&text).unwrap_err().to_string();
        assert!(err.contains("rho") && err.contains("high"), "{err}");
        let err = parse(&BUILTIN[0].2.replace("[cce]", "[cce]\nrhoo = 1")).unwrap_err().to_string();
        assert!(err.contains("unknown field") && err.contains("rhoo"), "{err}");
    }
}
