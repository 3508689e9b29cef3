//! `cce sweep`: an experiment over a grid of settings, every cell a run folder.
//!
//! `--set KEY=V1,V2,..` (repeatable) names any key of the experiment file by its dotted
//! path (`cce.n`, `task.trajectories`, `task.margin`, `cce.weights`); the cells are
//! the cartesian product. Every cell runs the same seeds on the same trajectory budget
//! (`[stop]` is replaced by `max_trajectories = BUDGET`) in `OUT/CELL/`, cells in
//! parallel. A cell whose `summary.json` exists is read, not rerun, so an interrupted
//! sweep continues where it stopped (a half-run cell resumes from its checkpoint).
//! The sweep writes `sweep.csv` (one row per cell, in grid order), `sweep.md` (the same,
//! most certified seeds first, then the largest mean E\[J\]) and `sweep.png` (each
//! seed's E\[J\] per cell, filled when certified).

use crate::experiment::{Experiment, ExperimentConfig};
use crate::files::{read_json, write_atomic};
use crate::memory;
use crate::plot::{sweep_chart, SweepRow};
use crate::run::{run_in, RunOptions};
use crate::schema::Summary;
use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// One key of the grid and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The dotted path, e.g. `cce.n`.
    pub key: String,
    /// The values, as TOML.
    pub values: Vec<toml::Value>,
}

/// A sweep as the command line gives it.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The experiment, as loaded.
    pub config: ExperimentConfig,
    /// Its folder (for relative paths in it).
    pub base: PathBuf,
    /// The grid.
    pub axes: Vec<Axis>,
    /// Seeds 0..seeds in every cell.
    pub seeds: u64,
    /// Learning trajectories per seed.
    pub budget: u64,
}

/// One finished cell, as `sweep.csv` has it.
#[derive(Clone, Debug)]
pub struct Cell {
    /// The cell's values, one per axis, as written in the grid.
    pub values: Vec<String>,
    /// The cell's folder name.
    pub name: String,
    /// Per seed: the returned policy's E\[J\] and whether it is certified.
    pub seeds: Vec<(f64, bool)>,
    /// Mean over seeds of the returned policy's H and the largest UCB.
    pub constraint: f64,
    /// The largest UCB on H over seeds.
    pub max_ucb: f64,
    /// Mean learning trajectories per seed.
    pub trajectories: f64,
    /// Wall seconds of the cell's seeds, summed.
    pub wall_seconds: f64,
}

