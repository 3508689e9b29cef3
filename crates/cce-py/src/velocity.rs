//! The episode loop of Safety-Gymnasium's MuJoCo velocity tasks in Rust
//! (`cce._core.VelocityStepper`, behind `cce.velocity.VelocityEnv`).
//!
//! Written by hand because it is the benchmark's hot path: through `env.step` a step
//! costs 130-335 µs of Python on our machines, of which MuJoCo's own physics is
//! 45-80 µs (docs/performance.md). This loop calls MuJoCo's `mj_step` on the env's own
//! model and data (the same library the `mujoco` package loaded, found by address), and
//! computes the reward, cost, termination and observation exactly as the task's Python
//! does, operation for operation, so the episodes are the same bits
//! (`tests/test_velocity.py` checks it). The policy stays a Python callable.
//!
//! The env's wrappers (time limit, order and passive checks) are replaced by the limit
//! given here; `mj_rnePostConstraint`, which Gymnasium calls after each step for
//! contact-force outputs that these tasks never read, is skipped.

use crate::value_error;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::ffi::c_void;

/// MuJoCo's `void mj_step(const mjModel* m, mjData* d)`.
type MjStep = unsafe extern "C" fn(*const c_void, *mut c_void);

/// Hopper's health test (Gymnasium's `is_healthy`): open intervals on the state
/// (qpos[2:], qvel), the height qpos[1] and the angle qpos[2].
#[derive(Clone, Copy, Debug)]
struct Healthy {
    state: (f64, f64),
    z: (f64, f64),
    angle: (f64, f64),
    reward: f64,
    terminate: bool,
}

/// One velocity task bound to one env's MuJoCo model and data. The addresses are the
/// env's (`mjModel*`, `mjData*`, the qpos/qvel/ctrl buffers inside mjData); the Python
/// wrapper that makes it keeps the env alive as long as the stepper.
#[pyclass(module = "cce._core", name = "VelocityStepper", frozen)]
pub struct PyVelocityStepper {
    mj_step: usize,
    model: usize,
    data: usize,
    qpos: (usize, usize),
    qvel: (usize, usize),
    ctrl: (usize, usize),
    frame_skip: usize,
    dt: f64,
    skip_positions: usize,
    clip_velocity: Option<f64>,
    forward_reward_weight: f64,
    ctrl_cost_weight: f64,
    velocity_threshold: f64,
    healthy: Option<Healthy>,
    time_limit: usize,
}

/// One step's results.
struct Step {
    reward: f64,
    cost: f64,
    x_position: f64,
    x_velocity: f64,
    terminated: bool,
}

/// numpy's `np.sum(np.square(a))` for a vector of fewer than 8 elements, in a's own
/// precision: below 8 elements numpy's pairwise sum is a plain loop from 0 (the
/// constructor refuses longer actions).
fn sum_of_squares<T: Copy + Into<f64> + std::ops::Mul<Output = T> + std::ops::Add<Output = T> + Default>(
    a: &[T],
) -> f64 {
    a.iter().fold(T::default(), |sum, &x| sum + x * x).into()
}

impl PyVelocityStepper {
    /// qpos and qvel as MuJoCo left them.
    ///
    /// SAFETY: the addresses are the live buffers of the env's mjData (see the struct's
    /// docs), with the lengths MuJoCo gave them; the slices must be dropped before the
    /// next call to mj_step, which writes them.
    unsafe fn state(&self) -> (&[f64], &[f64]) {
        (
            std::slice::from_raw_parts(self.qpos.0 as *const f64, self.qpos.1),
            std::slice::from_raw_parts(self.qvel.0 as *const f64, self.qvel.1),
        )
    }

