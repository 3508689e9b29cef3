//! `cce run` and `cce resume`: run an experiment's seeds one after the other, record one
//! curve row per iteration, checkpoint, and write the run folder:
//!
//! | file | what |
//! |---|---|
//! | `config.toml` | the resolved experiment, seeds included (enough to rerun it) |
//! | `curves.csv` | one row per seed and iteration ([`CurveRow`]) |
//! | `summary.json` | per seed: final objective and constraint, feasibility, budget, stop reasons |
//! | `policy-SEED.json` | the final mean policy and the best feasible policy |
//! | `checkpoint.json` | the state to resume from (`cce resume DIR`) |
//!
//! Files are written atomically. The results files are written when every seed is done;
//! until then the folder holds `config.toml` and `checkpoint.json`. A resumed run
//! produces the same numbers as an uninterrupted one (only wall times differ), because
//! every random stream is named by (seed, purpose, iteration, index).

use crate::curves::{curves_csv, CurveRow};
use crate::experiment::{Covariance, Experiment, InitKind};
use crate::files::{read_json, write_atomic, write_json};
use crate::gradient::GaussianPolicy;
use anyhow::{bail, Context, Result};
use cce_core::rng::{derive_seed, Purpose};
use cce_core::{
    BoxError, Branch, Cce, Certificate, CmaGaussian, DiagGaussian, Estimate, Executor, ExpFamily,
    FullGaussian, IterationReport, Observer, Problem, RunState, SepCmaGaussian, StopReason,
};
use cce_rl::{SavedPolicy, ScenarioConfig, Task};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::io::IsTerminal;
use std::path::Path;

/// Stream indices (`a` of `Purpose::User`) of the CLI's own randomness.
const INIT_STREAM: u64 = cce_core::streams::CLI_INIT;
const FINAL_EVAL_STREAM: u64 = cce_core::streams::FINAL_EVALUATION;

/// How a run behaves, beyond the experiment.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// No progress bar or per-seed lines.
    pub quiet: bool,
    /// Write `checkpoint.json` every K iterations (and after every seed).
    pub checkpoint_every: Option<u64>,
}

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

#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct Checkpoint<D: ExpFamily> {
    completed: Vec<SeedResult>,
    current: Option<Current<D>>,
}

#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct Current<D: ExpFamily> {
    seed: u64,
    initial: PolicyEstimate,
    state: RunState<D>,
    rows: Vec<CurveRow>,
}

/// The checkpoint as written mid-seed, borrowing what it saves.
#[derive(Serialize)]
#[serde(bound = "")]
struct CheckpointRef<'a, D: ExpFamily> {
    completed: &'a [SeedResult],
    current: Option<CurrentRef<'a, D>>,
}

#[derive(Serialize)]
#[serde(bound = "")]
struct CurrentRef<'a, D: ExpFamily> {
    seed: u64,
    initial: &'a PolicyEstimate,
    state: &'a RunState<D>,
    rows: &'a [CurveRow],
}

/// Run (or continue) every seed of `exp` in `dir`, then write the results files.
/// Returns the per-seed results in the order of the experiment's seeds.
pub fn run_in(exp: &Experiment, dir: &Path, options: &RunOptions) -> Result<Vec<SeedResult>> {
    let d = exp.task.architecture().param_count();
    let results = match exp.config.init.covariance {
        Covariance::Diag => run_seeds(exp, dir, options, DiagGaussian::isotropic)?,
        Covariance::Full => {
            run_seeds(exp, dir, options, |mean, std| FullGaussian::from_std(mean, &vec![std; d]))?
        }
        Covariance::Cma => {
            run_seeds(exp, dir, options, |mean, std| CmaGaussian::from_std(mean, &vec![std; d]))?
        }
        Covariance::SepCma => {
            run_seeds(exp, dir, options, |mean, std| SepCmaGaussian::from_std(mean, &vec![std; d]))?
        }
    };
    write_results(exp, dir, &results)?;
    Ok(results)
}

