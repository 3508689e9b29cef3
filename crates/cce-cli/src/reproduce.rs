//! `cce reproduce` (the paper's study: every built-in nav experiment, 5 seeds, the
//! Figure-1 grid and a report) and the plotting of run folders (`cce plot`).

use crate::curves::read_curves;
use crate::experiment::{Algorithm, Experiment, ExperimentConfig};
use crate::files::{read_json, write_atomic};
use crate::plot::{figure_grid, learning_curves, nav_trajectories, NavScene, Panel, Series};
use crate::run::{RunOptions, Summary};
use anyhow::{Context, Result};
use cce_baselines::trpo::TrpoConfig;
use cce_core::rng::{derive_seed, Purpose};
use cce_core::StopRules;
use cce_rl::episode::Episode as _;
use cce_rl::ScenarioConfig;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The experiments of the paper's Figure 1, in its order.
pub const STUDY: &[&str] = &["nav-exp1", "nav-exp2", "nav-exp3", "nav-exp4", "nav-exp1-feasible"];

/// The folder of Figure 2's TRPO run on J - 100 Z.
const FIGURE2_TRPO: &str = "nav-exp4-trpo-penalty-100";

/// Trajectories drawn in a run's picture of the plane.
const DRAWN_TRAJECTORIES: u64 = 40;
const DRAW_STREAM: u64 = cce_core::streams::DRAWN_TRAJECTORIES;

/// What `cce reproduce` runs.
#[derive(Clone, Debug)]
pub struct Study {
    /// 2 seeds instead of the experiments' 5.
    pub quick: bool,
    /// Also the gradient baselines (CPO, TRPO, PPO-Lagrangian) and Figure 2.
    pub figures: bool,
    /// With `figures`: the trajectory budgets per seed, each run by every algorithm,
    /// CCE included.
    pub budgets: Vec<u64>,
}

impl Study {
    /// The budget Figures 1 and 2 are drawn at: 10,000 if among the budgets, else the largest.
    fn figure_budget(&self) -> u64 {
        if self.budgets.contains(&10_000) {
            10_000
        } else {
            self.budgets.iter().copied().max().unwrap_or(10_000)
        }
    }
}

/// The algorithms of the comparison, in the paper's order.
const ALGORITHMS: &[Algorithm] = &[Algorithm::Cce, Algorithm::Cpo, Algorithm::Trpo, Algorithm::PpoLagrangian];

