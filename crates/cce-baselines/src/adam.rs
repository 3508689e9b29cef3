//! Adam (Kingma & Ba 2015, Algorithm 1), written for gradient *ascent*:
//! m <- b1 m + (1 - b1) g, v <- b2 v + (1 - b2) g^2,
//! theta <- theta + lr * m_hat / (sqrt(v_hat) + eps), m_hat = m / (1 - b1^t),
//! v_hat = v / (1 - b2^t); b1 = 0.9, b2 = 0.999, eps = 1e-8.

use serde::{Deserialize, Serialize};

/// Adam's state for one parameter vector (serialisable: it is part of a saved
/// PPO-Lagrangian run, [`crate::state`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Adam {
    lr: f64,
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
}

impl Adam {
    /// A fresh optimizer for `n` parameters with learning rate `lr`.
    pub fn new(n: usize, lr: f64) -> Self {
        Self { lr, m: vec![0.0; n], v: vec![0.0; n], t: 0 }
    }

    /// The lengths of its moments m and v (that of the parameter vector it steps).
    pub(crate) fn lengths(&self) -> [usize; 2] {
        [self.m.len(), self.v.len()]
    }

    /// One ascent step along the gradient `g`.
    pub fn ascend(&mut self, theta: &mut [f64], g: &[f64]) {
        let (b1, b2, eps) = (0.9, 0.999, 1e-8);
        self.t = self.t.saturating_add(1);
        let (c1, c2) = (1.0 - f64::powi(b1, self.t), 1.0 - f64::powi(b2, self.t));
        for i in 0..theta.len() {
            self.m[i] = b1 * self.m[i] + (1.0 - b1) * g[i];
            self.v[i] = b2 * self.v[i] + (1.0 - b2) * g[i] * g[i];
            theta[i] += self.lr * (self.m[i] / c1) / ((self.v[i] / c2).sqrt() + eps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_is_lr_times_the_sign() {
        // m_hat = g and v_hat = g^2 after one step: each coordinate moves by lr * sign(g).
        let mut theta = [0.0, 1.0];
        Adam::new(2, 0.1).ascend(&mut theta, &[5.0, -0.01]);
        assert!((theta[0] - 0.1).abs() < 1e-9 && (theta[1] - 0.9).abs() < 1e-6, "{theta:?}");
    }

    #[test]
    fn climbs_a_concave_quadratic() {
        let (mut theta, mut adam) = ([0.0], Adam::new(1, 0.05));
        for _ in 0..2000 {
            let g = [-2.0 * (theta[0] - 3.0)];
            adam.ascend(&mut theta, &g);
        }
        assert!((theta[0] - 3.0).abs() < 1e-3, "{theta:?}");
    }
}
