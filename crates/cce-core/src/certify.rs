//! Certification: which policy a run returns, and with what guarantee.
//!
//! The candidates (for CCE: the final mean and the archive of the best feasible
//! samples) are re-evaluated on K fresh trajectories that learning never saw, the same
//! K start states for every candidate. Each gets an upper confidence bound (UCB) on its
//! H = E\[Z\] ([`crate::confidence`]) at level 1 - delta/m for m candidates, so by the
//! union bound all m statements hold together with probability >= 1 - delta
//! (Bonferroni). Picking among them by their estimated E\[J\] therefore keeps the
//! guarantee for the one returned:
//!
//! - among the certified candidates (UCB <= d), the one with the largest mean J on the
//!   certification trajectories;
//! - if none certifies, the one with the smallest UCB (the least violating), marked
//!   "not certified".

use crate::confidence::{upper_bound, BoundMethod, ConfidenceError, Estimate, Support};
use serde::{Deserialize, Serialize};

/// How a run is certified, as plain data (the `[certify]` section of an experiment).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CertifyConfig {
    /// 1 - delta, the confidence of the statement, in (0, 1). Default 0.95.
    pub confidence: f64,
    /// K >= 2, fresh trajectories per candidate. Default 1000.
    pub trajectories: usize,
}

impl Default for CertifyConfig {
    fn default() -> Self {
        Self { confidence: 0.95, trajectories: 1000 }
    }
}

impl CertifyConfig {
    /// Check the fields.
    pub fn check(&self) -> Result<(), CertifyError> {
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(CertifyError::Confidence(self.confidence));
        }
        if self.trajectories < 2 {
            return Err(CertifyError::Trajectories(self.trajectories));
        }
        Ok(())
    }
}

/// Why a certification could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CertifyError {
    /// The confidence is outside (0, 1).
    #[error("certify.confidence ({0}) must lie in (0, 1)")]
    Confidence(f64),
    /// Too few trajectories.
    #[error("certify.trajectories ({0}) must be at least 2")]
    Trajectories(usize),
    /// No candidates, or candidates of unequal sizes.
    #[error("certification needs at least one candidate with {0} (J, Z) pairs each")]
    Candidates(usize),
    /// The bound failed (for example a cost outside its stated range).
    #[error(transparent)]
    Bound(#[from] ConfidenceError),
}

/// One candidate's per-trajectory objective J and cost Z on the certification trajectories.
#[derive(Clone, Debug, PartialEq)]
pub struct CandidateReturns {
    /// J(tau_k), k = 1..K.
    pub j: Vec<f64>,
    /// Z(tau_k), k = 1..K.
    pub z: Vec<f64>,
}

/// One candidate, re-evaluated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CandidateReport {
    /// E\[J\] on the certification trajectories.
    pub objective: Estimate,
    /// H = E\[Z\] on the same trajectories.
    pub constraint: Estimate,
    /// The upper confidence bound on H at level 1 - delta/m.
    pub ucb: f64,
    /// UCB <= d.
    pub certified: bool,
}

/// The statement about the returned policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// The returned candidate's UCB <= d.
    pub certified: bool,
    /// The index of the returned candidate.
    pub chosen: usize,
    /// The bound used.
    pub method: BoundMethod,
    /// 1 - delta, the confidence of the statement about the returned policy.
    pub confidence: f64,
    /// K, fresh trajectories per candidate.
    pub trajectories: usize,
    /// d.
    pub bound: f64,
    /// The returned candidate's UCB on H.
    pub ucb: f64,
    /// Every candidate's re-evaluation, in the order given.
    pub candidates: Vec<CandidateReport>,
}

impl Certificate {
    /// The returned candidate's re-evaluation.
    pub fn returned(&self) -> &CandidateReport {
        &self.candidates[self.chosen]
    }
    /// Trajectories simulated for certification: K per candidate (apart from learning).
    pub fn total_trajectories(&self) -> usize {
        self.trajectories * self.candidates.len()
    }
    /// One sentence: "certified feasible with 95% confidence: H <= UCB = .. <= d = .., on K
    /// fresh trajectories", or why not.
    pub fn statement(&self) -> String {
        let pct = 100.0 * self.confidence;
        let how = match self.method {
            BoundMethod::ClopperPearson => "Clopper-Pearson",
            BoundMethod::EmpiricalBernstein => "empirical Bernstein",
            BoundMethod::None => "no valid bound: the cost has no known range",
        };
        let m = self.candidates.len();
        let on = format!(
            "on {} fresh trajectories, {how}, best of {m} candidate{}",
            self.trajectories,
            if m == 1 { "" } else { "s" }
        );
        if self.certified {
            format!(
                "certified feasible with {pct}% confidence: H <= UCB = {:.4} <= d = {} ({on})",
                self.ucb, self.bound
            )
        } else {
            format!("NOT certified at {pct}%: UCB = {:.4} > d = {} or no valid bound ({on}); returned the least violating", self.ucb, self.bound)
        }
    }
}

