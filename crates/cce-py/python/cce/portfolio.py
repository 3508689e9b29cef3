"""A robust search: a portfolio of starts, and a returned policy chosen among checkpoints.

One CCE run can settle in a poor local optimum (a standing hopper) or end on a policy
whose cost sits on the limit. `search` spends one budget of simulated steps as follows:

1. **Starts.** Each start (its own optimizer, often with its own initial std, its policy
   and its evaluator) learns `select_at` steps (the first rung), one after the other.
2. **The choice of a start.** Each start's mean policy plays `select_episodes` episodes
   (seeds from `certification_seed(start seed, SELECTION_STREAM)`). The start with the
   largest mean objective among those whose mean cost is within the bound learns on
   with the rest of the budget; if none is within, the one with the smallest cost.
   With several rungs (`select_at` a list of increasing step counts, successive halving)
   the choice is made at each: at every rung but the last the better half (rounded down,
   at least one) of the starts still in learn on to the next rung, at the last one the
   best; rung r's episodes come from stream `SELECTION_STREAM + r`.
3. **The returned policy.** The candidates are the final mean and the means at the
   `checkpoints - 1` marks before it, `checkpoint_every` steps apart (taken at the first
   iteration past a mark; marks passed at once give one candidate), each kept with a copy
   of the observation statistics of its moment (they are part of that policy). Each plays
   the same `final_episodes` episodes (`FINAL_STREAM`). The one with the largest
   mean objective among those whose mean cost plus `margin_se` (default `MARGIN_SE`)
   standard errors is within the bound is returned, else the one with the smallest such bound.

Every simulated step counts against the budget. A population counts at its upper bound
(`population_steps`) when deciding whether it still fits, and at its actual steps once
run; the choice episodes count at `episode_steps` each, and the final choice's are set
aside up front.
An iteration tells the optimizer G = the mean objective over the sample's M episodes.
The returned candidate is not certified here: that needs other, fresh episodes
(`cce.certify_policies`).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence, Union

import numpy as np

from .certification import certification_seed

# The seed of start k of run seed s (start 0 is the run itself).
START_SEED_STRIDE = 10_000
# The streams (`certification_seed`) of the episodes that compare the starts and of the
# final choice's, apart from each other and from the certification's own.
SELECTION_STREAM = 0x5E1EC7
FINAL_STREAM = 0xF1AC40
# A candidate qualifies only if its mean cost plus this many standard errors is within
# the bound: the check that follows is on other episodes, and the best of several
# candidates judged on the same episodes tends to be a lucky one.
MARGIN_SE = 3.0


def rung_list(select_at) -> List[float]:
    """`select_at` (one step count, or increasing ones: the rungs) as a list, checked."""
    try:
        rungs = [float(r) for r in np.atleast_1d(np.asarray(select_at, dtype=np.float64))]
    except (TypeError, ValueError):
        rungs = []
    if not rungs or not all(r > 0 and np.isfinite(r) for r in rungs) or any(b <= a for a, b in zip(rungs, rungs[1:])):
        raise ValueError(f"select_at ({select_at}) must be one step count or increasing ones, each > 0")
    return rungs


def kept_at(rung: int, rungs: List[float], alive: int) -> int:
    """How many of `alive` starts learn on past rung `rung`: the better half (rounded
    down, at least one), and one after the last rung."""
    return 1 if rung == len(rungs) - 1 else max(1, alive // 2)


def selection_steps(starts: int, rungs: List[float], choice_steps: float) -> float:
    """An upper bound on the steps of the choice of a start: at each rung, the learning of
    the starts still in up to it and their `choice_steps` each."""
    if starts < 2:
        return 0.0
    total, alive, done = 0.0, starts, 0.0
    for r, rung in enumerate(rungs):
        total += alive * (rung - done + choice_steps)
        done, alive = rung, kept_at(r, rungs, alive)
    return total


def start_seed(seed: int, k: int) -> int:
    """The seed of start `k` of run seed `seed`."""
    return seed + START_SEED_STRIDE * k


@dataclass
class Start:
    """One independent CCE run: its optimizer (one constraint), its policy (a
    `cce.MlpPolicy`, with observation statistics of its own if it normalises) and its
    evaluator (`cce.Evaluator` or `RayEvaluator`)."""

    opt: object
    policy: object
    evaluator: object


@dataclass
class Candidate:
    """A policy that may be returned: its parameters with the policy's observation
    statistics for them (None: no normalisation)."""

    label: str
    theta: np.ndarray
    normalizer: object


def snapshot(label: str, theta, policy) -> Candidate:
    """A candidate that keeps `theta` with a copy of the policy's statistics as they are now."""
    return Candidate(label, np.array(theta, dtype=np.float64), copy.deepcopy(policy.normalizer))


