//! `cce`: constrained policy search with the Constrained Cross-Entropy method, from
//! experiment files. See `cce --help` and the README.
//!
//! Layout: [`experiment`] parses and checks experiment files; [`run`] runs them and
//! writes the run folder; [`curves`] is the CSV format the plots read; [`plot`] draws;
//! [`reproduce`] runs the paper's study. Dependencies point one way: this crate uses
//! `cce-rl` and `cce-core`, never the reverse.

mod certify;
mod curves;
mod experiment;
mod files;
mod gradient;
mod memory;
mod plot;
mod reproduce;
mod run;
mod sweep;
mod toml_text;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use experiment::{Experiment, ExperimentConfig, BUILTIN};
use run::RunOptions;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "cce", version, about = "Safe policy search with the Constrained Cross-Entropy method")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in experiments.
    List,
    /// Print a built-in experiment as TOML (a starting point for your own).
    Show {
        /// A built-in experiment's name.
        name: String,
    },
    /// Run an experiment (a built-in name or a TOML file) and write a run folder.
    Run {
        /// A built-in experiment's name or the path of an experiment file.
        experiment: String,
        /// Run seeds 0..K instead of the file's seeds.
        #[arg(long, conflicts_with = "seed")]
        seeds: Option<u64>,
        /// Run this one seed instead of the file's seeds.
        #[arg(long)]
        seed: Option<u64>,
        /// The run folder (default: results/NAME-ALGORITHM-TIME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace an existing run folder.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        common: Common,
    },
    /// Continue an interrupted run from its checkpoint.
    Resume {
        /// The run folder.
        dir: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Estimate E\[J\] and H of a saved policy, with standard errors.
    Eval {
        /// A `policy-SEED.json` of a run, or a saved policy.
        policy: PathBuf,
        /// The experiment (built-in name or file) whose task to evaluate on.
        #[arg(long)]
        experiment: String,
        /// Trajectories (fresh start states).
        #[arg(long, default_value_t = 1000)]
        trajectories: usize,
        /// Seed of the start states.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Evaluate the best feasible policy of a `policy-SEED.json` instead of the policy
        /// it returns.
        #[arg(long)]
        best: bool,
        /// The confidence of the certificate (an upper confidence bound on H).
        #[arg(long, default_value_t = 0.95)]
        confidence: f64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Redraw the plots from run folders' curves.csv, several runs overlaid.
    Plot {
        /// Run folders (each with curves.csv and summary.json).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write the plots (default: the first folder).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run an experiment over a grid of settings (cells in parallel; finished cells are
    /// skipped when rerun) and write sweep.csv, sweep.md and sweep.png.
    Sweep {
        /// A built-in experiment's name or the path of an experiment file.
        experiment: String,
        /// KEY=V1,V2,..: a dotted key of the experiment file and its values (repeatable),
        /// e.g. --set cce.n=20,50,100 --set task.trajectories=1,3,10.
        #[arg(long = "set", value_name = "KEY=VALUES")]
        set: Vec<String>,
        /// Seeds 0..K in every cell.
        #[arg(long, default_value_t = 5)]
        seeds: u64,
        /// Learning trajectories per seed (replaces the file's `[stop]`).
        #[arg(long, default_value_t = 10_000)]
        budget: u64,
        /// The sweep folder (default: results/sweep-NAME-TIME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// No per-cell lines.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: Bench,
    },
    /// Run the paper's study: every built-in nav experiment, 5 seeds, report and figures.
    Reproduce {
        /// 2 seeds instead of 5, for a look in under a minute.
        #[arg(long)]
        quick: bool,
        /// Also CPO, TRPO and PPO-Lagrangian (the paper's Figures 1 and 2), every algorithm at
        /// each of the same trajectory budgets (--budgets).
        #[arg(long)]
        figures: bool,
        /// With --figures: learning trajectories per seed, each run by every algorithm; the
        /// figures are drawn at 10000 (or the largest).
        #[arg(long, value_delimiter = ',', default_values_t = [3_000, 10_000, 30_000])]
        budgets: Vec<u64>,
        /// The output folder (default: results/reproduce-TIME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace an existing output folder.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        common: Common,
    },
}

#[derive(Subcommand)]
enum Bench {
    /// The experiment-1 rollout: P policies x M trajectories x 30 steps; env-steps/s.
    Rollout {
        /// P, policies.
        #[arg(long, default_value_t = 1000)]
        policies: usize,
        /// M, trajectories per policy.
        #[arg(long, default_value_t = 10)]
        trajectories: usize,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Whole CCE iterations on experiment 1 with the defaults (n = 100, M = 10), each
    /// split into sampling, rollout and update.
    Iteration {
        /// Timed iterations (after one warm-up).
        #[arg(long, default_value_t = 20)]
        iterations: u64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
}

#[derive(clap::Args, Clone)]
struct Common {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
    /// Write a checkpoint every K iterations (0: only after each seed).
    #[arg(long, default_value_t = 10)]
    checkpoint_every: u64,
}

impl Common {
    fn options(&self) -> Result<RunOptions> {
        set_threads(self.threads)?;
        Ok(RunOptions {
            quiet: self.quiet,
            checkpoint_every: (self.checkpoint_every > 0).then_some(self.checkpoint_every),
        })
    }
}

fn set_threads(threads: Option<usize>) -> Result<()> {
    if let Some(t) = threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .context("setting up the thread pool")?;
    }
    Ok(())
}

fn main() -> ExitCode {
    match dispatch(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::List => {
            for (name, description, _) in BUILTIN {
                println!("{name:<18} {description}");
            }
            Ok(())
        }
        Command::Show { name } => {
            let Some(text) = ExperimentConfig::show(&name) else {
                bail!("no built-in experiment {name:?} (see `cce list`)");
            };
            print!("{}", text?);
            Ok(())
        }
        Command::Run { experiment, seeds, seed, out, force, common } => {
            let (mut config, base) = ExperimentConfig::load(&experiment)?;
            if let Some(k) = seeds {
                if k == 0 {
                    bail!("--seeds must be at least 1");
                }
                config.seeds = Some((0..k).collect());
            }
            if let Some(s) = seed {
                config.seeds = Some(vec![s]);
            }
            let options = common.options()?;
            run_new(config, base, &experiment, out, force, &options).map(|_| ())
        }
        Command::Resume { dir, common } => {
            let options = common.options()?;
            let path = dir.join("config.toml");
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("{}: not a run folder (no config.toml)", dir.display()))?;
            let config = experiment::parse(&text).with_context(|| format!("in {}", path.display()))?;
            let exp = config.check(dir.clone()).with_context(|| format!("in {}", path.display()))?;
            run::run_in(&exp, &dir, &options)?;
            finish(&exp, &dir, &options)
        }
        Command::Eval { policy, experiment, trajectories, seed, best, confidence, json } => {
            let (config, base) = ExperimentConfig::load(&experiment)?;
            let exp = config.check(base)?;
            if trajectories < 2 {
                bail!("--trajectories must be at least 2");
            }
            let certify = cce_core::CertifyConfig { confidence, trajectories };
            certify.check()?;
            let file: Option<run::PolicyFile> = files::read_json(&policy).ok();
            let (e, certificate) = if let Some(gaussian) = file.as_ref().and_then(|f| f.gaussian.clone()) {
                // A gradient baseline's policy: its mean action.
                let env = cce_baselines::nav::TaskEnv::new(exp.task.clone())
                    .map_err(|e| anyhow::anyhow!("the experiment's task cannot run this policy: {e}"))?;
                let policy = gaussian.build()?;
                let e = gradient::estimate(&env, &policy, exp.task.bound(), seed, trajectories)?;
                (e, Some(certify::gaussian(&exp, &env, &policy, seed, trajectories, confidence)?))
            } else {
                let saved = if best {
                    file.and_then(|f| f.best_feasible).context("no best feasible policy in this file")?
                } else {
                    run::read_policy(&policy)?
                };
                if &saved.architecture != exp.task.architecture() {
                    bail!(
                        "{}: the policy's architecture does not fit the experiment's task",
                        policy.display()
                    );
                }
                let e = run::estimate_with(&exp, &saved.theta, seed, trajectories)?;
                let exact =
                    matches!(exp.task.config().scenario, cce_rl::ScenarioConfig::Lqr { exact: true, .. });
                let c = if exact { None } else { Some(exp.task.certify(&[&saved.theta], seed, &certify)?) };
                (e, c)
            };
            if json {
                println!("{}", serde_json::json!({ "estimate": e, "certificate": certificate }));
            } else {
                println!(
                    "E[J] = {:.4} ± {:.4}\nH    = {:.4} ± {:.4}  (d = {}: {})\n({} trajectories, seed {seed})",
                    e.objective,
                    e.objective_se,
                    e.constraint,
                    e.constraint_se,
                    exp.task.bound(),
                    if e.feasible { "feasible" } else { "infeasible" },
                    e.trajectories
                );
                match certificate {
                    Some(c) => println!("{}", c.statement()),
                    None => println!("(exact H: no certificate needed)"),
                }
            }
            Ok(())
        }
        Command::Sweep { experiment, set, seeds, budget, out, threads, quiet } => {
            set_threads(threads)?;
            let (config, base) = ExperimentConfig::load(&experiment)?;
            let axes = set.iter().map(|s| sweep::parse_axis(s)).collect::<Result<Vec<_>>>()?;
            let out = out.unwrap_or_else(|| {
                PathBuf::from("results").join(format!("sweep-{}-{}", config.name, files::timestamp()))
            });
            let study = sweep::Sweep { config, base, axes, seeds, budget };
            let cells = sweep::sweep(&study, &out, quiet)?;
            if !quiet {
                eprintln!("{} cells; sweep.md, sweep.csv and sweep.png in {}", cells.len(), out.display());
            }
            Ok(())
        }
        Command::Plot { dirs, out } => {
            let out = out.unwrap_or_else(|| dirs[0].clone());
            reproduce::plot_runs(&dirs, &out)
        }
        Command::Bench { what: Bench::Rollout { policies, trajectories, json, threads } } => {
            set_threads(threads)?;
            if policies == 0 || trajectories == 0 {
                bail!("--policies and --trajectories must be at least 1");
            }
            let r = cce_rl::bench::rollout(policies, trajectories, 0)?;
            if json {
                let value = serde_json::json!({
                    "policies": r.policies, "trajectories": r.trajectories, "horizon": r.horizon,
                    "env_steps_per_sec": r.env_steps_per_sec, "seconds": r.seconds,
                    "repetitions": r.repetitions, "path": r.path, "threads": r.threads,
                });
                println!("{value}");
            } else {
                println!(
                    "{:.1} M env-steps/s  ({} policies x {} trajectories x {} steps in {:.2} ms; {} threads; kernel {})",
                    r.env_steps_per_sec / 1e6,
                    r.policies,
                    r.trajectories,
                    r.horizon,
                    r.seconds * 1e3,
                    r.threads,
                    r.path
                );
            }
            Ok(())
        }
        Command::Bench { what: Bench::Iteration { iterations, json, threads } } => {
            set_threads(threads)?;
            if iterations == 0 {
                bail!("--iterations must be at least 1");
            }
            let r = cce_rl::bench::iteration(iterations, 0)?;
            let total = r.sampling + r.rollout + r.update;
            if json {
                let value = serde_json::json!({
                    "iterations": r.iterations, "policies": r.policies, "trajectories": r.trajectories,
                    "dim": r.dim, "sampling_seconds": r.sampling, "rollout_seconds": r.rollout,
                    "update_seconds": r.update, "path": r.path, "threads": r.threads,
                });
                println!("{value}");
            } else {
                let pct = |x: f64| 100.0 * x / total;
                println!(
                    "one CCE iteration: {:.2} ms = sampling {:.2} ms ({:.0}%) + rollout {:.2} ms ({:.0}%) + update {:.2} ms ({:.0}%)",
                    total * 1e3,
                    r.sampling * 1e3,
                    pct(r.sampling),
                    r.rollout * 1e3,
                    pct(r.rollout),
                    r.update * 1e3,
                    pct(r.update)
                );
                println!(
                    "  ({} policies x {} trajectories, dim {}, mean of {} iterations; {} threads; kernel {})",
                    r.policies, r.trajectories, r.dim, r.iterations, r.threads, r.path
                );
            }
            Ok(())
        }
        Command::Reproduce { quick, figures, budgets, out, force, common } => {
            let options = common.options()?;
            let out = out.unwrap_or_else(|| {
                PathBuf::from("results").join(format!("reproduce-{}", files::timestamp()))
            });
            if budgets.is_empty() || budgets.contains(&0) {
                bail!("--budgets must be a list of positive trajectory counts, e.g. 3000,10000,30000");
            }
            reproduce::reproduce(&reproduce::Study { quick, figures, budgets }, &out, force, &options)
        }
    }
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
    run::run_in(&exp, &dir, options)?;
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
    reproduce::plot_run(exp, dir)?;
    if !options.quiet {
        eprintln!("results in {}", dir.display());
    }
    Ok(())
}
