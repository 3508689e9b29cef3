//! The functionals' leaves accumulated per lane (the batched twin of
//! [`crate::functional::Tracker`], tested against it through the reference rollout).
//!
//! Sums and counts accumulate in f64. What needs no f64 to be exact stays in f32 until
//! [`Accumulators::values`]: the minimum of f32 distances, and the 0/1 flags of "visited"
//! and "entered the avoided region" (the f64 of an f32 minimum is the minimum of the
//! f64s). A band condition min <= v <= max on an f32 coordinate v is decided in f32
//! against the f32 bounds that give the same answer as the f64 comparison.

use super::Lane;
use crate::functional::{Axis, Condition, Leaf, LinearForm, Region, Reward, Value};

/// The leaves of a functional, accumulated per lane.
pub(super) struct Accumulators<'a, const L: usize> {
    form: &'a LinearForm,
    /// Per term: the sum (`Sum`, `StepsIn`).
    acc: Vec<[f64; L]>,
    /// Per term: the minimum (`MinDistance`, from +inf) or the visited flag (`Visited`,
    /// `VisitedAvoiding`, 0 or 1).
    low: Vec<[f32; L]>,
    /// Per term: 1 once the avoided region was entered (`VisitedAvoiding`).
    avoided: Vec<[f32; L]>,
    /// Per term, per case of a `Sum`'s reward: the f32 bounds of a band condition.
    bands: Vec<Vec<(f32, f32)>>,
}

impl<'a, const L: usize> Accumulators<'a, L> {
    pub(super) fn new(form: &'a LinearForm) -> Self {
        let low = form
            .terms
            .iter()
            .map(|(_, leaf)| [if matches!(leaf, Leaf::MinDistance(_)) { f32::INFINITY } else { 0.0 }; L])
            .collect();
        let n = form.terms.len();
        let bands = form
            .terms
            .iter()
            .map(|(_, leaf)| match leaf {
                Leaf::Sum(reward) => reward
                    .cases
                    .iter()
                    .map(|case| match case.when {
                        Condition::Band { min, max, .. } => (f32_at_least(min), f32_at_most(max)),
                        Condition::InRegion { .. } => (0.0, 0.0),
                    })
                    .collect(),
                _ => Vec::new(),
            })
            .collect();
        Self { form, acc: vec![[0.0; L]; n], low, avoided: vec![[0.0; L]; n], bands }
    }

    #[inline(always)]
    pub(super) fn step(&mut self, x: &Lane<L>, y: &Lane<L>, sd_g: &Lane<L>, sd_b: &Lane<L>) {
        let sd = |r: Region| match r {
            Region::Goal => sd_g,
            Region::Bad => sd_b,
        };
        let terms = self.form.terms.iter().zip(&mut self.acc).zip(&mut self.low).zip(&mut self.avoided);
        for (((((_, leaf), acc), low), avoided), bands) in terms.zip(&self.bands) {
            match leaf {
                Leaf::Sum(reward) => add_reward(reward, bands, x, y, sd_g, sd_b, acc),
                Leaf::StepsIn(r) => {
                    let d = sd(*r);
                    for l in 0..L {
                        acc[l] += if d[l] <= 0.0 { 1.0 } else { 0.0 };
                    }
                }
                Leaf::MinDistance(r) => {
                    let d = sd(*r);
                    for l in 0..L {
                        low[l] = low[l].min(d[l]);
                    }
                }
                // Flags are set with max, not `if hit { 1.0 } else { flag }`: LLVM turns that
                // into masked stores, which this CPU executes slowly.
                Leaf::Visited(r) => {
                    let d = sd(*r);
                    for l in 0..L {
                        low[l] = low[l].max(hit(d[l]));
                    }
                }
                Leaf::VisitedAvoiding(r, a) => {
                    let (d, e) = (sd(*r), sd(*a));
                    for l in 0..L {
                        low[l] = low[l].max(hit(d[l]));
                        avoided[l] = avoided[l].max(hit(e[l]));
                    }
                }
            }
        }
    }

    pub(super) fn values(&self) -> [f64; L] {
        let mut v = [0.0; L];
        let terms = self.form.terms.iter().zip(&self.acc).zip(&self.low).zip(&self.avoided);
        for ((((c, leaf), acc), low), avoided) in terms {
            for l in 0..L {
                let value = match leaf {
                    Leaf::Sum(_) | Leaf::StepsIn(_) => acc[l],
                    Leaf::MinDistance(_) | Leaf::Visited(_) => f64::from(low[l]),
                    Leaf::VisitedAvoiding(..) => {
                        if avoided[l] != 0.0 {
                            0.0
                        } else {
                            f64::from(low[l])
                        }
                    }
                };
                v[l] += c * value;
            }
        }
        v
    }
}

