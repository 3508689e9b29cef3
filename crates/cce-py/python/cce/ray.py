"""Evaluate populations on Ray: `RayEvaluator(env_fn, policy, num_workers=...)`.

The population is cut into chunks, each a Ray task that builds its own env and runs
`evaluate_rows`, exactly the code and the seeds of the local `Evaluator`, so the
results are identical. A task whose worker process dies is retried by Ray
(`max_retries`); results are assembled by sample index, each exactly once, so no
evaluation is lost or counted twice. Errors raised by the env or the policy are not
retried: they surface as exceptions. Needs `pip install cce[ray]`; call `ray.init()`
first to choose the cluster (otherwise Ray starts a local one).
"""

from __future__ import annotations

from typing import Callable, Optional

import ray

from .evaluate import Evaluator, chunks, evaluate_rows


def _run_task(env_fn, spec, rows, observe):
    env = env_fn()
    try:
        return evaluate_rows(env, spec, rows, observe)
    finally:
        env.close()


class RayEvaluator(Evaluator):
    """`RayEvaluator(env_fn, policy, episodes=10, objective=None, cost=None,
    temperature=1.0, max_steps=None, num_workers=None, max_retries=3)`.

    num_workers: how many tasks to aim for at once (the population is split into
    4 * num_workers chunks); default: the cluster's CPUs. Same `evaluate` as
    `Evaluator`.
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
        num_workers: Optional[int] = None,
        max_retries: int = 3,
    ):
        super().__init__(
            env_fn,
            policy,
            episodes=episodes,
            objective=objective,
            cost=cost,
            temperature=temperature,
            max_steps=max_steps,
        )
        self.num_workers = None if num_workers is None else int(num_workers)
        if self.num_workers is not None and self.num_workers < 1:
            raise ValueError(f"num_workers ({num_workers}) must be at least 1")
        if int(max_retries) < 0:
            raise ValueError(f"max_retries ({max_retries}) must be >= 0")
        self._task = ray.remote(num_cpus=1, max_retries=int(max_retries), retry_exceptions=False)(_run_task)
        self._refs = None

    def _run(self, rows: list, observe: bool = False) -> list:
        if self._refs is None:
            self._refs = ray.put(self.env_fn)
        workers = self.num_workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        # The spec is put anew each time: a normalizing policy changes between iterations.
        spec_ref = ray.put(self.spec)
        tasks = [self._task.remote(self._refs, spec_ref, part, observe) for part in chunks(rows, 4 * workers)]
        return [r for part in ray.get(tasks) for r in part]

    def close(self) -> None:
        self._refs = None