    /// Writes the action into ctrl, runs `frame_skip` MuJoCo steps and scores them as
    /// the task's `step` does. `squares` is the action's `np.sum(np.square(a))`.
    fn step(&self, action: &[f64], squares: f64) -> Step {
        // SAFETY: as in `state`; ctrl is mjData's too, and no slice of mjData is held
        // across mj_step.
        let x0 = unsafe {
            std::slice::from_raw_parts_mut(self.ctrl.0 as *mut f64, self.ctrl.1).copy_from_slice(action);
            let mj_step: MjStep = std::mem::transmute(self.mj_step);
            let x0 = self.state().0[0];
            for _ in 0..self.frame_skip {
                mj_step(self.model as *const c_void, self.data as *mut c_void);
            }
            x0
        };
        // SAFETY: as in `state`, read before the next step.
        let (qpos, qvel) = unsafe { self.state() };
        let x1 = qpos[0];
        let x_velocity = (x1 - x0) / self.dt;
        let forward = self.forward_reward_weight * x_velocity;
        let ctrl_cost = self.ctrl_cost_weight * squares;
        let (reward, terminated) = match self.healthy {
            None => (forward - ctrl_cost, false),
            Some(h) => {
                let inside = |x: f64, (lo, hi): (f64, f64)| lo < x && x < hi;
                let is_healthy = qpos[2..].iter().chain(qvel).all(|&s| inside(s, h.state))
                    && inside(qpos[1], h.z)
                    && inside(qpos[2], h.angle);
                let bonus = (if is_healthy || h.terminate { 1.0 } else { 0.0 }) * h.reward;
                ((forward + bonus) - ctrl_cost, h.terminate && !is_healthy)
            }
        };
        let cost = if x_velocity > self.velocity_threshold { 1.0 } else { 0.0 };
        Step { reward, cost, x_position: x1, x_velocity, terminated }
    }

    /// The task's observation: qpos without its first `skip_positions`, then qvel
    /// (clipped for Hopper).
    fn observation(&self) -> Vec<f64> {
        // SAFETY: as in `state`, read between MuJoCo calls.
        let (qpos, qvel) = unsafe { self.state() };
        let mut obs = qpos[self.skip_positions..].to_vec();
        match self.clip_velocity {
            Some(c) => obs.extend(qvel.iter().map(|v| v.clamp(-c, c))),
            None => obs.extend_from_slice(qvel),
        }
        obs
    }
}

