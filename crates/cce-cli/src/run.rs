//! `cce run` and `cce resume`: check the experiment, make the run folder, run its seeds
//! one after the other (each resumed from the checkpoint where it stopped), then write
//! the results files ([`crate::schema`]) and the plots.
//!
//! Files are written atomically. The results files are written when every seed is done;
//! until then the folder holds `config.toml` and `checkpoint.json`. A resumed run
//! produces the same numbers as an uninterrupted one (only wall times differ), because
//! every random stream is named by (seed, purpose, iteration, index).

use crate::checkpoint::{Checkpoint, Checkpointing, Current};
use crate::experiment::{self, Covariance, Experiment, ExperimentConfig};
use crate::plots::plot_run;
use crate::progress::report_seed;
use crate::schema::{write_results, SeedResult};
use crate::{cce_seed, files, gradient};
use anyhow::{bail, Context, Result};
use cce_baselines::TrainState;
use cce_core::{CmaGaussian, DiagGaussian, ExpFamily, FullGaussian, RunState, SepCmaGaussian};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// How a run behaves, beyond the experiment.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// No progress bar or per-seed lines.
    pub quiet: bool,
    /// Write `checkpoint.json` every K iterations (and after every seed).
    pub checkpoint_every: Option<u64>,
}

/// Check an experiment, make its run folder and run it. Nothing is created when the
/// experiment is invalid.
pub fn run_new(
    mut config: ExperimentConfig,
    base: PathBuf,
    source: &str,
    out: Option<PathBuf>,
    force: bool,
    options: &RunOptions,
) -> Result<(Experiment, PathBuf)> {
    if config.seeds.is_none() {
        let drawn = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0)
            % 1_000_000;
        eprintln!("no seeds given: drew seed {drawn} (recorded in config.toml)");
        config.seeds = Some(vec![drawn]);
    }
    if let Some(file) = &config.init.file {
        // Record an absolute path so that config.toml reruns from anywhere.
        let absolute = std::path::absolute(base.join(file)).unwrap_or_else(|_| base.join(file));
        config.init.file = Some(absolute);
    }
    let exp = config.check(base).with_context(|| format!("in {source}"))?;
    let dir = out.unwrap_or_else(|| {
        PathBuf::from("results").join(format!(
            "{}-{}-{}",
            exp.config.name,
            exp.config.algorithm.name(),
            files::timestamp()
        ))
    });
    prepare_dir(&dir, force)?;
    files::write_atomic(&dir.join("config.toml"), exp.config.to_toml()?.as_bytes())?;
    let unmet = exp.params.schedules().assumption_2b();
    if !options.quiet && !unmet.is_empty() && exp.baseline.is_none() {
        eprintln!("note: the schedules do not meet the paper's Assumption 2b (allowed; the convergence proof does not cover them):");
        for u in &unmet {
            eprintln!("  - {u}");
        }
    }
    run_in(&exp, &dir, options)?;
    finish(&exp, &dir, options)?;
    Ok((exp, dir))
}

/// Create `dir` (which must not exist, or be empty, unless `force`).
pub fn prepare_dir(dir: &Path, force: bool) -> Result<()> {
    if dir.exists() {
        let empty = std::fs::read_dir(dir).map(|mut d| d.next().is_none()).unwrap_or(false);
        if !empty && !force {
            bail!("{} exists: choose another --out, or pass --force to replace it", dir.display());
        }
        if !empty {
            std::fs::remove_dir_all(dir).with_context(|| format!("removing {}", dir.display()))?;
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
}

/// After a run: the plots, and where to look.
fn finish(exp: &Experiment, dir: &Path, options: &RunOptions) -> Result<()> {
    plot_run(exp, dir)?;
    if !options.quiet {
        eprintln!("results in {}", dir.display());
    }
    Ok(())
}

/// `cce resume DIR`: continue the run in `dir` from its checkpoint with its config.toml.
pub fn resume(dir: &Path, options: &RunOptions) -> Result<()> {
    let path = dir.join("config.toml");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: not a run folder (no config.toml)", dir.display()))?;
    let config = experiment::parse(&text).with_context(|| format!("in {}", path.display()))?;
    let exp = config.check(dir.to_path_buf()).with_context(|| format!("in {}", path.display()))?;
    run_in(&exp, dir, options)?;
    finish(&exp, dir, options)
}

/// Run (or continue) every seed of `exp` in `dir`, then write the results files.
/// Returns the per-seed results in the order of the experiment's seeds.
pub fn run_in(exp: &Experiment, dir: &Path, options: &RunOptions) -> Result<Vec<SeedResult>> {
    let results = match &exp.baseline {
        Some(baseline) => run_seeds::<TrainState>(exp, dir, options, |seed, current, checkpointing| {
            gradient::run_seed(exp, baseline, seed, current, checkpointing, options.quiet)
        })?,
        None => run_cce_seeds(exp, dir, options)?,
    };
    write_results(exp, dir, &results)?;
    Ok(results)
}

/// [`run_seeds`] for CCE, with the distribution `[init] covariance` names.
fn run_cce_seeds(exp: &Experiment, dir: &Path, options: &RunOptions) -> Result<Vec<SeedResult>> {
    let d = exp.task.architecture().param_count();
    match exp.config.init.covariance {
        Covariance::Diag => cce_seeds(exp, dir, options, DiagGaussian::isotropic),
        Covariance::Full => {
            cce_seeds(exp, dir, options, |mean, std| FullGaussian::from_std(mean, &vec![std; d]))
        }
        Covariance::Cma => {
            cce_seeds(exp, dir, options, |mean, std| CmaGaussian::from_std(mean, &vec![std; d]))
        }
        Covariance::SepCma => {
            cce_seeds(exp, dir, options, |mean, std| SepCmaGaussian::from_std(mean, &vec![std; d]))
        }
    }
}

fn cce_seeds<D: ExpFamily>(
    exp: &Experiment,
    dir: &Path,
    options: &RunOptions,
    make: impl Fn(Vec<f64>, f64) -> Result<D, cce_core::DistributionError>,
) -> Result<Vec<SeedResult>> {
    run_seeds::<RunState<D>>(exp, dir, options, |seed, current, checkpointing| {
        cce_seed::run_seed(exp, seed, current, &make, checkpointing, options.quiet)
    })
}

/// Run the seeds not finished in `dir/checkpoint.json`, each by `run_seed` (continued
/// from the checkpoint's state `S` for the seed that was running), checkpointing after
/// each; the results in the experiment's order of seeds.
fn run_seeds<S: Clone + Serialize + DeserializeOwned>(
    exp: &Experiment,
    dir: &Path,
    options: &RunOptions,
    mut run_seed: impl FnMut(u64, Option<Current<S>>, Checkpointing) -> Result<SeedResult>,
) -> Result<Vec<SeedResult>> {
    let path = dir.join("checkpoint.json");
    let mut checkpoint = Checkpoint::<S>::read(&path)?;
    let seeds = exp.config.seeds.clone().unwrap_or_default();
    for &seed in &seeds {
        if checkpoint.completed.iter().any(|r| r.summary.seed == seed) {
            continue;
        }
        let current = checkpoint.current.take().filter(|c| c.seed == seed);
        let every = options.checkpoint_every;
        let checkpointing = Checkpointing { path: &path, every, completed: &checkpoint.completed };
        let result = run_seed(seed, current, checkpointing)?;
        if !options.quiet {
            report_seed(exp, &result.summary);
        }
        checkpoint.completed.to_mut().push(result);
        Checkpoint::<S> { completed: Cow::Borrowed(&checkpoint.completed[..]), current: None }
            .write(&path)?;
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
