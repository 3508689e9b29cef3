//! The workspace's named random streams under [`Purpose::User`](crate::rng::Purpose::User):
//! one table, so that no two uses share an index by accident.
//!
//! Each constant is the `a` of a key (seed, `Purpose::User`, a, b) of
//! [`stream`](crate::rng::stream) / [`derive_seed`](crate::rng::derive_seed) (except
//! [`POLICY_INIT`], which is the `b`, with a = 0); its doc line says what the stream
//! seeds and what `b` counts. The values are part of every pinned result: changing one
//! changes the numbers of the runs that use it. The Python package takes
//! [`CERTIFICATION`] and [`RECERTIFICATION`] from here (`cce._core`).

/// The M start states of one evaluation of a policy (`cce_rl::Task`); b = 0.
pub const START_STATES: u64 = 0x5747;
/// A Glorot-uniform policy initialisation (`cce_rl::Architecture::init`): the `b` of
/// the key, with a = 0.
pub const POLICY_INIT: u64 = 0x1417;
/// The master seed of the CCE pre-run that finds a feasible initial policy
/// (`cce_rl::defaults::feasible_initial_policy`); b = 0.
pub const PRE_RUN: u64 = 0xFEA5;
/// The start states of the H check of random draw b of
/// `cce_rl::defaults::infeasible_initial_policy`.
pub const INFEASIBLE_CHECK: u64 = 0x1AF;
/// The start states of a run seed's certification trajectories (the CLI, and the
/// Python package's `CERTIFY_STREAM`); b = 0.
pub const CERTIFICATION: u64 = 0xCE27;
/// The start states of a second certification of a run's returned policy, on episodes
/// the first did not see (`bench/safety_gymnasium/certify.py`); b = 0.
pub const RECERTIFICATION: u64 = 0xCE28;
/// The start state of trajectory b drawn in a `cce reproduce` picture of the plane.
pub const DRAWN_TRAJECTORIES: u64 = 0xD4A;
/// The random initial policy of a CLI run (`init.kind = "random"`); b = 0.
pub const CLI_INIT: u64 = 0xC110;
/// The CLI's fresh estimates of a CCE run's policies: b = 0 the initial mean, 1 the
/// final mean, 2 the best feasible sample.
pub const FINAL_EVALUATION: u64 = 0xC112;
/// The start state of episode b of a baseline policy's estimate in the CLI.
pub const BASELINE_EPISODE: u64 = 0xB45E;
/// The seed of a baseline run's estimates in the CLI: b = 0 the initial policy, 1 the
/// final one.
pub const BASELINE_ESTIMATE: u64 = 0xB45F;
/// The start states of the policy assessments in `cce-rl`'s `table` example; b = 0.
pub const TABLE_ASSESSMENT: u64 = 77;
/// Repetition b of the coverage simulations in `cce-core`'s confidence tests.
pub const COVERAGE_TEST: u64 = 0xC0FE;

/// Every stream of the table, with its name.
pub const ALL: [(&str, u64); 13] = [
    ("START_STATES", START_STATES),
    ("POLICY_INIT", POLICY_INIT),
    ("PRE_RUN", PRE_RUN),
    ("INFEASIBLE_CHECK", INFEASIBLE_CHECK),
    ("CERTIFICATION", CERTIFICATION),
    ("RECERTIFICATION", RECERTIFICATION),
    ("DRAWN_TRAJECTORIES", DRAWN_TRAJECTORIES),
    ("CLI_INIT", CLI_INIT),
    ("FINAL_EVALUATION", FINAL_EVALUATION),
    ("BASELINE_EPISODE", BASELINE_EPISODE),
    ("BASELINE_ESTIMATE", BASELINE_ESTIMATE),
    ("TABLE_ASSESSMENT", TABLE_ASSESSMENT),
    ("COVERAGE_TEST", COVERAGE_TEST),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stream_indices_are_distinct() {
        for (i, (a, x)) in ALL.iter().enumerate() {
            for (b, y) in &ALL[i + 1..] {
                assert_ne!(x, y, "{a} and {b} share the index {x:#x}");
            }
        }
    }

    #[test]
    fn the_values_are_the_pinned_ones() {
        // Independent of the table above: the literals the pinned results were made with.
        assert_eq!(CERTIFICATION, 0xCE27, "the Python package's CERTIFY_STREAM");
        assert_eq!(START_STATES, 0x5747);
        assert_eq!(POLICY_INIT, 0x1417);
        assert_eq!(PRE_RUN, 0xFEA5);
        assert_eq!(INFEASIBLE_CHECK, 0x1AF);
        assert_eq!(FINAL_EVALUATION, 0xC112);
    }
}