fn run_seeds<D: ExpFamily>(
    exp: &Experiment,
    dir: &Path,
    options: &RunOptions,
    make: impl Fn(Vec<f64>, f64) -> Result<D, cce_core::DistributionError>,
) -> Result<Vec<SeedResult>> {
    let path = dir.join("checkpoint.json");
    let mut checkpoint: Checkpoint<D> = if path.exists() {
        read_json(&path).context("the checkpoint does not match this experiment's distribution")?
    } else {
        Checkpoint { completed: Vec::new(), current: None }
    };
    let seeds = exp.config.seeds.clone().unwrap_or_default();
    for &seed in &seeds {
        if checkpoint.completed.iter().any(|r| r.summary.seed == seed) {
            continue;
        }
        let current = checkpoint.current.take().filter(|c| c.seed == seed);
        let result = match &exp.baseline {
            Some(baseline) => run_baseline_seed(exp, baseline, seed, options)?,
            None => run_seed(exp, seed, current, &make, &checkpoint.completed, &path, options)?,
        };
        if !options.quiet {
            report_seed(exp, &result.summary);
        }
        checkpoint.completed.push(result);
        write_json(&path, &CheckpointRef::<D> { completed: &checkpoint.completed, current: None })?;
    }
    let mut results = Vec::new();
    for seed in seeds {
        let Some(r) = checkpoint.completed.iter().find(|r| r.summary.seed == seed) else {
            bail!("seed {seed} missing from the checkpoint");
        };
        results.push(r.clone());
    }
    Ok(results)
}

fn report_seed(exp: &Experiment, s: &SeedSummary) {
    let first =
        s.trajectories_to_first_feasible.map_or("never".to_string(), |t| format!("after {t} trajectories"));
    let (objective_se, constraint_se, verdict) = match &s.returned.certificate {
        Some(c) => (c.returned().objective.se, c.returned().constraint.se, c.statement()),
        None => (
            s.final_evaluation.objective_se,
            s.final_evaluation.constraint_se,
            format!(
                "{} (exact H, no certificate needed)",
                if s.returned.feasible { "feasible" } else { "INFEASIBLE" }
            ),
        ),
    };
    eprintln!(
        "{} seed {}: E[J] = {:.3} ± {objective_se:.3}, H = {:.3} ± {constraint_se:.3} (d = {}); {verdict}; \
         mean first feasible {first}; {} iterations, {} learning + {} certification trajectories, {:.1} s",
        exp.config.name,
        s.seed,
        s.returned.objective,
        s.returned.constraint,
        exp.task.bound(),
        s.iterations,
        s.trajectories,
        s.returned.certification_trajectories,
        s.wall_seconds
    );
}

fn run_seed<D: ExpFamily>(
    exp: &Experiment,
    seed: u64,
    current: Option<Current<D>>,
    make: &impl Fn(Vec<f64>, f64) -> Result<D, cce_core::DistributionError>,
    completed: &[SeedResult],
    checkpoint_path: &Path,
    options: &RunOptions,
) -> Result<SeedResult> {
    let task = &exp.task;
    let stop = exp.config.stop.clone();
    let (initial, executor, mut rows) = match current {
        Some(c) => (c.initial, Executor::resume(task, exp.params.clone(), c.state, stop)?, c.rows),
        None => {
            let mean = initial_policy(exp, seed)?;
            let initial = estimate(exp, &mean, derive_seed(seed, Purpose::User, FINAL_EVAL_STREAM, 0))?;
            let dist = make(mean, exp.config.init.std).context("[init]")?;
            (initial, Executor::new(task, Cce::new(exp.params.clone(), dist, seed), stop)?, Vec::new())
        }
    };
    let (progress, by_trajectories) = progress_bar(exp, seed, options);
    let recorder = Recorder {
        algorithm: exp.config.algorithm.name(),
        seed,
        by_trajectories,
        rows: &mut rows,
        progress: &progress,
        checkpoint: options.checkpoint_every.map(|every| (checkpoint_path, every, completed, &initial)),
    };
    let result = executor.observe(recorder).run().with_context(|| format!("seed {seed}"))?;
    progress.finish_and_clear();

    let state = &result.state;
    let mean = state.optimizer.distribution.mean().to_vec();
    let final_evaluation = estimate(exp, &mean, derive_seed(seed, Purpose::User, FINAL_EVAL_STREAM, 1))?;
    let best = state.optimizer.archive.first().map(|b| b.theta.clone());
    let best_feasible = match &best {
        Some(theta) => Some(estimate(exp, theta, derive_seed(seed, Purpose::User, FINAL_EVAL_STREAM, 2))?),
        None => None,
    };
    let candidates: Vec<&[f64]> = std::iter::once(mean.as_slice())
        .chain(state.optimizer.archive.iter().map(|b| b.theta.as_slice()))
        .collect();
    let certificate = crate::certify::cce(exp, &candidates, seed)?;
    let returned = certificate.as_ref().map(|c| candidates[c.chosen].to_vec());
    let last = rows.last().context("the run did no iteration")?;
    let summary = SeedSummary {
        seed,
        returned: Returned::new(certificate.clone(), &final_evaluation),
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
        trajectories: state.trajectories,
        evaluations: state.optimizer.evaluations,
        wall_seconds: state.wall_seconds,
        trajectories_to_first_feasible: state.first_feasible_trajectories,
        stop_reasons: result.stop_reasons.clone(),
    };
    let architecture = task.architecture().clone();
    let saved = |theta| SavedPolicy { architecture: architecture.clone(), theta };
    let policy = PolicyFile {
        seed,
        algorithm: exp.config.algorithm.name().to_string(),
        returned: returned.map(saved),
        certificate,
        mean: Some(saved(mean)),
        gaussian: None,
        best_feasible: best.map(saved),
    };
    Ok(SeedResult { summary, rows, policy })
}

