"""cce: the Constrained Cross-Entropy method (Wen & Topcu, NeurIPS 2018) for safe RL.

- `CCE`: the ask/tell optimizer (the Rust core) on numpy arrays.
- `optimize(fn, mean, std, bound=..., max_iterations=...)`: one call for black-box
  functions returning (objective, constraint values).
- `MlpPolicy`, `Evaluator`, `step`: policy search on a Gymnasium environment, with
  M episodes per parameter vector in local processes; `cce.ray.RayEvaluator` does the
  same on Ray.
- `certify(candidates, bound, support)`: which of several policies, re-evaluated on
  the same fresh trajectories, is certified (H <= UCB <= d with confidence 1 - delta);
  `certify_run(opt, evaluator)` re-evaluates a run's final mean and archive and
  certifies them, `format_certificate` prints the result.
"""

from ._core import CCE, certify, derive_seed
from .certification import certification_seed, certify_policies, certify_run, format_certificate
from .evaluate import Evaluations, Evaluator, Trajectory, episode_seed, run_episode, step
from .optimize import OptimizeResult, optimize
from .policy import MlpPolicy, to_action

__all__ = [
    "CCE",
    "derive_seed",
    "certify",
    "certify_policies",
    "certify_run",
    "certification_seed",
    "format_certificate",
    "optimize",
    "OptimizeResult",
    "MlpPolicy",
    "to_action",
    "Evaluator",
    "Evaluations",
    "Trajectory",
    "episode_seed",
    "run_episode",
    "step",
]