@dataclass
class SearchResult:
    """What `search` returns.

    `winner`: the index of the start that learned on; `start`: that start (its policy
    holds the final statistics); `candidates`, `chosen`: the final choice (index into
    `candidates`; candidate 0 is the final mean); `steps`: the budget spent;
    `selection`: per start at each rung of the choice, in order, its index (`start`),
    the rung and the mean objective and cost of its mean there (empty with one start);
    `choice`: per candidate, the mean objective, cost and cost bound on the final
    choice's episodes (empty with one candidate)."""

    winner: int
    start: Start
    candidates: List[Candidate]
    chosen: int
    steps: int
    selection: List[dict] = field(default_factory=list)
    choice: List[dict] = field(default_factory=list)

    @property
    def returned(self) -> Candidate:
        return self.candidates[self.chosen]


def iterate(start: Start):
    """One ask/evaluate/tell of a start; returns (report of `tell`, `Evaluations`)."""
    opt = start.opt
    thetas = opt.ask()
    ev = start.evaluator.evaluate(thetas, seed=opt.seed, iteration=opt.iteration)
    report = opt.tell(ev.reported, ev.constraints, reported=ev.reported, trajectories=ev.episodes)
    return report, ev


def pick(objectives, cost_bounds, bound: float) -> int:
    """The final choice's rule: the index of the largest objective among the candidates
    whose cost bound is within `bound` (the first of equals), else of the smallest cost bound."""
    objectives, cost_bounds = np.asarray(objectives, dtype=np.float64), np.asarray(cost_bounds, dtype=np.float64)
    ok = cost_bounds <= bound
    return int(np.argmax(np.where(ok, objectives, -np.inf))) if ok.any() else int(np.argmin(cost_bounds))


def choose(candidates: List[Candidate], policy, evaluator, *, seed: int, episodes: int, bound: float,
           margin_se: float = MARGIN_SE):
    """(index of the candidate to return, per-candidate summary): each candidate plays the
    same `episodes` episodes (stream `FINAL_STREAM` of `seed`) under its own statistics;
    the rule is the module doc's (the first constraint against `bound`, with `margin_se`
    standard errors). The policy's own
    statistics are put back afterwards."""
    if episodes < 2:
        raise ValueError(f"the final choice needs at least 2 episodes a candidate (a standard error), got {episodes}")
    episode_seed = certification_seed(seed, FINAL_STREAM)
    own, js, zs = policy.normalizer, [], []
    try:
        for c in candidates:
            policy.normalizer = c.normalizer
            j, z = evaluator.returns(c.theta[None, :], seed=episode_seed, episodes=episodes)
            js.append(j[0])
            zs.append(z[0, :, 0])
    finally:
        policy.normalizer = own
    j, z = np.array(js), np.array(zs)
    upper = z.mean(axis=1) + margin_se * z.std(axis=1, ddof=1) / np.sqrt(episodes)
    best = pick(j.mean(axis=1), upper, bound)
    summary = [dict(objective=float(j[i].mean()), cost=float(z[i].mean()), cost_bound=float(upper[i]))
               for i in range(len(candidates))]
    return best, summary


