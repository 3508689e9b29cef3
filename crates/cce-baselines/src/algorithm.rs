//! One entry point for the CLI: [`Algorithm`], the algorithm choice and the one table
//! of its names, and an externally tagged enum of the baselines' configs
//! (`{"cpo": {...}}`, in TOML a `[cpo]` table), dispatching to their `train` and
//! `resume`.

use crate::cpo::{self, CpoConfig};
use crate::driver::{Observer, RunSpec, TrainError, TrainResult};
pub use crate::name::{Algorithm, UnknownAlgorithm};
use crate::ppo_lagrangian::{self, PpoLagrangianConfig};
use crate::state::TrainState;
use crate::trpo::{self, TrpoConfig};
use crate::EpisodicEnv;
use serde::{Deserialize, Serialize};

/// A gradient baseline and its hyperparameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum AlgorithmConfig {
    /// TRPO on J, or on J - c Z ([`TrpoConfig::penalty`]).
    Trpo(TrpoConfig),
    /// CPO with the constraint E\[Z\] <= d ([`RunSpec::bound`]).
    Cpo(CpoConfig),
    /// PPO-Lagrangian with the constraint E\[Z\] <= d ([`RunSpec::bound`]).
    PpoLagrangian(PpoLagrangianConfig),
}

impl AlgorithmConfig {
    /// Which algorithm this configures.
    pub fn algorithm(&self) -> Algorithm {
        match self {
            Self::Trpo(_) => Algorithm::Trpo,
            Self::Cpo(_) => Algorithm::Cpo,
            Self::PpoLagrangian(_) => Algorithm::PpoLagrangian,
        }
    }

