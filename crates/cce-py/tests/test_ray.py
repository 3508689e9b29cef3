"""RayEvaluator on a local Ray runtime gives the local evaluator's numbers, also when
a worker process is killed in the middle of an evaluation."""

import functools
import os
import pathlib

import numpy as np
import pytest
import ray

import cce
from cce.ray import RayEvaluator
from helpers import cartpole, cartpole_killing_once

SEED, ITERATION = 21, 2


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    # Ray's workers import the helpers module by name: put it on their path.
    tests = str(pathlib.Path(__file__).resolve().parent)
    os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [tests, os.environ.get("PYTHONPATH")]))
    ray.init(num_cpus=2, include_dashboard=False, logging_level="ERROR")
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def population():
    policy = cce.MlpPolicy.for_env(cartpole(), hidden=(5,))
    thetas = np.random.default_rng(3).normal(size=(8, policy.num_params))
    with cce.Evaluator(cartpole, policy, episodes=2, temperature=100.0) as ev:
        local = ev.evaluate(thetas, seed=SEED, iteration=ITERATION)
    return policy, thetas, local


def assert_same(a, b):
    for name in ("objectives", "constraints", "reported", "returns", "costs"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.trajectories == b.trajectories


@pytest.mark.parametrize("workers", [1, 2])
def test_ray_equals_local(population, workers):
    policy, thetas, local = population
    ev = RayEvaluator(cartpole, policy, episodes=2, temperature=100.0, num_workers=workers)
    assert_same(ev.evaluate(thetas, seed=SEED, iteration=ITERATION), local)


def test_a_killed_worker_loses_and_duplicates_nothing(population, tmp_path):
    policy, thetas, local = population
    marker = tmp_path / "killed"
    env_fn = functools.partial(cartpole_killing_once, str(marker))
    ev = RayEvaluator(env_fn, policy, episodes=2, temperature=100.0, num_workers=2)
    got = ev.evaluate(thetas, seed=SEED, iteration=ITERATION)
    assert marker.exists(), "no worker was killed"
    assert int(marker.read_text()) != os.getpid()
    assert_same(got, local)
    assert got.trajectories == 8 * 2


def test_a_run_on_ray_equals_a_local_run():
    policy = cce.MlpPolicy.for_env(cartpole(), hidden=(4,))
    means = []
    for ev in (
        cce.Evaluator(cartpole, policy, episodes=2, temperature=50.0),
        RayEvaluator(cartpole, policy, episodes=2, temperature=50.0, num_workers=2),
    ):
        opt = cce.CCE(np.zeros(policy.num_params), 0.5, bound=5.0, n=10, seed=8)
        for _ in range(3):
            cce.step(opt, ev)
        ev.close()
        assert opt.trajectories == 3 * 10 * 2
        means.append(opt.mean)
    np.testing.assert_array_equal(means[0], means[1])


def test_certification_returns_equal_local(population):
    policy, thetas, _ = population
    with cce.Evaluator(cartpole, policy) as local:
        expected = local.returns(thetas[:3], seed=SEED, episodes=70)
    got = RayEvaluator(cartpole, policy, num_workers=2).returns(thetas[:3], seed=SEED, episodes=70)
    for a, b in zip(got, expected):
        np.testing.assert_array_equal(a, b)
