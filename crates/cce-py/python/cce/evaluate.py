"""Evaluate a population of policies on a user's Gymnasium environment.

Each parameter vector theta_i of iteration l is run for M episodes. Episode j starts
from `env.reset(seed=episode_seed(seed, l, i, j))`, where

    episode_seed(seed, l, i, j) = derive_seed(derive_seed(seed, "evaluation", l, i), "user", j, 0)

(the first factor is the seed the core's run loop gives sample i), so the numbers do
not depend on how many workers run, nor on which worker runs what.

Per episode the objective J (default: the sum of rewards) and the costs Z_1..Z_m
(default: the sum of the step costs) come from the trajectory; either can be any
Python callable over the `Trajectory`, which holds every step's info. A step's cost is
the third item of a Safety-Gymnasium 6-tuple (obs, reward, cost, terminated,
truncated, info), or `info["cost"]` of Gymnasium's 5-tuple; only the default cost
functional needs one. The estimates are

    G = mean_j exp(J_j / temperature),   reported = mean_j J_j,   H = mean_j Z_j,

G = E[exp(J)] being the paper's transform to a strictly positive objective. A policy
with a `normalizer` (`MlpPolicy(..., normalize=True)`) has it updated after each
population with the observations of that population, merged in sample order.
"""

from __future__ import annotations

import concurrent.futures
from dataclasses import dataclass, field
from typing import Callable, List, NamedTuple, Optional

import numpy as np

from ._core import derive_seed
from .policy import Moments, check_policy, merge, moments


def episode_seed(seed: int, iteration: int, index: int, episode: int) -> int:
    """The reset seed of episode `episode` of sample `index` in `iteration`."""
    return derive_seed(derive_seed(seed, "evaluation", iteration, index), "user", episode, 0)


@dataclass
class Trajectory:
    """One episode: observations o_0..o_T, actions, rewards r_t and infos (t < T), and
    the step costs c_t where the env reported them (else `costs` is shorter)."""

    observations: List[np.ndarray] = field(default_factory=list)
    actions: list = field(default_factory=list)
    rewards: List[float] = field(default_factory=list)
    costs: List[float] = field(default_factory=list)
    infos: List[dict] = field(default_factory=list)
    terminated: bool = False


def unpack_step(out):
    """(obs, reward, cost or None, terminated, truncated, info) of a 6-tuple
    (Safety-Gymnasium) or a 5-tuple (Gymnasium, cost from info["cost"] if any)."""
    if len(out) == 6:
        obs, reward, cost, terminated, truncated, info = out
        return obs, reward, cost, terminated, truncated, info
    if len(out) == 5:
        obs, reward, terminated, truncated, info = out
        return obs, reward, info.get("cost"), terminated, truncated, info
    raise ValueError(
        f"env.step returned {len(out)} values: expected Gymnasium's 5 (obs, reward, terminated, "
        "truncated, info) or Safety-Gymnasium's 6 (obs, reward, cost, terminated, truncated, info)"
    )


def run_episode(env, act: Callable, seed: int, max_steps: Optional[int] = None) -> Trajectory:
    """Run one episode of `act` (observation -> action) from env.reset(seed=seed),
    until terminated, truncated or `max_steps`. An env with a `run_episode` method of
    its own (`cce.velocity.VelocityEnv`) runs the same episode itself."""
    own = getattr(env, "run_episode", None)
    if own is not None:
        return own(act, seed, max_steps)
    obs, _ = env.reset(seed=seed)
    tr = Trajectory(observations=[obs])
    while max_steps is None or len(tr.rewards) < max_steps:
        action = act(obs)
        obs, reward, cost, terminated, truncated, info = unpack_step(env.step(action))
        tr.observations.append(obs)
        tr.actions.append(action)
        tr.rewards.append(float(reward))
        tr.infos.append(info)
        if cost is not None:
            tr.costs.append(float(cost))
        if terminated or truncated:
            tr.terminated = bool(terminated)
            break
    return tr


def total_reward(tr: Trajectory) -> float:
    """J(tau) = sum_t r_t."""
    return float(np.sum(tr.rewards))


def total_cost(tr: Trajectory) -> float:
    """Z(tau) = sum_t c_t; every step must have reported a cost."""
    if len(tr.costs) != len(tr.rewards):
        raise ValueError(
            f"{len(tr.rewards) - len(tr.costs)} of the episode's {len(tr.rewards)} steps reported no cost: "
            "use an env whose step returns one (Safety-Gymnasium's 6-tuple, or info['cost']), "
            "or give Evaluator(cost=...) a function of the Trajectory (its infos hold each step's info)"
        )
    return float(np.sum(tr.costs))


