//! How much memory a run needs, estimated from the experiment before anything is
//! allocated, and the check that refuses a run that would not fit.
//!
//! The estimate adds up the allocations that scale with the experiment's settings
//! (the rest is a few MB whatever the settings), each a few times too large rather
//! than too small:
//!
//! | part | bytes | settings |
//! |---|---|---|
//! | population | 8 n D (the samples, n x D f64s) + 64 n | `cce.n` (n grows with `cce.beta`), the policy's D |
//! | distribution | diagonal: 8 x 8 D (moments, refit, archive copies); full: 6 x 8 D^2 (covariance, its Cholesky factor, the refit's D x D temporaries), cma: 8 x 8 D^2 (with the eigendecomposition) | `init.covariance` |
//! | checkpoint | 40 bytes per saved f64 (pretty JSON), twice (the text and its growth), for the distribution, the archive and the finished seeds' policies | |
//! | rollouts | per worker thread: a group of up to 8 policies, each its f32 weights (4 D) and 64 bytes per trajectory (start states, returns) | `task.trajectories` |
//! | certification, evaluation | 16 bytes per trajectory and candidate kept, 64 per trajectory in flight | `certify.trajectories`, `cce.archive`, `eval.trajectories` |
//! | curves | 900 bytes per iteration and seed (the row, and its JSON in the checkpoint) | `[stop]` |
//! | gradient baselines | 32 x 8 D (policy, gradients, conjugate-gradient vectors) and per step of the batch 256 bytes + 24 bytes per hidden unit (activations kept for backpropagation) | `batch_trajectories` |
//!
//! The limit is the smaller of [`FIXED_LIMIT`] and the memory the machine has free
//! (`MemAvailable` of `/proc/meminfo` on Linux; the fixed limit alone elsewhere).

use anyhow::{bail, Result};
use cce_core::{Schedules, StopRules};
use cce_rl::Architecture;
use std::fmt::Write as _;

/// No run may need more than this, whatever the machine has free: 64 GB.
pub const FIXED_LIMIT: f64 = 64e9;

/// Policies one rollout call packs at most (`cce_rl`'s largest group).
const GROUP: f64 = 8.0;
/// Bytes per trajectory in flight: its start state (24), a copy of it (24), its returns (16).
const PER_TRAJECTORY: f64 = 64.0;
/// Bytes of a saved f64 in pretty-printed JSON (indentation, digits, separator).
const JSON_F64: f64 = 40.0;
/// Bytes per curve row: in memory and in the checkpoint's JSON.
const PER_ROW: f64 = 900.0;

/// What the estimate needs to know of a run, as plain settings (the experiment's
/// checker fills it in; this module knows nothing of experiment files).
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// The policy's shape.
    pub architecture: Architecture,
    /// The nav MLP's hidden widths (None for lqr), to name the key.
    pub hidden: Option<Vec<usize>>,
    /// M, trajectories per estimate (`task.trajectories`).
    pub trajectories: usize,
    /// G and H in closed form (exact lqr): one "trajectory" per estimate.
    pub exact: bool,
    /// N, steps per trajectory.
    pub horizon: usize,
    /// The seeds run.
    pub seeds: usize,
    /// `eval.trajectories`.
    pub eval_trajectories: usize,
    /// `certify.trajectories`.
    pub certify_trajectories: usize,
    /// `[stop]`.
    pub stop: StopRules,
    /// What learns.
    pub learner: Learner,
}

/// The algorithm of a [`Shape`].
#[derive(Clone, Debug, PartialEq)]
pub enum Learner {
    /// CCE.
    Cce {
        /// n_l, its population sizes.
        schedules: Schedules,
        /// `cce.n`.
        n: usize,
        /// `cce.beta`.
        beta: f64,
        /// `cce.archive`.
        archive: usize,
        /// The covariance form.
        covariance: Form,
    },
    /// A gradient baseline.
    Gradient {
        /// Its trajectories per batch.
        batch: usize,
        /// The key of the batch size, e.g. `cpo.batch_trajectories`.
        key: &'static str,
    },
}