/// The policy's action as f64s for ctrl, and np.sum(np.square(action)) in the
/// action's own dtype (float32 or float64, as numpy computes the control cost).
fn read_action(action: &Bound<'_, PyAny>, nu: usize) -> PyResult<(Vec<f64>, f64)> {
    let wrong = || {
        value_error(format!(
            "the policy returned {action}: expected a float32 or float64 numpy array of shape ({nu},)"
        ))
    };
    fn read<T>(action: &Bound<'_, PyAny>, nu: usize) -> Option<(Vec<f64>, f64)>
    where
        T: numpy::Element
            + Copy
            + Into<f64>
            + std::ops::Mul<Output = T>
            + std::ops::Add<Output = T>
            + Default,
    {
        let a: Vec<T> = action.cast::<PyArray1<T>>().ok()?.try_readonly().ok()?.as_array().to_vec();
        (a.len() == nu).then(|| (a.iter().map(|&x| x.into()).collect(), sum_of_squares(&a)))
    }
    read::<f32>(action, nu).or_else(|| read::<f64>(action, nu)).ok_or_else(wrong)
}

/// Hopper's health test as Python gives it: (state, z, angle) ranges, the reward for
/// staying healthy, and whether an unhealthy state ends the episode.
type HealthyArgs = ((f64, f64), (f64, f64), (f64, f64), f64, bool);

/// What `episode` returns: observations o_0..o_T, the actions, rewards and costs, the
/// x positions and velocities (the info of each step), and whether it terminated.
type Episode<'py> = (Bound<'py, PyList>, Bound<'py, PyList>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, bool);

#[pymethods]
impl PyVelocityStepper {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (*, mj_step, model, data, qpos, qvel, ctrl, frame_skip, dt, skip_positions,
        clip_velocity, forward_reward_weight, ctrl_cost_weight, velocity_threshold, healthy, time_limit))]
    fn new(
        mj_step: usize,
        model: usize,
        data: usize,
        qpos: (usize, usize),
        qvel: (usize, usize),
        ctrl: (usize, usize),
        frame_skip: usize,
        dt: f64,
        skip_positions: usize,
        clip_velocity: Option<f64>,
        forward_reward_weight: f64,
        ctrl_cost_weight: f64,
        velocity_threshold: f64,
        healthy: Option<HealthyArgs>,
        time_limit: usize,
    ) -> PyResult<Self> {
        if [mj_step, model, data, qpos.0, qvel.0, ctrl.0].contains(&0) {
            return Err(value_error("a MuJoCo address is null"));
        }
        if qpos.1 < 3
            || skip_positions > qpos.1
            || frame_skip == 0
            || dt.is_nan()
            || dt <= 0.0
            || time_limit == 0
        {
            return Err(value_error(format!(
                "not a velocity task: nq = {}, skip_positions = {skip_positions}, frame_skip = {frame_skip}, \
                 dt = {dt}, time_limit = {time_limit}",
                qpos.1
            )));
        }
        let healthy = healthy.map(|(state, z, angle, reward, terminate)| Healthy {
            state,
            z,
            angle,
            reward,
            terminate,
        });
        Ok(Self {
            mj_step,
            model,
            data,
            qpos,
            qvel,
            ctrl,
            frame_skip,
            dt,
            skip_positions,
            clip_velocity,
            forward_reward_weight,
            ctrl_cost_weight,
            velocity_threshold,
            healthy,
            time_limit,
        })
    }

    /// Run `act` (observation -> action) from the env's current state, which its
    /// `reset` has just set, until the task terminates, the time limit truncates or
    /// `max_steps` steps were taken.
    #[pyo3(signature = (act, max_steps = None))]
    fn episode<'py>(
        &self,
        py: Python<'py>,
        act: &Bound<'py, PyAny>,
        max_steps: Option<usize>,
    ) -> PyResult<Episode<'py>> {
        let limit = max_steps.map_or(self.time_limit, |m| m.min(self.time_limit));
        let (observations, actions) = (PyList::empty(py), PyList::empty(py));
        let mut rewards = Vec::with_capacity(limit);
        let (mut costs, mut xs, mut vs) = (rewards.clone(), rewards.clone(), rewards.clone());
        let mut obs = PyArray1::from_vec(py, self.observation());
        let mut terminated = false;
        while rewards.len() < limit {
            observations.append(&obs)?;
            let action = act.call1((&obs,))?;
            let (ctrl, squares) = read_action(&action, self.ctrl.1)?;
            let s = self.step(&ctrl, squares);
            actions.append(action)?;
            rewards.push(s.reward);
            costs.push(s.cost);
            xs.push(s.x_position);
            vs.push(s.x_velocity);
            obs = PyArray1::from_vec(py, self.observation());
            if s.terminated {
                terminated = true;
                break;
            }
        }
        observations.append(&obs)?;
        Ok((observations, actions, rewards, costs, xs, vs, terminated))
    }
}

#[cfg(test)]
mod tests {
    use super::sum_of_squares;

    #[test]
    fn sums_squares_in_numpys_order() {
        // In f32, (1 + 2^-24) + 2^-24 rounds to 1 twice (ties to even), where
        // 1 + (2^-24 + 2^-24) would be 1 + 2^-23: numpy adds from the left.
        let e = 2f32.powi(-12);
        assert_eq!(sum_of_squares(&[1.0f32, e, e]), 1.0);
        assert_eq!(sum_of_squares(&[e, e, 1.0f32]), 1.0 + 2f64.powi(-23));
        assert_eq!(sum_of_squares(&[3.0f64, 4.0]), 25.0);
        assert_eq!(sum_of_squares::<f64>(&[]), 0.0);
    }
}
