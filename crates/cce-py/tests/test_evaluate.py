"""Local evaluation on Gymnasium envs equals stepping the env by hand, whatever the
worker count."""

import gymnasium as gym
import numpy as np
import pytest

import cce
from helpers import cartpole, pendulum

SEED, ITERATION, EPISODES = 11, 3, 3


def hand_mlp(theta, sizes, obs):
    """The layout, written out: per layer W (out x in) row-major, then b; tanh."""
    h, at = np.asarray(obs, dtype=np.float64), 0
    for n_in, n_out in zip(sizes[:-1], sizes[1:]):
        w = np.array([[theta[at + r * n_in + c] for c in range(n_in)] for r in range(n_out)])
        at += n_in * n_out
        b = np.array(theta[at : at + n_out])
        at += n_out
        h = np.tanh(w @ h + b)
    assert at == len(theta)
    return h


def by_hand(env_fn, sizes, to_env_action, thetas, temperature):
    env = env_fn()
    g, h, j_mean = [], [], []
    for i, theta in enumerate(thetas):
        js, zs = [], []
        for j in range(EPISODES):
            obs, _ = env.reset(seed=cce.episode_seed(SEED, ITERATION, i, j))
            ret = cost = 0.0
            done = False
            while not done:
                obs, r, terminated, truncated, info = env.step(to_env_action(hand_mlp(theta, sizes, obs)))
                ret += r
                cost += info["cost"]
                done = terminated or truncated
            js.append(ret)
            zs.append(cost)
        g.append(np.mean(np.exp(np.array(js) / temperature)))
        h.append(np.mean(zs))
        j_mean.append(np.mean(js))
    return np.array(g), np.array(h), np.array(j_mean)


@pytest.mark.parametrize(
    "env_fn, hidden, to_env_action, temperature",
    [
        (cartpole, (5,), lambda u: int(np.argmax(u)), 100.0),
        (pendulum, (4, 3), lambda u: (2.0 * u).astype(np.float32), 1000.0),
    ],
)
def test_evaluation_equals_stepping_by_hand(env_fn, hidden, to_env_action, temperature):
    policy = cce.MlpPolicy.for_env(env_fn(), hidden=hidden)
    thetas = np.random.default_rng(0).normal(size=(5, policy.num_params))
    with cce.Evaluator(env_fn, policy, episodes=EPISODES, temperature=temperature) as ev:
        got = ev.evaluate(thetas, seed=SEED, iteration=ITERATION)
    g, h, j = by_hand(env_fn, policy.sizes, to_env_action, thetas, temperature)
    np.testing.assert_allclose(got.objectives, g, rtol=1e-12)
    np.testing.assert_allclose(got.constraints[:, 0], h, rtol=1e-12)
    np.testing.assert_allclose(got.reported, j, rtol=1e-12)
    assert got.returns.shape == (5, EPISODES) and got.trajectories == 5 * EPISODES
    assert len(set(got.reported)) > 1, "the policies behave differently"


def test_worker_count_does_not_change_the_numbers():
    policy = cce.MlpPolicy.for_env(cartpole(), hidden=(5,))
    thetas = np.random.default_rng(1).normal(size=(7, policy.num_params))
    results = []
    for workers in (1, 2, 3):
        with cce.Evaluator(cartpole, policy, episodes=2, num_workers=workers, temperature=100.0) as ev:
            results.append(ev.evaluate(thetas, seed=SEED, iteration=ITERATION))
    for other in results[1:]:
        np.testing.assert_array_equal(other.returns, results[0].returns)
        np.testing.assert_array_equal(other.costs, results[0].costs)


def test_custom_functionals_and_several_costs():
    policy = cce.MlpPolicy.for_env(cartpole(), hidden=(5,))
    thetas = np.random.default_rng(2).normal(size=(4, policy.num_params))
    with cce.Evaluator(
        cartpole,
        policy,
        episodes=2,
        objective=lambda tr: len(tr.rewards) / 10.0,
        cost=lambda tr: (max(tr.costs), float(tr.terminated)),
    ) as ev:
        got = ev.evaluate(thetas, seed=SEED, iteration=1)
    with cce.Evaluator(cartpole, policy, episodes=2) as ev:
        plain = ev.evaluate(thetas, seed=SEED, iteration=1)
    np.testing.assert_allclose(got.reported, plain.reported / 10.0, rtol=1e-14)  # CartPole pays 1 per step
    assert got.constraints.shape == (4, 2)
    assert set(np.unique(got.costs)) <= {0.0, 1.0}
    opt = cce.CCE(np.zeros(policy.num_params), 1.0, bound=[0.5, 0.5], n=4)
    opt.tell(got.objectives, got.constraints, reported=got.reported, trajectories=got.episodes)
    assert opt.trajectories == 8


def test_to_action():
    box = gym.spaces.Box(low=np.array([-2.0, 0.0]), high=np.array([2.0, 1.0]), dtype=np.float64)
    np.testing.assert_array_equal(cce.to_action(box, np.array([-1.0, 1.0])), [-2.0, 1.0])
    np.testing.assert_array_equal(cce.to_action(box, np.array([0.0, 0.0])), [0.0, 0.5])
    assert cce.to_action(gym.spaces.Discrete(3, start=1), np.array([0.1, 0.9, -0.2])) == 2


def test_bad_inputs():
    policy = cce.MlpPolicy([4, 2])
    assert policy.num_params == 10
    with pytest.raises(ValueError, match=r"theta has shape \(3,\), expected \(10,\)"):
        policy.bind(np.zeros(3))
    with pytest.raises(ValueError, match="sizes"):
        cce.MlpPolicy([4])
    ev = cce.Evaluator(cartpole, cce.MlpPolicy.for_env(cartpole(), hidden=(5,)))
    with pytest.raises(ValueError, match="the policy has 37 parameters but thetas have 3 columns"):
        ev.evaluate(np.zeros((2, 3)), seed=0, iteration=1)
    with pytest.raises(ValueError, match="expected \\(n, D\\)"):
        ev.evaluate(np.zeros(37), seed=0, iteration=1)
    no_cost = cce.Evaluator(lambda: gym.make("CartPole-v1"), cce.MlpPolicy([4, 2], gym.spaces.Discrete(2)))
    with pytest.raises(ValueError, match="steps reported no cost"):
        no_cost.evaluate(np.zeros((1, 10)), seed=0, iteration=1)
    with pytest.raises(ValueError, match="episodes"):
        cce.Evaluator(cartpole, policy, episodes=0)


@pytest.mark.parametrize("n,count", [(20, 8), (20, 7), (3, 8), (1, 1), (17, 4), (100, 8)])
def test_chunks_cover_the_rows_in_order_with_sizes_one_apart(n, count):
    from cce.evaluate import chunks

    parts = chunks(list(range(n)), count)
    assert [r for part in parts for r in part] == list(range(n))
    assert len(parts) == min(n, count)
    sizes = [len(p) for p in parts]
    assert max(sizes) - min(sizes) <= 1
    if (n, count) == (20, 8):
        assert sizes == [3, 3, 3, 3, 2, 2, 2, 2]
