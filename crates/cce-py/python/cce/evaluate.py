"""Evaluate a population of policies on a user's Gymnasium environment.

Each parameter vector theta_i of iteration l is run for M episodes. Episode j starts
from `env.reset(seed=episode_seed(seed, l, i, j))`, where

    episode_seed(seed, l, i, j) = derive_seed(derive_seed(seed, "evaluation", l, i), "user", j, 0)

(the first factor is the seed the core's run loop gives sample i), so the numbers do
not depend on how many workers run, nor on which worker runs what.

Per episode the objective J (default: the sum of rewards) and the costs Z_1..Z_m
(default: the sum of `info["cost"]`) come from the trajectory; either can be any
Python callable over the `Trajectory`. The estimates are

    G = mean_j exp(J_j / temperature),   reported = mean_j J_j,   H = mean_j Z_j,

G = E[exp(J)] being the paper's transform to a strictly positive objective.
"""

from __future__ import annotations

import concurrent.futures
from dataclasses import dataclass, field
from typing import Callable, List, Optional

import numpy as np

from ._core import derive_seed
from .policy import check_policy


def episode_seed(seed: int, iteration: int, index: int, episode: int) -> int:
    """The reset seed of episode `episode` of sample `index` in `iteration`."""
    return derive_seed(derive_seed(seed, "evaluation", iteration, index), "user", episode, 0)


@dataclass
class Trajectory:
    """One episode: observations o_0..o_T, actions, rewards and costs r_t, c_t (t < T)."""

    observations: List[np.ndarray] = field(default_factory=list)
    actions: list = field(default_factory=list)
    rewards: List[float] = field(default_factory=list)
    costs: List[float] = field(default_factory=list)
    terminated: bool = False


def run_episode(env, act: Callable, seed: int, max_steps: Optional[int] = None) -> Trajectory:
    """Run one episode of `act` (observation -> action) from env.reset(seed=seed),
    until terminated, truncated or `max_steps`. Every step's info must hold "cost"."""
    obs, _ = env.reset(seed=seed)
    tr = Trajectory(observations=[obs])
    while max_steps is None or len(tr.rewards) < max_steps:
        action = act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        if "cost" not in info:
            raise ValueError(
                "the env's step info has no 'cost': wrap the env to report one "
                "(info['cost'], as Safety-Gymnasium does)"
            )
        tr.observations.append(obs)
        tr.actions.append(action)
        tr.rewards.append(float(reward))
        tr.costs.append(float(info["cost"]))
        if terminated or truncated:
            tr.terminated = bool(terminated)
            break
    return tr


def total_reward(tr: Trajectory) -> float:
    """J(tau) = sum_t r_t."""
    return float(np.sum(tr.rewards))


def total_cost(tr: Trajectory) -> float:
    """Z(tau) = sum_t info["cost"]_t."""
    return float(np.sum(tr.costs))


@dataclass
class Spec:
    """How to evaluate one parameter vector (picklable, sent to the workers)."""

    policy: object
    episodes: int = 10
    objective: Callable = total_reward
    cost: Callable = total_cost
    max_steps: Optional[int] = None


def evaluate_rows(env, spec: Spec, rows) -> list:
    """rows: (key, theta, sample_seed, episodes), `episodes` a range of episode
    numbers j, each run from env.reset(seed=derive_seed(sample_seed, "user", j, 0)).
    Returns (key, J (len(episodes),), Z (len(episodes), m)) per row."""
    out = []
    for key, theta, sample_seed, episodes in rows:
        act = spec.policy.bind(theta)
        js, zs = [], []
        for j in episodes:
            tr = run_episode(env, act, derive_seed(sample_seed, "user", j, 0), spec.max_steps)
            js.append(float(spec.objective(tr)))
            zs.append(np.atleast_1d(np.asarray(spec.cost(tr), dtype=np.float64)))
        out.append((key, np.array(js), np.vstack(zs)))
    return out


@dataclass
class Evaluations:
    """Per sample: G (n,), H (n, m), reported E[J] (n,); the raw J (n, M), Z (n, M, m)."""

    objectives: np.ndarray
    constraints: np.ndarray
    reported: np.ndarray
    returns: np.ndarray
    costs: np.ndarray
    episodes: int

    @property
    def trajectories(self) -> int:
        """Episodes simulated in all."""
        return int(self.returns.size)


def assemble(results, n: int, episodes: int, temperature: float) -> Evaluations:
    """Put the rows back in order (each index exactly once) and form the estimates."""
    by_index = {}
    for index, js, zs in results:
        if index in by_index:
            raise RuntimeError(f"sample {index} was evaluated twice")
        by_index[index] = (js, zs)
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
    )


def chunks(rows: list, count: int) -> list:
    """Split rows into at most `count` contiguous chunks of near-equal size."""
    count = max(1, min(count, len(rows)))
    size = -(-len(rows) // count)
    return [rows[k : k + size] for k in range(0, len(rows), size)]


_worker = {}

# Episodes per unit of work in `Evaluator.returns` (a row of `evaluate_rows`).
_BLOCK = 50


def _init_worker(env_fn, spec):
    _worker["env"] = env_fn()
    _worker["spec"] = spec


def _run_chunk(rows):
    return evaluate_rows(_worker["env"], _worker["spec"], rows)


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
        """Evaluate the rows of `thetas` (n, D) as the population of `iteration`."""
        rows = self.rows(thetas, seed, iteration)
        return assemble(self._run(rows), len(rows), self.spec.episodes, self.temperature)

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
        for key, js, zs in self._run(rows):
            if key in blocks:
                raise RuntimeError(f"episodes {key} were evaluated twice")
            blocks[key] = (js, zs)
        if len(blocks) != len(rows):
            raise RuntimeError(f"{len(rows) - len(blocks)} blocks of episodes were not evaluated")
        j = np.stack([np.concatenate([blocks[i, s][0] for s in starts]) for i in range(len(thetas))])
        z = np.stack([np.concatenate([blocks[i, s][1] for s in starts]) for i in range(len(thetas))])
        return j, z

    def _run(self, rows: list) -> list:
        if self.num_workers == 1:
            if self._env is None:
                self._env = self.env_fn()
            return evaluate_rows(self._env, self.spec, rows)
        if self._pool is None:
            self._pool = concurrent.futures.ProcessPoolExecutor(
                self.num_workers, initializer=_init_worker, initargs=(self.env_fn, self.spec)
            )
        parts = self._pool.map(_run_chunk, chunks(rows, 4 * self.num_workers))
        return [r for part in parts for r in part]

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

