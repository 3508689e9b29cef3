//! [`Algorithm`]: which algorithm runs, CCE or a gradient baseline, and the one table of
//! its names (a leaf module, so that the saved states of [`crate::state`] can name
//! their algorithm without importing the algorithms).

use serde::{Deserialize, Serialize};

/// Which algorithm runs: CCE or one of the gradient baselines. Its names (serde's,
/// [`Algorithm::name`], [`std::str::FromStr`]) are those of experiment files, folder
/// names and the baselines' config sections.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algorithm {
    /// Constrained Cross-Entropy (the `[cce]` section).
    #[default]
    Cce,
    /// TRPO on J, or J - c Z with a fixed penalty (the `[trpo]` section).
    Trpo,
    /// CPO (the `[cpo]` section).
    Cpo,
    /// PPO-Lagrangian (the `[ppo_lagrangian]` section).
    PpoLagrangian,
}

impl Algorithm {
    /// Every algorithm, CCE first.
    pub const ALL: [Algorithm; 4] =
        [Algorithm::Cce, Algorithm::Trpo, Algorithm::Cpo, Algorithm::PpoLagrangian];

    /// The name used in experiment files, file and folder names: `cce`, `trpo`, `cpo`,
    /// `ppo_lagrangian`.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Cce => "cce",
            Algorithm::Trpo => "trpo",
            Algorithm::Cpo => "cpo",
            Algorithm::PpoLagrangian => "ppo_lagrangian",
        }
    }
}

impl std::fmt::Display for Algorithm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An algorithm name that is none of [`Algorithm::ALL`]'s.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown algorithm {0:?} (cce, trpo, cpo or ppo_lagrangian)")]
pub struct UnknownAlgorithm(pub String);

impl std::str::FromStr for Algorithm {
    type Err = UnknownAlgorithm;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Algorithm::ALL.into_iter().find(|a| a.name() == s).ok_or_else(|| UnknownAlgorithm(s.to_string()))
    }
}