/// What a covariance form costs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    /// O(D) (`diag`, `sep_cma`).
    Diagonal,
    /// A D x D covariance and its Cholesky factor (`full`).
    Full,
    /// A D x D covariance and its eigendecomposition (`cma`).
    Cma,
}

/// One part of the estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// What it is, with its arithmetic, e.g. "the population: 100 samples x 1142 f64s".
    pub what: String,
    /// The experiment's settings it grows with, as `key = value`.
    pub keys: Vec<String>,
    /// Bytes.
    pub bytes: f64,
}

/// The memory a run needs, part by part.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// D, the policy's parameters.
    pub dim: f64,
    /// The parts, largest first.
    pub parts: Vec<Part>,
}

impl Estimate {
    /// Total bytes.
    pub fn total(&self) -> f64 {
        self.parts.iter().map(|p| p.bytes).sum()
    }
}

/// Bytes as a person reads them: "240 GB", "3.1 MB".
pub fn human(bytes: f64) -> String {
    let (value, unit) = [(1e12, "TB"), (1e9, "GB"), (1e6, "MB"), (1e3, "kB")]
        .into_iter()
        .find(|(scale, _)| bytes >= *scale)
        .map_or((bytes, "bytes"), |(scale, unit)| (bytes / scale, unit));
    if value >= 10.0 || unit == "bytes" {
        format!("{value:.0} {unit}")
    } else {
        format!("{value:.1} {unit}")
    }
}

/// A count with thousands separators: "10,000,800,002".
fn count(x: f64) -> String {
    if !(x.is_finite() && x.abs() < 1e18) {
        return format!("{x:e}");
    }
    let digits = format!("{:.0}", x.abs());
    let mut text = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            text.push(',');
        }
        text.push(c);
    }
    if x < 0.0 {
        text.insert(0, '-');
    }
    text
}

/// The layers of a policy as (inputs, outputs, biases), in f64 so that no width
/// overflows.
fn layers(architecture: &Architecture) -> Vec<(f64, f64, f64)> {
    match architecture {
        Architecture::Mlp { sizes } => {
            sizes.windows(2).map(|w| (w[0] as f64, w[1] as f64, w[1] as f64)).collect()
        }
        Architecture::Linear { inputs, outputs } => vec![(*inputs as f64, *outputs as f64, 0.0)],
    }
}

/// Iterations the stopping rules allow at most, and the largest population on the way
/// (None: no rule bounds the iterations).
fn reach(stop: &StopRules, schedules: &Schedules, beta: f64, per_evaluation: f64) -> (Option<f64>, f64) {
    let n1 = schedules.n(1) as f64;
    if stop.max_iterations.is_none() && stop.max_trajectories.is_none() && stop.max_evaluations.is_none() {
        return (None, n1);
    }
    let (max_it, max_traj, max_evals) = (
        stop.max_iterations.map_or(f64::INFINITY, |v| v as f64),
        stop.max_trajectories.map_or(f64::INFINITY, |v| v as f64),
        stop.max_evaluations.map_or(f64::INFINITY, |v| v as f64),
    );
    if beta == 0.0 {
        let l = max_it.min((max_traj / (n1 * per_evaluation)).ceil()).min((max_evals / n1).ceil());
        return (Some(l), n1);
    }
    // n_l changes with l: walk the schedule (at most a million steps).
    let (mut l, mut trajectories, mut evaluations, mut largest) = (0u64, 0.0, 0.0, n1);
    while (l as f64) < max_it && trajectories < max_traj && evaluations < max_evals && l < 1_000_000 {
        l += 1;
        let n = schedules.n(l) as f64;
        largest = largest.max(n);
        trajectories += n * per_evaluation;
        evaluations += n;
    }
    (Some(l as f64), largest)
}

