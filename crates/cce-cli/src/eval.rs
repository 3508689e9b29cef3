//! `cce eval`: a saved policy's E\[J\] and H on fresh trajectories, with standard errors
//! and a certificate (a CCE policy, or a gradient baseline's mean action).

use crate::certify;
use crate::estimate::{estimate_with, gaussian_estimate};
use crate::experiment::Experiment;
use crate::files::read_json;
use crate::schema::{read_policy, PolicyFile};
use anyhow::{bail, Context, Result};
use std::path::Path;

/// `cce eval`'s options.
#[derive(Clone, Debug)]
pub struct EvalOptions {
    /// Trajectories (fresh start states).
    pub trajectories: usize,
    /// Seed of the start states.
    pub seed: u64,
    /// The best feasible policy of a `policy-SEED.json` instead of the one it returns.
    pub best: bool,
    /// The certificate's confidence.
    pub confidence: f64,
    /// Print one JSON object.
    pub json: bool,
}

/// Evaluate the policy in `policy` on `exp`'s task and print the estimate.
pub fn eval(exp: &Experiment, policy: &Path, options: &EvalOptions) -> Result<()> {
    let EvalOptions { trajectories, seed, best, confidence, json } = options.clone();
    if trajectories < 2 {
        bail!("--trajectories must be at least 2");
    }
    let certify = cce_core::CertifyConfig { confidence, trajectories };
    certify.check()?;
    let file: Option<PolicyFile> = read_json(policy).ok();
    let (e, certificate) = if let Some(gaussian) = file.as_ref().and_then(|f| f.gaussian.clone()) {
        // A gradient baseline's policy: its mean action.
        exp.task.episode(0).context("the experiment's task cannot run this policy")?;
        let env = exp.task.clone();
        let policy = gaussian.build()?;
        let e = gaussian_estimate(&env, &policy, exp.task.bound(), seed, trajectories)?;
        (e, Some(certify::gaussian(exp, &env, &policy, seed, trajectories, confidence)?))
    } else {
        let saved = if best {
            file.and_then(|f| f.best_feasible).context("no best feasible policy in this file")?
        } else {
            read_policy(policy)?
        };
        if &saved.architecture != exp.task.architecture() {
            bail!("{}: the policy's architecture does not fit the experiment's task", policy.display());
        }
        let e = estimate_with(exp, &saved.theta, seed, trajectories)?;
        let exact = matches!(exp.task.config().scenario, cce_rl::ScenarioConfig::Lqr { exact: true, .. });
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
