//! The CCE optimizer as an ask/tell state machine (Algorithm 1).
//!
//! `ask` draws the population theta_1..theta_{n_l} ~ f_{v_l} (step 5); the caller
//! evaluates G and H for each (step 6); `tell` selects the elites (steps 7-10, see
//! [`crate::elite`]) and updates the moments (steps 11-12):
//!
//! ```text
//! eta_{l+1} = alpha_l * sum_{elites} G_i Gamma(theta_i) / sum_{elites} G_i
//!           + (1 - alpha_l) * ( lambda_l * mean_{all n} Gamma(theta_i) + (1 - lambda_l) * eta_l )
//! v_{l+1}   = m^{-1}(eta_{l+1})
//! ```
//!
//! That is the paper's G-weighting ([`EliteWeights::Objective`], the default), which
//! needs G > 0; the other [`EliteWeights`] replace G_i / sum G by their own weights and
//! accept any finite objective (the optimizer maximises it).
//!
//! The paper starts from eta_1 = 0; we start from eta_1 = m(v_1), the initial
//! distribution's moments (identical when lambda_1 = 1, and free of a pull towards the
//! origin otherwise). The optimizer never evaluates anything, prints or touches files.

mod params;
pub(crate) use params::check_schedules;
pub use params::{CceConfig, CceError, CceParams, CceParamsParts};

use crate::distribution::{check_finite, ExpFamily};
use crate::elite::{elite_weights, select_elites, select_elites_multi, Branch, EliteWeights, Elites};
use crate::rng::{stream, Purpose};
use serde::{Deserialize, Serialize};

/// The estimates for one sample: G and the H_j.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// G(pi), the objective to maximise: finite, and > 0 for the paper's G-weighting
    /// ([`EliteWeights::Objective`]).
    pub objective: f64,
    /// H_j(pi), feasible when H_j <= d_j for every j.
    pub constraints: Vec<f64>,
    /// The objective as the user reports it, when G is a transform of it (`E[J]` where
    /// `G = E[exp J]`); `None` means G itself.
    pub reported: Option<f64>,
    /// How many trajectories (simulations) the estimate cost; counts towards budgets.
    pub trajectories: u64,
}

impl Evaluation {
    /// G and one constraint value, from one simulation.
    pub fn new(objective: f64, constraint: f64) -> Self {
        Self { objective, constraints: vec![constraint], reported: None, trajectories: 1 }
    }
    /// The reported objective: `reported`, or G.
    pub fn reported_objective(&self) -> f64 {
        self.reported.unwrap_or(self.objective)
    }
    /// Pool `other`, an independent estimate of the same parameters, into this one:
    /// every value becomes the average of the two weighted by their trajectory counts
    /// (the estimate over all their trajectories, for means of per-trajectory values).
    pub fn pool(&mut self, other: &Evaluation) {
        let (a, b) = (self.trajectories.max(1) as f64, other.trajectories.max(1) as f64);
        let mix = |x: f64, y: f64| (a * x + b * y) / (a + b);
        self.objective = mix(self.objective, other.objective);
        for (h, o) in self.constraints.iter_mut().zip(&other.constraints) {
            *h = mix(*h, *o);
        }
        self.reported = match (self.reported, other.reported) {
            (None, None) => None,
            (x, y) => Some(mix(x.unwrap_or(self.objective), y.unwrap_or(other.objective))),
        };
        self.trajectories += other.trajectories;
    }
    /// Feasible for the bounds d: every H_j <= d_j.
    pub fn is_feasible(&self, bounds: &[f64]) -> bool {
        self.constraints.iter().zip(bounds).all(|(h, d)| h <= d)
    }
}

/// The parameter vectors of one iteration, n rows of D, row major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Population {
    /// The iteration l that asked for it.
    pub iteration: u64,
    /// D.
    pub dim: usize,
    /// n x D values, row i is theta_i.
    pub thetas: Vec<f64>,
}

impl Population {
    /// n, the number of samples.
    pub fn len(&self) -> usize {
        self.thetas.len() / self.dim.max(1)
    }
    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.thetas.is_empty()
    }
    /// theta_i.
    pub fn get(&self, i: usize) -> &[f64] {
        &self.thetas[i * self.dim..(i + 1) * self.dim]
    }
    /// theta_1..theta_n in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &[f64]> {
        self.thetas.chunks_exact(self.dim)
    }
}

/// A feasible sample and its evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Incumbent {
    /// The parameters.
    pub theta: Vec<f64>,
    /// Their evaluation.
    pub evaluation: Evaluation,
    /// The iteration that sampled it.
    pub iteration: u64,
}

/// What `tell` did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TellReport {
    /// l, the iteration just completed.
    pub iteration: u64,
    /// n_l.
    pub n: usize,
    /// k_l.
    pub k: usize,
    /// alpha_l used.
    pub alpha: f64,
    /// lambda_l used.
    pub lambda: f64,
    /// Which branch selected the elites.
    pub branch: Branch,
    /// Fraction of the population that was feasible.
    pub feasible_fraction: f64,
    /// Mean of G over the population.
    pub population_objective: f64,
    /// Mean of the reported objective over the population.
    pub population_reported: f64,
    /// Mean of each H_j over the population.
    pub population_constraints: Vec<f64>,
    /// How many variances the floor raised in this update.
    pub floored: usize,
    /// Largest standard deviation of the updated distribution.
    pub max_std: f64,
    /// Mean standard deviation of the updated distribution.
    pub mean_std: f64,
    /// Whether this iteration improved the best feasible G so far.
    pub improved: bool,
}

