//! Conversions between Python values and the core's types: float arrays, the
//! hyperparameters, the evaluations of a population, serde values as dicts.

use cce_core::{CceConfig, EliteWeights, Evaluation, Incumbent, SearchBox};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use serde::Serialize;

/// Any displayable error as a Python `ValueError` carrying its message.
pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// An array-like of floats (any dtype numpy can cast).
pub(crate) type Floats<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// A 1-D array as a vector; any other shape is a `ValueError` naming `what`.
pub(crate) fn vector(what: &str, array: &Floats<'_>) -> PyResult<Vec<f64>> {
    let view = array.as_array();
    match view.shape() {
        [_] => Ok(view.iter().copied().collect()),
        shape => Err(value_error(format!("{what} has shape {shape:?}, expected a 1-D array"))),
    }
}

/// A serde value as plain Python objects (dicts, lists, floats including inf).
pub(crate) fn to_py<'py>(py: Python<'py>, value: &impl Serialize) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, value).map_err(value_error)
}

/// The hyperparameters from the constructor's keywords. Every field is given, so a
/// field added to the core fails to compile here until the bindings expose it.
pub(crate) fn config(
    rho: f64,
    n: usize,
    (beta, alpha, alpha_decay, lambda, lambda_decay): (f64, f64, f64, f64, f64),
    (weights, temperature): (&str, f64),
    variance_floor: f64,
    archive: usize,
) -> PyResult<CceConfig> {
    let weights = match weights {
        "objective" => EliteWeights::Objective,
        "uniform" => EliteWeights::Uniform,
        "rank" => EliteWeights::Rank,
        "temperature" => EliteWeights::Temperature,
        other => {
            return Err(value_error(format!(
                "weights ({other:?}) must be \"objective\", \"uniform\", \"rank\" or \"temperature\""
            )))
        }
    };
    Ok(CceConfig {
        rho,
        n,
        beta,
        alpha,
        alpha_decay,
        lambda,
        lambda_decay,
        weights,
        temperature,
        variance_floor,
        archive,
        ..CceConfig::default()
    })
}

pub(crate) fn bounds_of(bound: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(d) = bound.extract::<f64>() {
        return Ok(vec![d]);
    }
    bound.extract::<Vec<f64>>().map_err(|_| value_error("bound must be a number or a sequence of numbers"))
}

/// One `Evaluation` per sample of a population of `n` from G (n,), H (n,) or (n, m),
/// and the optional reported objectives (n,). A length that is not n is an error that
/// names the array, its length and the population's size.
pub(crate) fn evaluations(
    n: usize,
    objectives: &Floats<'_>,
    constraints: &Floats<'_>,
    reported: Option<&Floats<'_>>,
    trajectories: u64,
) -> PyResult<Vec<Evaluation>> {
    let mismatch = |what: &str, len: usize| {
        value_error(format!(
            "{what} has {len} entries but the population has {n} samples (objectives: {}, constraints: {} rows)",
            objectives.as_array().shape().first().copied().unwrap_or(0),
            constraints.as_array().shape().first().copied().unwrap_or(0),
        ))
    };
    let g = vector("objectives", objectives)?;
    if g.len() != n {
        return Err(mismatch("objectives", g.len()));
    }
    let h = constraints.as_array();
    let rows: Vec<Vec<f64>> = match h.shape() {
        [len] | [len, _] if *len != n => return Err(mismatch("constraints", *len)),
        [_] => h.iter().map(|&x| vec![x]).collect(),
        [_, _] => h.outer_iter().map(|row| row.iter().copied().collect()).collect(),
        shape => {
            return Err(value_error(format!(
                "constraints has shape {shape:?}, expected ({n},) or ({n}, m) for a population of {n}"
            )))
        }
    };
    let reported: Vec<Option<f64>> = match reported {
        None => vec![None; n],
        Some(r) => {
            let r = vector("reported", r)?;
            if r.len() != n {
                return Err(mismatch("reported", r.len()));
            }
            r.into_iter().map(Some).collect()
        }
    };
    Ok(g.into_iter()
        .zip(rows)
        .zip(reported)
        .map(|((objective, constraints), reported)| Evaluation {
            objective,
            constraints,
            reported,
            trajectories,
        })
        .collect())
}

pub(crate) fn incumbent<'py>(py: Python<'py>, b: &Incumbent) -> PyResult<Bound<'py, PyAny>> {
    let dict = to_py(py, b)?;
    dict.set_item("theta", b.theta.clone().into_pyarray(py))?;
    Ok(dict)
}

/// The box from `lower` and `upper` (each a number, one per dimension, or None for
/// unbounded on that side); None when both are None.
pub(crate) fn search_box_of(
    dim: usize,
    lower: Option<&Bound<'_, PyAny>>,
    upper: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<SearchBox>> {
    if lower.is_none() && upper.is_none() {
        return Ok(None);
    }
    let side = |what: &str, value: Option<&Bound<'_, PyAny>>, unbounded: f64| -> PyResult<Vec<f64>> {
        let Some(value) = value else { return Ok(vec![unbounded; dim]) };
        if let Ok(x) = value.extract::<f64>() {
            return Ok(vec![x; dim]);
        }
        let v = vector(what, &value.extract::<Floats<'_>>()?)?;
        if v.len() != dim {
            return Err(value_error(format!("{what} has {} entries, the mean {dim}", v.len())));
        }
        Ok(v)
    };
    let b = SearchBox::new(side("lower", lower, f64::NEG_INFINITY)?, side("upper", upper, f64::INFINITY)?);
    b.map(Some).map_err(value_error)
}
