//! Test problems with known answers, for tests, benchmarks and examples (as argmin
//! ships `argmin_testfunctions`). They are black boxes like any other [`Problem`].
//!
//! - [`ConstrainedLqr`]: the constrained LQR of `docs/lqr.md` in exact mode,
//!   G and H from their closed forms.
//! - [`ConstrainedQuadratic`]: G = exp(-|theta - a|^2 / s) under one linear constraint
//!   c^T theta <= d, in any dimension; the optimum is the projection of a onto the
//!   half-space.

use crate::optimizer::Evaluation;
use crate::run::{BoxError, Problem};

type M2 = [[f64; 2]; 2];

fn mul(a: &M2, b: &M2) -> M2 {
    let mut c = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
        }
    }
    c
}

fn add_gram(acc: &mut M2, m: &M2, scale: f64) {
    // acc += scale * m^T m
    for i in 0..2 {
        for j in 0..2 {
            acc[i][j] += scale * (m[0][i] * m[0][j] + m[1][i] * m[1][j]);
        }
    }
}

/// The constrained LQR of `docs/lqr.md`: a double integrator
/// x' = A x + B u, u = K x, horizon N, start x_0 ~ N(0, Sigma0), with
/// J = exp(-c(tau) / 10) and Z = sum_t u_t^2 <= d. In closed form, with Phi = A + B K:
///
/// - S(K) = sum_{t=0..N-1} (Phi^t)^T K^T K Phi^t,
///   P(K) = sum_{t=1..N} (Phi^t)^T Phi^t + r S(K);
/// - G(K) = det(I + 2 Sigma0 P / 10)^(-1/2), H(K) = trace(S Sigma0).
///
/// A non-finite G counts as 0 and a non-finite H as +inf (unstable, huge gains).
#[derive(Clone, Debug, PartialEq)]
pub struct ConstrainedLqr {
    /// Dynamics matrix A.
    pub a: M2,
    /// Input matrix B (a column).
    pub b: [f64; 2],
    /// Start covariance Sigma0 (diagonal).
    pub sigma0: [f64; 2],
    /// Weight r of u^2 in the trajectory cost.
    pub r: f64,
    /// Horizon N.
    pub horizon: usize,
    /// Bound d on the control effort.
    pub bound: f64,
}

impl Default for ConstrainedLqr {
    fn default() -> Self {
        Self {
            a: [[1.0, 0.1], [0.0, 1.0]],
            b: [0.005, 0.1],
            sigma0: [1.0, 0.25],
            r: 0.01,
            horizon: 30,
            bound: 10.0,
        }
    }
}

impl ConstrainedLqr {
    /// (G(K), H(K)) from the closed forms.
    pub fn closed_form(&self, k: [f64; 2]) -> (f64, f64) {
        let phi: M2 = [
            [self.a[0][0] + self.b[0] * k[0], self.a[0][1] + self.b[0] * k[1]],
            [self.a[1][0] + self.b[1] * k[0], self.a[1][1] + self.b[1] * k[1]],
        ];
        let kk: M2 = [[k[0], k[1]], [0.0, 0.0]]; // K as a 1 x 2 matrix, padded
        let mut power: M2 = [[1.0, 0.0], [0.0, 1.0]]; // Phi^t
        let mut s = [[0.0; 2]; 2];
        let mut p = [[0.0; 2]; 2];
        for _ in 0..self.horizon {
            add_gram(&mut s, &mul(&kk, &power), 1.0); // (K Phi^t)^T (K Phi^t)
            power = mul(&phi, &power);
            add_gram(&mut p, &power, 1.0);
        }
        for i in 0..2 {
            for j in 0..2 {
                p[i][j] += self.r * s[i][j];
            }
        }
        // det(I + 0.2 Sigma0 P), Sigma0 diagonal.
        let m = |i: usize, j: usize| f64::from(u8::from(i == j)) + 0.2 * self.sigma0[i] * p[i][j];
        let det = m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0);
        let g = det.powf(-0.5);
        let h = s[0][0] * self.sigma0[0] + s[1][1] * self.sigma0[1];
        let g = if g.is_finite() { g } else { 0.0 };
        let h = if h.is_finite() { h } else { f64::INFINITY };
        (g, h)
    }

    /// (K*, G*): the feasible K with the largest G on a grid over [-25, 5] x [-15, 5],
    /// then on three finer grids of two steps either side of the best point so far
    /// (`docs/lqr.md`). A reference for examples and tests of other crates.
    pub fn grid_optimum(&self) -> ([f64; 2], f64) {
        let (mut lo, mut hi, mut n) = ([-25.0, -15.0], [5.0, 5.0], [301, 201]);
        let mut best = ([0.0, 0.0], f64::NEG_INFINITY);
        for _ in 0..4 {
            let step = [(hi[0] - lo[0]) / (n[0] - 1) as f64, (hi[1] - lo[1]) / (n[1] - 1) as f64];
            for i in 0..n[0] {
                for j in 0..n[1] {
                    let k = [lo[0] + i as f64 * step[0], lo[1] + j as f64 * step[1]];
                    let (g, h) = self.closed_form(k);
                    if h <= self.bound && g > best.1 {
                        best = (k, g);
                    }
                }
            }
            lo = [best.0[0] - 2.0 * step[0], best.0[1] - 2.0 * step[1]];
            hi = [best.0[0] + 2.0 * step[0], best.0[1] + 2.0 * step[1]];
            n = [201, 201];
        }
        best
    }
}