/// The memory a run of `shape` needs with `threads` worker threads.
pub fn estimate(shape: &Shape, threads: usize) -> Estimate {
    let layers = layers(&shape.architecture);
    let dim: f64 = layers.iter().map(|(i, o, b)| i * o + b).sum::<f64>().max(1.0);
    // The rollout engine's f32 weights, output units padded to tiles of 32.
    let packed: f64 = layers.iter().map(|(i, o, _)| 4.0 * (o / 32.0).ceil() * 32.0 * (i + 1.0)).sum();
    let hidden = shape.hidden.as_ref().map(|h| format!("task.scenario.nav.hidden = {h:?}"));
    let d_keys = || hidden.iter().cloned().collect::<Vec<_>>();
    let m = shape.trajectories as f64;
    let per_evaluation = if shape.exact { 1.0 } else { m };
    let seeds = shape.seeds as f64;
    let threads = threads.max(1) as f64;
    let k = shape.certify_trajectories as f64;
    let mut parts = Vec::new();
    let mut part = |what: String, keys: Vec<String>, bytes: f64| parts.push(Part { what, keys, bytes });

    match &shape.learner {
        Learner::Gradient { batch, key } => {
            let units: f64 = layers.iter().map(|(_, o, _)| o).sum();
            let steps = *batch as f64 * shape.horizon as f64;
            part(
                format!("the policy and its update vectors: 32 x {} f64s", count(dim)),
                d_keys(),
                256.0 * dim,
            );
            let mut keys = vec![format!("{key} = {batch}")];
            keys.extend(d_keys());
            part(
                format!("the batch: {} steps x (256 bytes + 24 per hidden unit)", count(steps)),
                keys,
                steps * (256.0 + 24.0 * units),
            );
        }
        Learner::Cce { schedules, n: n1, beta, archive, covariance } => {
            let (iterations, n) = reach(&shape.stop, schedules, *beta, per_evaluation);
            let mut keys = vec![format!("cce.n = {n1}")];
            if *beta != 0.0 {
                keys.push(format!("cce.beta = {beta}"));
            }
            keys.extend(d_keys());
            part(
                format!("the population: {} samples x {} f64s", count(n), count(dim)),
                keys,
                n * (8.0 * dim + 64.0),
            );
            let archive = *archive as f64;
            let (factor, saved, form) = match covariance {
                Form::Diagonal => (8.0 * 8.0 * dim, 4.0 * dim, "diagonal"),
                Form::Full => (6.0 * 8.0 * dim * dim, 2.0 * dim * dim, "full, 6 x D^2 f64s"),
                Form::Cma => (8.0 * 8.0 * dim * dim, dim * dim, "cma, 8 x D^2 f64s"),
            };
            // The covariance form is to blame only where it costs D^2.
            let mut keys = match covariance {
                Form::Full => vec!["init.covariance = \"full\"".to_string()],
                Form::Cma => vec!["init.covariance = \"cma\"".to_string()],
                Form::Diagonal => Vec::new(),
            };
            keys.extend(d_keys());
            part(
                format!("the distribution ({form}, D = {})", count(dim)),
                keys.clone(),
                factor + 8.0 * archive * dim,
            );
            let saved = saved + (archive + 3.0 * seeds) * dim;
            part(format!("the checkpoint: {} f64s as JSON", count(saved)), keys, 2.0 * JSON_F64 * saved);
            // As `Task::evaluate_population` groups them: up to 8 policies per call, fewer
            // when that leaves under 4 calls per thread; one call per thread at a time.
            let group = (n / (4.0 * threads)).floor().clamp(1.0, GROUP);
            let workers = threads.min((n / group).ceil());
            let mut keys = vec![format!("task.trajectories = {}", shape.trajectories)];
            keys.extend(d_keys());
            part(
                format!("the rollouts: {workers} threads x {group} policies x {} trajectories", count(m)),
                keys,
                workers * group * (m * PER_TRAJECTORY + packed),
            );
            let candidates = 1.0 + archive;
            part(
                format!("certification: {candidates} candidates x {} trajectories", count(k)),
                vec![
                    format!("certify.trajectories = {}", shape.certify_trajectories),
                    format!("cce.archive = {archive}"),
                ],
                k * (16.0 * candidates + PER_TRAJECTORY),
            );
            if let Some(l) = iterations {
                part(
                    format!("the curves: {} iterations x {seeds} seeds", count(l)),
                    stop_keys(&shape.stop),
                    l * seeds * PER_ROW,
                );
            }
        }
    }
    let e = shape.eval_trajectories as f64;
    part(
        format!("the final evaluation: {} trajectories", count(e)),
        vec![format!("eval.trajectories = {}", shape.eval_trajectories)],
        e * (PER_TRAJECTORY + 16.0),
    );
    parts.sort_by(|a, b| b.bytes.total_cmp(&a.bytes));
    Estimate { dim, parts }
}