/// The progress bar of a seed (hidden when quiet or not on a terminal), and whether it
/// counts trajectories (when the budget is in trajectories) rather than iterations.
fn run_baseline_seed(
    exp: &Experiment,
    baseline: &cce_baselines::AlgorithmConfig,
    seed: u64,
    options: &RunOptions,
) -> Result<SeedResult> {
    let theta0 = initial_policy(exp, seed)?;
    let label = format!("{} {} seed {seed}", exp.config.name, baseline.name());
    let progress = new_bar(&label, crate::gradient::budget(exp, baseline)?, "traj", options);
    let (summary, rows, gaussian) = crate::gradient::run_seed(exp, baseline, seed, theta0, &progress)?;
    progress.finish_and_clear();
    let policy = PolicyFile {
        seed,
        algorithm: baseline.name().to_string(),
        returned: None,
        certificate: summary.returned.certificate.clone(),
        mean: None,
        gaussian: Some(gaussian),
        best_feasible: None,
    };
    Ok(SeedResult { summary, rows, policy })
}

fn progress_bar(exp: &Experiment, seed: u64, options: &RunOptions) -> (ProgressBar, bool) {
    let stop = &exp.config.stop;
    let by_trajectories = stop.max_iterations.is_none() && stop.max_trajectories.is_some();
    let (len, unit) = match (stop.max_iterations, stop.max_trajectories) {
        (Some(n), _) => (n, "it"),
        (None, Some(t)) => (t, "traj"),
        _ => (0, "it"),
    };
    (new_bar(&format!("{} seed {seed}", exp.config.name), len, unit, options), by_trajectories)
}

