//! The built-in scenarios of cce-rl for Python: [`PyTask`] (`cce._core.Task`) wraps a
//! checked [`Task`] for the batched evaluation of a population, and hands out
//! step-wise episodes behind the Gymnasium environments of `cce.envs`:
//! [`PyNavEpisode`] and [`PyLqrEpisode`] convert cce-rl's [`NavEpisode`] and
//! [`LqrEpisode`], whose start states the task draws.

use crate::certify::{certificate_to_py, support_to_py};
use crate::{value_error, Floats};
use cce_core::rng::{derive_seed, Purpose};
use cce_core::{CertifyConfig, Population, Problem};
use cce_rl::episode::{Episode, LqrEpisode, NavEpisode};
use cce_rl::{Architecture, Task, TaskConfig};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;

/// A float64 numpy vector.
type Array<'py> = Bound<'py, PyArray1<f64>>;

/// A built-in task: `Task.nav(experiment, trajectories=10)` (docs/nav.md, Table 1) or
/// `Task.lqr(exact=False, trajectories=10)` (docs/lqr.md).
#[pyclass(module = "cce._core", name = "Task", frozen)]
pub struct PyTask {
    task: Task,
}

fn task(mut config: TaskConfig, trajectories: usize) -> PyResult<PyTask> {
    config.trajectories = trajectories;
    Ok(PyTask { task: Task::new(&config).map_err(value_error)? })
}

#[pymethods]
impl PyTask {
    /// Nav experiment 1-4 with M trajectories per evaluation.
    #[staticmethod]
    #[pyo3(signature = (experiment, trajectories = 10))]
    fn nav(experiment: u32, trajectories: usize) -> PyResult<Self> {
        task(TaskConfig::nav_experiment(experiment).map_err(value_error)?, trajectories)
    }

    /// The constrained LQR, sampled (M trajectories) or exact (closed forms).
    #[staticmethod]
    #[pyo3(signature = (exact = false, trajectories = 10))]
    fn lqr(exact: bool, trajectories: usize) -> PyResult<Self> {
        let config = if exact { TaskConfig::lqr_exact() } else { TaskConfig::lqr_sampled() };
        task(config, trajectories)
    }

    /// D, the policy's parameter count.
    #[getter]
    fn dim(&self) -> usize {
        self.task.dim()
    }
    /// d, the constraint bound.
    #[getter]
    fn bound(&self) -> f64 {
        self.task.bound()
    }
    /// N, the horizon.
    #[getter]
    fn horizon(&self) -> usize {
        self.task.horizon()
    }
    /// M, trajectories per evaluation.
    #[getter]
    fn trajectories(&self) -> usize {
        self.task.trajectories()
    }
    /// The MLP's layer sizes (nav), or None (the lqr's linear policy u = K x).
    #[getter]
    fn sizes(&self) -> Option<Vec<usize>> {
        match self.task.architecture() {
            Architecture::Mlp { sizes } => Some(sizes.clone()),
            _ => None,
        }
    }

