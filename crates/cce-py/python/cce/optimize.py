"""`optimize`: CCE on a black-box function in one call (the ask/tell loop in Python)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, List, Optional

import numpy as np

from ._core import CCE

_RULES = ("max_iterations", "max_evaluations", "max_trajectories", "min_std", "patience")


@dataclass
class OptimizeResult:
    """What `optimize` returns: the final mean, the best feasible sample (dict or
    None), every iteration's report, why it stopped, and the optimizer itself."""

    mean: np.ndarray
    best_feasible: Optional[dict]
    reports: List[dict]
    stop_reasons: List[dict]
    optimizer: CCE


def optimize(
    fn: Callable,
    mean,
    std,
    *,
    bound,
    map: Callable = map,
    **options,
) -> OptimizeResult:
    """Maximise G(theta) subject to H_j(theta) <= bound[j].

    `fn(theta) -> (G, H)` with H a number or a sequence of m numbers; G finite, and > 0
    with the default weights="objective" (the paper's). `options` are the keywords of
    `CCE` (rho, n, alpha, lambda_, weights, temperature, covariance, seed, ...); at
    least one stopping rule (max_iterations, max_evaluations, max_trajectories,
    min_std, patience) is required. `map` evaluates the population (pass a pool's
    `map` to evaluate in parallel; results are taken in order).
    """
    if all(options.get(r) is None for r in _RULES):
        raise ValueError(f"no stopping rule is set: give at least one of {', '.join(_RULES)}")
    opt = CCE(mean, std, bound=bound, **options)
    reports = []
    while not opt.stop_reasons:
        thetas = opt.ask()
        values = list(map(fn, thetas))
        if len(values) != len(thetas):
            raise ValueError(f"fn gave {len(values)} results for {len(thetas)} samples")
        for i, v in enumerate(values):
            if not (isinstance(v, (tuple, list)) and len(v) == 2):
                raise ValueError(f"sample {i}: fn must return (objective, constraints), got {v!r}")
        g = np.array([v[0] for v in values], dtype=np.float64)
        h = np.array([np.atleast_1d(np.asarray(v[1], dtype=np.float64)) for v in values])
        reports.append(opt.tell(g, h))
    return OptimizeResult(opt.mean, opt.best_feasible, reports, opt.stop_reasons, opt)
