//! What a run shows while it runs: a progress bar per seed and a line per finished seed.

use crate::experiment::Experiment;
use crate::schema::SeedSummary;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// The progress bar of a seed (hidden when quiet or not on a terminal), and whether it
/// counts trajectories (when the budget is in trajectories) rather than iterations.
pub fn progress_bar(exp: &Experiment, seed: u64, quiet: bool) -> (ProgressBar, bool) {
    let stop = &exp.config.stop;
    let by_trajectories = stop.max_iterations.is_none() && stop.max_trajectories.is_some();
    let (len, unit) = match (stop.max_iterations, stop.max_trajectories) {
        (Some(n), _) => (n, "it"),
        (None, Some(t)) => (t, "traj"),
        _ => (0, "it"),
    };
    (new_bar(&format!("{} seed {seed}", exp.config.name), len, unit, quiet), by_trajectories)
}

/// A bar `LABEL [=====>   ] pos/len UNIT msg` (a spinner when `len` is 0), hidden when
/// quiet or when stderr is not a terminal.
pub fn new_bar(label: &str, len: u64, unit: &str, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = if len > 0 { ProgressBar::new(len) } else { ProgressBar::new_spinner() };
    let template = format!("{label} [{{bar:30}}] {{pos}}/{{len}} {unit} {{msg}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// The line a finished seed prints: the returned policy, its certificate, the budget.
pub fn report_seed(exp: &Experiment, s: &SeedSummary) {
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