    /// evaluate(thetas (n, D), seed, iteration=1) -> (G (n,), H (n,), reported (n,) or
    /// None, trajectories per row). Row i uses the seed derive_seed(seed,
    /// "evaluation", iteration, i), as the core's run loop does; the rows run in
    /// parallel in Rust, without the GIL.
    #[pyo3(signature = (thetas, seed, iteration = 1))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        thetas: Floats<'py>,
        seed: u64,
        iteration: u64,
    ) -> PyResult<(Array<'py>, Array<'py>, Option<Array<'py>>, u64)> {
        let (n, dim) = self.rows_shape(&thetas, "n")?;
        let view = thetas.as_array();
        let population = Population { iteration, dim, thetas: view.iter().copied().collect() };
        let seeds: Vec<u64> =
            (0..n as u64).map(|i| derive_seed(seed, Purpose::Evaluation, iteration, i)).collect();
        let evaluations =
            py.detach(|| self.task.evaluate_population(&population, &seeds)).map_err(value_error)?;
        let g: Vec<f64> = evaluations.iter().map(|e| e.objective).collect();
        let h: Vec<f64> = evaluations.iter().map(|e| e.constraints[0]).collect();
        let reported: Option<Vec<f64>> = evaluations.iter().map(|e| e.reported).collect();
        let trajectories = evaluations.first().map_or(0, |e| e.trajectories);
        Ok((g.into_pyarray(py), h.into_pyarray(py), reported.map(|r| r.into_pyarray(py)), trajectories))
    }

    /// returns(theta, seed, count) -> (J (count,), Z (count,)): per trajectory, from
    /// the start states of the evaluation seed `seed` (sampled modes only).
    fn returns<'py>(
        &self,
        py: Python<'py>,
        theta: Vec<f64>,
        seed: u64,
        count: usize,
    ) -> PyResult<(Array<'py>, Array<'py>)> {
        let r = self.task.returns(&theta, seed, count).map_err(value_error)?;
        Ok((r.j.into_pyarray(py), r.z.into_pyarray(py)))
    }

    /// The values a trajectory's cost Z can take, in the form `cce.certify` takes:
    /// ("binary", lo, hi), ("interval", lo, hi) or None (no known range, e.g. the lqr).
    #[getter]
    fn cost_support(&self) -> Option<(&'static str, f64, f64)> {
        support_to_py(self.task.cost_support())
    }

    /// certify(thetas (m, D), seed, trajectories=1000, confidence=0.95) -> dict: cce-rl's
    /// certification against the task's bound d, each candidate on the same
    /// `trajectories` start states of the evaluation seed `seed` (give a seed learning
    /// never used, e.g. `cce.certification_seed(run_seed)`). The dict is `cce.certify`'s.
    #[pyo3(signature = (thetas, seed, trajectories = 1000, confidence = 0.95))]
    fn certify<'py>(
        &self,
        py: Python<'py>,
        thetas: Floats<'py>,
        seed: u64,
        trajectories: usize,
        confidence: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.rows_shape(&thetas, "m")?;
        let view = thetas.as_array();
        let rows: Vec<Vec<f64>> = view.outer_iter().map(|row| row.iter().copied().collect()).collect();
        let refs: Vec<&[f64]> = rows.iter().map(Vec::as_slice).collect();
        let config = CertifyConfig { confidence, trajectories };
        let certificate = py.detach(|| self.task.certify(&refs, seed, &config)).map_err(value_error)?;
        certificate_to_py(py, &certificate)
    }

    /// forward(theta, x) -> the policy's output layer (before the output tanh).
    fn forward<'py>(&self, py: Python<'py>, theta: Vec<f64>, x: Vec<f64>) -> PyResult<Array<'py>> {
        let architecture = self.task.architecture();
        architecture.check_theta(&theta).map_err(value_error)?;
        if x.len() != architecture.inputs() {
            return Err(value_error(format!("x has length {}, expected {}", x.len(), architecture.inputs())));
        }
        Ok(architecture.forward(&theta, &x).into_pyarray(py))
    }

    /// A nav episode from the first start state of the evaluation seed `seed`.
    fn nav_episode(&self, seed: u64) -> PyResult<PyNavEpisode> {
        Ok(PyNavEpisode { episode: self.task.episode(seed).map_err(value_error)? })
    }

    /// An lqr episode from the first start state of the evaluation seed `seed` (the
    /// start of `returns(theta, seed, 1)`).
    fn lqr_episode(&self, seed: u64) -> PyResult<PyLqrEpisode> {
        Ok(PyLqrEpisode { episode: self.task.lqr_episode(seed).map_err(value_error)? })
    }
}

/// One nav episode: `observation()`, `step(action) -> (observation, reward, cost,
/// done)`; rewards and costs sum to the episode's J and Z.
#[pyclass(module = "cce._core", name = "NavEpisode")]
pub struct PyNavEpisode {
    episode: NavEpisode,
}

impl PyTask {
    /// The (rows, D) shape of a 2-D array of policies, or a `ValueError` naming the
    /// expected shape, with `rows` as the name of its first dimension.
    fn rows_shape(&self, thetas: &Floats<'_>, rows: &str) -> PyResult<(usize, usize)> {
        let dim = self.task.dim();
        match thetas.as_array().shape() {
            [n, d] if *d == dim => Ok((*n, dim)),
            shape => Err(value_error(format!("thetas has shape {shape:?}, expected ({rows}, {dim})"))),
        }
    }
}

#[pymethods]
impl PyNavEpisode {
    fn observation<'py>(&self, py: Python<'py>) -> Array<'py> {
        self.episode.observation().to_vec().into_pyarray(py)
    }

    fn step<'py>(&mut self, py: Python<'py>, action: Vec<f64>) -> PyResult<(Array<'py>, f64, f64, bool)> {
        let s = self.episode.advance(&action).map_err(value_error)?;
        Ok((s.observation.into_pyarray(py), s.reward, s.cost, s.done))
    }
}

/// One lqr episode (docs/lqr.md): x' = A x + B u. `step(u)` returns (x', reward, cost, done)
/// with reward = -(x'^T x' + r u^2) (so the rewards sum to -c(tau)) and cost = u^2 (so
/// the costs sum to Z); `j()` is J = exp(-c / 10), computed as cce-rl's rollout does
/// (a NaN J counts as 0; a non-finite u is not refused).
#[pyclass(module = "cce._core", name = "LqrEpisode")]
pub struct PyLqrEpisode {
    episode: LqrEpisode,
}

#[pymethods]
impl PyLqrEpisode {
    fn observation<'py>(&self, py: Python<'py>) -> Array<'py> {
        self.episode.observation().to_vec().into_pyarray(py)
    }

    fn step<'py>(&mut self, py: Python<'py>, u: f64) -> PyResult<(Array<'py>, f64, f64, bool)> {
        let s = self.episode.advance(u).map_err(value_error)?;
        let reward = -(s.state_cost + self.episode.system().r * u * u);
        Ok((s.x.to_vec().into_pyarray(py), reward, s.effort, self.episode.is_done()))
    }

    /// J = exp(-c(tau) / 10) of the steps so far.
    fn j(&self) -> f64 {
        self.episode.returns().0
    }
}
