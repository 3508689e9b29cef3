//! `cce.CCE`: the core's ask/tell optimizer over a diagonal or full Gaussian, its
//! stopping rules and its state as plain data (for `state_dict` and pickling).

use crate::convert::{
    bounds_of, config, evaluations, incumbent, search_box_of, to_py, value_error, vector, Floats,
};
use cce_core::stop::Progress;
use cce_core::{
    Cce, CceConfig, CceState, CmaGaussian, DiagGaussian, ExpFamily, FullGaussian, Population, SearchBox,
    SepCmaGaussian, StopReason, StopRules, TellReport,
};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use serde::{Deserialize, Serialize};

/// The optimizer over one of the two sampling distributions.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "covariance", content = "state", rename_all = "snake_case")]
enum Optimizer {
    Diag(CceState<DiagGaussian>),
    Full(CceState<FullGaussian>),
    Cma(CceState<CmaGaussian>),
    SepCma(CceState<SepCmaGaussian>),
}

/// Everything `state_dict` holds: the hyperparameters as given, the optimizer's state
/// and the counters the stopping rules look at.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Saved {
    config: CceConfig,
    bounds: Vec<f64>,
    #[serde(default)]
    search_box: Option<SearchBox>,
    stop: StopRules,
    optimizer: Optimizer,
    trajectories: u64,
    last_improvement: Option<u64>,
    last_report: Option<TellReport>,
}

enum Inner {
    Diag(Cce<DiagGaussian>),
    Full(Cce<FullGaussian>),
    Cma(Cce<CmaGaussian>),
    SepCma(Cce<SepCmaGaussian>),
}

/// Call the same expression on either optimizer.
macro_rules! each {
    ($inner:expr, $c:ident => $body:expr) => {
        match $inner {
            Inner::Diag($c) => $body,
            Inner::Full($c) => $body,
            Inner::Cma($c) => $body,
            Inner::SepCma($c) => $body,
        }
    };
}

/// The Constrained Cross-Entropy optimizer with ask/tell on numpy arrays.
///
/// `CCE(mean, std, *, bound, rho=0.1, n=100, beta=0.0, alpha=0.5, alpha_decay=0.0,
/// lambda_=0.0, lambda_decay=0.0, weights="objective", temperature=1.0,
/// variance_floor=1e-12, archive=4, covariance="diag", seed=0, max_iterations=None,
/// max_evaluations=None, max_trajectories=None, min_std=None, patience=None, lower=None,
/// upper=None)`
///
/// Maximises G(theta) subject to `H_j(theta) <= bound[j]`. `std` is a scalar or one
/// value per dimension; `covariance` is "diag" or "full" (the paper's moment update),
/// or "cma" / "sep_cma" (full or diagonal covariance moved as CMA-ES moves it, with
/// step-size adaptation; `alpha` is the mean's learning rate c_m, 1 in CMA-ES). `weights` is "objective" (the
/// paper's G-weighting, which needs G > 0), "uniform", "rank" or "temperature"
/// (w ∝ exp(G / T), T = `temperature` times the elites' standard deviation of G); all
/// but "objective" take any finite G. `archive` (>= 1) is how many of the best
/// feasible samples (largest G) the optimizer keeps (`archive`): with the final mean,
/// the candidates a certification re-evaluates (`cce.certify_run`). `lower` and
/// `upper` (numbers or (D,) arrays) put a box on theta: `ask` clips every sample onto
/// it, and the update learns from the clipped points (beyond the paper).
#[pyclass(module = "cce._core", name = "CCE")]
pub struct PyCce {
    config: CceConfig,
    /// The box every sample is clipped onto, if any (`lower`/`upper`).
    search_box: Option<SearchBox>,
    stop: StopRules,
    inner: Inner,
    /// The population of the last `ask`, until `tell` consumes it.
    pending: Option<Population>,
    trajectories: u64,
    last_improvement: Option<u64>,
    last_report: Option<TellReport>,
}