impl Problem for ConstrainedLqr {
    fn dim(&self) -> usize {
        2
    }
    fn evaluate(&self, theta: &[f64], _seed: u64) -> Result<Evaluation, BoxError> {
        let (g, h) = self.closed_form([theta[0], theta[1]]);
        Ok(Evaluation::new(g, h))
    }
}

/// Maximise G = exp(-|theta - a|^2 / s) subject to c^T theta <= d.
/// The optimum is theta* = a - max(0, c^T a - d) c / |c|^2.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstrainedQuadratic {
    /// The unconstrained optimum a.
    pub target: Vec<f64>,
    /// The constraint's normal c.
    pub normal: Vec<f64>,
    /// The bound d.
    pub bound: f64,
    /// The scale s.
    pub scale: f64,
}

impl ConstrainedQuadratic {
    /// The constrained optimum theta*.
    pub fn optimum(&self) -> Vec<f64> {
        let dot: f64 = self.normal.iter().zip(&self.target).map(|(c, a)| c * a).sum();
        let norm2: f64 = self.normal.iter().map(|c| c * c).sum();
        let step = (dot - self.bound).max(0.0) / norm2;
        self.target.iter().zip(&self.normal).map(|(a, c)| a - step * c).collect()
    }
    /// (G, H) at theta.
    pub fn value(&self, theta: &[f64]) -> (f64, f64) {
        let dist2: f64 = theta.iter().zip(&self.target).map(|(t, a)| (t - a) * (t - a)).sum();
        let h = theta.iter().zip(&self.normal).map(|(t, c)| t * c).sum();
        ((-dist2 / self.scale).exp(), h)
    }
}

impl Problem for ConstrainedQuadratic {
    fn dim(&self) -> usize {
        self.target.len()
    }
    fn evaluate(&self, theta: &[f64], _seed: u64) -> Result<Evaluation, BoxError> {
        let (g, h) = self.value(theta);
        Ok(Evaluation::new(g, h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Simulate x_t = Phi^t x_0 for the two unit start vectors and sum up by hand:
    /// E[x^T P x] = trace(P Sigma0) checks P, and H = E[sum u^2] is exact this way.
    #[test]
    fn lqr_closed_form_matches_direct_simulation() {
        let lqr = ConstrainedLqr::default();
        let k = [-1.5, -2.5];
        let (g, h) = lqr.closed_form(k);
        let mut h_direct = 0.0;
        let mut p_diag = [0.0; 2];
        for (e, var) in [([1.0, 0.0], 1.0), ([0.0, 1.0], 0.25)] {
            let mut x: [f64; 2] = e;
            let (mut cost_x, mut cost_u) = (0.0, 0.0);
            for _ in 0..lqr.horizon {
                let u = k[0] * x[0] + k[1] * x[1];
                cost_u += u * u;
                x = [x[0] + 0.1 * x[1] + 0.005 * u, x[1] + 0.1 * u];
                cost_x += x[0] * x[0] + x[1] * x[1];
            }
            h_direct += var * cost_u;
            p_diag[if e[0] == 1.0 { 0 } else { 1 }] = cost_x + 0.01 * cost_u;
        }
        assert!((h - h_direct).abs() < 1e-10 * h_direct, "{h} vs {h_direct}");
        // With K = 0 the system is x1 += 0.1 x2: G and H have simple values.
        let (g0, h0) = lqr.closed_form([0.0, 0.0]);
        assert_eq!(h0, 0.0);
        assert!(g0 > 0.18 && g0 < 0.19, "{g0}");
        assert!(g > g0 && g < 1.0);
        // G <= exp(-E[c]/10) (Jensen), with E[c] = P_11 + P_22 / 4.
        assert!(g >= (-(p_diag[0] + 0.25 * p_diag[1]) / 10.0).exp());
    }

    #[test]
    fn quadratic_optimum_is_the_projection() {
        let q =
            ConstrainedQuadratic { target: vec![1.0, 1.0], normal: vec![1.0, 1.0], bound: 0.0, scale: 1.0 };
        assert_eq!(q.optimum(), vec![0.0, 0.0]);
        let (g, h) = q.value(&[0.0, 0.0]);
        assert!((g - (-2.0f64).exp()).abs() < 1e-15 && h == 0.0);
    }
}
