//! The initial policy of a seed: the mean of CCE's first distribution, and the mean
//! network the gradient baselines start from (`[init] kind`).

use crate::experiment::{Experiment, InitKind};
use crate::schema::read_policy;
use anyhow::{bail, Context, Result};
use cce_core::rng::{derive_seed, Purpose};

/// Stream index (`a` of `Purpose::User`) of random initial policies.
const INIT_STREAM: u64 = cce_core::streams::CLI_INIT;

/// The initial distribution's mean for a seed.
pub fn initial_policy(exp: &Experiment, seed: u64) -> Result<Vec<f64>> {
    let init = &exp.config.init;
    let architecture = exp.task.architecture();
    Ok(match init.kind {
        InitKind::Random => architecture.init(derive_seed(seed, Purpose::User, INIT_STREAM, 0)),
        InitKind::Infeasible => {
            cce_rl::defaults::infeasible_initial_policy(&exp.task, seed)
                .context("[init] kind = \"infeasible\"")?
                .0
        }
        InitKind::Feasible => cce_rl::defaults::feasible_initial_policy(&exp.task, seed)
            .context("[init] kind = \"feasible\"")?,
        InitKind::Values => init.values.clone().context("[init] values missing")?,
        InitKind::File => {
            let file = init.file.as_ref().context("[init] file missing")?;
            let path = exp.base.join(file);
            let saved = read_policy(&path)?;
            if &saved.architecture != architecture {
                bail!("{}: the policy's architecture does not match the task's", path.display());
            }
            saved.theta
        }
    })
}