/// A bar `LABEL [=====>   ] pos/len UNIT msg` (a spinner when `len` is 0), hidden when
/// quiet or when stderr is not a terminal.
fn new_bar(label: &str, len: u64, unit: &str, options: &RunOptions) -> ProgressBar {
    if options.quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = if len > 0 { ProgressBar::new(len) } else { ProgressBar::new_spinner() };
    let template = format!("{label} [{{bar:30}}] {{pos}}/{{len}} {unit} {{msg}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// The observer that records curve rows, moves the progress bar and checkpoints.
struct Recorder<'a> {
    algorithm: &'static str,
    seed: u64,
    by_trajectories: bool,
    rows: &'a mut Vec<CurveRow>,
    progress: &'a ProgressBar,
    checkpoint: Option<(&'a Path, u64, &'a [SeedResult], &'a PolicyEstimate)>,
}

impl<D: ExpFamily> Observer<D> for Recorder<'_> {
    fn observe(&mut self, report: &IterationReport, state: &RunState<D>) -> Result<(), BoxError> {
        let row = curve_row(self.algorithm, self.seed, report);
        self.progress.set_position(if self.by_trajectories {
            report.trajectories
        } else {
            report.tell.iteration
        });
        self.progress.set_message(format!(
            "feasible {:>3.0}% | mean E[J] {:.3} H {:.3}",
            100.0 * report.tell.feasible_fraction,
            row.objective,
            row.constraint
        ));
        self.rows.push(row);
        if let Some((path, every, completed, initial)) = self.checkpoint {
            if report.tell.iteration % every == 0 {
                let current = CurrentRef { seed: self.seed, initial, state, rows: self.rows };
                write_json(path, &CheckpointRef { completed, current: Some(current) })?;
            }
        }
        Ok(())
    }
}

fn curve_row(algorithm: &str, seed: u64, r: &IterationReport) -> CurveRow {
    CurveRow {
        algorithm: algorithm.to_string(),
        seed,
        iteration: r.tell.iteration,
        trajectories: r.trajectories,
        evaluations: r.evaluations,
        objective: r.mean.reported_objective(),
        constraint: r.mean.constraints[0],
        feasible: r.mean_feasible,
        feasible_fraction: Some(r.tell.feasible_fraction),
        best_feasible_objective: r.best_feasible.as_ref().map(|e| e.reported_objective()),
        max_std: r.tell.max_std,
        sampled_objective: None,
        sampled_constraint: None,
        population_objective: Some(r.tell.population_reported),
        population_constraint: r.tell.population_constraints.first().copied(),
        branch: Some(
            match r.tell.branch {
                Branch::ByConstraint => "by_constraint",
                Branch::ByObjective => "by_objective",
            }
            .to_string(),
        ),
        wall_seconds: r.wall_seconds,
    }
}

/// The initial distribution's mean for a seed.
fn initial_policy(exp: &Experiment, seed: u64) -> Result<Vec<f64>> {
    let init = &exp.config.init;
    let architecture = exp.task.architecture();
    Ok(match init.kind {
        InitKind::Random => architecture.init(derive_seed(seed, Purpose::User, INIT_STREAM, 0)),
        InitKind::Infeasible => {
            cce_rl::defaults::infeasible_initial_policy(&exp.task, seed)
                .context("[init] kind = \"infeasible\"")?
                .0
        }
        InitKind::Feasible => cce_rl::defaults::feasible_initial_policy(&exp.task, seed)
            .context("[init] kind = \"feasible\"")?,
        InitKind::Values => init.values.clone().context("[init] values missing")?,
        InitKind::File => {
            let file = init.file.as_ref().context("[init] file missing")?;
            let path = exp.base.join(file);
            let saved = read_policy(&path)?;
            if &saved.architecture != architecture {
                bail!("{}: the policy's architecture does not match the task's", path.display());
            }
            saved.theta
        }
    })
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

/// E\[J\], H and standard errors of `theta` on `eval.trajectories` fresh trajectories.
pub fn estimate(exp: &Experiment, theta: &[f64], seed: u64) -> Result<PolicyEstimate> {
    estimate_with(exp, theta, seed, exp.config.eval.trajectories)
}

/// [`estimate`] with `n` trajectories.
pub fn estimate_with(exp: &Experiment, theta: &[f64], seed: u64, n: usize) -> Result<PolicyEstimate> {
    let task: &Task = &exp.task;
    let d = task.bound();
    if let ScenarioConfig::Lqr { exact: true, .. } = task.config().scenario {
        let e = task.evaluate(theta, seed).map_err(anyhow::Error::from_boxed)?;
        let h = e.constraints[0];
        return Ok(PolicyEstimate {
            objective: e.reported_objective(),
            objective_se: 0.0,
            constraint: h,
            constraint_se: 0.0,
            feasible: h <= d,
            trajectories: 0,
        });
    }
    let returns = task.returns(theta, seed, n)?;
    Ok(PolicyEstimate::from_returns(&returns.j, &returns.z, d))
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

/// Write curves.csv, summary.json and policy-SEED.json.
fn write_results(exp: &Experiment, dir: &Path, results: &[SeedResult]) -> Result<()> {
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
