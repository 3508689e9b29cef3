//! A box lower <= theta <= upper on the parameters, kept by repair: every sample of a
//! population is clipped onto the box before it is evaluated, and the update learns
//! from the clipped points (Lamarckian repair; Hansen, *The CMA Evolution Strategy: A
//! Tutorial*, appendix B.3, discusses repair for CMA-ES).
//!
//! Beyond the paper. A box told as 2D constraints instead makes every sample outside it
//! infeasible, so an optimum on the box's boundary (a vertex, say) is approached only
//! by samples that happen to fall inside; clipped samples land on the boundary itself.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a box cannot be built.
#[derive(Debug, Error, PartialEq)]
pub enum SearchBoxError {
    /// lower and upper differ in length.
    #[error("lower has {lower} entries and upper {upper}; they must have one per parameter")]
    Length { lower: usize, upper: usize },
    /// An entry is NaN, or lower > upper.
    #[error("lower[{index}] = {lower} and upper[{index}] = {upper}: need lower <= upper, neither NaN")]
    Order { index: usize, lower: f64, upper: f64 },
    /// The box's dimension is not the distribution's.
    #[error("the box has {got} dimensions, the distribution {expected}")]
    Dimension { got: usize, expected: usize },
}

/// lower_j <= theta_j <= upper_j (either end may be infinite).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SearchBoxParts", into = "SearchBoxParts")]
pub struct SearchBox {
    parts: SearchBoxParts,
}

/// The serialized form of a [`SearchBox`], checked on load.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchBoxParts {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

impl TryFrom<SearchBoxParts> for SearchBox {
    type Error = SearchBoxError;
    fn try_from(parts: SearchBoxParts) -> Result<Self, SearchBoxError> {
        Self::new(parts.lower, parts.upper)
    }
}

impl From<SearchBox> for SearchBoxParts {
    fn from(b: SearchBox) -> Self {
        b.parts
    }
}

impl SearchBox {
    /// The box, checked: equal lengths, lower_j <= upper_j, no NaN.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, SearchBoxError> {
        if lower.len() != upper.len() {
            return Err(SearchBoxError::Length { lower: lower.len(), upper: upper.len() });
        }
        if let Some(index) = lower.iter().zip(&upper).position(|(l, u)| l.is_nan() || u.is_nan() || l > u) {
            return Err(SearchBoxError::Order { index, lower: lower[index], upper: upper[index] });
        }
        Ok(Self { parts: SearchBoxParts { lower, upper } })
    }
    /// D.
    pub fn dim(&self) -> usize {
        self.parts.lower.len()
    }
    /// The lower ends.
    pub fn lower(&self) -> &[f64] {
        &self.parts.lower
    }
    /// The upper ends.
    pub fn upper(&self) -> &[f64] {
        &self.parts.upper
    }
    /// An error unless the box has `dim` dimensions.
    pub fn check_dim(&self, dim: usize) -> Result<(), SearchBoxError> {
        if self.dim() == dim {
            Ok(())
        } else {
            Err(SearchBoxError::Dimension { got: self.dim(), expected: dim })
        }
    }
    /// Clip one point onto the box, in place.
    pub fn clip(&self, theta: &mut [f64]) {
        for ((x, l), u) in theta.iter_mut().zip(&self.parts.lower).zip(&self.parts.upper) {
            *x = x.clamp(*l, *u);
        }
    }
    /// Clip every row of an n x D matrix (a population's `thetas`) onto the box, in place.
    pub fn clip_rows(&self, thetas: &mut [f64]) {
        thetas.chunks_exact_mut(self.dim().max(1)).for_each(|row| self.clip(row));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_each_coordinate_to_its_own_interval() {
        let b = SearchBox::new(vec![0.0, -1.0, f64::NEG_INFINITY], vec![1.0, 1.0, 2.0]).unwrap();
        let mut thetas = vec![-0.5, 0.5, -9.0, 1.5, -3.0, 3.0];
        b.clip_rows(&mut thetas);
        assert_eq!(thetas, vec![0.0, 0.5, -9.0, 1.0, -1.0, 2.0]);
    }

    #[test]
    fn rejects_bad_boxes() {
        assert_eq!(
            SearchBox::new(vec![0.0], vec![1.0, 2.0]),
            Err(SearchBoxError::Length { lower: 1, upper: 2 })
        );
        assert!(matches!(
            SearchBox::new(vec![0.0, 2.0], vec![1.0, 1.0]),
            Err(SearchBoxError::Order { index: 1, .. })
        ));
        assert!(matches!(
            SearchBox::new(vec![f64::NAN], vec![1.0]),
            Err(SearchBoxError::Order { index: 0, .. })
        ));
        let b = SearchBox::new(vec![0.0; 2], vec![1.0; 2]).unwrap();
        assert_eq!(b.check_dim(3), Err(SearchBoxError::Dimension { got: 2, expected: 3 }));
        let bad: Result<SearchBox, _> = serde_json::from_str(r#"{"lower":[1.0],"upper":[0.0]}"#);
        assert!(bad.is_err());
    }
}