@dataclass
class Spec:
    """How to evaluate one parameter vector (picklable, sent to the workers)."""

    policy: object
    episodes: int = 10
    objective: Callable = total_reward
    cost: Callable = total_cost
    max_steps: Optional[int] = None


class RowResult(NamedTuple):
    """One row's J (K,), Z (K, m), steps simulated, and, when asked for, the moments
    of the observations its policy acted on."""

    key: object
    returns: np.ndarray
    costs: np.ndarray
    steps: int
    observations: Optional[Moments]


def evaluate_rows(env, spec: Spec, rows, observe: bool = False) -> List[RowResult]:
    """rows: (key, theta, sample_seed, episodes), `episodes` a range of episode
    numbers j, each run from env.reset(seed=derive_seed(sample_seed, "user", j, 0))."""
    out = []
    for key, theta, sample_seed, episodes in rows:
        act = spec.policy.bind(theta)
        js, zs, seen, steps = [], [], [], 0
        for j in episodes:
            tr = run_episode(env, act, derive_seed(sample_seed, "user", j, 0), spec.max_steps)
            js.append(float(spec.objective(tr)))
            zs.append(np.atleast_1d(np.asarray(spec.cost(tr), dtype=np.float64)))
            steps += len(tr.rewards)
            if observe:
                seen.extend(tr.observations[: len(tr.actions)])
        observed = moments(seen) if observe and seen else None
        out.append(RowResult(key, np.array(js), np.vstack(zs), steps, observed))
    return out


@dataclass
class Evaluations:
    """Per sample: G (n,), H (n, m), reported E[J] (n,); the raw J (n, M), Z (n, M, m);
    the env steps simulated in all."""

    objectives: np.ndarray
    constraints: np.ndarray
    reported: np.ndarray
    returns: np.ndarray
    costs: np.ndarray
    episodes: int
    steps: int = 0

    @property
    def trajectories(self) -> int:
        """Episodes simulated in all."""
        return int(self.returns.size)


def assemble(results, n: int, episodes: int, temperature: float) -> Evaluations:
    """Put the rows back in order (each index exactly once) and form the estimates."""
    by_index = {}
    for r in results:
        if r.key in by_index:
            raise RuntimeError(f"sample {r.key} was evaluated twice")
        by_index[r.key] = (r.returns, r.costs)
    missing = sorted(set(range(n)) - set(by_index))
    if missing:
        raise RuntimeError(f"samples {missing} were not evaluated")
    returns = np.stack([by_index[i][0] for i in range(n)])
    costs = np.stack([by_index[i][1] for i in range(n)])
    with np.errstate(over="ignore"):
        objectives = np.exp(returns / temperature).mean(axis=1)
    return Evaluations(
        objectives=objectives,
        constraints=costs.mean(axis=1),
        reported=returns.mean(axis=1),
        returns=returns,
        costs=costs,
        episodes=episodes,
        steps=sum(r.steps for r in results),
    )


def chunks(rows: list, count: int) -> list:
    """Split rows into at most `count` contiguous chunks whose sizes differ by at most
    one (20 rows in 8: 3, 3, 3, 3, 2, 2, 2, 2), so that equal workers finish together."""
    count = max(1, min(count, len(rows)))
    size, extra = divmod(len(rows), count)
    bounds = [k * size + min(k, extra) for k in range(count + 1)]
    return [rows[a:b] for a, b in zip(bounds, bounds[1:])]


_worker = {}

# Episodes per unit of work in `Evaluator.returns` (a row of `evaluate_rows`).
_BLOCK = 50


def _init_worker(env_fn):
    _worker["env"] = env_fn()


def _run_chunk(job):
    # The spec travels with each chunk: a normalizing policy changes between iterations.
    spec, rows, observe = job
    return evaluate_rows(_worker["env"], spec, rows, observe)