impl Cell {
    /// Certified seeds.
    pub fn certified(&self) -> usize {
        self.seeds.iter().filter(|s| s.1).count()
    }
    /// Mean, standard deviation and minimum of E\[J\] over seeds.
    pub fn objective(&self) -> (f64, f64, f64) {
        let j: Vec<f64> = self.seeds.iter().map(|s| s.0).collect();
        let n = j.len() as f64;
        let mean = j.iter().sum::<f64>() / n;
        let sd = (j.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        (mean, sd, j.iter().copied().fold(f64::INFINITY, f64::min))
    }
}

/// Parse `KEY=V1,V2,..`; values are TOML (numbers, booleans, arrays, quoted strings), a
/// bare word is a string. Commas inside brackets do not split.
pub fn parse_axis(text: &str) -> Result<Axis> {
    let Some((key, values)) = text.split_once('=') else {
        bail!("--set {text:?}: expected KEY=V1,V2,.. (for example cce.n=20,50)");
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        bail!("--set {text:?}: the key must be a dotted path such as cce.n");
    }
    let (mut parts, mut depth, mut start) = (Vec::new(), 0i32, 0);
    for (i, c) in values.char_indices() {
        match c {
            '[' => depth += 1,
            ']' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&values[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&values[start..]);
    let values = parts
        .iter()
        .map(|p| {
            let p = p.trim();
            if p.is_empty() {
                bail!("--set {text:?}: an empty value");
            }
            Ok(toml::from_str::<toml::Table>(&format!("v = {p}"))
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(p.to_string())))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Axis { key: key.to_string(), values })
}

/// `value` written as in the grid: strings bare, the rest as TOML.
fn shown(value: &toml::Value) -> String {
    match value {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Set the dotted `key` of `table` to `value`, creating tables on the way.
fn set(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<()> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().context("empty key")?;
    let mut t = table;
    for p in parts {
        let entry = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry.as_table_mut().with_context(|| format!("--set {key}: {p} is not a table"))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

/// The grid's cells: each a list of (axis, value index).
fn cells(axes: &[Axis]) -> Vec<Vec<usize>> {
    axes.iter().fold(vec![Vec::new()], |acc, axis| {
        acc.iter().flat_map(|c| (0..axis.values.len()).map(move |i| [c.clone(), vec![i]].concat())).collect()
    })
}

/// A folder name from the cell's settings (the last part of each key).
fn cell_name(axes: &[Axis], cell: &[usize]) -> String {
    let parts: Vec<String> = axes
        .iter()
        .zip(cell)
        .map(|(a, &i)| format!("{}={}", a.key.rsplit('.').next().unwrap_or(&a.key), shown(&a.values[i])))
        .collect();
    let name = if parts.is_empty() { "default".to_string() } else { parts.join("_") };
    name.chars().map(|c| if c.is_ascii_alphanumeric() || "=._-".contains(c) { c } else { '-' }).collect()
}

/// Run the sweep into `out` and write its tables and plot. Every cell's experiment is
/// checked before anything runs.
pub fn sweep(s: &Sweep, out: &Path, quiet: bool) -> Result<Vec<Cell>> {
    if s.seeds == 0 || s.budget == 0 {
        bail!("--seeds and --budget must be at least 1");
    }
    let mut base_table = toml::Table::try_from(&s.config).context("the experiment as TOML")?;
    base_table.remove("stop");
    set(&mut base_table, "stop.max_trajectories", toml::Value::Integer(s.budget as i64))?;
    base_table
        .insert("seeds".into(), toml::Value::Array((0..s.seeds as i64).map(toml::Value::Integer).collect()));
    let grid = cells(&s.axes);
    let mut planned = Vec::new();
    for cell in &grid {
        let mut table = base_table.clone();
        for (axis, &i) in s.axes.iter().zip(cell) {
            set(&mut table, &axis.key, axis.values[i].clone())?;
        }
        let name = cell_name(&s.axes, cell);
        let config: ExperimentConfig = table
            .try_into()
            .map_err(|e: toml::de::Error| anyhow::anyhow!("{}", e.to_string().trim_end()))
            .with_context(|| format!("cell {name}"))?;
        let config = ExperimentConfig { name: format!("{}-{name}", s.config.name), ..config };
        let exp = config.check(s.base.clone()).with_context(|| format!("cell {name}"))?;
        let values: Vec<String> = s.axes.iter().zip(cell).map(|(a, &i)| shown(&a.values[i])).collect();
        planned.push((name, values, exp));
    }
    check_memory(&planned)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let done = AtomicUsize::new(0);
    let total = planned.len();
    let options = RunOptions { quiet: true, checkpoint_every: Some(10) };
    let results: Vec<Cell> = planned
        .par_iter()
        .map(|(name, values, exp)| {
            let dir = out.join(name);
            let toml = exp.config.to_toml()?;
            let summary_path = dir.join("summary.json");
            let config_path = dir.join("config.toml");
            if config_path.exists() {
                // The same experiment, whatever the layout of its text.
                let text = std::fs::read_to_string(&config_path)
                    .with_context(|| format!("reading {}", config_path.display()))?;
                if crate::experiment::parse(&text).ok().as_ref() != Some(&exp.config) {
                    bail!("{}: run with other settings; choose another --out", dir.display());
                }
            }
            if !summary_path.exists() {
                std::fs::create_dir_all(&dir)?;
                write_atomic(&config_path, toml.as_bytes())?;
                run_in(exp, &dir, &options).with_context(|| format!("cell {name}"))?;
            }
            let summary: Summary = read_json(&summary_path)?;
            let cell = summarise(name, values.clone(), &summary);
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            if !quiet {
                let (mean, _, min) = cell.objective();
                eprintln!(
                    "[{k}/{total}] {name}: certified {}/{}, E[J] mean {mean:.2} (min {min:.2})",
                    cell.certified(),
                    cell.seeds.len()
                );
            }
            Ok(cell)
        })
        .collect::<Result<_>>()?;
    write_tables(s, out, &results)?;
    let rows: Vec<SweepRow> =
        results.iter().map(|c| SweepRow { values: &c.values, seeds: &c.seeds }).collect();
    sweep_chart(&rows, &s.config.name, &out.join("sweep.png"))?;
    Ok(results)
}

/// The cells run side by side, one per thread at most: the largest that may run at
/// once must fit in memory together (each fits alone: `ExperimentConfig::check`).
fn check_memory(planned: &[(String, Vec<String>, Experiment)]) -> Result<()> {
    let threads = rayon::current_num_threads();
    let mut parts: Vec<memory::Part> = planned
        .iter()
        .map(|(name, _, exp)| memory::Part {
            what: format!("cell {name}"),
            keys: vec![format!("running {} cells at once (--threads)", threads.min(planned.len()))],
            bytes: memory::estimate(&exp.memory_shape(), threads).total(),
        })
        .collect();
    parts.sort_by(|a, b| b.bytes.total_cmp(&a.bytes));
    parts.truncate(threads);
    memory::check(&memory::Estimate { dim: 0.0, parts }, memory::Limit::here())
}

fn summarise(name: &str, values: Vec<String>, summary: &Summary) -> Cell {
    let seeds = &summary.seeds;
    let n = seeds.len() as f64;
    Cell {
        values,
        name: name.to_string(),
        seeds: seeds.iter().map(|s| (s.returned.objective, s.returned.certified)).collect(),
        constraint: seeds.iter().map(|s| s.returned.constraint).sum::<f64>() / n,
        max_ucb: seeds
            .iter()
            .map(|s| s.returned.certificate.as_ref().map_or(s.returned.constraint, |c| c.ucb))
            .fold(f64::NEG_INFINITY, f64::max),
        trajectories: seeds.iter().map(|s| s.trajectories as f64).sum::<f64>() / n,
        wall_seconds: seeds.iter().map(|s| s.wall_seconds).sum(),
    }
}

fn write_tables(s: &Sweep, out: &Path, cells: &[Cell]) -> Result<()> {
    let keys: Vec<&str> = s.axes.iter().map(|a| a.key.as_str()).collect();
    let header: Vec<String> = keys
        .iter()
        .map(|k| k.to_string())
        .chain(
            [
                "seeds",
                "certified",
                "objective_mean",
                "objective_sd",
                "objective_min",
                "constraint_mean",
                "max_ucb",
            ]
            .into_iter()
            .chain(["learning_trajectories", "wall_seconds", "folder"])
            .map(String::from),
        )
        .collect();
    let row = |c: &Cell| -> Vec<String> {
        let (mean, sd, min) = c.objective();
        c.values
            .iter()
            .cloned()
            .chain([
                c.seeds.len().to_string(),
                c.certified().to_string(),
                format!("{mean:.4}"),
                format!("{sd:.4}"),
                format!("{min:.4}"),
                format!("{:.4}", c.constraint),
                format!("{:.4}", c.max_ucb),
                format!("{:.0}", c.trajectories),
                format!("{:.2}", c.wall_seconds),
                c.name.clone(),
            ])
            .collect()
    };
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(&header)?;
    for c in cells {
        csv.write_record(row(c))?;
    }
    write_atomic(&out.join("sweep.csv"), &csv.into_inner().context("writing sweep.csv")?)?;

    let mut sorted: Vec<&Cell> = cells.iter().collect();
    sorted
        .sort_by(|a, b| b.certified().cmp(&a.certified()).then(b.objective().0.total_cmp(&a.objective().0)));
    let mut md = format!(
        "# Sweep of `{}`: {} seeds, {} learning trajectories per seed\n\n\
         E[J] and H are the returned policy's, on the certification trajectories; certified: its upper \
         confidence bound on H is <= d = {}. Most certified first, then largest mean E[J].\n\n",
        s.config.name, s.seeds, s.budget, s.config.task.bound
    );
    md += &format!("| {} | certified | E[J] mean ± sd | E[J] min | H mean | max UCB |\n", keys.join(" | "));
    md += &format!("|{}\n", "---|".repeat(keys.len() + 5));
    for c in sorted {
        let (mean, sd, min) = c.objective();
        md += &format!(
            "| {} | {}/{} | {mean:.2} ± {sd:.2} | {min:.2} | {:.3} | {:.3} |\n",
            c.values.join(" | "),
            c.certified(),
            c.seeds.len(),
            c.constraint,
            c.max_ucb
        );
    }
    write_atomic(&out.join("sweep.md"), md.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_toml_values_and_bare_words() {
        let a = parse_axis("cce.n=20, 50").unwrap();
        assert_eq!(
            (a.key.as_str(), a.values.clone()),
            ("cce.n", vec![toml::Value::Integer(20), toml::Value::Integer(50)])
        );
        let w = parse_axis("cce.weights=uniform,\"rank\"").unwrap();
        assert_eq!(w.values, vec![toml::Value::String("uniform".into()), toml::Value::String("rank".into())]);
        let h = parse_axis("task.scenario.nav.hidden=[16,16],[30, 30]").unwrap();
        assert_eq!(h.values.len(), 2);
        assert!(
            parse_axis("cce.n").is_err() && parse_axis("=1").is_err() && parse_axis("cce.n=1,,2").is_err()
        );
    }

    #[test]
    fn the_grid_is_the_cartesian_product_in_order() {
        let axes = vec![parse_axis("a.x=1,2").unwrap(), parse_axis("b.y=p,q,r").unwrap()];
        let c = cells(&axes);
        assert_eq!(c.len(), 6);
        assert_eq!(c[0], vec![0, 0]);
        assert_eq!(c[1], vec![0, 1]);
        assert_eq!(c[5], vec![1, 2]);
        assert_eq!(cell_name(&axes, &c[5]), "x=2_y=r");
    }
}