/// The `[stop]` rules that bound the iterations, as `key = value`.
fn stop_keys(stop: &StopRules) -> Vec<String> {
    [
        ("stop.max_iterations", stop.max_iterations),
        ("stop.max_trajectories", stop.max_trajectories),
        ("stop.max_evaluations", stop.max_evaluations),
    ]
    .into_iter()
    .filter_map(|(key, value)| value.map(|v| format!("{key} = {v}")))
    .collect()
}

/// Where the limit comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Limit {
    /// [`FIXED_LIMIT`].
    Fixed(f64),
    /// What the machine has free (below the fixed limit).
    Available(f64),
}

impl Limit {
    /// The limit on this machine: the smaller of the fixed one and `MemAvailable`.
    pub fn here() -> Self {
        let available = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| mem_available(&t));
        match available {
            Some(bytes) if bytes < FIXED_LIMIT => Limit::Available(bytes),
            _ => Limit::Fixed(FIXED_LIMIT),
        }
    }
    /// Bytes.
    pub fn bytes(self) -> f64 {
        match self {
            Limit::Fixed(b) | Limit::Available(b) => b,
        }
    }
}

/// `MemAvailable` of a `/proc/meminfo` text, in bytes.
fn mem_available(meminfo: &str) -> Option<f64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut words = line.split_whitespace().skip(1);
    let value: f64 = words.next()?.parse().ok()?;
    let scale = match words.next() {
        Some("kB") => 1024.0,
        None => 1.0,
        Some(_) => return None,
    };
    Some(value * scale)
}