/// Everything that changes during a run: serialize it to checkpoint, and resume with
/// [`Cce::from_state`] for the identical next iteration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct CceState<D: ExpFamily> {
    /// The current sampling distribution f_{v_l}.
    pub distribution: D,
    /// l, the iteration of the next `ask` (starts at 1).
    pub iteration: u64,
    /// The master seed of every random stream.
    pub seed: u64,
    /// The best feasible samples so far, largest G first, at most `archive` of them.
    pub archive: Vec<Incumbent>,
    /// Samples evaluated so far (sum of n_l over completed iterations).
    pub evaluations: u64,
}

/// The Constrained Cross-Entropy optimizer.
#[derive(Clone, Debug)]
pub struct Cce<D: ExpFamily> {
    params: CceParams,
    state: CceState<D>,
}

impl<D: ExpFamily> Cce<D> {
    /// A fresh optimizer from checked parameters, the initial distribution f_{v_1} and
    /// the master seed.
    pub fn new(params: CceParams, initial: D, seed: u64) -> Self {
        let state =
            CceState { distribution: initial, iteration: 1, seed, archive: Vec::new(), evaluations: 0 };
        Self { params, state }
    }

    /// Continue from a saved state.
    pub fn from_state(params: CceParams, state: CceState<D>) -> Self {
        Self { params, state }
    }

    /// The parameters.
    pub fn params(&self) -> &CceParams {
        &self.params
    }
    /// The state (serialize it to checkpoint).
    pub fn state(&self) -> &CceState<D> {
        &self.state
    }
    /// The current sampling distribution.
    pub fn distribution(&self) -> &D {
        &self.state.distribution
    }
    /// The distribution's mean.
    pub fn mean(&self) -> &[f64] {
        self.state.distribution.mean()
    }
    /// The best feasible sample so far.
    pub fn best_feasible(&self) -> Option<&Incumbent> {
        self.state.archive.first()
    }
    /// The archive: the best feasible samples so far, largest G first.
    pub fn archive(&self) -> &[Incumbent] {
        &self.state.archive
    }
    /// l, the iteration of the next `ask`.
    pub fn iteration(&self) -> u64 {
        self.state.iteration
    }

    /// Step 5: draw the n_l samples of the current iteration. Sample i comes from the
    /// stream (seed, Sample, l, i), so asking twice gives the same population.
    pub fn ask(&self) -> Population {
        let l = self.state.iteration;
        let n = self.params.schedules.n(l);
        let dim = self.state.distribution.dim();
        let mut rngs: Vec<_> =
            (0..n as u64).map(|i| stream(self.state.seed, Purpose::Sample, l, i)).collect();
        let mut thetas = vec![0.0; n * dim];
        self.state.distribution.sample_rows(&mut rngs, &mut thetas);
        Population { iteration: l, dim, thetas }
    }

    /// Steps 7-13: select elites, update the distribution, advance to l + 1.
    /// `evaluations[i]` is the estimate for `population.get(i)`. Every objective must
    /// be finite ([`CceError::ObjectiveNotFinite`]), and > 0 with the paper's
    /// G-weighting ([`CceError::Objective`]); constraint values must not be NaN or -inf.
    /// A rejected call changes nothing.
    pub fn tell(
        &mut self,
        population: &Population,
        evaluations: &[Evaluation],
    ) -> Result<TellReport, CceError> {
        let l = self.state.iteration;
        let m = self.params.bounds.len();
        self.validate(population, evaluations)?;
        let n = population.len();
        let k = self.params.k(n);

        // Steps 7-10: the elites.
        let g: Vec<f64> = evaluations.iter().map(|e| e.objective).collect();
        let elites = self.elites(&g, evaluations, k);

        // Step 11: eta' = sum_i c_i Gamma(theta_i) + c0 eta_l.
        let (alpha, lambda) = (self.params.schedules.alpha(l), self.params.schedules.lambda(l));
        let mut c = vec![(1.0 - alpha) * lambda / n as f64; n];
        for (&i, w) in elites.indices.iter().zip(elite_weights(
            self.params.weights,
            self.params.temperature,
            &elites,
            &g,
        )) {
            c[i] += alpha * w;
        }
        let c0 = (1.0 - alpha) * (1.0 - lambda);
        // Step 12: v_{l+1} = m^{-1}(eta_{l+1}).
        let (distribution, floored) =
            self.state.distribution.refit(&population.thetas, &c, c0, self.params.variance_floor)?;

        // Bookkeeping: the archive of the best feasible samples, counters.
        let improved = self.update_archive(population, evaluations, l);
        let std = distribution.std_devs();
        let mean_of = |f: &dyn Fn(&Evaluation) -> f64| evaluations.iter().map(f).sum::<f64>() / n as f64;
        let report = TellReport {
            iteration: l,
            n,
            k,
            alpha,
            lambda,
            branch: elites.branch,
            feasible_fraction: elites.feasible as f64 / n as f64,
            population_objective: mean_of(&|e| e.objective),
            population_reported: mean_of(&|e| e.reported_objective()),
            population_constraints: (0..m).map(|j| mean_of(&|e| e.constraints[j])).collect(),
            floored,
            max_std: std.iter().copied().fold(0.0, f64::max),
            mean_std: std.iter().sum::<f64>() / std.len() as f64,
            improved,
        };
        self.state.distribution = distribution;
        self.state.iteration += 1;
        self.state.evaluations += n as u64;
        Ok(report)
    }

