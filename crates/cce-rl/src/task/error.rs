//! The errors of a task: invalid configs and failed evaluations.

use crate::functional::FunctionalError;
use crate::lqr::LqrError;
use crate::nav::NavError;
use crate::policy::PolicyError;
use cce_core::CertifyError;

/// An invalid task, or a failed evaluation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TaskError {
    /// A field is out of range.
    #[error("task.{field} ({value}) must {rule}")]
    Field {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The rule.
        rule: &'static str,
    },
    /// The nav constants are invalid.
    #[error(transparent)]
    Nav(#[from] NavError),
    /// The lqr constants are invalid.
    #[error(transparent)]
    Lqr(#[from] LqrError),
    /// J or Z is invalid.
    #[error("{which}: {source}")]
    Functional {
        /// "objective" or "cost".
        which: &'static str,
        /// What is wrong.
        source: FunctionalError,
    },
    /// The policy shape or parameters are invalid.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// A parameter is not finite.
    #[error("theta[{index}] = {value} is not finite")]
    Theta {
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// G = E[exp J] is not a positive finite f64.
    #[error(
        "G = E[exp J] = {g} is not finite and > 0 (J ranges over [{j_min}, {j_max}]): rescale J \
         so that exp(J) stays within f64"
    )]
    ObjectiveRange {
        /// G.
        g: f64,
        /// The smallest J.
        j_min: f64,
        /// The largest J.
        j_max: f64,
    },
    /// The certification failed.
    #[error(transparent)]
    Certify(#[from] CertifyError),
    /// Only nav experiments 1-4 exist.
    #[error("nav experiment {0} does not exist (1-4)")]
    Experiment(u32),
    /// What was asked needs simulated trajectories (not the exact lqr mode) or the nav
    /// scenario.
    #[error("{0} is not available for this task")]
    Unsupported(&'static str),
}
