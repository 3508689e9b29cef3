//! The plots of run folders, drawn from their files: the learning curves of one run or
//! several overlaid (`cce plot`, a grid when there are several experiments), and for
//! nav the plane with trajectories of the final policy.

use crate::curves::read_curves;
use crate::experiment::Experiment;
use crate::files::read_json;
use crate::plot::{figure_grid, learning_curves, nav_trajectories, NavScene, Panel, Series};
use crate::schema::{PolicyFile, Summary};
use anyhow::{Context, Result};
use cce_core::rng::{derive_seed, Purpose};
use cce_rl::episode::Episode as _;
use cce_rl::ScenarioConfig;
use std::path::{Path, PathBuf};

/// Trajectories drawn in a run's picture of the plane.
const DRAWN_TRAJECTORIES: u64 = 40;
const DRAW_STREAM: u64 = cce_core::streams::DRAWN_TRAJECTORIES;

/// Group run folders by experiment into panels (one series per algorithm).
pub fn panels(dirs: &[PathBuf]) -> Result<Vec<Panel>> {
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
    let file: PolicyFile = read_json(&dir.join(format!("policy-{seed}.json")))?;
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