/// Run the study into `out`: one folder per experiment (and algorithm), `figure1.png`,
/// with `figures` also `figure2.png`, and `report.md`.
pub fn reproduce(study: &Study, out: &Path, force: bool, options: &RunOptions) -> Result<()> {
    crate::prepare_dir(out, force)?;
    let started = Instant::now();
    let algorithms = if study.figures { ALGORITHMS } else { &ALGORITHMS[..1] };
    // The runs: (experiment, config, folder); and which of them Figure 2 shows.
    let mut jobs: Vec<(&str, ExperimentConfig, String)> = Vec::new();
    let mut in_figure2: Vec<bool> = Vec::new();
    let mut in_figure1: Vec<bool> = Vec::new();
    let budgets: Vec<Option<u64>> =
        if study.figures { study.budgets.iter().map(|&b| Some(b)).collect() } else { vec![None] };
    for name in STUDY {
        for &budget in &budgets {
            for &algorithm in algorithms {
                let mut config = ExperimentConfig::builtin(name).context("built-in experiment missing")??;
                if study.quick {
                    config.seeds = Some(vec![0, 1]);
                }
                config.algorithm = algorithm;
                if let Some(b) = budget {
                    config.stop = StopRules { max_trajectories: Some(b), ..StopRules::default() };
                }
                let folder = match budget {
                    Some(b) => format!("{name}-{}-{b}", algorithm.name()),
                    None => name.to_string(),
                };
                let drawn = budget.is_none_or(|b| b == study.figure_budget());
                jobs.push((name, config.clone(), folder));
                in_figure1.push(drawn);
                in_figure2.push(drawn && *name == "nav-exp4" && algorithm != Algorithm::PpoLagrangian);
                // Figure 2: experiment 4 with TRPO on J - 100 Z.
                if drawn && study.figures && *name == "nav-exp4" && algorithm == Algorithm::Trpo {
                    config.trpo = Some(TrpoConfig { penalty: 100.0, ..TrpoConfig::default() });
                    jobs.push((name, config, format!("{FIGURE2_TRPO}-{}", study.figure_budget())));
                    in_figure1.push(false);
                    in_figure2.push(true);
                }
            }
        }
    }
    // With the baselines, the runs go two at a time (the gradient methods use the cores
    // poorly on their own); every run's numbers are the same either way.
    let run = |(name, config, folder): &(&str, ExperimentConfig, String), options: &RunOptions| {
        let t = Instant::now();
        let (_, dir) =
            crate::run_new(config.clone(), PathBuf::from("."), name, Some(out.join(folder)), false, options)?;
        Ok::<_, anyhow::Error>((dir, t.elapsed().as_secs_f64()))
    };
    let dirs: Vec<PathBuf> = if study.figures {
        let quiet = RunOptions { quiet: true, ..options.clone() };
        jobs.par_iter()
            .map(|job| {
                let (dir, seconds) = run(job, &quiet)?;
                if !options.quiet {
                    eprintln!("{} done ({seconds:.0} s)", dir.display());
                }
                Ok(dir)
            })
            .collect::<Result<_>>()?
    } else {
        jobs.iter().map(|job| run(job, options).map(|(dir, _)| dir)).collect::<Result<_>>()?
    };
    let shown = |flags: &[bool]| -> Vec<PathBuf> {
        dirs.iter().zip(flags).filter(|(_, shown)| **shown).map(|(d, _)| d.clone()).collect()
    };
    let (by_experiment, figure2) = (shown(&in_figure1), shown(&in_figure2));
    let total = started.elapsed().as_secs_f64();
    plot_runs(&by_experiment, out)?;
    if study.figures {
        let panels = panels(&figure2)?;
        if let Some(panel) = panels.first() {
            let panel = Panel { title: "nav-exp4 (Figure 2: TRPO on J - 100 Z)".into(), ..panel.clone() };
            learning_curves(&panel, &out.join("figure2.png"), Some(&out.join("figure2.svg")))?;
        }
    }
    let report = report(&dirs, total, study)?;
    write_atomic(&out.join("report.md"), report.as_bytes())?;
    if !options.quiet {
        eprintln!("\n{report}");
        eprintln!("report, figures and runs in {}", out.display());
    }
    Ok(())
}

