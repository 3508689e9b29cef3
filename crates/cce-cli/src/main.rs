//! `cce`: constrained policy search with the Constrained Cross-Entropy method, from
//! experiment files. See `cce --help` and the README.
//!
//! Layout, each module using only those below it (this file dispatches the commands):
//!
//! | layer | modules |
//! |---|---|
//! | commands | [`reproduce`], [`sweep`], [`eval`], [`bench`](mod@bench) |
//! | a run | [`run`]: new, resume, the seed loop, checkpoints |
//! | one seed | [`cce_seed`] (CCE), [`gradient`] (the baselines) |
//! | a seed's parts | [`init`], [`progress`], [`certify`], [`estimate`], [`plots`] (of run folders; drawing in [`plot`]) |
//! | run-folder files | [`schema`] (summary.json, policy-SEED.json), [`checkpoint`], [`curves`] |
//! | experiments | [`builtin`], [`experiment`], [`memory`], [`toml_text`], [`files`] |
//!
//! Dependencies point one way: this crate uses `cce-baselines`, `cce-rl` and `cce-core`,
//! never the reverse.

mod bench;
mod builtin;
mod cce_seed;
mod certify;
mod checkpoint;
mod curves;
mod estimate;
mod eval;
mod experiment;
mod files;
mod gradient;
mod init;
mod memory;
mod plot;
mod plots;
mod progress;
mod reproduce;
mod run;
mod schema;
mod sweep;
mod toml_text;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use run::RunOptions;
use std::path::PathBuf;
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
            for (name, description, _) in builtin::BUILTIN {
                println!("{name:<18} {description}");
            }
            Ok(())
        }
        Command::Show { name } => {
            let Some(text) = builtin::show(&name) else {
                bail!("no built-in experiment {name:?} (see `cce list`)");
            };
            print!("{}", text?);
            Ok(())
        }
        Command::Run { experiment, seeds, seed, out, force, common } => {
            let (mut config, base) = builtin::load(&experiment)?;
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
            run::run_new(config, base, &experiment, out, force, &options).map(|_| ())
        }
        Command::Resume { dir, common } => run::resume(&dir, &common.options()?),
        Command::Eval { policy, experiment, trajectories, seed, best, confidence, json } => {
            let (config, base) = builtin::load(&experiment)?;
            let exp = config.check(base)?;
            eval::eval(&exp, &policy, &eval::EvalOptions { trajectories, seed, best, confidence, json })
        }
        Command::Sweep { experiment, set, seeds, budget, out, threads, quiet } => {
            set_threads(threads)?;
            let (config, base) = builtin::load(&experiment)?;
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
            plots::plot_runs(&dirs, &out)
        }
        Command::Bench { what: Bench::Rollout { policies, trajectories, json, threads } } => {
            set_threads(threads)?;
            bench::rollout(policies, trajectories, json)
        }
        Command::Bench { what: Bench::Iteration { iterations, json, threads } } => {
            set_threads(threads)?;
            bench::iteration(iterations, json)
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
