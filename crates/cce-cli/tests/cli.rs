//! CLI tests with tiny budgets: every built-in experiment runs and writes consistent
//! outputs; bad input fails clearly and leaves nothing behind; a run killed with
//! SIGKILL and resumed (CCE's, and each gradient baseline's) ends with the same numbers
//! as an uninterrupted one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

fn cce() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cce"))
}

fn run_ok(args: &[&str]) -> Output {
    let out = cce().args(args).output().expect("cce runs");
    assert!(out.status.success(), "cce {args:?} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cce-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A built-in experiment with its budget cut down, written to `dir/NAME.toml`.
fn tiny(name: &str, dir: &Path, n: i64, iterations: i64) -> PathBuf {
    let text = String::from_utf8(run_ok(&["show", name]).stdout).unwrap();
    let mut doc: toml::Table = text.parse().unwrap();
    doc["seeds"] = toml::Value::Array(vec![0.into(), 1.into()]);
    doc["cce"].as_table_mut().unwrap()["n"] = n.into();
    doc["stop"] = toml::Value::Table(toml::toml! { max_iterations = iterations });
    doc["eval"] = toml::Value::Table(toml::toml! { trajectories = 50 });
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
    path
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    csv::Reader::from_path(path).unwrap().deserialize().map(|r| r.unwrap()).collect()
}

/// A PNG that is an image of something: its size, and many distinct colours.
fn check_png(path: &Path) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert!(info.width >= 300 && info.height >= 300, "{}: {}x{}", path.display(), info.width, info.height);
    let pixels: std::collections::HashSet<&[u8]> = buf[..info.buffer_size()].chunks(3).collect();
    assert!(pixels.len() > 20, "{} looks blank ({} colours)", path.display(), pixels.len());
}

#[test]
fn every_builtin_runs_and_its_outputs_agree() {
    let dir = scratch("builtins");
    let list = String::from_utf8(run_ok(&["list"]).stdout).unwrap();
    let names: Vec<&str> = list.lines().map(|l| l.split_whitespace().next().unwrap()).collect();
    assert_eq!(
        names,
        [
            "nav-exp1",
            "nav-exp1-feasible",
            "nav-exp2",
            "nav-exp3",
            "nav-exp4",
            "nav-world-a",
            "nav-world-b",
            "lqr",
            "lqr-exact"
        ]
    );
    for name in names {
        let file = tiny(name, &dir, 20, 3);
        let out = dir.join(format!("run-{name}"));
        run_ok(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
        let summary = json(&out.join("summary.json"));
        let rows = csv_rows(&out.join("curves.csv"));
        assert_eq!(rows.len(), 6, "{name}: 2 seeds x 3 iterations");
        assert_eq!(summary["experiment"], name);
        assert_eq!(summary["algorithm"], "cce");
        for s in summary["seeds"].as_array().unwrap() {
            let seed = s["seed"].as_u64().unwrap();
            let mine: Vec<_> = rows.iter().filter(|r| r["seed"] == seed.to_string()).collect();
            let last = mine.last().unwrap();
            assert_eq!(mine.len() as u64, s["iterations"].as_u64().unwrap());
            assert_eq!(last["trajectories"], s["trajectories"].to_string(), "{name}");
            assert_eq!(last["evaluations"], s["evaluations"].to_string());
            let li = &s["last_iteration"];
            assert_eq!(last["objective"].parse::<f64>().unwrap(), li["objective"].as_f64().unwrap());
            assert_eq!(last["constraint"].parse::<f64>().unwrap(), li["constraint"].as_f64().unwrap());
            assert_eq!(last["feasible"], li["feasible"].to_string());
            let h = s["constraint"].as_f64().unwrap();
            assert_eq!(s["feasible"].as_bool().unwrap(), h <= summary["bound"].as_f64().unwrap());
            assert!(out.join(format!("policy-{seed}.json")).exists());
            // The saved policy evaluates through `cce eval`.
            let policy = out.join(format!("policy-{seed}.json"));
            let e = run_ok(&[
                "eval",
                policy.to_str().unwrap(),
                "--experiment",
                name,
                "--trajectories",
                "20",
                "--json",
            ]);
            let e: serde_json::Value = serde_json::from_slice(&e.stdout).unwrap();
            assert!(e["estimate"]["objective"].as_f64().unwrap().is_finite());
            // A certificate on the 20 trajectories, except for the exact lqr (H is known).
            let certified = &e["certificate"];
            assert_eq!(certified.is_null(), name == "lqr-exact", "{name}: {e}");
            if !certified.is_null() {
                assert_eq!(certified["trajectories"].as_u64(), Some(20), "{name}");
            }
        }
        check_png(&out.join("curves.png"));
        assert!(std::fs::read_to_string(out.join("curves.svg")).unwrap().contains("<svg"));
        if name.starts_with("nav") {
            check_png(&out.join("trajectories.png"));
        }
        // config.toml reruns the experiment exactly.
        let again = dir.join(format!("again-{name}"));
        run_ok(&["run", out.join("config.toml").to_str().unwrap(), "--out", again.to_str().unwrap(), "-q"]);
        assert_eq!(without_wall_time(&out.join("curves.csv")), without_wall_time(&again.join("curves.csv")));
    }
}

#[test]
fn show_prints_an_experiment_that_parses_back() {
    let text = String::from_utf8(run_ok(&["show", "nav-exp3"]).stdout).unwrap();
    let doc: toml::Table = text.parse().unwrap();
    assert_eq!(doc["name"].as_str(), Some("nav-exp3"));
    assert_eq!(doc["task"]["bound"].as_float(), Some(-5.0));
    let out = cce().args(["show", "nope"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cce list"));
}

/// Bad experiment files fail with a message naming the problem, a non-zero exit
/// code, and no run folder.
#[test]
fn bad_experiment_files_fail_clearly() {
    let dir = scratch("bad");
    let good = std::fs::read_to_string(tiny("lqr", &dir, 20, 2)).unwrap();
    let cases = [
        ("unknown-key", good.replace("[cce]\n", "[cce]\nrhoo = 0.2\n"), "rhoo"),
        ("rho", good.replace("rho = 0.1", "rho = 1.5"), "rho (1.5) must lie in (0, 1)"),
        ("wrong-type", good.replace("n = 20", "n = \"many\""), "n"),
        ("bad-bound", good.replace("bound = 10.0", "bound = nan"), "bound"),
        ("no-stop", good.replace("max_iterations = 2", "max_iterations = 0"), "max_iterations"),
        ("bad-std", good.replace("std = 3.0", "std = -1.0"), "std (-1)"),
    ];
    for (name, text, needle) in cases {
        assert_ne!(text, good, "{name}: the replacement did not apply");
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        let out_dir = dir.join(format!("out-{name}"));
        let out =
            cce().args(["run", file.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name} succeeded");
        assert!(stderr.contains(needle), "{name}: {stderr}");
        assert!(stderr.contains(file.to_str().unwrap()), "{name}: the message names the file: {stderr}");
        assert!(!out_dir.exists(), "{name}: a run folder was left behind");
    }
    let missing = dir.join("missing.toml");
    let out = cce().args(["run", missing.to_str().unwrap()]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no such file"));
}

/// Experiments that would need more memory than any machine here has are refused
/// before anything is allocated or written, by a message naming the key, not by an
/// allocation failure with a backtrace.
#[test]
fn experiments_too_large_for_memory_are_refused() {
    let dir = scratch("memory");
    let good = std::fs::read_to_string(tiny("nav-exp1", &dir, 20, 3)).unwrap();
    let cases = [
        // D = 4 x 10^5 + 10^10 + ... parameters: 20 samples alone are 1.6 TB.
        (
            "hidden",
            good.replace("hidden = [30, 30]", "hidden = [100000, 100000]"),
            "task.scenario.nav.hidden = [100000, 100000]",
        ),
        // 10^9 trajectories of 64 bytes in flight per policy: 64 GB and more.
        (
            "trajectories",
            good.replace("trajectories = 1\n", "trajectories = 1000000000\n"),
            "task.trajectories = 1000000000",
        ),
        // A full covariance with hidden [300, 300] (D = 92,402): D^2 f64s are 68 GB.
        (
            "full",
            good.replace("hidden = [30, 30]", "hidden = [300, 300]")
                .replace("covariance = \"diag\"", "covariance = \"full\""),
            "init.covariance = \"full\"",
        ),
        // A gradient baseline's batch: 10^8 trajectories x 30 steps of 300 bytes and more.
        (
            "cpo-batch",
            good.replace("algorithm = \"cce\"", "algorithm = \"cpo\"")
                + "\n[cpo]\nbatch_trajectories = 100000000\n",
            "cpo.batch_trajectories = 100000000",
        ),
    ];
    for (name, text, needle) in cases {
        assert_ne!(text, good, "{name}: the replacement did not apply");
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        for command in ["run", "sweep"] {
            let out_dir = dir.join(format!("out-{name}-{command}"));
            let out = cce()
                .args([command, file.to_str().unwrap(), "--out", out_dir.to_str().unwrap(), "--threads", "2"])
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{name} {command} succeeded");
            assert!(stderr.contains(needle) && stderr.contains(" about "), "{name} {command}: {stderr}");
            assert!(stderr.contains("more than the"), "{name} {command}: {stderr}");
            assert!(!stderr.contains("panicked") && !stderr.contains("memory allocation"), "{stderr}");
            assert!(!out_dir.exists(), "{name} {command}: a folder was left behind");
        }
    }
}

#[test]
fn an_existing_run_folder_is_not_overwritten_and_unseeded_runs_record_their_seed() {
    let dir = scratch("existing");
    let text = std::fs::read_to_string(tiny("lqr-exact", &dir, 10, 2)).unwrap();
    let unseeded: String = text.lines().filter(|l| !l.starts_with("seeds")).collect::<Vec<_>>().join("\n");
    let file = dir.join("unseeded.toml");
    std::fs::write(&file, unseeded).unwrap();
    let out = dir.join("run");
    run_ok(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]);
    let config: toml::Table = std::fs::read_to_string(out.join("config.toml")).unwrap().parse().unwrap();
    assert_eq!(config["seeds"].as_array().map(Vec::len), Some(1), "the drawn seed is recorded");
    let again = cce().args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    run_ok(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q", "--force"]);
}

/// curves.csv without its wall_seconds column.
fn without_wall_time(path: &Path) -> Vec<Vec<String>> {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let wall = reader.headers().unwrap().iter().position(|h| h == "wall_seconds").unwrap();
    reader
        .records()
        .map(|r| {
            r.unwrap().iter().enumerate().filter(|(i, _)| *i != wall).map(|(_, v)| v.to_string()).collect()
        })
        .collect()
}

/// summary.json without wall times.
fn summary_without_wall_time(path: &Path) -> serde_json::Value {
    let mut s = json(path);
    for seed in s["seeds"].as_array_mut().unwrap() {
        seed["wall_seconds"] = serde_json::Value::Null;
    }
    s
}

/// Curve rows saved in a checkpoint so far (0 if there is none yet).
fn checkpoint_rows(path: &Path) -> usize {
    let Ok(text) = std::fs::read_to_string(path) else { return 0 };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else { return 0 };
    let done: usize = v["completed"]
        .as_array()
        .map_or(0, |c| c.iter().map(|r| r["rows"].as_array().map_or(0, Vec::len)).sum());
    done + v["current"]["rows"].as_array().map_or(0, Vec::len)
}

/// Runs `file` uninterrupted into `dir/reference`, then again, killed with SIGKILL once
/// its checkpoint holds each of `kill_rows` curve rows, and resumed: every resumed run
/// ends with the reference's curves and summary (but wall times) and policies, byte for
/// byte. Returns how many runs were killed before they finished, and how many of those
/// in the middle of a seed (the checkpoint holding a seed's state).
fn kill_and_resume(dir: &Path, file: &Path, kill_rows: &[usize]) -> (usize, usize) {
    let reference = dir.join("reference");
    let run = |out: &Path| {
        let args =
            ["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q", "--checkpoint-every", "1"];
        cce().args(args).spawn().unwrap()
    };
    assert!(run(&reference).wait().unwrap().success());
    let (mut interrupted, mut mid_seed) = (0, 0);
    for (i, &rows) in kill_rows.iter().enumerate() {
        let out = dir.join(format!("killed-{i}"));
        let mut child = run(&out);
        let started = std::time::Instant::now();
        while checkpoint_rows(&out.join("checkpoint.json")) < rows
            && child.try_wait().unwrap().is_none()
            && started.elapsed() < Duration::from_secs(120)
        {
            std::thread::sleep(Duration::from_millis(2));
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        if out.join("summary.json").exists() {
            continue; // it finished before the kill
        }
        interrupted += 1;
        // Every file present parses: nothing is half-written.
        for entry in std::fs::read_dir(&out).unwrap() {
            let path = entry.unwrap().path();
            match path.extension().and_then(|e| e.to_str()) {
                Some("json") => drop(json(&path)),
                Some("toml") => drop(std::fs::read_to_string(&path).unwrap().parse::<toml::Table>().unwrap()),
                _ => {}
            }
        }
        let checkpoint = out.join("checkpoint.json");
        if checkpoint.exists() && !json(&checkpoint)["current"].is_null() {
            mid_seed += 1;
        }
        run_ok(&["resume", out.to_str().unwrap(), "-q"]);
        assert_eq!(
            without_wall_time(&out.join("curves.csv")),
            without_wall_time(&reference.join("curves.csv"))
        );
        assert_eq!(
            summary_without_wall_time(&out.join("summary.json")),
            summary_without_wall_time(&reference.join("summary.json"))
        );
        for seed in [0, 1] {
            let name = format!("policy-{seed}.json");
            assert_eq!(
                std::fs::read(out.join(&name)).unwrap(),
                std::fs::read(reference.join(&name)).unwrap()
            );
        }
    }
    (interrupted, mid_seed)
}

#[test]
fn killed_and_resumed_runs_end_identical() {
    let dir = scratch("resume");
    let file = tiny("nav-exp1", &dir, 60, 40);
    // Kill points: once the checkpoint holds this many curve rows (2 seeds x 40).
    let (interrupted, _) = kill_and_resume(&dir, &file, &[2, 25, 41, 70]);
    assert!(interrupted >= 3, "only {interrupted} of 4 runs were killed mid-run");
}

/// The gradient baselines checkpoint mid-seed too (policy, baselines, multiplier, Adam
/// moments), and a killed baseline resumes mid-seed with the same numbers.
#[test]
fn killed_and_resumed_baselines_end_identical() {
    let dir = scratch("resume-baselines");
    let text = std::fs::read_to_string(tiny("nav-exp4", &dir, 20, 3)).unwrap();
    for (algorithm, extra) in [
        ("trpo", "[trpo]\npenalty = 100.0\nbatch_trajectories = 25\n"),
        ("cpo", "[cpo]\nbatch_trajectories = 25\n"),
        ("ppo_lagrangian", "[ppo_lagrangian]\nbatch_trajectories = 25\n"),
    ] {
        let mut doc: toml::Table = text.parse().unwrap();
        doc["algorithm"] = algorithm.into();
        // 40 iterations per seed.
        doc["stop"] = toml::Value::Table(toml::toml! { max_trajectories = 1000 });
        let file = dir.join(format!("{algorithm}.toml"));
        std::fs::write(&file, format!("{}\n{extra}", toml::to_string(&doc).unwrap())).unwrap();
        let sub = dir.join(algorithm);
        std::fs::create_dir_all(&sub).unwrap();
        // Kill points in rows (2 seeds x 40): in seed 0, just into seed 1, late in seed 1.
        let (interrupted, mid_seed) = kill_and_resume(&sub, &file, &[3, 20, 45, 70]);
        assert!(interrupted >= 3 && mid_seed >= 2, "{algorithm}: {interrupted} killed, {mid_seed} mid-seed");
    }
}

#[test]
fn bench_rollout_prints_json() {
    let out = run_ok(&["bench", "rollout", "--policies", "20", "--trajectories", "4", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["env_steps_per_sec"].as_f64().unwrap() > 0.0);
    assert_eq!(v["policies"], 20);
}

#[test]
fn bench_iteration_splits_an_iteration() {
    let out = run_ok(&["bench", "iteration", "--iterations", "1", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (v["policies"].as_u64(), v["trajectories"].as_u64(), v["dim"].as_u64()),
        (Some(100), Some(10), Some(1142))
    );
    for phase in ["sampling_seconds", "rollout_seconds", "update_seconds"] {
        assert!(v[phase].as_f64().unwrap() > 0.0, "{phase}: {}", v[phase]);
    }
}

/// The gradient baselines run from the same experiment files and write the same files.
#[test]
fn baselines_write_the_same_outputs() {
    let dir = scratch("baselines");
    let text = std::fs::read_to_string(tiny("nav-exp4", &dir, 20, 3)).unwrap();
    for (algorithm, extra) in [
        ("trpo", "[trpo]\npenalty = 100.0\n"),
        ("cpo", ""),
        ("ppo_lagrangian", "[ppo_lagrangian]\nbatch_trajectories = 20\n"),
    ] {
        let mut doc: toml::Table = text.parse().unwrap();
        doc["algorithm"] = algorithm.into();
        doc["stop"] = toml::Value::Table(toml::toml! { max_trajectories = 150 });
        let body = format!("{}\n{extra}", toml::to_string(&doc).unwrap());
        let file = dir.join(format!("{algorithm}.toml"));
        std::fs::write(&file, body).unwrap();
        let out = dir.join(format!("run-{algorithm}"));
        run_ok(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]);
        let summary = json(&out.join("summary.json"));
        let rows = csv_rows(&out.join("curves.csv"));
        assert_eq!(summary["algorithm"], algorithm);
        for s in summary["seeds"].as_array().unwrap() {
            let seed = s["seed"].as_u64().unwrap().to_string();
            let mine: Vec<_> = rows.iter().filter(|r| r["seed"] == seed).collect();
            let last = mine.last().unwrap();
            assert_eq!(last["algorithm"], algorithm);
            assert!(last["trajectories"].parse::<u64>().unwrap() <= 150);
            assert_eq!(last["trajectories"], s["trajectories"].to_string());
            assert_eq!(
                last["objective"].parse::<f64>().unwrap(),
                s["last_iteration"]["objective"].as_f64().unwrap()
            );
            assert!(!last["sampled_objective"].is_empty(), "the sampled-action policy is reported too");
            let policy = out.join(format!("policy-{seed}.json"));
            let e = run_ok(&[
                "eval",
                policy.to_str().unwrap(),
                "--experiment",
                "nav-exp4",
                "--trajectories",
                "20",
                "--json",
            ]);
            let e: serde_json::Value = serde_json::from_slice(&e.stdout).unwrap();
            assert!(e["estimate"]["constraint"].as_f64().unwrap() <= 0.0);
            assert_eq!(e["certificate"]["candidates"].as_array().map(Vec::len), Some(1));
        }
        check_png(&out.join("curves.png"));
        check_png(&out.join("trajectories.png"));
    }
    // A baseline on a task it cannot run is refused before anything is written.
    let lqr = std::fs::read_to_string(tiny("lqr", &dir, 20, 2))
        .unwrap()
        .replace("algorithm = \"cce\"", "algorithm = \"cpo\"");
    let file = dir.join("cpo-lqr.toml");
    std::fs::write(&file, lqr).unwrap();
    let out_dir = dir.join("cpo-lqr");
    let out =
        cce().args(["run", file.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]).output().unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("nav task"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!out_dir.exists());
}

/// `cce reproduce --figures` on a tiny budget: every algorithm on every experiment of
/// the study, both figures and the report.
#[test]
fn reproduce_figures_writes_the_report_and_both_figures() {
    let dir = scratch("reproduce");
    let out = dir.join("study");
    run_ok(&["reproduce", "--quick", "--figures", "--budgets", "200", "--out", out.to_str().unwrap(), "-q"]);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for experiment in ["nav-exp1", "nav-exp2", "nav-exp3", "nav-exp4", "nav-exp1-feasible"] {
        for algorithm in ["cce", "cpo", "trpo", "ppo_lagrangian"] {
            assert!(
                report.contains(&format!("| {experiment} | {algorithm} |")),
                "{experiment} {algorithm}:\n{report}"
            );
            assert!(out.join(format!("{experiment}-{algorithm}-200")).join("summary.json").exists());
        }
    }
    assert!(report.contains("| nav-exp4 | trpo (J - 100 Z) |"), "{report}");
    check_png(&out.join("figure1.png"));
    check_png(&out.join("figure2.png"));
}
