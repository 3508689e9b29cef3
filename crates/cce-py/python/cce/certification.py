"""Certify a run: which policy it returns, and with what guarantee.

After learning, the candidates (for CCE: the final mean and the optimizer's archive of
the best feasible samples) are re-evaluated on K fresh episodes, the same K for every
candidate, whose seeds learning never used. `cce.certify` (the Rust core) bounds each
candidate's H = E[Z] from above at level 1 - delta/m (Bonferroni over the m
candidates) and returns the best certified candidate (UCB <= d, largest mean J), or,
if none certifies, the least violating one, marked "NOT certified".

Seeds: the certification seed of a run seed s is

    certification_seed(s) = derive_seed(s, "user", 0xCE27, 0)

(the CLI's), and episode k of every candidate starts from
env.reset(seed=derive_seed(certification_seed(s), "user", k, 0)) (a built-in task:
from the start states of `Task.returns(theta, certification_seed(s), K)`). Learning
derives its episode seeds from (s, "evaluation", l, i) instead, so the certification
episodes are fresh; they do not depend on the worker count.

The bound needs to know the values a trajectory's cost can take (`cost_support`):
("binary", lo, hi) for a cost with two values (Clopper-Pearson), ("interval", lo,
hi) for a bounded one (empirical Bernstein), None when no range is known: then no
valid bound exists and the result is "NOT certified" whatever the numbers.
"""

from __future__ import annotations

from typing import List, Optional, Sequence

import numpy as np

# The stream indices (`a` of the "user" purpose) of the certification episodes (the
# CLI's) and of a second certification of the same policies, from cce-core's table.
from ._core import CERTIFY_STREAM, RECERTIFY_STREAM, certify, derive_seed

# The default of `cost_support`: the evaluator's own (`TaskEvaluator.cost_support`),
# None for an evaluator that does not know it.
FROM_EVALUATOR = "from the evaluator"


def certification_seed(seed: int, stream: int = CERTIFY_STREAM) -> int:
    """The seed of the certification episodes of run seed `seed` (see the module doc);
    another `stream` gives another set of episodes (a second certification of the same
    policy needs episodes that the first did not see)."""
    return derive_seed(seed, "user", stream, 0)


def certify_policies(
    evaluator,
    thetas,
    bound: float,
    *,
    seed: int,
    trajectories: int = 1000,
    confidence: float = 0.95,
    cost_support=FROM_EVALUATOR,
    labels: Optional[Sequence[str]] = None,
    stream: int = CERTIFY_STREAM,
) -> dict:
    """Re-evaluate the rows of `thetas` (m, D) on `trajectories` fresh episodes each
    (the same for every row, from `certification_seed(seed, stream)`) and certify them
    against H <= `bound` with `confidence` (`cce.certify`).

    `evaluator` has `returns(thetas, seed=, episodes=) -> (J (m, K), Z (m, K, 1))`
    (`cce.Evaluator`, `cce.ray.RayEvaluator`, `cce.envs.TaskEvaluator`); its cost must
    be a single one. `cost_support`: ("binary", lo, hi), ("interval", lo, hi) or None;
    default: the evaluator's `cost_support` if it has one (the built-in tasks), else
    None. Returns `cce.certify`'s dict plus `seed` (the certification seed), `theta`
    (the returned candidate's parameters) and, per candidate, `label` and `returned`.
    """
    thetas = np.asarray(thetas, dtype=np.float64)
    if thetas.ndim != 2 or len(thetas) == 0:
        raise ValueError(f"thetas has shape {thetas.shape}, expected (m, D) with m >= 1")
    # Check what can be checked before simulating m * K episodes.
    if int(trajectories) < 1:
        raise ValueError(f"trajectories ({trajectories}) must be at least 1")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence ({confidence}) must lie in (0, 1)")
    labels = [f"candidate {i}" for i in range(len(thetas))] if labels is None else list(labels)
    if len(labels) != len(thetas):
        raise ValueError(f"{len(labels)} labels for {len(thetas)} candidates")
    if isinstance(cost_support, str) and cost_support == FROM_EVALUATOR:
        cost_support = getattr(evaluator, "cost_support", None)
    cert_seed = certification_seed(seed, stream)
    j, z = evaluator.returns(thetas, seed=cert_seed, episodes=int(trajectories))
    if z.ndim != 3 or z.shape[2] != 1:
        raise ValueError(f"certification covers one cost, the evaluator gives Z of shape {z.shape}")
    result = certify([(j[i], z[i, :, 0]) for i in range(len(thetas))], bound, cost_support, confidence)
    for i, candidate in enumerate(result["candidates"]):
        candidate["label"] = labels[i]
        candidate["returned"] = i == result["chosen"]
    result["seed"] = cert_seed
    result["theta"] = thetas[result["chosen"]].copy()
    return result


def certify_run(
    opt,
    evaluator,
    *,
    bound: Optional[float] = None,
    trajectories: int = 1000,
    confidence: float = 0.95,
    cost_support=FROM_EVALUATOR,
) -> dict:
    """Certify a finished CCE run: its final mean and its archive (`opt.archive`),
    against `bound` (default: the optimizer's single bound), on `trajectories` fresh
    episodes from `certification_seed(opt.seed)`. Labels: "mean", "archive 1", ...

    With a normalizing policy (`MlpPolicy(normalize=True)`) only the final mean is a
    candidate: an archived sample was evaluated under the observation statistics of
    its iteration, which have moved since, so under today's statistics it is another
    policy (on SafetyHalfCheetahVelocity after 1e7 steps, an archived sample gave a
    reward of 22.5 on fresh episodes where the final mean gave 1523). See `certify_policies` for the rest and the result."""
    if bound is None:
        if len(opt.bounds) != 1:
            raise ValueError(f"certification covers one constraint, the optimizer has {len(opt.bounds)}")
        bound = opt.bounds[0]
    normalizing = getattr(getattr(getattr(evaluator, "spec", None), "policy", None), "normalizer", None) is not None
    archive = [] if normalizing else opt.archive
    thetas = np.stack([opt.mean] + [b["theta"] for b in archive])
    labels = ["mean"] + [f"archive {k + 1} (iteration {b['iteration']})" for k, b in enumerate(archive)]
    return certify_policies(
        evaluator,
        thetas,
        bound,
        seed=opt.seed,
        trajectories=trajectories,
        confidence=confidence,
        cost_support=cost_support,
        labels=labels,
    )


def format_certificate(certificate: dict) -> str:
    """The certificate as text: one line per candidate (E[J], H with standard errors,
    the UCB), the returned one marked with "->", then the statement."""
    lines: List[str] = []
    for i, c in enumerate(certificate["candidates"]):
        mark = "->" if i == certificate["chosen"] else "  "
        label = c.get("label", f"candidate {i}")
        o, h = c["objective"], c["constraint"]
        lines.append(
            f"{mark} {label}: E[J] = {o['mean']:.4g} +- {o['se']:.2g}, "
            f"H = {h['mean']:.4g} +- {h['se']:.2g}, UCB = {c['ucb']:.4g}"
            + (", certified" if c["certified"] else "")
        )
    lines.append(certificate["statement"])
    return "\n".join(lines)
