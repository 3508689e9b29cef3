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
- `cce.portfolio.search(starts, budget=...)`: a robust search on one budget of steps,
  several starts of which the best learns on, and the returned policy chosen among
  checkpoints of its mean.
- `cce.envs` (the built-in scenarios as Gymnasium environments; needs gymnasium) and
  `cce.ray` (`RayEvaluator`; needs ray) load on first use: `import cce` is enough.
"""

import importlib

from ._core import CCE, certify, derive_seed
from . import portfolio
from .certification import certification_seed, certify_policies, certify_run, format_certificate
from .evaluate import Evaluations, Evaluator, Trajectory, episode_seed, run_episode, step
from .optimize import OptimizeResult, optimize
from .policy import MlpPolicy, Normalizer, to_action

# Submodules with optional dependencies, imported on first attribute access.
_LAZY = {"envs": ("gymnasium", "gym"), "ray": ("ray", "ray")}


def __getattr__(name):
    if name not in _LAZY:
        raise AttributeError(f"module 'cce' has no attribute {name!r}")
    package, extra = _LAZY[name]
    try:
        importlib.import_module(package)
    except ImportError as e:
        raise ImportError(f"cce.{name} needs {package}, which is not installed: pip install 'cce[{extra}]'") from e
    return importlib.import_module(f".{name}", __name__)

__all__ = [
    "CCE",
    "derive_seed",
    "certify",
    "certify_policies",
    "certify_run",
    "certification_seed",
    "format_certificate",
    "optimize",
    "portfolio",
    "OptimizeResult",
    "MlpPolicy",
    "Normalizer",
    "to_action",
    "Evaluator",
    "Evaluations",
    "Trajectory",
    "episode_seed",
    "run_episode",
    "step",
]
