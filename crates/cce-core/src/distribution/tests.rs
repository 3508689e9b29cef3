use super::*;
use crate::rng::{stream, Purpose};

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
}

#[test]
fn diag_moment_round_trip() {
    let g = DiagGaussian::new(vec![1.0, -2.0, 0.5], vec![0.3, 2.0, 1e-3]).unwrap();
    let eta = g.moments();
    assert!(close(&eta, &[1.0, -2.0, 0.5, 1.09, 8.0, 0.25 + 1e-6], 1e-15));
    let (back, floored) = g.inverse_moments(&eta, 0.0).unwrap();
    assert_eq!(floored, 0);
    assert!(close(back.mean(), g.mean(), 1e-15));
    assert!(close(&back.std_devs(), &g.std_devs(), 1e-9));
}

#[test]
fn full_moment_round_trip() {
    let cov = vec![2.0, 0.5, 0.0, 0.5, 1.0, -0.3, 0.0, -0.3, 0.5];
    let g = FullGaussian::new(vec![1.0, 0.0, -1.0], cov.clone()).unwrap();
    let eta = g.moments();
    // eta2[0][0] = 2 + 1, eta2[0][2] = 0 + 1 * -1
    assert_eq!(eta[3], 3.0);
    assert_eq!(eta[3 + 2], -1.0);
    let (back, floored) = g.inverse_moments(&eta, 0.0).unwrap();
    assert_eq!(floored, 0);
    assert!(close(back.mean(), g.mean(), 1e-15));
    assert!(close(back.cov(), &cov, 1e-14));
}

/// refit is m^{-1} of the convex combination of moment vectors, computed in centred
/// form; check it against the raw formula of `docs/algorithm.md`.
fn refit_matches_raw_formula<D: ExpFamily>(g: &D) {
    let d = g.dim();
    let thetas: Vec<f64> = (0..3 * d).map(|i| ((i * 7 % 11) as f64) * 0.3 - 1.0).collect();
    let weights = [0.2, 0.0, 0.5];
    let c0 = 0.3;
    let mut eta: Vec<f64> = g.moments().iter().map(|e| c0 * e).collect();
    let mut stat = vec![0.0; g.stat_len()];
    for (row, w) in thetas.chunks(d).zip(weights) {
        g.sufficient_statistic(row, &mut stat);
        for (e, s) in eta.iter_mut().zip(&stat) {
            *e += w * s;
        }
    }
    let (raw, _) = g.inverse_moments(&eta, 0.0).unwrap();
    let (centred, floored) = g.refit(&thetas, &weights, c0, 0.0).unwrap();
    assert_eq!(floored, 0);
    assert!(close(centred.mean(), raw.mean(), 1e-12));
    assert!(close(&centred.std_devs(), &raw.std_devs(), 1e-10));
    assert!(close(&centred.moments(), &eta, 1e-10));
}

#[test]
fn refit_is_m_inverse_of_the_mixture_moments() {
    refit_matches_raw_formula(&DiagGaussian::new(vec![0.5, -1.0], vec![0.7, 1.3]).unwrap());
    let full = FullGaussian::new(vec![0.5, -1.0], vec![0.49, 0.1, 0.1, 1.69]).unwrap();
    refit_matches_raw_formula(&full);
}

#[test]
fn refit_hand_computed_one_dimension() {
    // Mixture 0.5 delta(1) + 0.5 delta(3): mean 2, variance 1.
    let g = DiagGaussian::new(vec![0.0], vec![1.0]).unwrap();
    let (f, _) = g.refit(&[1.0, 3.0], &[0.5, 0.5], 0.0, 0.0).unwrap();
    assert_eq!(f.mean(), &[2.0]);
    assert_eq!(f.std_devs(), vec![1.0]);
    // With c0 = 0.5 on N(0, 1) and all weight on theta = 2: mean 1,
    // E[theta^2] = 0.5 * 1 + 0.5 * 4 = 2.5, variance 1.5.
    let (f, _) = g.refit(&[2.0], &[0.5], 0.5, 0.0).unwrap();
    assert_eq!(f.mean(), &[1.0]);
    assert!((f.std_devs()[0] - 1.5f64.sqrt()).abs() < 1e-15);
}