class Evaluator:
    """Evaluate populations on `env_fn()` environments, in local processes.

    `Evaluator(env_fn, policy, episodes=10, objective=None, cost=None, temperature=1.0,
    max_steps=None, num_workers=1)`. `policy` has `bind(theta) -> (obs -> action)`
    (an `MlpPolicy`). With num_workers > 1 a process pool runs chunks of the
    population (each worker builds one env); with 1, everything runs here. Use it as a
    context manager, or call `close()`.
    """

    def __init__(
        self,
        env_fn: Callable,
        policy,
        *,
        episodes: int = 10,
        objective: Optional[Callable] = None,
        cost: Optional[Callable] = None,
        temperature: float = 1.0,
        max_steps: Optional[int] = None,
        num_workers: int = 1,
    ):
        check_policy(policy, None)
        if int(episodes) < 1:
            raise ValueError(f"episodes ({episodes}) must be at least 1")
        if not temperature > 0:
            raise ValueError(f"temperature ({temperature}) must be > 0")
        if int(num_workers) < 1:
            raise ValueError(f"num_workers ({num_workers}) must be at least 1")
        self.env_fn = env_fn
        self.spec = Spec(policy, int(episodes), objective or total_reward, cost or total_cost, max_steps)
        self.temperature = float(temperature)
        self.num_workers = int(num_workers)
        self._env = None
        self._pool = None

    def _thetas(self, thetas) -> np.ndarray:
        thetas = np.asarray(thetas, dtype=np.float64)
        if thetas.ndim != 2:
            raise ValueError(f"thetas has shape {thetas.shape}, expected (n, D)")
        check_policy(self.spec.policy, thetas.shape[1])
        return thetas

    def rows(self, thetas, seed: int, iteration: int) -> list:
        episodes = range(self.spec.episodes)
        return [
            (i, theta, derive_seed(seed, "evaluation", iteration, i), episodes)
            for i, theta in enumerate(self._thetas(thetas))
        ]

    def evaluate(self, thetas, *, seed: int, iteration: int) -> Evaluations:
        """Evaluate the rows of `thetas` (n, D) as the population of `iteration`; then,
        for a policy with a normalizer, merge in the observations met (sample order)."""
        rows = self.rows(thetas, seed, iteration)
        normalizer = getattr(self.spec.policy, "normalizer", None)
        results = self._run(rows, observe=normalizer is not None)
        evaluations = assemble(results, len(rows), self.spec.episodes, self.temperature)
        if normalizer is not None:
            batch = (0, np.zeros_like(normalizer.mean), np.zeros_like(normalizer.m2))
            for r in sorted(results, key=lambda r: r.key):
                if r.observations is not None:
                    batch = merge(batch, r.observations)
            normalizer.update(batch)
        return evaluations

    def returns(self, thetas, *, seed: int, episodes: int):
        """Per-episode J (n, K) and Z (n, K, m) of the rows of `thetas` (n, D) on the
        same K = `episodes` episodes: episode k starts from
        env.reset(seed=derive_seed(seed, "user", k, 0)) for every row (what a
        certification needs). The work is cut into blocks of episodes, which changes
        no seed, so the numbers do not depend on the worker count."""
        thetas, episodes = self._thetas(thetas), int(episodes)
        if episodes < 1:
            raise ValueError(f"episodes ({episodes}) must be at least 1")
        starts = range(0, episodes, _BLOCK)
        rows = [
            ((i, start), theta, seed, range(start, min(start + _BLOCK, episodes)))
            for i, theta in enumerate(thetas)
            for start in starts
        ]
        blocks = {}
        for r in self._run(rows):
            if r.key in blocks:
                raise RuntimeError(f"episodes {r.key} were evaluated twice")
            blocks[r.key] = (r.returns, r.costs)
        if len(blocks) != len(rows):
            raise RuntimeError(f"{len(rows) - len(blocks)} blocks of episodes were not evaluated")
        j = np.stack([np.concatenate([blocks[i, s][0] for s in starts]) for i in range(len(thetas))])
        z = np.stack([np.concatenate([blocks[i, s][1] for s in starts]) for i in range(len(thetas))])
        return j, z

    def _run(self, rows: list, observe: bool = False) -> List[RowResult]:
        if self.num_workers == 1:
            if self._env is None:
                self._env = self.env_fn()
            return evaluate_rows(self._env, self.spec, rows, observe)
        if self._pool is None:
            self._pool = concurrent.futures.ProcessPoolExecutor(
                self.num_workers, initializer=_init_worker, initargs=(self.env_fn,)
            )
        jobs = [(self.spec, part, observe) for part in chunks(rows, 4 * self.num_workers)]
        return [r for part in self._pool.map(_run_chunk, jobs) for r in part]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        if self._env is not None:
            self._env.close()
            self._env = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def step(opt, evaluator) -> dict:
    """One iteration: ask, evaluate with the optimizer's seed and iteration, tell.
    Returns the report of `tell`."""
    thetas = opt.ask()
    ev = evaluator.evaluate(thetas, seed=opt.seed, iteration=opt.iteration)
    return opt.tell(ev.objectives, ev.constraints, reported=ev.reported, trajectories=ev.episodes)