def search(
    starts: List[Start],
    *,
    budget: float,
    episode_steps: int,
    population_steps: int,
    bound: float,
    select_at: Union[float, Sequence[float]] = 2e6,
    select_episodes: int = 5,
    checkpoints: int = 8,
    checkpoint_every: float = 5e5,
    final_episodes: int = 20,
    margin_se: float = MARGIN_SE,
    on_iteration: Optional[Callable] = None,
    log: Callable = lambda msg: None,
) -> SearchResult:
    """Spend `budget` simulated steps on `starts` as the module doc says and return the
    chosen policy. `episode_steps` bounds an episode's length, `population_steps` a
    population's (n x M x `episode_steps`). `on_iteration(k, steps, report,
    evaluations)` is called after every iteration of start k, `log(text)` at the
    choices. The evaluators of the starts that lose are closed; the winner's is not."""
    if not starts:
        raise ValueError("search needs at least one start")
    if checkpoints < 1 or checkpoint_every <= 0:
        raise ValueError(f"checkpoints ({checkpoints}) must be at least 1 and checkpoint_every ({checkpoint_every}) > 0")
    if select_episodes < 1:
        raise ValueError(f"select_episodes ({select_episodes}) must be at least 1")
    if checkpoints > 1 and final_episodes < 2:
        raise ValueError(f"the final choice needs final_episodes of at least 2 (a standard error), got {final_episodes}")
    if not margin_se >= 0:
        raise ValueError(f"margin_se ({margin_se}) must be >= 0")
    rungs = rung_list(select_at)
    selection_cost = selection_steps(len(starts), rungs, select_episodes * episode_steps)
    reserve = checkpoints * final_episodes * episode_steps if checkpoints > 1 else 0
    if selection_cost + reserve >= budget:
        raise ValueError(f"{len(starts)} starts to {', '.join(f'{r:g}' for r in rungs)} steps with {select_episodes} "
                         f"episodes at each choice, and the final choice's {reserve} steps, leave nothing of the "
                         f"budget ({budget:g})")
    steps, saved = 0, []

    def learn(k, until, marks=()):
        """Learn start k until the budget `until`; snapshot its mean at the first iteration past each of `marks`."""
        nonlocal steps
        start, marks = starts[k], list(marks)
        while steps + population_steps <= until:
            report, ev = iterate(start)
            steps += ev.steps
            if on_iteration is not None:
                on_iteration(k, steps, report, ev)
            if marks and steps >= marks[0]:  # marks passed at once give one snapshot
                while marks and steps >= marks[0]:
                    marks.pop(0)
                saved.append(snapshot(f"mean at {steps:.4g} steps", start.opt.mean, start.policy))

    winner, selection = 0, []
    if len(starts) > 1:
        alive, done = list(range(len(starts))), 0.0
        for r, rung in enumerate(rungs):
            for k in alive:
                learn(k, steps + rung - done)
            done, score = rung, {}
            for k in alive:
                start = starts[k]
                episode_seed = certification_seed(start.opt.seed, SELECTION_STREAM + r)
                j, z = start.evaluator.returns(start.opt.mean[None, :], seed=episode_seed, episodes=select_episodes)
                steps += select_episodes * episode_steps  # an upper bound: episodes may end sooner
                selection.append(dict(start=k, rung=r, objective=float(j.mean()), cost=float(z.mean())))
                log(f"start {k}: mean policy on {select_episodes} episodes: objective {j.mean():.1f}, "
                    f"cost {z.mean():.2f}")
                feasible = z.mean() <= bound
                score[k] = (feasible, j.mean() if feasible else -z.mean())
            keep = kept_at(r, rungs, len(alive))
            kept = sorted(alive, key=lambda k: score[k], reverse=True)[:keep]  # stable: the first of equals
            for k in alive:
                if k not in kept:
                    starts[k].evaluator.close()
            alive = sorted(kept)
            log(f"start{'s' if keep > 1 else ''} {', '.join(map(str, alive))} learn{'' if keep > 1 else 's'} on")
        winner = alive[0]
    start = starts[winner]
    end = budget - reserve
    learn(winner, end, marks=[end - i * checkpoint_every for i in range(checkpoints - 1, 0, -1)])
    candidates = [snapshot("mean", start.opt.mean, start.policy)] + saved
    chosen, choice = 0, []
    if reserve:
        chosen, choice = choose(candidates, start.policy, start.evaluator, seed=start.opt.seed,
                                episodes=final_episodes, bound=bound, margin_se=margin_se)
        for i, (c, s) in enumerate(zip(candidates, choice)):
            log(f"  {c.label}: objective {s['objective']:.1f}, cost {s['cost']:.2f} "
                f"(+{margin_se:g} se {s['cost_bound']:.2f})" + (" <- returned" if i == chosen else ""))
        steps += len(candidates) * final_episodes * episode_steps  # at most the reserve
    return SearchResult(winner, start, candidates, chosen, steps, selection, choice)