#[test]
fn floor_binds_and_is_reported() {
    let g = DiagGaussian::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    // All weight on one point: the variance collapses to 0 and the floor raises it.
    let (f, floored) = g.refit(&[1.0, 2.0], &[1.0], 0.0, 1e-6).unwrap();
    assert_eq!(floored, 2);
    assert!(close(&f.std_devs(), &[1e-3, 1e-3], 1e-12));
    // Without a floor a collapse is an error, not a zero standard deviation.
    assert!(g.refit(&[1.0, 2.0], &[1.0], 0.0, 0.0).is_err());
    let full = FullGaussian::from_std(vec![0.0, 0.0], &[1.0, 1.0]).unwrap();
    let (f, floored) = full.refit(&[1.0, 2.0], &[1.0], 0.0, 1e-6).unwrap();
    assert!(floored >= 2);
    assert!(f.std_devs().iter().all(|s| *s >= 1e-3 && *s < 1e-2));
}

#[test]
fn constructors_validate() {
    use DistributionError as E;
    assert_eq!(DiagGaussian::new(vec![], vec![]), Err(E::Empty));
    assert!(matches!(DiagGaussian::new(vec![0.0], vec![1.0, 1.0]), Err(E::Length { .. })));
    assert!(matches!(DiagGaussian::new(vec![f64::NAN], vec![1.0]), Err(E::NotFinite { .. })));
    assert!(matches!(DiagGaussian::new(vec![0.0], vec![0.0]), Err(E::NotPositive { .. })));
    assert!(matches!(DiagGaussian::new(vec![0.0], vec![-1.0]), Err(E::NotPositive { .. })));
    assert!(matches!(
        FullGaussian::new(vec![0.0, 0.0], vec![1.0, 2.0, 2.0, 1.0]),
        Err(E::NotPositiveDefinite(_))
    ));
    assert!(matches!(
        FullGaussian::new(vec![0.0, 0.0], vec![1.0, 0.5, 0.0, 1.0]),
        Err(E::NotPositiveDefinite(_))
    ));
    assert!(matches!(FullGaussian::new(vec![0.0], vec![1.0, 0.0]), Err(E::Length { .. })));
    let g = DiagGaussian::new(vec![0.0], vec![1.0]).unwrap();
    assert!(matches!(g.refit(&[1.0], &[0.5], 0.2, 0.0), Err(E::Weights(_))));
    assert!(matches!(g.refit(&[1.0], &[1.0], 0.0, -1.0), Err(E::Floor(_))));
}

#[test]
fn full_batch_sampling_equals_one_at_a_time() {
    let g =
        FullGaussian::new(vec![1.0, 2.0, 3.0], vec![1.0, 0.3, 0.1, 0.3, 2.0, 0.2, 0.1, 0.2, 0.5]).unwrap();
    let mut rngs: Vec<_> = (0..5).map(|i| stream(3, Purpose::Sample, 1, i)).collect();
    let mut batch = vec![0.0; 15];
    g.sample_rows(&mut rngs, &mut batch);
    for i in 0..5 {
        let mut one = [0.0; 3];
        g.sample_to_slice(&mut stream(3, Purpose::Sample, 1, i as u64), &mut one);
        assert!(close(&batch[3 * i..3 * i + 3], &one, 1e-14), "sample {i}");
    }
}

