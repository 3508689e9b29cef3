//! `cce bench`: the rollout engine's env-steps/s and the parts of one CCE iteration.

use anyhow::{bail, Result};

/// `cce bench rollout`: P policies x M trajectories on experiment 1.
pub fn rollout(policies: usize, trajectories: usize, json: bool) -> Result<()> {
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

/// `cce bench iteration`: whole CCE iterations, split into sampling, rollout and update.
pub fn iteration(iterations: u64, json: bool) -> Result<()> {
    if iterations == 0 {
        bail!("--iterations must be at least 1");
    }
    let r = cce_rl::bench::iteration(&cce_rl::defaults::nav_cce(), iterations, 0)?;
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
