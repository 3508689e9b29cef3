//! The batched f32 engine against the f64 reference rollout, and determinism across
//! thread counts.

use cce_core::rng::{stream, Purpose};
use cce_core::{Population, Problem};
use cce_rl::engine::{nav_returns, nav_returns_batch, nav_returns_portable, NavModel, Scratch};
use cce_rl::functional::{Functional, LinearForm};
use cce_rl::nav::{NavConfig, State};
use cce_rl::reference::{rollout, Trajectory};
use cce_rl::{Architecture, Task, TaskConfig};
use rand_distr::{Distribution, Normal};

/// Experiment k's world and its checked J and Z.
fn experiment_model(k: u32) -> (NavConfig, LinearForm, LinearForm) {
    let config = TaskConfig::nav_experiment(k).unwrap();
    let cce_rl::ScenarioConfig::Nav { world, objective, cost, .. } = config.scenario else { panic!() };
    (world, objective.check().unwrap(), cost.check().unwrap())
}

/// The smallest distance, over a trajectory, of a quantity that drives an indicator to
/// its threshold: region boundaries, the sensing radius, the reward band's ends.
fn margin(world: &NavConfig, t: &Trajectory) -> f64 {
    let mut m = f64::INFINITY;
    for (k, s) in t.states.iter().enumerate() {
        let f = world.features(s);
        let mut d = vec![(f.sd_goal - world.sense_radius).abs(), (f.sd_bad - world.sense_radius).abs()];
        if k > 0 {
            d.extend([f.sd_goal.abs(), f.sd_bad.abs(), (f.y + 2.0).abs(), (f.y + 0.2).abs()]);
        }
        m = d.into_iter().fold(m, f64::min);
    }
    m
}

/// The tally of comparisons of both kernels with the reference rollout.
#[derive(Default)]
struct Agreement {
    compared: usize,
    skipped: usize,
    worst: f64,
}

impl Agreement {
    /// Both kernels against the reference on `starts`: J and Z agree to 2e-3 on every
    /// trajectory that stays 1e-3 away from all thresholds (the others are counted).
    fn check(&mut self, model: &NavModel, arch: &Architecture, theta: &[f64], starts: &[State], what: &str) {
        let (mut out, mut portable) = (Vec::new(), Vec::new());
        nav_returns(model, theta, starts, &mut out);
        nav_returns_portable(model, theta, starts, &mut portable);
        assert_eq!((out.len(), portable.len()), (starts.len(), starts.len()));
        for ((s, r), q) in starts.iter().zip(&out).zip(&portable) {
            let t = rollout(model.world, arch, theta, *s, model.objective, model.cost);
            if margin(model.world, &t) < 1e-3 {
                self.skipped += 1;
                continue;
            }
            self.compared += 1;
            for (name, e) in [("dispatched", r), ("portable", q)] {
                let err = (e.j - t.j).abs().max((e.z - t.z).abs());
                self.worst = self.worst.max(err);
                assert!(err < 2e-3, "{what}, {name} kernel: {e:?} vs reference ({}, {})", t.j, t.z);
            }
        }
    }

    /// Near-threshold trajectories must be a small minority.
    fn finish(&self) {
        let Agreement { compared, skipped, worst } = self;
        println!("compared {compared}, skipped {skipped} near thresholds, worst |error| {worst:e}");
        assert!(
            skipped * 10 < *compared,
            "too many near-threshold trajectories: {skipped} of {}",
            compared + skipped
        );
    }
}

/// Random policies (Glorot init and Gaussian perturbations of it, to get varied
/// behaviour), M in {5, 10, 13, 20} (lane groups of 8 and 16 and tails), every
/// experiment's functionals: J and Z agree to 2e-3 on every trajectory that stays
/// 1e-3 away from all thresholds, and those are the vast majority; on the dispatched
/// kernel (AVX2+FMA here) and on the portable one.
#[test]
fn batched_engine_matches_the_reference_rollout() {
    let arch = Architecture::mlp(4, &[30, 30], 2);
    let sizes = [4usize, 30, 30, 2];
    let mut agreement = Agreement::default();
    let noise = Normal::new(0.0, 0.5).unwrap();
    for experiment in 1..=4 {
        let (world, objective, cost) = experiment_model(experiment);
        let world = &world;
        for p in 0..12u64 {
            let mut theta = arch.init(100 * experiment as u64 + p);
            let mut rng = stream(p, Purpose::User, 9, experiment as u64);
            theta.iter_mut().for_each(|t| *t += noise.sample(&mut rng));
            let m = [5, 10, 13, 20][p as usize % 4];
            let starts: Vec<State> = (0..m).map(|_| world.start_state(&mut rng)).collect();
            let model = NavModel { world, sizes: &sizes, objective: &objective, cost: &cost };
            agreement.check(&model, &arch, &theta, &starts, &format!("experiment {experiment}, policy {p}"));
        }
    }
    agreement.finish();
}