    /// The algorithm's name as in experiment files: `trpo`, `cpo`, `ppo_lagrangian`
    /// ([`Algorithm::name`]).
    pub fn name(&self) -> &'static str {
        self.algorithm().name()
    }

    /// Trains with this algorithm on `env`.
    pub fn train<E: EpisodicEnv>(
        &self,
        env: &E,
        spec: &RunSpec,
        observer: &mut dyn Observer,
    ) -> Result<TrainResult, TrainError> {
        self.resume(env, spec, None, observer)
    }

    /// Trains as [`AlgorithmConfig::train`] does, from `state` if given (a [`TrainState`]
    /// that a run of this config and `spec` reported): the same numbers as if that run
    /// had not stopped. A state of another algorithm is refused
    /// ([`crate::state::StateError`]).
    pub fn resume<E: EpisodicEnv>(
        &self,
        env: &E,
        spec: &RunSpec,
        state: Option<TrainState>,
        observer: &mut dyn Observer,
    ) -> Result<TrainResult, TrainError> {
        match self {
            Self::Trpo(c) => trpo::resume(env, c, spec, state, observer),
            Self::Cpo(c) => cpo::resume(env, c, spec, state, observer),
            Self::PpoLagrangian(c) => ppo_lagrangian::resume(env, c, spec, state, observer),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_tagged_configs_with_defaults_and_rejects_unknown_fields() {
        let c: AlgorithmConfig = serde_json::from_str(r#"{"cpo": {"max_kl": 0.02}}"#).unwrap();
        assert_eq!(c, AlgorithmConfig::Cpo(CpoConfig { max_kl: 0.02, ..CpoConfig::default() }));
        assert_eq!(c.name(), "cpo");
        let t: AlgorithmConfig = serde_json::from_str(r#"{"trpo": {"penalty": 100}}"#).unwrap();
        assert_eq!(t, AlgorithmConfig::Trpo(TrpoConfig { penalty: 100.0, ..TrpoConfig::default() }));
        let err = serde_json::from_str::<AlgorithmConfig>(r#"{"ppo_lagrangian": {"lr": 1}}"#).unwrap_err();
        assert!(err.to_string().contains("unknown field `lr`"), "{err}");
    }

    #[test]
    fn one_name_table_for_serde_from_str_and_the_config_tags() {
        for a in Algorithm::ALL {
            assert_eq!(serde_json::to_value(a).unwrap(), serde_json::json!(a.name()));
            assert_eq!(a.name().parse::<Algorithm>(), Ok(a));
            assert_eq!(a.to_string(), a.name());
        }
        assert_eq!("sac".parse::<Algorithm>(), Err(UnknownAlgorithm("sac".to_string())));
        let configs = [
            AlgorithmConfig::Trpo(TrpoConfig::default()),
            AlgorithmConfig::Cpo(CpoConfig::default()),
            AlgorithmConfig::PpoLagrangian(PpoLagrangianConfig::default()),
        ];
        for c in configs {
            let tagged = serde_json::to_value(&c).unwrap();
            assert_eq!(tagged.as_object().unwrap().keys().collect::<Vec<_>>(), [c.name()], "{c:?}");
        }
    }

    /// One invalid value per checked field: the error names that field.
    #[test]
    fn every_checked_field_is_rejected_by_name() {
        let env = crate::toy::DoubleIntegrator { horizon: 5 };
        type T = TrpoConfig;
        let trpo: Vec<(&str, T)> = vec![
            ("hidden", T { hidden: vec![0], ..T::default() }),
            ("init_log_std", T { init_log_std: f64::NAN, ..T::default() }),
            ("batch_trajectories", T { batch_trajectories: 0, ..T::default() }),
            ("eval_episodes", T { eval_episodes: 0, ..T::default() }),
            ("gamma", T { gamma: 0.0, ..T::default() }),
            ("gae_lambda", T { gae_lambda: 1.5, ..T::default() }),
            ("max_kl", T { max_kl: 0.0, ..T::default() }),
            ("penalty", T { penalty: -1.0, ..T::default() }),
            ("cg_iterations", T { cg_iterations: 0, ..T::default() }),
            ("cg_damping", T { cg_damping: -0.1, ..T::default() }),
            ("backtrack_ratio", T { backtrack_ratio: 0.0, ..T::default() }),
            ("max_backtracks", T { max_backtracks: 0, ..T::default() }),
        ];
        for (field, c) in trpo {
            assert!(c.check(&env).unwrap_err().to_string().starts_with(&format!("{field} (")), "{field}");
        }
        type C = CpoConfig;
        let cpo: Vec<(&str, C)> = vec![
            ("gamma", C { gamma: 1.5, ..C::default() }),
            ("gae_lambda", C { gae_lambda: -0.5, ..C::default() }),
            ("cost_gamma", C { cost_gamma: 0.0, ..C::default() }),
            ("cost_gae_lambda", C { cost_gae_lambda: 2.0, ..C::default() }),
            ("max_kl", C { max_kl: f64::NAN, ..C::default() }),
            ("cg_iterations", C { cg_iterations: 0, ..C::default() }),
            ("cg_damping", C { cg_damping: f64::INFINITY, ..C::default() }),
            ("backtrack_ratio", C { backtrack_ratio: 1.0, ..C::default() }),
            ("max_backtracks", C { max_backtracks: 0, ..C::default() }),
            ("batch_trajectories", C { batch_trajectories: 0, ..C::default() }),
        ];
        for (field, c) in cpo {
            assert!(
                c.check(&env, 0.0).unwrap_err().to_string().starts_with(&format!("{field} (")),
                "{field}"
            );
        }
        type P = PpoLagrangianConfig;
        let ppo: Vec<(&str, P)> = vec![
            ("gamma", P { gamma: -1.0, ..P::default() }),
            ("gae_lambda", P { gae_lambda: 1.1, ..P::default() }),
            ("cost_gamma", P { cost_gamma: 2.0, ..P::default() }),
            ("cost_gae_lambda", P { cost_gae_lambda: -0.1, ..P::default() }),
            ("clip_ratio", P { clip_ratio: 0.0, ..P::default() }),
            ("learning_rate", P { learning_rate: 0.0, ..P::default() }),
            ("epochs", P { epochs: 0, ..P::default() }),
            ("minibatches", P { minibatches: 0, ..P::default() }),
            ("target_kl", P { target_kl: 0.0, ..P::default() }),
            ("lambda_init", P { lambda_init: -1.0, ..P::default() }),
            ("lambda_lr", P { lambda_lr: -1.0, ..P::default() }),
            ("eval_episodes", P { eval_episodes: 0, ..P::default() }),
        ];
        for (field, c) in ppo {
            assert!(
                c.check(&env, 0.0).unwrap_err().to_string().starts_with(&format!("{field} (")),
                "{field}"
            );
        }
        // d comes from the task, not the config, and is checked with it.
        let err = C::default().check(&env, f64::INFINITY).unwrap_err().to_string();
        assert!(err.starts_with("bound ("), "{err}");
        let err = P::default().check(&env, f64::NAN).unwrap_err().to_string();
        assert!(err.starts_with("bound ("), "{err}");
        assert!(TrpoConfig::default().check(&env).is_ok() && CpoConfig::default().check(&env, 0.0).is_ok());
        assert!(PpoLagrangianConfig::default().check(&env, 0.0).is_ok());
    }

    #[test]
    fn invalid_values_name_the_field() {
        let env = crate::toy::DoubleIntegrator { horizon: 5 };
        let err = TrpoConfig { max_kl: -1.0, ..TrpoConfig::default() }.check(&env).unwrap_err();
        assert_eq!(err.to_string(), "max_kl (-1) must be positive and finite");
        let err = CpoConfig { backtrack_ratio: 1.0, ..CpoConfig::default() }.check(&env, 0.0).unwrap_err();
        assert_eq!(err.to_string(), "backtrack_ratio (1) must lie in (0, 1)");
        let err = PpoLagrangianConfig { minibatches: 0, ..PpoLagrangianConfig::default() }
            .check(&env, 0.0)
            .unwrap_err();
        assert_eq!(err.to_string(), "minibatches (0) must be positive");
        let err = CpoConfig { hidden: vec![3, 0], ..CpoConfig::default() }.check(&env, 0.0).unwrap_err();
        assert_eq!(err.to_string(), "hidden ([3, 0]) must hold positive layer sizes");
    }
}