/// mean ± standard deviation over seeds.
fn spread(x: &[f64]) -> String {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = if x.len() > 1 {
        (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    format!("{mean:.3} ± {sd:.3}")
}

/// The report's table, one row per run folder.
pub fn report(dirs: &[PathBuf], total_seconds: f64, study: &Study) -> Result<String> {
    let mut text = String::from("# cce reproduce\n\n");
    let _ = writeln!(
        text,
        "The paper's study (Wen & Topcu 2018, Section 5, Figure 1) on the navigation scenario \
         (`docs/nav.md`){}. Each seed returns one policy, certified on fresh trajectories that \
         learning never saw (`[certify]`: 1000 per candidate, 95% confidence, see `docs/certification.md`). \
         E[J] and H are the returned policies', on those trajectories: mean ± standard deviation over seeds. \
         \"Certified\" counts the seeds whose upper confidence bound on H is <= d; \"feasible\" those whose \
         point estimate is. \"Initial H\" is the initial policy's H: above d means the run started \
         infeasible. The budget counts learning trajectories only; certification adds 1000 per candidate.\n",
        if study.quick { " (`--quick`: 2 seeds)" } else { "" }
    );
    if study.figures {
        let _ = writeln!(
            text,
            "Every algorithm ran at each budget of learning trajectories per seed. For the gradient methods \
             the returned policy is the Gaussian's mean action (their sampled-action estimates are in \
             curves.csv); all start from the same initial policy as CCE for the same seed (as their \
             Gaussian's mean network, so their initial H can differ from CCE's). The figures are drawn at \
             {} trajectories.\n",
            study.figure_budget()
        );
    }
    text.push_str("| experiment | algorithm | budget | d | E[J] | H | certified | feasible | initial H | trajectories to first feasibility | wall time (s) |\n");
    text.push_str("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for dir in dirs {
        let s: Summary = read_json(&dir.join("summary.json"))?;
        let j: Vec<f64> = s.seeds.iter().map(|x| x.returned.objective).collect();
        let h: Vec<f64> = s.seeds.iter().map(|x| x.returned.constraint).collect();
        let h0: Vec<f64> = s.seeds.iter().map(|x| x.initial.constraint).collect();
        let feasible = s.seeds.iter().filter(|x| x.returned.feasible).count();
        let certified = s.seeds.iter().filter(|x| x.returned.certified).count();
        let mut first: Vec<u64> = s.seeds.iter().filter_map(|x| x.trajectories_to_first_feasible).collect();
        first.sort_unstable();
        let first = match first.len() {
            0 => "never".to_string(),
            n => format!("median {} ({} of {} seeds)", first[(n - 1) / 2], n, s.seeds.len()),
        };
        let budget = s.seeds.iter().map(|x| x.trajectories).max().unwrap_or(0);
        let wall: f64 = s.seeds.iter().map(|x| x.wall_seconds).sum();
        let (name, n) = (&s.experiment, s.seeds.len());
        let _ = writeln!(
            text,
            "| {name} | {} | {budget} | {} | {} | {} | {certified}/{n} | {feasible}/{n} | {} | {first} | {wall:.1} |",
            s.label,
            s.bound,
            spread(&j),
            spread(&h),
            spread(&h0),
        );
    }
    let figures = if study.figures { "`figure1.png`, `figure2.png`" } else { "`figure1.png`" };
    let _ = writeln!(text, "\nTotal wall time: {total_seconds:.1} s. Figures: {figures}.");
    Ok(text)
}

/// Group run folders by experiment into panels (one series per algorithm).
fn panels(dirs: &[PathBuf]) -> Result<Vec<Panel>> {
    let mut panels: Vec<Panel> = Vec::new();
    for dir in dirs {
        let summary: Summary = read_json(&dir.join("summary.json"))
            .with_context(|| format!("{}: not a finished run folder", dir.display()))?;
        let rows = read_curves(&dir.join("curves.csv"))?;
        let series = Series { label: summary.label.clone(), rows };
        match panels.iter_mut().find(|p| p.title == summary.experiment) {
            Some(p) => p.series.push(series),
            None => {
                panels.push(Panel { title: summary.experiment, bound: summary.bound, series: vec![series] })
            }
        }
    }
    Ok(panels)
}

/// `cce plot`: the learning curves of the runs, overlaid per experiment; a grid when
/// there are several experiments.
pub fn plot_runs(dirs: &[PathBuf], out: &Path) -> Result<()> {
    let panels = panels(dirs)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    if let [panel] = panels.as_slice() {
        learning_curves(panel, &out.join("curves.png"), Some(&out.join("curves.svg")))?;
    } else {
        figure_grid(&panels, &out.join("figure1.png"), Some(&out.join("figure1.svg")))?;
    }
    Ok(())
}

/// The plots of one finished run folder: its learning curves and, for nav, the plane
/// with a few dozen trajectories of the first seed's final mean policy.
pub fn plot_run(exp: &Experiment, dir: &Path) -> Result<()> {
    plot_runs(&[dir.to_path_buf()], dir)?;
    let ScenarioConfig::Nav { world, .. } = &exp.task.config().scenario else {
        return Ok(());
    };
    let seed = exp.config.seeds.as_ref().and_then(|s| s.first().copied()).unwrap_or(0);
    let file: crate::run::PolicyFile = read_json(&dir.join(format!("policy-{seed}.json")))?;
    let mut paths = Vec::new();
    for i in 0..DRAWN_TRAJECTORIES {
        let start = derive_seed(seed, Purpose::User, DRAW_STREAM, i);
        let path: Vec<(f64, f64)> = match (&file.mean, &file.gaussian) {
            (Some(policy), _) => {
                exp.task.trajectory(&policy.theta, start)?.states.iter().map(|s| (s.x, s.y)).collect()
            }
            (None, Some(gaussian)) => {
                // A gradient baseline: its mean action, stepped through the task.
                let policy = gaussian.build()?;
                let mut episode = exp.task.episode(start)?;
                let mut path = vec![(episode.state().x, episode.state().y)];
                while !episode.is_done() {
                    episode.advance(&policy.mean(episode.observation()))?;
                    path.push((episode.state().x, episode.state().y));
                }
                path
            }
            (None, None) => anyhow::bail!("policy-{seed}.json holds no policy"),
        };
        paths.push(path);
    }
    let w = world.start_position;
    let scene = NavScene {
        goal: (world.goal.centre[0], world.goal.centre[1], world.goal.radius),
        bad: (world.bad.centre[0], world.bad.centre[1], world.bad.radius),
        start: [-w, w, -w, w],
        title: format!("{}: final mean policy, seed {seed}", exp.config.name),
    };
    nav_trajectories(&scene, &paths, &dir.join("trajectories.png"), Some(&dir.join("trajectories.svg")))
}