/// Functionals not in Table 1 (a fifth experiment from a config file): add, scale,
/// steps in B, a band on x.
#[test]
fn a_user_functional_from_json_runs_in_both_engines() {
    let json = r#"{"add": {"terms": [
        {"scale": {"factor": 2.5, "of": {"steps_in": {"region": "bad"}}}},
        {"sum": {"reward": {"cases": [{"when": {"band": {"axis": "x", "min": 0.5, "max": 2.0}},
                                        "value": {"abs": {"axis": "y", "scale": -1.0}}}],
                             "otherwise": 0.1}}},
        {"min_distance": {"region": "goal"}}]}}"#;
    let f: Functional = serde_json::from_str(json).unwrap();
    let form = f.check().unwrap();
    assert_eq!(form.terms.len(), 3);
    let world = NavConfig::default();
    let arch = Architecture::mlp(4, &[30, 30], 2);
    let theta = arch.init(3);
    let starts: Vec<State> = (0..10).map(|k| State { x: 0.02 * k as f64, y: -0.1, psi: -0.4 }).collect();
    let mut out = Vec::new();
    nav_returns(
        &NavModel { world: &world, sizes: &[4, 30, 30, 2], objective: &form, cost: &form },
        &theta,
        &starts,
        &mut out,
    );
    for (s, r) in starts.iter().zip(&out) {
        let t = rollout(&world, &arch, &theta, *s, &form, &form);
        assert!((r.j - t.j).abs() < 2e-3, "{} vs {}", r.j, t.j);
        assert!((t.rewards.iter().sum::<f64>() - t.j).abs() < 1e-9);
    }
    assert!(serde_json::from_str::<Functional>(r#"{"visited": {"region": "goal", "typo": 1}}"#).is_err());
}

#[test]
fn identical_results_with_one_and_two_threads() {
    let task = Task::new(&TaskConfig::nav_experiment(4).unwrap()).unwrap();
    let dim = task.dim();
    let thetas: Vec<f64> = (0..40).flat_map(|i| task.architecture().init(i)).collect();
    let population = Population { iteration: 1, dim, thetas };
    let seeds: Vec<u64> = (0..40).map(|i| 1000 + i).collect();
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| task.evaluate_population(&population, &seeds).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two);
    // And each row equals its own single evaluation.
    for (i, e) in one.iter().enumerate() {
        assert_eq!(*e, task.evaluate(population.get(i), seeds[i]).unwrap());
        assert_eq!(e.trajectories, 10);
    }
}

/// Other MLP shapes (no hidden layer, widths below, at and above one 32-unit tile of
/// the packed kernel, three hidden layers) against the reference rollout, on both
/// kernels, with the tolerance of the test above.
#[test]
fn other_mlp_shapes_match_the_reference_rollout() {
    let (world, objective, cost) = experiment_model(1);
    let world = &world;
    let mut agreement = Agreement::default();
    let noise = Normal::new(0.0, 0.3).unwrap();
    let shapes: [&[usize]; 6] = [&[], &[7], &[32], &[40, 33], &[64], &[9, 30, 17]];
    for (k, hidden) in shapes.iter().enumerate() {
        let arch = Architecture::mlp(4, hidden, 2);
        let sizes: Vec<usize> = [4].iter().chain(hidden.iter()).chain([2].iter()).copied().collect();
        for p in 0..4u64 {
            let mut theta = arch.init(50 * k as u64 + p);
            let mut rng = stream(p, Purpose::User, 11, k as u64);
            theta.iter_mut().for_each(|t| *t += noise.sample(&mut rng));
            let m = [3, 10, 16, 21][p as usize];
            let starts: Vec<State> = (0..m).map(|_| world.start_state(&mut rng)).collect();
            let model = NavModel { world, sizes: &sizes, objective: &objective, cost: &cost };
            agreement.check(&model, &arch, &theta, &starts, &format!("sizes {sizes:?}, policy {p}"));
        }
    }
    agreement.finish();
}

/// Several policies in one engine call (their trajectories sharing lane groups, pairs
/// and chunks straddling policy boundaries for odd M) give exactly the returns of each
/// policy alone, on both kernels' dispatch path, with a scratch reused across shapes.
#[test]
fn a_batch_of_policies_equals_each_policy_alone() {
    let (world, objective, cost) = experiment_model(4);
    let world = &world;
    let mut scratch = Scratch::default();
    for hidden in [&[30usize, 30][..], &[7], &[40, 33]] {
        let arch = Architecture::mlp(4, hidden, 2);
        let sizes: Vec<usize> = [4].iter().chain(hidden.iter()).chain([2].iter()).copied().collect();
        let model = NavModel { world, sizes: &sizes, objective: &objective, cost: &cost };
        for counts in [&[10usize, 10, 10][..], &[5, 13, 1, 7, 20], &[3], &[16, 16, 9]] {
            let mut rng = stream(counts.len() as u64, Purpose::User, 12, hidden[0] as u64);
            let thetas: Vec<Vec<f64>> = (0..counts.len()).map(|k| arch.init(k as u64 + 7)).collect();
            let starts: Vec<Vec<State>> =
                counts.iter().map(|&m| (0..m).map(|_| world.start_state(&mut rng)).collect()).collect();
            let policies: Vec<(&[f64], &[State])> =
                thetas.iter().zip(&starts).map(|(t, s)| (&t[..], &s[..])).collect();
            let mut batch = Vec::new();
            nav_returns_batch(&model, &policies, &mut batch, &mut scratch);
            let mut alone = Vec::new();
            for (theta, s) in &policies {
                let mut out = Vec::new();
                nav_returns(&model, theta, s, &mut out);
                alone.extend(out);
            }
            assert_eq!(batch.len(), counts.iter().sum::<usize>());
            assert_eq!(batch, alone, "hidden {hidden:?}, counts {counts:?}");
        }
    }
}
