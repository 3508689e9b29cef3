//! rllab's linear feature baseline (Duan et al. 2016), the value estimate V(s_t).
//!
//! Features of step t of a trajectory with observation o (clipped to [-10, 10]):
//! phi_t = (o, o^2, t/100, (t/100)^2, (t/100)^3, 1), length 2 * obs_dim + 4. The
//! coefficients w solve the ridge least-squares problem
//! (Phi^T Phi + c I) w = Phi^T y over all steps of a batch, y the returns-to-go, with
//! c = 1e-5, multiplied by 10 (up to 5 times) while the solve fails. Before the first
//! fit the baseline predicts 0.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The linear feature baseline (see the module docs); serialisable, as part of a saved
/// run ([`crate::state`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearBaseline {
    coeffs: Option<Vec<f64>>,
}

/// The ridge coefficient c of the first solve.
pub const RIDGE: f64 = 1e-5;

fn features(obs: &[f64], t: usize, out: &mut Vec<f64>) {
    out.clear();
    out.extend(obs.iter().map(|o| o.clamp(-10.0, 10.0)));
    out.extend(obs.iter().map(|o| o.clamp(-10.0, 10.0).powi(2)));
    let al = t as f64 / 100.0;
    out.extend([al, al * al, al * al * al, 1.0]);
}

impl LinearBaseline {
    /// An unfitted baseline (predicts 0).
    pub fn new() -> Self {
        Self::default()
    }

    /// A baseline fitted with `coeffs` (for tests of saved states).
    #[cfg(test)]
    pub(crate) fn from_coeffs(coeffs: Vec<f64>) -> Self {
        Self { coeffs: Some(coeffs) }
    }

    /// The fitted coefficients, if any.
    pub fn coeffs(&self) -> Option<&[f64]> {
        self.coeffs.as_deref()
    }

    /// V(s_t) for every step of one trajectory (`observations` holds its rows).
    pub fn predict(&self, observations: &[f64], obs_dim: usize) -> Vec<f64> {
        let rows = observations.chunks_exact(obs_dim);
        let Some(w) = &self.coeffs else { return vec![0.0; rows.len()] };
        let mut phi = Vec::new();
        rows.enumerate()
            .map(|(t, o)| {
                features(o, t, &mut phi);
                phi.iter().zip(w).map(|(a, b)| a * b).sum()
            })
            .collect()
    }

    /// Refits on a batch of (observation rows, returns-to-go) trajectories. If every
    /// solve fails (a non-finite batch), the previous fit is kept.
    pub fn fit(&mut self, trajectories: &[(&[f64], &[f64])], obs_dim: usize) {
        let k = 2 * obs_dim + 4;
        let mut gram = DMatrix::<f64>::zeros(k, k);
        let mut rhs = DVector::<f64>::zeros(k);
        let mut phi = Vec::with_capacity(k);
        for (obs, ret) in trajectories {
            for (t, (o, y)) in obs.chunks_exact(obs_dim).zip(ret.iter()).enumerate() {
                features(o, t, &mut phi);
                for i in 0..k {
                    rhs[i] += phi[i] * y;
                    for j in 0..k {
                        gram[(i, j)] += phi[i] * phi[j];
                    }
                }
            }
        }
        let mut ridge = RIDGE;
        for _ in 0..5 {
            let a = &gram + DMatrix::<f64>::identity(k, k) * ridge;
            if let Some(chol) = a.cholesky() {
                let w = chol.solve(&rhs);
                if w.iter().all(|x| x.is_finite()) {
                    self.coeffs = Some(w.as_slice().to_vec());
                    return;
                }
            }
            ridge *= 10.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_target_in_its_span() {
        // y = 1 + 2 o - o^2 + 5 t/100 is in the span of the features: the fit is exact
        // up to the ridge term.
        let mut b = LinearBaseline::new();
        assert_eq!(b.predict(&[1.0, 2.0], 1), vec![0.0, 0.0]);
        let target = |o: f64, t: usize| 1.0 + 2.0 * o - o * o + 5.0 * t as f64 / 100.0;
        let trajs: Vec<(Vec<f64>, Vec<f64>)> = (0..4)
            .map(|k| {
                let obs: Vec<f64> = (0..20).map(|t| ((k * 20 + t) as f64 * 0.37).sin() * 2.0).collect();
                let ret = obs.iter().enumerate().map(|(t, &o)| target(o, t)).collect();
                (obs, ret)
            })
            .collect();
        let refs: Vec<(&[f64], &[f64])> = trajs.iter().map(|(o, r)| (o.as_slice(), r.as_slice())).collect();
        b.fit(&refs, 1);
        let w = b.coeffs().unwrap();
        // The observation and constant terms are well determined; the time powers are
        // nearly collinear over t/100 in [0, 0.19], so only their sum is checked (below).
        for (got, want) in [w[0], w[1], w[5]].into_iter().zip([2.0, -1.0, 1.0]) {
            assert!((got - want).abs() < 1e-3, "{w:?}");
        }
        let pred = b.predict(&[0.5, -3.0, 1.0], 1);
        for (t, o) in [0.5, -3.0, 1.0].into_iter().enumerate() {
            assert!((pred[t] - target(o, t)).abs() < 1e-3, "t {t}: {} vs {}", pred[t], target(o, t));
        }
        // Observations beyond 10 are clipped in the features.
        assert_eq!(b.predict(&[50.0], 1), b.predict(&[10.0], 1));
    }
}
