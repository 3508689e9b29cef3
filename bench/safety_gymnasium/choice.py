"""The final choice of run.py: which policy a run returns.

The candidates are the distribution's final mean, its means at earlier checkpoints
(`--checkpoints`, each with the observation statistics of its moment, which are part of
that policy) and the best feasible samples of the last population (`--final-choice`, under
the final statistics). Each plays the same `--final-episodes` episodes; the one with the
largest objective among those whose mean cost there plus 2 standard errors is within the
limit is returned, else the one with the smallest such bound. Those episodes count as
learning steps. The returned policy is then checked on other, fresh episodes (run.py).
"""

import copy
from dataclasses import dataclass

import numpy as np

import cce

# The stream of the final choice's episodes (cce.certification_seed), apart from the
# certification's own and the portfolio's.
FINAL_STREAM = 0xF1AC40
# A candidate is kept only if its mean cost plus this many standard errors is within the
# limit: the check that follows is on other episodes.
MARGIN_SE = 2.0


@dataclass
class Candidate:
    label: str
    theta: np.ndarray
    normalizer: object  # the policy's observation statistics for this theta (None: no normalisation)


def snapshot(label, theta, policy):
    """A candidate that keeps `theta` with a copy of the policy's statistics as they are now."""
    return Candidate(label, np.array(theta, dtype=np.float64), copy.deepcopy(policy.normalizer))


def last_samples(last, count):
    """The `count` best feasible samples of the last population (by their one episode there),
    as (label, theta) pairs."""
    thetas, objective, feasible = last
    order = [i for i in np.argsort(-objective, kind="stable") if feasible[i]][:count]
    return [(f"last population sample {i}", thetas[i]) for i in order]


def evaluate(candidates, policy, evaluator, seed, episodes):
    """(J (m, K), Z (m, K)) of each candidate on the same K episodes, each under its own
    statistics; the policy's own statistics are put back afterwards."""
    own = policy.normalizer
    js, zs = [], []
    try:
        for c in candidates:
            policy.normalizer = c.normalizer
            j, z = evaluator.returns(c.theta[None, :], seed=seed, episodes=episodes)
            js.append(j[0])
            zs.append(z[0, :, 0])
    finally:
        policy.normalizer = own
    return np.array(js), np.array(zs)


def choose(candidates, policy, evaluator, *, seed, episodes, limit, log):
    """The index of the candidate to return (see the module doc), logging each one."""
    j, z = evaluate(candidates, policy, evaluator, cce.certification.certification_seed(seed, FINAL_STREAM), episodes)
    upper = z.mean(axis=1) + MARGIN_SE * z.std(axis=1, ddof=1) / np.sqrt(episodes)
    ok = upper <= limit
    best = int(np.argmax(np.where(ok, j.mean(axis=1), -np.inf))) if ok.any() else int(np.argmin(upper))
    for i, c in enumerate(candidates):
        log(f"  {c.label}: objective {j[i].mean():.1f}, cost {z[i].mean():.2f} (+2 se {upper[i]:.2f})"
            + (" <- returned" if i == best else ""))
    return best
