//! `cce.certify`: the core's certification ([`cce_core::certify()`]) on per-trajectory
//! returns given as numpy arrays, and the cost support in its Python form.
//!
//! A support is `("binary", lo, hi)` (the cost takes only the values lo and hi:
//! Clopper-Pearson), `("interval", lo, hi)` (any value in [lo, hi]: empirical
//! Bernstein) or `None` (no known range: never certified).

use crate::convert::{to_py, value_error, vector, Floats};
use cce_core::{CandidateReturns, Certificate, Support};
use pyo3::prelude::*;

/// The support from its Python form (see the module doc).
pub(crate) fn support_of(support: Option<&Bound<'_, PyAny>>) -> PyResult<Support> {
    let Some(support) = support else { return Ok(Support::Unbounded) };
    let form = r#"support must be ("binary", lo, hi), ("interval", lo, hi) or None"#;
    let (kind, lo, hi) =
        support.extract::<(String, f64, f64)>().map_err(|_| value_error(format!("{form}, got {support}")))?;
    match kind.as_str() {
        "binary" => Ok(Support::Binary { lo, hi }),
        "interval" => Ok(Support::Interval { lo, hi }),
        other => Err(value_error(format!("{form}: unknown kind {other:?}"))),
    }
}

/// The support in its Python form: a tuple, or None when unbounded.
pub(crate) fn support_to_py(support: Support) -> Option<(&'static str, f64, f64)> {
    match support {
        Support::Binary { lo, hi } => Some(("binary", lo, hi)),
        Support::Interval { lo, hi } => Some(("interval", lo, hi)),
        Support::Unbounded => None,
    }
}

/// A certificate as a dict: the core's fields, plus `statement` (the sentence) and
/// `total_trajectories` (K times the number of candidates).
pub(crate) fn certificate_to_py<'py>(py: Python<'py>, c: &Certificate) -> PyResult<Bound<'py, PyAny>> {
    let dict = to_py(py, c)?;
    dict.set_item("statement", c.statement())?;
    dict.set_item("total_trajectories", c.total_trajectories())?;
    Ok(dict)
}

/// The two arrays of a (j, z) pair: any sequence of length two (tuple, list, array).
fn pair<'py>(item: &Bound<'py, PyAny>) -> Option<(Floats<'py>, Floats<'py>)> {
    if item.len().ok()? != 2 {
        return None;
    }
    Some((item.get_item(0).ok()?.extract().ok()?, item.get_item(1).ok()?.extract().ok()?))
}

/// certify(candidates, bound, support, confidence=0.95) -> dict
///
/// `candidates`: a list of (j, z) pairs of 1-D float arrays, each candidate's
/// per-trajectory objective J and cost Z on the same K fresh trajectories. `support`:
/// ("binary", lo, hi), ("interval", lo, hi) or None. Returns the certificate of the
/// returned candidate against H = E[Z] <= bound at the given confidence (Bonferroni
/// over the candidates): certified, chosen, method, confidence, trajectories, bound,
/// ucb, statement, total_trajectories and per candidate {objective: {mean, se, n},
/// constraint: {mean, se, n}, ucb, certified}.
#[pyfunction]
#[pyo3(signature = (candidates, bound, support, confidence = 0.95))]
pub(crate) fn certify<'py>(
    py: Python<'py>,
    candidates: &Bound<'py, PyAny>,
    bound: f64,
    support: Option<&Bound<'py, PyAny>>,
    confidence: f64,
) -> PyResult<Bound<'py, PyAny>> {
    if bound.is_nan() {
        return Err(value_error("bound (NaN) must be a number"));
    }
    let support = support_of(support)?;
    let mut returns = Vec::new();
    let items =
        candidates.try_iter().map_err(|_| value_error("candidates must be a list of (j, z) pairs"))?;
    for (i, item) in items.enumerate() {
        let item = item?;
        let (j, z) = pair(&item).ok_or_else(|| {
            let kind = item.get_type().name().map_or_else(|_| "?".to_string(), |n| n.to_string());
            value_error(format!("candidate {i} must be a pair (j, z) of 1-D float arrays, got {kind}"))
        })?;
        let (j, z) = (vector(&format!("candidate {i}'s j"), &j)?, vector(&format!("candidate {i}'s z"), &z)?);
        // The core rejects unequal lengths too; here the message says which candidate.
        if j.len() != z.len() {
            return Err(value_error(format!(
                "candidate {i} has {} values of j but {} of z",
                j.len(),
                z.len()
            )));
        }
        if let Some(first) = returns.first().map(|c: &CandidateReturns| c.z.len()) {
            if z.len() != first {
                return Err(value_error(format!(
                    "candidate {i} has {} trajectories, candidate 0 has {first}: every candidate must be \
                     re-evaluated on the same trajectories",
                    z.len()
                )));
            }
        }
        returns.push(CandidateReturns { j, z });
    }
    let certificate =
        py.detach(|| cce_core::certify(&returns, support, bound, confidence)).map_err(value_error)?;
    certificate_to_py(py, &certificate)
}