impl PyCce {
    fn from_saved(saved: Saved) -> PyResult<Self> {
        let params = saved.config.check(&saved.bounds).map_err(value_error)?;
        if saved.stop != StopRules::default() {
            saved.stop.validate().map_err(value_error)?;
        }
        // Rebuild the distributions through their checked constructors, so that a
        // hand-edited state cannot hold a negative std or a broken covariance.
        let inner = match saved.optimizer {
            Optimizer::Diag(mut state) => {
                let d = &state.distribution;
                state.distribution =
                    DiagGaussian::new(d.mean().to_vec(), d.std_devs()).map_err(value_error)?;
                Inner::Diag(Cce::from_state(params, state))
            }
            Optimizer::Full(mut state) => {
                let d = &state.distribution;
                state.distribution =
                    FullGaussian::new(d.mean().to_vec(), d.cov().to_vec()).map_err(value_error)?;
                Inner::Full(Cce::from_state(params, state))
            }
            // The CMA states are checked (and their eigendecomposition rebuilt) as
            // they deserialize.
            Optimizer::Cma(state) => Inner::Cma(Cce::from_state(params, state)),
            Optimizer::SepCma(state) => Inner::SepCma(Cce::from_state(params, state)),
        };
        if let Some(b) = &saved.search_box {
            b.check_dim(each!(&inner, c => c.distribution().dim())).map_err(value_error)?;
        }
        Ok(Self {
            config: saved.config,
            search_box: saved.search_box,
            stop: saved.stop,
            inner,
            pending: None,
            trajectories: saved.trajectories,
            last_improvement: saved.last_improvement,
            last_report: saved.last_report,
        })
    }

    fn saved(&self) -> Saved {
        Saved {
            config: self.config.clone(),
            bounds: each!(&self.inner, c => c.params().bounds().to_vec()),
            search_box: self.search_box.clone(),
            stop: self.stop.clone(),
            optimizer: match &self.inner {
                Inner::Diag(c) => Optimizer::Diag(c.state().clone()),
                Inner::Full(c) => Optimizer::Full(c.state().clone()),
                Inner::Cma(c) => Optimizer::Cma(c.state().clone()),
                Inner::SepCma(c) => Optimizer::SepCma(c.state().clone()),
            },
            trajectories: self.trajectories,
            last_improvement: self.last_improvement,
            last_report: self.last_report.clone(),
        }
    }

    fn from_dict(state: &Bound<'_, PyAny>) -> PyResult<Self> {
        let saved: Saved =
            pythonize::depythonize(state).map_err(|e| value_error(format!("invalid state: {e}")))?;
        Self::from_saved(saved)
    }

    fn population(&mut self) -> Population {
        let iteration = each!(&self.inner, c => c.iteration());
        match self.pending.take() {
            Some(p) if p.iteration == iteration => p,
            _ => {
                let mut population = each!(&self.inner, c => c.ask());
                if let Some(b) = &self.search_box {
                    b.clip_rows(&mut population.thetas);
                }
                population
            }
        }
    }

    fn reasons(&self) -> Vec<StopReason> {
        let Some(report) = &self.last_report else { return Vec::new() };
        self.stop.check(&Progress {
            iterations: report.iteration,
            evaluations: each!(&self.inner, c => c.state().evaluations),
            trajectories: self.trajectories,
            max_std: report.max_std,
            since_improvement: self.last_improvement.map(|l| report.iteration - l),
        })
    }
}

