"""cce.velocity: the Rust episode loop gives the same episodes as env.step, bit for bit,
on the three velocity tasks (Safety-Gymnasium, Python 3.10 only; skipped elsewhere)."""

from pathlib import Path

import numpy as np
import pytest

safety_gymnasium = pytest.importorskip("safety_gymnasium", reason="safety-gymnasium needs Python 3.10")

import cce  # noqa: E402
from cce.evaluate import run_episode  # noqa: E402
from cce.velocity import VelocityEnv  # noqa: E402

LEARNED = Path(__file__).parents[3] / "bench/safety_gymnasium/results-1e7-seeds1-3/halfcheetah/halfcheetah-seed2.json"
TASKS = ["SafetyHalfCheetahVelocity-v1", "SafetyHopperVelocity-v1", "SafetySwimmerVelocity-v1"]


def policies(env, count, std):
    """`count` linear normalised policies with random weights and observation statistics."""
    policy = cce.MlpPolicy.for_env(env, hidden=(), normalize=True)
    rng = np.random.default_rng(len(TASKS) + count)
    size = policy.sizes[0]
    policy.normalizer.update((100, rng.normal(0, 0.5, size), rng.uniform(1, 50, size)))
    return [policy.bind(std * rng.standard_normal(policy.num_params)) for _ in range(count)]


def assert_same(a, b):
    assert len(a.observations) == len(b.observations)
    for x, y in zip(a.observations, b.observations):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    for x, y in zip(a.actions, b.actions):
        assert np.array_equal(x, y)
    assert a.rewards == b.rewards
    assert a.costs == b.costs
    assert a.terminated == b.terminated
    assert [i["x_velocity"] for i in a.infos] == [i["x_velocity"] for i in b.infos]
    assert [i["x_position"] for i in a.infos] == [i["x_position"] for i in b.infos]


@pytest.mark.parametrize("name", TASKS)
def test_the_same_episodes_as_env_step(name):
    env, fast = safety_gymnasium.make(name), VelocityEnv(safety_gymnasium.make(name))
    # std 0.5 saturates the actions and makes Hopper fall; 0.05 keeps it up longer.
    acts = policies(env, 2, 0.5) + policies(env, 2, 0.05)
    lengths, costs = [], []
    for k, act in enumerate(acts):
        a, b = run_episode(env, act, 10 + k), run_episode(fast, act, 10 + k)
        assert_same(a, b)
        lengths.append(len(a.rewards))
        costs.append(sum(a.costs))
    if "Hopper" in name:
        assert any(n < 1000 for n in lengths), "no episode terminated: the test misses the health check"
    else:
        assert all(n == 1000 for n in lengths)
    # A truncated episode (max_steps) and the env's own time limit.
    assert_same(run_episode(env, acts[0], 3, max_steps=17), run_episode(fast, acts[0], 3, max_steps=17))
    # float64 actions (the control cost in float64), also as a strided view.
    wide = lambda obs: np.repeat(acts[0](obs).astype(np.float64), 2)[::2]  # noqa: E731
    assert_same(run_episode(env, wide, 4), run_episode(fast, wide, 4))


def test_costs_are_counted():
    """A policy the benchmark learned runs at the velocity limit and pays the cost at some
    steps: the comparison above is not only on zeros."""
    env, fast = safety_gymnasium.make(TASKS[0]), VelocityEnv(safety_gymnasium.make(TASKS[0]))
    policy, theta = cce.MlpPolicy.load(LEARNED, env.action_space)
    act = policy.bind(theta)
    a, b = run_episode(env, act, 0), run_episode(fast, act, 0)
    assert 0 < sum(a.costs) < len(a.costs)
    assert_same(a, b)


def test_errors():
    env = safety_gymnasium.make(TASKS[2])
    fast = VelocityEnv(env)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        run_episode(fast, lambda obs: np.zeros(3, dtype=np.float32), 0)
    with pytest.raises(ValueError, match="float32 or float64"):
        run_episode(fast, lambda obs: [0.0, 0.0], 0)
    # A policy's own exception reaches the caller unchanged.
    with pytest.raises(ZeroDivisionError):
        run_episode(fast, lambda obs: 1 / 0, 0)
    with pytest.raises(ValueError, match="not one of the velocity tasks"):
        VelocityEnv(safety_gymnasium.make("SafetySwimmerVelocity-v0"))
    import gymnasium

    with pytest.raises(ValueError, match="wrappers"):
        VelocityEnv(gymnasium.wrappers.ClipAction(safety_gymnasium.make(TASKS[2])))
