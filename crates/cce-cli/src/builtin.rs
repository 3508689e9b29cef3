//! The built-in experiments, embedded in the binary (`cce list`, `cce show NAME`), and
//! the loading of an experiment by built-in name or file path.

use crate::experiment::{parse, ExperimentConfig};
use anyhow::{bail, Context, Result};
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

/// A built-in experiment by name.
pub fn builtin(name: &str) -> Option<Result<ExperimentConfig>> {
    BUILTIN
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(n, _, text)| parse(text).with_context(|| format!("built-in experiment {n}")))
}

/// A built-in experiment's name or a TOML file's path.
pub fn load(name_or_path: &str) -> Result<(ExperimentConfig, PathBuf)> {
    if let Some(config) = builtin(name_or_path) {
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

/// What `cce show NAME` prints: the built-in file's opening comments, then the
/// experiment as [`ExperimentConfig::to_toml`] writes it.
pub fn show(name: &str) -> Option<Result<String>> {
    let (_, _, text) = BUILTIN.iter().find(|(n, _, _)| *n == name)?;
    let comments: String =
        text.lines().take_while(|l| l.starts_with('#')).map(|l| format!("{l}\n")).collect();
    let shown = builtin(name)?.and_then(|c| c.to_toml()).map(|t| format!("{comments}\n{t}"));
    Some(shown)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::InitKind;
    use cce_rl::TaskConfig;

    /// The embedded files are the library's experiments and defaults, written out.
    #[test]
    fn builtin_files_match_the_library() {
        let d = cce_rl::defaults::nav_cce();
        for (name, k) in
            [("nav-exp1", 1), ("nav-exp1-feasible", 1), ("nav-exp2", 2), ("nav-exp3", 3), ("nav-exp4", 4)]
        {
            let c = builtin(name).unwrap().unwrap();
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
            let c = builtin(name).unwrap().unwrap();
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
            let shown = show(name).unwrap().unwrap();
            assert_eq!(parse(&shown).unwrap(), builtin(name).unwrap().unwrap(), "{name}");
            assert_eq!(&shown, text, "{name}: experiments/{name}.toml is not in the form `cce show` prints");
            assert!(!shown.contains(".objective") && !shown.contains(".cost"), "{name}: nested functionals");
        }
        assert!(show("nope").is_none());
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
