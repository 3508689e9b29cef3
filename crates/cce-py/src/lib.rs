//! # cce-py: Python bindings of cce (PyO3)
//!
//! A thin layer that only converts: numpy arrays and Python scalars in, the core's
//! types ([`cce_core::Cce`], [`cce_core::CceConfig`], [`cce_core::StopRules`]) do the
//! work, numpy arrays and plain dicts out. Every core error becomes a `ValueError`
//! with the core's message.
//!
//! ## Map
//! - [`optimizer`]: [`PyCce`] (`cce.CCE` in Python), the ask/tell optimizer over a
//!   diagonal or full Gaussian, with the stopping rules and a plain-data state for
//!   `state_dict` and pickling.
//! - `derive_seed` (Python): the core's named random streams, so that Python-side
//!   evaluators seed episodes exactly as the core's run loop seeds evaluations.
//! - `CERTIFY_STREAM`, `RECERTIFY_STREAM` (Python): the stream indices of the
//!   certification episodes, from cce-core's table (`cce_core::streams`).
//! - `certify` (Python): the core's certification of candidate policies from their
//!   per-trajectory returns (an upper confidence bound on each H, Bonferroni over the
//!   candidates); `support` has a tuple form, see [`certify`].
//! - [`envs`]: cce-rl's built-in tasks (`cce._core.Task`): batched evaluation of a
//!   population and step-wise episodes for the Gymnasium environments of `cce.envs`.
//!
//! The pure-Python parts (the one-call `optimize`, MLP policies, local and Ray
//! evaluators, the Gymnasium environments) live in `python/cce/`; the conversions
//! shared by the classes are in `convert`.

pub mod certify;
mod convert;
pub mod envs;
pub mod optimizer;
pub mod velocity;

use cce_core::rng::Purpose;
use pyo3::prelude::*;

pub(crate) use convert::{value_error, Floats};
pub use optimizer::PyCce;

/// derive_seed(seed, purpose, a, b) -> int: the core's seed for the stream
/// (seed, purpose, a, b); purpose is "sample", "evaluation", "mean_evaluation" or
/// "user". The core's run loop evaluates sample i of iteration l with
/// derive_seed(seed, "evaluation", l, i).
#[pyfunction]
fn derive_seed(seed: u64, purpose: &str, a: u64, b: u64) -> PyResult<u64> {
    let purpose = match purpose {
        "sample" => Purpose::Sample,
        "evaluation" => Purpose::Evaluation,
        "mean_evaluation" => Purpose::MeanEvaluation,
        "user" => Purpose::User,
        other => {
            return Err(value_error(format!(
                "purpose ({other:?}) must be \"sample\", \"evaluation\", \"mean_evaluation\" or \"user\""
            )))
        }
    };
    Ok(cce_core::rng::derive_seed(seed, purpose, a, b))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCce>()?;
    m.add_class::<envs::PyTask>()?;
    m.add_class::<envs::PyNavEpisode>()?;
    m.add_class::<envs::PyLqrEpisode>()?;
    m.add_class::<velocity::PyVelocityStepper>()?;
    m.add_function(wrap_pyfunction!(derive_seed, m)?)?;
    m.add("CERTIFY_STREAM", cce_core::streams::CERTIFICATION)?;
    m.add("RECERTIFY_STREAM", cce_core::streams::RECERTIFICATION)?;
    m.add_function(wrap_pyfunction!(certify::certify, m)?)?;
    m.add_function(wrap_pyfunction!(optimizer::_from_state_dict, m)?)?;
    Ok(())
}
