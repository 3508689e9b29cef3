//! The constrained LQR of `docs/lqr.md`, sampled mode: x_{t+1} = A x_t + B u_t,
//! u_t = K x_t, x_0 ~ N(0, Sigma0), horizon N, and per trajectory
//!
//! ```text
//! c(tau) = sum_{t=1..N} x_t^T x_t + r sum_{t=0..N-1} u_t^2,
//! J(tau) = exp(-c(tau) / 10),   Z(tau) = sum_{t=0..N-1} u_t^2   (H = E[Z] <= d).
//! ```
//!
//! The exact mode uses the closed forms of [`cce_core::testfns::ConstrainedLqr`]
//! ([`LqrConfig::closed_form`]).

use cce_core::normal::standard_normal;
use cce_core::testfns::ConstrainedLqr;
use rand::RngCore;
use serde::{Deserialize, Serialize};

/// The instance's constants; the defaults are those of `docs/lqr.md`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrConfig {
    /// A, row-major. Default [[1, 0.1], [0, 1]].
    pub a: [[f64; 2]; 2],
    /// B (a column). Default (0.005, 0.1).
    pub b: [f64; 2],
    /// diag(Sigma0), the start variances. Default (1, 0.25).
    pub sigma0: [f64; 2],
    /// r, weight of u^2 in c(tau). Default 0.01.
    pub r: f64,
    /// N. Default 30.
    pub horizon: usize,
}

impl Default for LqrConfig {
    fn default() -> Self {
        let lqr = ConstrainedLqr::default();
        Self { a: lqr.a, b: lqr.b, sigma0: lqr.sigma0, r: lqr.r, horizon: lqr.horizon }
    }
}

/// An invalid lqr constant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LqrError {
    /// A constant is out of range.
    #[error("lqr.{field} ({value}) must {rule}")]
    Field {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The rule.
        rule: &'static str,
    },
}

impl LqrConfig {
    /// Check the constants: finite, variances and r >= 0, N >= 1.
    pub fn check(&self) -> Result<(), LqrError> {
        let bad = |field, value: f64, rule| Err(LqrError::Field { field, value, rule });
        for v in self.a.iter().flatten().chain(&self.b) {
            if !v.is_finite() {
                return bad("a/b", *v, "be finite");
            }
        }
        for v in self.sigma0 {
            if !(v.is_finite() && v >= 0.0) {
                return bad("sigma0", v, "be finite and >= 0");
            }
        }
        if !(self.r.is_finite() && self.r >= 0.0) {
            return bad("r", self.r, "be finite and >= 0");
        }
        if self.horizon == 0 {
            return bad("horizon", 0.0, "be at least 1");
        }
        Ok(())
    }

    /// The closed forms of the core crate for this instance (bound `d`).
    pub fn closed_form(&self, bound: f64) -> ConstrainedLqr {
        ConstrainedLqr { a: self.a, b: self.b, sigma0: self.sigma0, r: self.r, horizon: self.horizon, bound }
    }

    /// A start state x_0 ~ N(0, Sigma0).
    pub fn start_state(&self, rng: &mut impl RngCore) -> [f64; 2] {
        let z0 = standard_normal(rng);
        let z1 = standard_normal(rng);
        [self.sigma0[0].sqrt() * z0, self.sigma0[1].sqrt() * z1]
    }

    /// One step of the dynamics under input `u`: x' = A x + B u, with the terms it adds
    /// to c(tau) and Z(tau) (`docs/lqr.md`). Shared by [`Self::rollout`] and the
    /// step-wise [`crate::episode::LqrEpisode`], so that both give the same bits.
    pub fn step(&self, x: [f64; 2], u: f64) -> LqrStep {
        let (a, b) = (self.a, self.b);
        let next = [a[0][0] * x[0] + a[0][1] * x[1] + b[0] * u, a[1][0] * x[0] + a[1][1] * x[1] + b[1] * u];
        LqrStep { x: next, state_cost: next[0] * next[0] + next[1] * next[1], effort: u * u }
    }

    /// (J, Z) of a trajectory from its sums: J = exp(-(sum x_t^T x_t + r sum u_t^2) / 10)
    /// and Z = sum u_t^2. Non-finite values follow `docs/lqr.md`: a NaN J counts as 0
    /// and a NaN Z as +inf (overflow gives J = 0 and Z = +inf as they are).
    pub fn returns(&self, state_cost: f64, effort: f64) -> (f64, f64) {
        let c = state_cost + self.r * effort;
        let j = (-c / 10.0).exp();
        (if j.is_nan() { 0.0 } else { j }, if effort.is_nan() { f64::INFINITY } else { effort })
    }

    /// (J, Z) of the trajectory from x_0 under u = K x.
    pub fn rollout(&self, k: [f64; 2], x0: [f64; 2]) -> (f64, f64) {
        let mut x = x0;
        let (mut state_cost, mut effort) = (0.0, 0.0);
        for _ in 0..self.horizon {
            let s = self.step(x, k[0] * x[0] + k[1] * x[1]);
            effort += s.effort;
            x = s.x;
            state_cost += s.state_cost;
        }
        self.returns(state_cost, effort)
    }
}

/// What one step of [`LqrConfig::step`] gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrStep {
    /// x_{t+1} = A x_t + B u_t.
    pub x: [f64; 2],
    /// x_{t+1}^T x_{t+1}, the state's term of c(tau).
    pub state_cost: f64,
    /// u_t^2, the term of Z(tau) (r u_t^2 is the input's term of c(tau)).
    pub effort: f64,
}