    /// Which samples of the current population to estimate again before `tell`: with
    /// `reevaluate = R > 0`, the elites that `tell` would select from `evaluations`,
    /// each to be given R more estimates (pool them with [`Evaluation::pool`]); empty
    /// with R = 0. Validates as `tell` does.
    pub fn reevaluation_request(
        &self,
        population: &Population,
        evaluations: &[Evaluation],
    ) -> Result<Vec<usize>, CceError> {
        self.validate(population, evaluations)?;
        if self.params.reevaluate == 0 {
            return Ok(Vec::new());
        }
        let g: Vec<f64> = evaluations.iter().map(|e| e.objective).collect();
        let mut indices = self.elites(&g, evaluations, self.params.k(population.len())).indices;
        indices.sort_unstable();
        Ok(indices)
    }

    /// Steps 7-10 on validated evaluations, whose objectives are `g`.
    fn elites(&self, g: &[f64], evaluations: &[Evaluation], k: usize) -> Elites {
        if self.params.bounds.len() == 1 {
            let h: Vec<f64> = evaluations.iter().map(|e| e.constraints[0]).collect();
            select_elites(g, &h, self.params.bounds[0], k)
        } else {
            let h: Vec<Vec<f64>> = evaluations.iter().map(|e| e.constraints.clone()).collect();
            select_elites_multi(g, &h, &self.params.bounds, k)
        }
    }

    /// Merge this iteration's feasible samples into the archive (largest G first, the
    /// earlier sample first among equal G); true when the best one changed.
    fn update_archive(&mut self, population: &Population, evaluations: &[Evaluation], l: u64) -> bool {
        let bounds = &self.params.bounds;
        let keep = self.params.archive;
        let mut feasible: Vec<usize> =
            (0..evaluations.len()).filter(|&i| evaluations[i].is_feasible(bounds)).collect();
        feasible
            .sort_by(|&a, &b| evaluations[b].objective.total_cmp(&evaluations[a].objective).then(a.cmp(&b)));
        feasible.truncate(keep);
        let previous_best = self.state.archive.first().map(|b| b.evaluation.objective);
        let archive = &mut self.state.archive;
        for i in feasible {
            let e = &evaluations[i];
            let at = archive.partition_point(|b| b.evaluation.objective >= e.objective);
            if at < keep {
                archive.insert(
                    at,
                    Incumbent { theta: population.get(i).to_vec(), evaluation: e.clone(), iteration: l },
                );
                archive.truncate(keep);
            }
        }
        let best = archive.first().map(|b| b.evaluation.objective);
        best.is_some() && best != previous_best
    }

    fn validate(&self, population: &Population, evaluations: &[Evaluation]) -> Result<(), CceError> {
        let l = self.state.iteration;
        if population.iteration != l {
            return Err(CceError::Iteration { got: population.iteration, expected: l });
        }
        let dim = self.state.distribution.dim();
        let mismatch = |what: String, got, expected| Err(CceError::Mismatch { what, got, expected });
        if population.dim != dim || population.thetas.len() % dim != 0 {
            return mismatch("population dimension".into(), population.dim, dim);
        }
        if population.is_empty() {
            return mismatch("population size".into(), 0, self.params.schedules.n(l));
        }
        check_finite("population", &population.thetas)?;
        if evaluations.len() != population.len() {
            return mismatch("number of evaluations".into(), evaluations.len(), population.len());
        }
        let m = self.params.bounds.len();
        let paper = self.params.weights == EliteWeights::Objective;
        for (index, e) in evaluations.iter().enumerate() {
            // The paper's weights are G_i / sum G: G must be > 0. The others only need
            // to order and compare finite values.
            if paper && !(e.objective.is_finite() && e.objective > 0.0) {
                return Err(CceError::Objective { index, value: e.objective });
            }
            if !e.objective.is_finite() {
                return Err(CceError::ObjectiveNotFinite { index, value: e.objective });
            }
            if e.constraints.len() != m {
                return mismatch(
                    format!("sample {index}: number of constraint values"),
                    e.constraints.len(),
                    m,
                );
            }
            if let Some(j) = e.constraints.iter().position(|h| h.is_nan() || *h == f64::NEG_INFINITY) {
                return Err(CceError::Constraint { index, constraint: j, value: e.constraints[j] });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