/// Certify `candidates` against H <= `bound` (see the module doc for the rule).
pub fn certify(
    candidates: &[CandidateReturns],
    support: Support,
    bound: f64,
    confidence: f64,
) -> Result<Certificate, CertifyError> {
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(CertifyError::Confidence(confidence));
    }
    let k = candidates.first().map_or(0, |c| c.z.len());
    if k == 0 || candidates.iter().any(|c| c.z.len() != k || c.j.len() != k) {
        return Err(CertifyError::Candidates(k));
    }
    let delta = (1.0 - confidence) / candidates.len() as f64;
    let mut method = BoundMethod::None;
    let mut reports = Vec::with_capacity(candidates.len());
    for c in candidates {
        let (ucb, m) = upper_bound(&c.z, support, delta)?;
        method = m;
        let certified = m != BoundMethod::None && ucb <= bound;
        reports.push(CandidateReport {
            objective: Estimate::of(&c.j),
            constraint: Estimate::of(&c.z),
            ucb,
            certified,
        });
    }
    let best_certified = (0..reports.len())
        .filter(|&i| reports[i].certified)
        .max_by(|&a, &b| reports[a].objective.mean.total_cmp(&reports[b].objective.mean).then(b.cmp(&a)));
    let least_violating =
        || (0..reports.len()).min_by(|&a, &b| reports[a].ucb.total_cmp(&reports[b].ucb).then(a.cmp(&b)));
    let chosen = best_certified.or_else(least_violating).unwrap_or(0);
    Ok(Certificate {
        certified: reports[chosen].certified,
        chosen,
        method,
        confidence,
        trajectories: k,
        bound,
        ucb: reports[chosen].ucb,
        candidates: reports,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::confidence::clopper_pearson_upper;

    fn candidate(j: f64, hits: usize, k: usize) -> CandidateReturns {
        // Z = -1 on `hits` trajectories (goal reached), else 0.
        CandidateReturns { j: vec![j; k], z: (0..k).map(|i| if i < hits { -1.0 } else { 0.0 }).collect() }
    }

    #[test]
    fn returns_the_best_certified_candidate_with_a_bonferroni_level() {
        let support = Support::Binary { lo: -1.0, hi: 0.0 };
        // d = -0.5 on K = 100: 70 hits certifies, 52 does not; J favours the uncertified one.
        let c = certify(
            &[candidate(5.0, 52, 100), candidate(3.0, 70, 100), candidate(1.0, 90, 100)],
            support,
            -0.5,
            0.9,
        )
        .unwrap();
        assert_eq!((c.chosen, c.certified), (1, true));
        // Each bound at delta / m = 0.1 / 3: 30 misses of 100.
        let expected = -1.0 + clopper_pearson_upper(30, 100, 0.1 / 3.0);
        assert!((c.ucb - expected).abs() < 1e-15);
        assert_eq!(c.returned().objective.mean, 3.0);
        assert_eq!(c.total_trajectories(), 300);
        assert!(c.statement().starts_with("certified feasible with 90% confidence"), "{}", c.statement());
    }

    #[test]
    fn none_certified_returns_the_least_violating() {
        let support = Support::Binary { lo: -1.0, hi: 0.0 };
        let c = certify(&[candidate(5.0, 40, 100), candidate(3.0, 50, 100)], support, -0.5, 0.95).unwrap();
        assert_eq!((c.chosen, c.certified), (1, false));
        assert!(c.statement().starts_with("NOT certified"));
    }

    #[test]
    fn unbounded_costs_never_certify() {
        let c = certify(&[candidate(1.0, 100, 100)], Support::Unbounded, 0.0, 0.95).unwrap();
        assert!(!c.certified && c.method == BoundMethod::None);
    }

    #[test]
    fn bad_input_is_an_error() {
        let support = Support::Binary { lo: -1.0, hi: 0.0 };
        assert!(certify(&[], support, 0.0, 0.95).is_err());
        assert!(certify(&[candidate(1.0, 1, 10), candidate(1.0, 1, 9)], support, 0.0, 0.95).is_err());
        assert_eq!(certify(&[candidate(1.0, 1, 10)], support, 0.0, 1.0), Err(CertifyError::Confidence(1.0)));
        assert_eq!(
            CertifyConfig { trajectories: 1, ..CertifyConfig::default() }.check(),
            Err(CertifyError::Trajectories(1))
        );
    }
}