/// A hand-edited state is refused on load, with an error naming the field; a valid one
/// round-trips byte for byte.
#[test]
fn diag_deserialize_validates() {
    let g = DiagGaussian::new(vec![0.5, -1.25], vec![0.3, 2.0]).unwrap();
    let json = serde_json::to_string(&g).unwrap();
    assert_eq!(json, r#"{"mean":[0.5,-1.25],"std":[0.3,2.0]}"#);
    let back: DiagGaussian = serde_json::from_str(&json).unwrap();
    assert_eq!(back, g);
    assert_eq!(serde_json::to_string(&back).unwrap(), json);
    let negative = r#"{"mean":[0.5,-1.25],"std":[0.3,-2.0]}"#;
    let err = serde_json::from_str::<DiagGaussian>(negative).unwrap_err().to_string();
    assert!(err.contains("std[1] = -2 must be positive"), "{err}");
    let short = r#"{"mean":[0.5,-1.25],"std":[0.3]}"#;
    let err = serde_json::from_str::<DiagGaussian>(short).unwrap_err().to_string();
    assert!(err.contains("std has length 1"), "{err}");
}

/// A full Gaussian after an update (a factor with off-diagonal entries).
fn updated_full() -> FullGaussian {
    let g =
        FullGaussian::new(vec![0.0, 1.0, -1.0], vec![2.0, 0.3, 0.1, 0.3, 1.0, -0.2, 0.1, -0.2, 0.5]).unwrap();
    let thetas = [0.3, 1.2, -0.7, -0.4, 0.9, -1.5, 1.1, 1.3, -0.2];
    g.refit(&thetas, &[0.2, 0.3, 0.1], 0.4, 1e-12).unwrap().0
}

#[test]
fn full_deserialize_validates() {
    let g = updated_full();
    let json = serde_json::to_string(&g).unwrap();
    assert!(
        json.starts_with(r#"{"mean":["#) && json.contains(r#","cov":["#) && json.contains(r#","chol":["#)
    );
    let back: FullGaussian = serde_json::from_str(&json).unwrap();
    assert_eq!(back, g);
    assert_eq!(serde_json::to_string(&back).unwrap(), json);

    let parts = |cov: Vec<f64>, chol: Vec<f64>| {
        serde_json::to_string(&FullParts { mean: g.mean().to_vec(), cov, chol }).unwrap()
    };
    let load = |json: String| serde_json::from_str::<FullGaussian>(&json).unwrap_err().to_string();
    let (cov, chol) = (g.cov().to_vec(), g.chol.clone());
    // Not symmetric.
    let mut c = cov.clone();
    c[1] += 0.5;
    let err = load(parts(c, chol.clone()));
    assert!(err.contains("not symmetric positive definite: cov[1][0]"), "{err}");
    // A negative variance.
    let mut c = cov.clone();
    c[4] = -1.0;
    let err = load(parts(c, chol.clone()));
    assert!(err.contains("cov diagonal (variance)[1] = -1 must be positive"), "{err}");
    // Symmetric with positive variances, but not positive definite.
    let mut c = cov.clone();
    (c[1], c[3]) = (10.0, 10.0);
    let err = load(parts(c, chol.clone()));
    assert!(err.contains("covariance matrix is not symmetric positive definite"), "{err}");
    // A factor that is not lower triangular, or has a negative diagonal, or does not
    // reproduce cov.
    let mut l = chol.clone();
    l[1] = 0.1;
    let err = load(parts(cov.clone(), l));
    assert!(err.contains("chol is not lower triangular"), "{err}");
    let mut l = chol.clone();
    l[0] = -l[0];
    let err = load(parts(cov.clone(), l));
    assert!(err.contains("chol diagonal[0]"), "{err}");
    let mut l = chol.clone();
    l[3] *= 1.0 + 1e-6;
    let err = load(parts(cov.clone(), l));
    assert!(err.contains("chol does not reproduce cov"), "{err}");
    let err = load(parts(cov.clone(), vec![1.0]));
    assert!(err.contains("chol has length 1"), "{err}");
    // A factor that differs from the recomputed one by rounding only is kept as stored:
    // a resumed run samples with the very same factor.
    let mut l = chol.clone();
    l[3] = f64::from_bits(l[3].to_bits() + 1);
    let kept: FullGaussian = serde_json::from_str(&parts(cov.clone(), l.clone())).unwrap();
    assert_eq!(kept.chol, l);
    assert_eq!(serde_json::to_string(&kept).unwrap(), parts(cov, l));
}

#[test]
fn check_finite_names_the_first_non_finite_entry() {
    // Lengths around the eight-lane chunks, a bad value in a chunk or in the remainder,
    // huge finite values (whose x * 0 is still 0) and every kind of non-finite number.
    for len in [0usize, 1, 7, 8, 9, 16, 23, 57] {
        let v: Vec<f64> = (0..len).map(|i| if i % 3 == 0 { f64::MAX } else { -1e-300 * i as f64 }).collect();
        assert_eq!(check_finite("v", &v), Ok(()), "len {len}");
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for at in (0..len).step_by(3) {
                let mut w = v.clone();
                w[at] = bad;
                if at + 2 < len {
                    w[at + 2] = f64::NAN; // a later bad entry must not be the one named
                }
                match check_finite("v", &w) {
                    Err(DistributionError::NotFinite { what: "v", index, .. }) => assert_eq!(index, at),
                    other => panic!("len {len}, {bad} at {at}: {other:?}"),
                }
            }
        }
    }
}
