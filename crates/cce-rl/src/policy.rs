//! Policies: an MLP with tanh hidden layers (the paper's 4 -> 30 -> 30 -> 2) and a
//! linear policy (for lqr), both as functions of a flat parameter vector theta.
//!
//! **Flat layout** (other crates rely on it): for each layer l = 1..L in order, the
//! weight matrix W_l row-major (out x in: `W_l[o][i]` at `o * in + i`), then the bias
//! b_l (out). The forward pass is h_0 = o, h_l = tanh(W_l h_{l-1} + b_l) for the hidden
//! layers, and the output layer y = W_L h_{L-1} + b_L; CCE's deterministic policy acts
//! u = tanh(y), the Gaussian policies of the baselines use y as their mean. The default
//! nav MLP has 4*30+30 + 30*30+30 + 30*2+2 = 1142 parameters.
//!
//! Initialisation: Glorot/Xavier uniform, W_l ~ U[-a, a] with a = sqrt(6 / (in + out)),
//! zero biases, from a seeded ChaCha stream.

use cce_core::rng::{stream, Purpose};
use serde::{Deserialize, Serialize};

/// Stream index (`b` of `Purpose::User`) of policy initialisation.
const INIT_STREAM: u64 = cce_core::streams::POLICY_INIT;

/// A policy's shape, as a config or a saved file gives it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Architecture {
    /// An MLP: `sizes` = [inputs, hidden.., outputs], tanh on the hidden layers.
    Mlp {
        /// Layer widths, inputs first, outputs last (at least two entries).
        sizes: Vec<usize>,
    },
    /// u = K x, K row-major (outputs x inputs), no bias.
    Linear {
        /// Inputs.
        inputs: usize,
        /// Outputs.
        outputs: usize,
    },
}

/// An invalid policy shape or parameter vector.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// A layer width is zero, or an MLP has fewer than two sizes.
    #[error("policy sizes {0:?}: need at least [inputs, outputs], every width >= 1")]
    Sizes(Vec<usize>),
    /// theta has the wrong length.
    #[error("policy parameters: got {got}, expected {expected}")]
    Length {
        /// Given.
        got: usize,
        /// Expected.
        expected: usize,
    },
    /// A saved policy could not be read or written.
    #[error("policy JSON: {0}")]
    Json(String),
}

impl Architecture {
    /// The MLP with the given hidden widths between `inputs` and `outputs`.
    pub fn mlp(inputs: usize, hidden: &[usize], outputs: usize) -> Self {
        let mut sizes = vec![inputs];
        sizes.extend_from_slice(hidden);
        sizes.push(outputs);
        Architecture::Mlp { sizes }
    }

    /// Check the widths.
    pub fn check(&self) -> Result<(), PolicyError> {
        let sizes = match self {
            Architecture::Mlp { sizes } => sizes.clone(),
            Architecture::Linear { inputs, outputs } => vec![*inputs, *outputs],
        };
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(PolicyError::Sizes(sizes));
        }
        Ok(())
    }

    /// The layers as (inputs, outputs, has bias).
    fn layers(&self) -> Vec<(usize, usize, bool)> {
        match self {
            Architecture::Mlp { sizes } => sizes.windows(2).map(|w| (w[0], w[1], true)).collect(),
            Architecture::Linear { inputs, outputs } => vec![(*inputs, *outputs, false)],
        }
    }

    /// The number of inputs (observation size).
    pub fn inputs(&self) -> usize {
        self.layers().first().map_or(0, |l| l.0)
    }
    /// The number of outputs (action size).
    pub fn outputs(&self) -> usize {
        self.layers().last().map_or(0, |l| l.1)
    }

    /// D, the length of theta.
    pub fn param_count(&self) -> usize {
        self.layers().iter().map(|&(i, o, b)| o * i + if b { o } else { 0 }).sum()
    }

    /// A random initial theta: Glorot uniform weights, zero biases, from the stream
    /// (seed, User, 0, INIT_STREAM).
    pub fn init(&self, seed: u64) -> Vec<f64> {
        let mut rng = stream(seed, Purpose::User, 0, INIT_STREAM);
        let mut theta = Vec::with_capacity(self.param_count());
        for (i, o, bias) in self.layers() {
            let a = (6.0 / (i + o) as f64).sqrt();
            for _ in 0..i * o {
                theta.push(a * (2.0 * crate::nav::unit(&mut rng) - 1.0));
            }
            if bias {
                theta.extend(std::iter::repeat_n(0.0, o));
            }
        }
        theta
    }

    /// The output layer y (before any output tanh) for the input `x`, in f64.
    /// `theta` must have [`Architecture::param_count`] entries.
    pub fn forward(&self, theta: &[f64], x: &[f64]) -> Vec<f64> {
        let layers = self.layers();
        let mut h = x.to_vec();
        let mut offset = 0;
        for (l, &(inputs, outputs, bias)) in layers.iter().enumerate() {
            let w = &theta[offset..offset + inputs * outputs];
            offset += inputs * outputs;
            let mut next: Vec<f64> =
                (0..outputs).map(|o| (0..inputs).map(|i| w[o * inputs + i] * h[i]).sum()).collect();
            if bias {
                for (y, b) in next.iter_mut().zip(&theta[offset..offset + outputs]) {
                    *y += b;
                }
                offset += outputs;
            }
            if l + 1 < layers.len() {
                next.iter_mut().for_each(|y| *y = y.tanh());
            }
            h = next;
        }
        h
    }

    /// Check that theta fits.
    pub fn check_theta(&self, theta: &[f64]) -> Result<(), PolicyError> {
        let expected = self.param_count();
        if theta.len() == expected {
            Ok(())
        } else {
            Err(PolicyError::Length { got: theta.len(), expected })
        }
    }
}

/// A policy saved as JSON: its shape and its parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedPolicy {
    /// The shape.
    pub architecture: Architecture,
    /// theta in the flat layout of the module doc.
    pub theta: Vec<f64>,
}

impl SavedPolicy {
    /// The JSON text.
    pub fn to_json(&self) -> Result<String, PolicyError> {
        serde_json::to_string_pretty(self).map_err(|e| PolicyError::Json(e.to_string()))
    }
    /// Read and check a saved policy.
    pub fn from_json(text: &str) -> Result<Self, PolicyError> {
        let saved: SavedPolicy = serde_json::from_str(text).map_err(|e| PolicyError::Json(e.to_string()))?;
        saved.architecture.check()?;
        saved.architecture.check_theta(&saved.theta)?;
        Ok(saved)
    }
}