#[pymethods]
impl PyCce {
    #[new]
    #[pyo3(signature = (
        mean, std, *, bound, rho = 0.1, n = 100, beta = 0.0, alpha = 0.5, alpha_decay = 0.0,
        lambda_ = 0.0, lambda_decay = 0.0, weights = "objective", temperature = 1.0,
        variance_floor = 1e-12, archive = 4, covariance = "diag", seed = 0, max_iterations = None, max_evaluations = None,
        max_trajectories = None, min_std = None, patience = None, lower = None, upper = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        mean: Floats<'_>,
        std: &Bound<'_, PyAny>,
        bound: &Bound<'_, PyAny>,
        rho: f64,
        n: usize,
        beta: f64,
        alpha: f64,
        alpha_decay: f64,
        lambda_: f64,
        lambda_decay: f64,
        weights: &str,
        temperature: f64,
        variance_floor: f64,
        archive: usize,
        covariance: &str,
        seed: u64,
        max_iterations: Option<u64>,
        max_evaluations: Option<u64>,
        max_trajectories: Option<u64>,
        min_std: Option<f64>,
        patience: Option<u64>,
        lower: Option<&Bound<'_, PyAny>>,
        upper: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let schedules = (beta, alpha, alpha_decay, lambda_, lambda_decay);
        let config = config(rho, n, schedules, (weights, temperature), variance_floor, archive)?;
        let bounds = bounds_of(bound)?;
        let mean = vector("mean", &mean)?;
        let std = match std.extract::<f64>() {
            Ok(s) => vec![s; mean.len()],
            Err(_) => vector("std", &std.extract::<Floats<'_>>()?)?,
        };
        let params = config.check(&bounds).map_err(value_error)?;
        let search_box = search_box_of(mean.len(), lower, upper)?;
        let stop = StopRules { max_iterations, max_evaluations, max_trajectories, min_std, patience };
        if stop != StopRules::default() {
            stop.validate().map_err(value_error)?;
        }
        let inner = match covariance {
            "diag" => Inner::Diag(Cce::new(params, DiagGaussian::new(mean, std).map_err(value_error)?, seed)),
            "full" => {
                Inner::Full(Cce::new(params, FullGaussian::from_std(mean, &std).map_err(value_error)?, seed))
            }
            "cma" => {
                Inner::Cma(Cce::new(params, CmaGaussian::from_std(mean, &std).map_err(value_error)?, seed))
            }
            "sep_cma" => Inner::SepCma(Cce::new(
                params,
                SepCmaGaussian::from_std(mean, &std).map_err(value_error)?,
                seed,
            )),
            other => {
                return Err(value_error(format!(
                    "covariance ({other:?}) must be \"diag\", \"full\", \"cma\" or \"sep_cma\""
                )))
            }
        };
        Ok(Self {
            config,
            search_box,
            stop,
            inner,
            pending: None,
            trajectories: 0,
            last_improvement: None,
            last_report: None,
        })
    }