/// 1 in the region (signed distance d <= 0), else 0.
#[inline(always)]
fn hit(d: f32) -> f32 {
    if d <= 0.0 {
        1.0
    } else {
        0.0
    }
}

/// acc += r(s) lane by lane: the first case that holds gives the value. The cases are
/// applied last to first, each overriding where it holds, which leaves the first.
#[inline(always)]
fn add_reward<const L: usize>(
    reward: &Reward,
    bands: &[(f32, f32)],
    x: &Lane<L>,
    y: &Lane<L>,
    sd_g: &Lane<L>,
    sd_b: &Lane<L>,
    acc: &mut [f64; L],
) {
    let mut r = [reward.otherwise; L];
    let coord = |a: Axis| match a {
        Axis::X => x,
        Axis::Y => y,
    };
    for (case, &(lo, hi)) in reward.cases.iter().zip(bands).rev() {
        let mut holds = [false; L];
        match case.when {
            Condition::InRegion { region } => {
                let d = if region == Region::Goal { sd_g } else { sd_b };
                for l in 0..L {
                    holds[l] = d[l] <= 0.0;
                }
            }
            Condition::Band { axis, .. } => {
                let v = coord(axis);
                for l in 0..L {
                    holds[l] = v[l] >= lo && v[l] <= hi;
                }
            }
        }
        match case.value {
            Value::Constant { value: k } => {
                for l in 0..L {
                    r[l] = if holds[l] { k } else { r[l] };
                }
            }
            Value::Abs { axis, scale } => {
                let v = coord(axis);
                for l in 0..L {
                    let value = scale * f64::from(v[l].abs());
                    r[l] = if holds[l] { value } else { r[l] };
                }
            }
        }
    }
    for l in 0..L {
        acc[l] += r[l];
    }
}

/// The smallest f32 >= m: for an f32 v, `v >= f32_at_least(m)` iff `f64::from(v) >= m`.
#[inline(never)]
fn f32_at_least(m: f64) -> f32 {
    let f = m as f32;
    if f64::from(f) < m {
        next_up(f)
    } else {
        f
    }
}

/// The largest f32 <= m: for an f32 v, `v <= f32_at_most(m)` iff `f64::from(v) <= m`.
#[inline(never)]
fn f32_at_most(m: f64) -> f32 {
    let f = m as f32;
    if f64::from(f) > m {
        -next_up(-f)
    } else {
        f
    }
}

/// The next f32 towards +inf (`f32::next_up`, stable only since Rust 1.86; MSRV is 1.82).
fn next_up(f: f32) -> f32 {
    if f.is_nan() || f == f32::INFINITY {
        f
    } else if f == 0.0 {
        f32::from_bits(1)
    } else if f > 0.0 {
        f32::from_bits(f.to_bits() + 1)
    } else {
        f32::from_bits(f.to_bits() - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_up_is_the_next_f32() {
        for (f, want) in [
            (1.0f32, 1.000_000_1f32),
            (-1.0, -0.999_999_94),
            (0.0, f32::from_bits(1)),
            (-0.0, f32::from_bits(1)),
            (f32::MAX, f32::INFINITY),
            (f32::NEG_INFINITY, -f32::MAX),
            (-f32::from_bits(1), -0.0),
        ] {
            assert_eq!(next_up(f), want, "next_up({f})");
        }
        assert_eq!(next_up(f32::INFINITY), f32::INFINITY);
        assert!(next_up(f32::NAN).is_nan());
    }

    /// The f32 bounds decide a band exactly as the f64 comparison does, at and around
    /// the bounds (f32 neighbours of bounds that are and are not f32 numbers).
    #[test]
    fn f32_bounds_decide_a_band_as_f64_does() {
        for m in
            [-2.0, -0.2, 0.1, 1.0 / 3.0, -1e-30, 3.4e38, 1e39, -1e39, 0.0, f64::INFINITY, f64::NEG_INFINITY]
        {
            let (lo, hi) = (f32_at_least(m), f32_at_most(m));
            let base = m.clamp(-3.0e38, 3.0e38) as f32;
            let mut v = base;
            for _ in 0..4 {
                v = -next_up(-v);
            }
            for _ in 0..9 {
                assert_eq!(v >= lo, f64::from(v) >= m, "{v} >= {m}");
                assert_eq!(v <= hi, f64::from(v) <= m, "{v} <= {m}");
                v = next_up(v);
            }
            for v in [f32::INFINITY, f32::NEG_INFINITY, f32::NAN, f32::MAX, -f32::MAX] {
                assert_eq!(v >= lo, f64::from(v) >= m, "{v} >= {m}");
                assert_eq!(v <= hi, f64::from(v) <= m, "{v} <= {m}");
            }
        }
    }
}