/// Refuse an estimate above the limit, naming the settings of its largest part.
pub fn check(estimate: &Estimate, limit: Limit) -> Result<()> {
    let total = estimate.total();
    if total <= limit.bytes() {
        return Ok(());
    }
    let Some(largest) = estimate.parts.first() else { return Ok(()) };
    let keys =
        if largest.keys.is_empty() { "the experiment".to_string() } else { largest.keys.join(" and ") };
    let verb = if largest.keys.len() > 1 { "need" } else { "needs" };
    let mut detail = String::new();
    for p in estimate.parts.iter().filter(|p| p.bytes >= 0.01 * total) {
        let _ = write!(detail, "{}{}: {}", if detail.is_empty() { "" } else { "; " }, p.what, human(p.bytes));
    }
    let against = match limit {
        Limit::Fixed(b) => format!("more than the {} limit of cce", human(b)),
        Limit::Available(b) => format!("more than the {} this machine has free", human(b)),
    };
    bail!("{keys} {verb} about {} ({detail}), {against}", human(total))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sampled lqr's shape: D = 2 (linear policy), M = 10, n = 20, diagonal.
    fn lqr() -> Shape {
        let schedules =
            *cce_core::CceConfig { n: 20, ..Default::default() }.check(&[10.0]).unwrap().schedules();
        Shape {
            architecture: Architecture::Linear { inputs: 2, outputs: 1 },
            hidden: None,
            trajectories: 10,
            exact: false,
            horizon: 30,
            seeds: 2,
            eval_trajectories: 100,
            certify_trajectories: 1000,
            stop: StopRules::iterations(50),
            learner: Learner::Cce { schedules, n: 20, beta: 0.0, archive: 4, covariance: Form::Diagonal },
        }
    }

    /// The default nav MLP 4 -> 30 -> 30 -> 2 with `covariance` and `n` samples.
    fn nav(covariance: Form, n: usize) -> Shape {
        let schedules = *cce_core::CceConfig { n, ..Default::default() }.check(&[-0.5]).unwrap().schedules();
        Shape {
            architecture: Architecture::mlp(4, &[30, 30], 2),
            hidden: Some(vec![30, 30]),
            learner: Learner::Cce { schedules, n, beta: 0.0, archive: 4, covariance },
            ..lqr()
        }
    }

    /// The sampled lqr, 1 thread, by hand.
    #[test]
    fn the_estimate_of_a_small_config_is_the_hand_computed_one() {
        let e = estimate(&lqr(), 1);
        assert_eq!(e.dim, 2.0);
        let by = |what: &str| e.parts.iter().find(|p| p.what.starts_with(what)).unwrap().bytes;
        // n = 20 samples of D = 2 f64s, plus 64 bytes of bookkeeping each.
        assert_eq!(by("the population"), 20.0 * (16.0 + 64.0));
        // 8 x 8 D for the moments, plus the archive's 4 samples.
        assert_eq!(by("the distribution"), 128.0 + 4.0 * 16.0);
        // Saved: 4 D moments + (archive 4 + 3 x 2 seeds) x D = 28 f64s, 80 bytes each.
        assert_eq!(by("the checkpoint"), 28.0 * 80.0);
        // One worker, 5 policies a call (20 / (4 x 1 thread)), each 10 trajectories x 64
        // bytes and one padded tile of 32 f32 outputs x (2 inputs + 1).
        assert_eq!(by("the rollouts"), 5.0 * (640.0 + 4.0 * 32.0 * 3.0));
        assert_eq!(by("certification"), 1000.0 * (16.0 * 5.0 + 64.0));
        assert_eq!(by("the curves"), 50.0 * 2.0 * 900.0);
        assert_eq!(by("the final evaluation"), 100.0 * 80.0);
        assert_eq!(e.parts.len(), 7);
        assert!(e.parts.windows(2).all(|w| w[0].bytes >= w[1].bytes), "largest first");
    }

    #[test]
    fn a_full_covariance_costs_d_squared() {
        let e = estimate(&nav(Form::Full, 100), 2);
        assert_eq!(e.dim, 1142.0);
        let d2 = 1142.0f64 * 1142.0;
        let distribution = e.parts.iter().find(|p| p.what.starts_with("the distribution")).unwrap();
        assert!(distribution.bytes >= 48.0 * d2 && distribution.bytes < 49.0 * d2);
        assert_eq!(distribution.keys[0], "init.covariance = \"full\"");
        let diagonal = estimate(&nav(Form::Diagonal, 100), 2);
        assert!(diagonal.total() < e.total() / 100.0);
    }

    #[test]
    fn the_check_names_the_key_and_the_limit() {
        let e = estimate(&nav(Form::Diagonal, 1_000_000), 2);
        // 10^6 samples x 1142 f64s = 9.2 GB, the largest part.
        assert!(e.parts[0].what.starts_with("the population"));
        let err = check(&e, Limit::Available(2e9)).unwrap_err().to_string();
        assert!(
            err.starts_with("cce.n = 1000000 and task.scenario.nav.hidden = [30, 30] need about 9.2 GB"),
            "{err}"
        );
        assert!(err.ends_with("more than the 2.0 GB this machine has free"), "{err}");
        assert!(check(&e, Limit::Fixed(64e9)).is_ok());
    }

    #[test]
    fn mem_available_is_read_in_kb() {
        let text = "MemTotal:       24000000 kB\nMemFree:        1000 kB\nMemAvailable:   20000000 kB\n";
        assert_eq!(mem_available(text), Some(20_000_000.0 * 1024.0));
        assert_eq!(mem_available("MemTotal: 1 kB\n"), None);
        assert_eq!(human(240e9), "240 GB");
        assert_eq!(human(3.14e6), "3.1 MB");
        assert_eq!(count(10_000_800_002.0), "10,000,800,002");
        assert_eq!((count(100.0), count(1000.0), count(0.0)), ("100".into(), "1,000".into(), "0".into()));
    }
}