    /// ask() -> ndarray (n, D): the population of the current iteration. Asking twice
    /// gives the same population (sample i comes from the stream (seed, Sample, l, i)).
    fn ask<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        // Sampling (and, below, the update) runs without the GIL: O(n D^2) for "full".
        let population = py.detach(|| self.population());
        let (n, dim) = (population.len(), population.dim);
        let array = Array2::from_shape_vec((n, dim), population.thetas.clone()).map_err(value_error)?;
        self.pending = Some(population);
        Ok(array.into_pyarray(py))
    }

    /// tell(objectives, constraints, reported=None, trajectories=1) -> dict
    ///
    /// G (n,) and H (n,) or (n, m) for the population of the last `ask`, row for row;
    /// G finite, and > 0 with weights="objective". `reported` (n,) is the objective as
    /// the user reports it when G is a transform of it; each estimate cost
    /// `trajectories` simulations. Returns the report of the update (also in `report`).
    #[pyo3(signature = (objectives, constraints, reported = None, trajectories = 1))]
    fn tell<'py>(
        &mut self,
        py: Python<'py>,
        objectives: Floats<'py>,
        constraints: Floats<'py>,
        reported: Option<Floats<'py>>,
        trajectories: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let population = py.detach(|| self.population());
        let evaluations =
            match evaluations(population.len(), &objectives, &constraints, reported.as_ref(), trajectories) {
                Ok(evaluations) => evaluations,
                Err(e) => {
                    self.pending = Some(population);
                    return Err(e);
                }
            };
        let told = py.detach(|| each!(&mut self.inner, c => c.tell(&population, &evaluations)));
        let report = match told {
            Ok(report) => report,
            Err(e) => {
                self.pending = Some(population);
                return Err(value_error(e));
            }
        };
        self.trajectories += evaluations.iter().map(|e| e.trajectories).sum::<u64>();
        if report.improved {
            self.last_improvement = Some(report.iteration);
        }
        let dict = to_py(py, &report)?;
        self.last_report = Some(report);
        Ok(dict)
    }

    /// The stopping rules that hold now, as dicts {"reason": ..., value, "message": ...};
    /// empty before the first `tell` or while no rule holds.
    #[getter]
    fn stop_reasons<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        self.reasons()
            .iter()
            .map(|r| {
                let dict = to_py(py, r)?;
                dict.set_item("message", r.to_string())?;
                Ok(dict)
            })
            .collect()
    }

    /// stop() -> list: the same as `stop_reasons` (truthy when the run should stop).
    fn stop<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        self.stop_reasons(py)
    }

    /// The sampling distribution's mean (D,).
    #[getter]
    fn mean<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        each!(&self.inner, c => c.mean().to_vec()).into_pyarray(py)
    }

    /// The sampling distribution's marginal standard deviations (D,).
    #[getter]
    fn std<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        each!(&self.inner, c => c.distribution().std_devs()).into_pyarray(py)
    }

    /// The covariance matrix (D, D) of the samples (sigma^2 C for "cma"; diagonal for
    /// "diag" and "sep_cma").
    #[getter]
    fn cov<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let d = self.dim();
        let diagonal = |std: Vec<f64>| {
            let mut cov = vec![0.0; d * d];
            for (i, s) in std.iter().enumerate() {
                cov[i * d + i] = s * s;
            }
            cov
        };
        let cov = match &self.inner {
            Inner::Full(c) => c.distribution().cov().to_vec(),
            Inner::Cma(c) => {
                let s2 = c.distribution().sigma().powi(2);
                c.distribution().cov().iter().map(|x| s2 * x).collect()
            }
            Inner::Diag(c) => diagonal(c.distribution().std_devs()),
            Inner::SepCma(c) => diagonal(c.distribution().std_devs()),
        };
        Ok(Array2::from_shape_vec((d, d), cov).map_err(value_error)?.into_pyarray(py))
    }

    /// "diag", "full", "cma" or "sep_cma".
    #[getter]
    fn covariance(&self) -> &'static str {
        match self.inner {
            Inner::Diag(_) => "diag",
            Inner::Full(_) => "full",
            Inner::Cma(_) => "cma",
            Inner::SepCma(_) => "sep_cma",
        }
    }

    /// D, the number of parameters.
    #[getter]
    fn dim(&self) -> usize {
        each!(&self.inner, c => c.distribution().dim())
    }

    /// l, the iteration of the next `ask` (starts at 1).
    #[getter]
    fn iteration(&self) -> u64 {
        each!(&self.inner, c => c.iteration())
    }

    /// Samples evaluated so far.
    #[getter]
    fn evaluations(&self) -> u64 {
        each!(&self.inner, c => c.state().evaluations)
    }

    /// Trajectories told so far.
    #[getter]
    fn trajectories(&self) -> u64 {
        self.trajectories
    }

    /// The master seed.
    #[getter]
    fn seed(&self) -> u64 {
        each!(&self.inner, c => c.state().seed)
    }

    /// The constraint bounds d_j.
    #[getter]
    fn bounds(&self) -> Vec<f64> {
        each!(&self.inner, c => c.params().bounds().to_vec())
    }

    /// The best feasible sample so far as a dict {theta, evaluation, iteration}, or None.
    #[getter]
    fn best_feasible<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        each!(&self.inner, c => c.best_feasible()).map(|b| incumbent(py, b)).transpose()
    }

    /// The archive: the best feasible samples so far, largest G first (at most
    /// `archive` of them), each a dict {theta, evaluation, iteration} like
    /// `best_feasible` (its first entry).
    #[getter]
    fn archive<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        each!(&self.inner, c => c.archive()).iter().map(|b| incumbent(py, b)).collect()
    }

    /// The report of the last `tell` as a dict, or None.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.last_report.as_ref().map(|r| to_py(py, r)).transpose()
    }

    /// state_dict() -> dict of plain data (json.dumps writes it; non-finite floats as
    /// Python's json writes them); `CCE.from_state_dict` or
    /// `load_state_dict` continue with the identical next iteration.
    fn state_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.saved())
    }

    /// load_state_dict(state): replace everything by a saved state.
    fn load_state_dict(&mut self, state: &Bound<'_, PyAny>) -> PyResult<()> {
        *self = Self::from_dict(state)?;
        Ok(())
    }

    /// CCE.from_state_dict(state) -> CCE.
    #[staticmethod]
    fn from_state_dict(state: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::from_dict(state)
    }

    /// Pickle as `_from_state_dict(state_dict())`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyAny>,))> {
        let restore = py.import("cce._core")?.getattr("_from_state_dict")?;
        Ok((restore, (self.state_dict(py)?,)))
    }

    fn __repr__(&self) -> String {
        format!(
            "CCE(dim={}, covariance={:?}, iteration={}, bounds={:?})",
            self.dim(),
            self.covariance(),
            self.iteration(),
            self.bounds()
        )
    }
}

/// Unpickle a `CCE` from its state dict.
#[pyfunction]
pub(crate) fn _from_state_dict(state: &Bound<'_, PyAny>) -> PyResult<PyCce> {
    PyCce::from_dict(state)
}
