"""Issue 15's Python edges: both step APIs, costs without info["cost"], step infos in
the Trajectory, the lazy `cce.envs`, observation normalisation saved with the policy."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import cce
from helpers import cartpole, pendulum

SEED, ITERATION = 5, 2


class SixTuple(gym.Wrapper):
    """Safety-Gymnasium's step API: (obs, reward, cost, terminated, truncated, info),
    the cost taken out of the info."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info)
        cost = info.pop("cost")
        return obs, reward, cost, terminated, truncated, info


class NoCost(gym.Wrapper):
    """Pendulum whose info carries the torque applied but no cost."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {"torque": np.asarray(action).copy()}


def six_tuple_pendulum():
    return SixTuple(pendulum())


def no_cost_pendulum():
    return NoCost(gym.make("Pendulum-v1", max_episode_steps=50))


def population(policy, n=4):
    return np.random.default_rng(1).normal(size=(n, policy.num_params))


def evaluate(env_fn, policy, thetas, **kw):
    with cce.Evaluator(env_fn, policy, episodes=3, temperature=100.0, **kw) as ev:
        return ev.evaluate(thetas, seed=SEED, iteration=ITERATION)


def test_six_tuple_gives_the_numbers_of_the_five_tuple():
    policy = cce.MlpPolicy.for_env(pendulum(), hidden=(4,))
    thetas = population(policy)
    five, six = evaluate(pendulum, policy, thetas), evaluate(six_tuple_pendulum, policy, thetas)
    np.testing.assert_array_equal(five.returns, six.returns)
    np.testing.assert_array_equal(five.costs, six.costs)
    assert five.constraints.min() > 0  # the squared torque: not trivially zero
    assert five.steps == six.steps == 4 * 3 * 50  # truncated at 50 steps


def test_a_step_count_is_the_sum_of_the_episode_lengths():
    policy = cce.MlpPolicy.for_env(cartpole(), hidden=(4,))
    got = evaluate(cartpole, policy, population(policy))
    assert got.steps == int(got.returns.sum())  # CartPole: reward 1 per step


def test_a_cost_function_needs_no_info_cost_and_sees_the_step_infos():
    policy = cce.MlpPolicy.for_env(pendulum(), hidden=(4,))
    thetas = population(policy)

    def torque(tr):  # the cost of helpers.PendulumCost, rebuilt from the infos
        assert len(tr.infos) == len(tr.rewards) and tr.costs == []
        return sum(float(np.sum(np.square(info["torque"]))) for info in tr.infos)

    got = evaluate(no_cost_pendulum, policy, thetas, cost=torque)
    want = evaluate(pendulum, policy, thetas)
    np.testing.assert_allclose(got.costs, want.costs, rtol=1e-12)
    np.testing.assert_array_equal(got.returns, want.returns)


def test_the_default_cost_without_costs_says_what_to_do():
    policy = cce.MlpPolicy.for_env(pendulum(), hidden=(4,))
    with pytest.raises(ValueError, match=r"50 of the episode's 50 steps reported no cost: .*Evaluator\(cost=\.\.\.\)"):
        evaluate(no_cost_pendulum, policy, population(policy))


def test_a_step_of_another_length_is_an_error():
    class Four(gym.Wrapper):
        def step(self, action):
            return self.env.step(action)[:4]

    policy = cce.MlpPolicy.for_env(cartpole(), hidden=(4,))
    with pytest.raises(ValueError, match="env.step returned 4 values"):
        evaluate(lambda: Four(cartpole()), policy, population(policy))


def run_python(code):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)


def test_envs_load_from_import_cce():
    out = run_python("import cce; env = cce.envs.Nav(experiment=2); print(env.observation_space.shape)")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "(4,)"


def test_envs_without_gymnasium_say_what_to_install():
    code = "import sys; sys.modules['gymnasium'] = None\nimport cce\ncce.envs"
    out = run_python(code)
    assert out.returncode != 0
    assert "cce.envs needs gymnasium, which is not installed: pip install 'cce[gym]'" in out.stderr
    assert "has no attribute" in run_python("import cce; cce.nothing").stderr


def test_moments_merge_to_those_of_the_union():
    rng = np.random.default_rng(0)
    parts = [rng.normal(size=(k, 3)) * [1, 10, 0.1] + 5 for k in (1, 7, 40)]
    norm = cce.Normalizer(3)
    for p in parts:
        norm.update(cce.policy.moments(p))
    union = np.vstack(parts)
    assert norm.count == 48
    np.testing.assert_allclose(norm.mean, union.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(norm.std(), union.std(axis=0), rtol=1e-12)


def normalizing_run(workers, iterations=3):
    policy = cce.MlpPolicy.for_env(pendulum(), hidden=(), normalize=True)
    opt = cce.CCE(np.zeros(policy.num_params), 0.5, bound=1e9, n=6, rho=0.5, weights="rank", seed=3)
    with cce.Evaluator(pendulum, policy, episodes=2, num_workers=workers) as ev:
        evs = []
        for _ in range(iterations):
            thetas = opt.ask()
            e = ev.evaluate(thetas, seed=opt.seed, iteration=opt.iteration)
            opt.tell(e.reported, e.constraints)
            evs.append(e)
    return policy, opt, evs


def test_the_normalizer_holds_the_moments_of_every_observation_acted_on():
    policy, _, evs = normalizing_run(1)
    # Pendulum-v1 truncated at 50 steps: 3 iterations x 6 samples x 2 episodes x 50 steps.
    assert policy.normalizer.count == 3 * 6 * 2 * 50 == sum(e.steps for e in evs)
    # Replay iteration 1 by hand: before it the mean is 0 and the std 1, so its actions
    # are those of the plain linear policy; the normalizer after it holds the moments
    # of the observations o_0..o_49 of its 12 episodes.
    after_one, _, _ = normalizing_run(1, iterations=1)
    plain = cce.MlpPolicy.for_env(pendulum(), hidden=())
    opt = cce.CCE(np.zeros(policy.num_params), 0.5, bound=1e9, n=6, rho=0.5, weights="rank", seed=3)
    seen, env = [], pendulum()
    for i, theta in enumerate(opt.ask()):
        for j in range(2):
            tr = cce.run_episode(env, plain.bind(theta), cce.episode_seed(3, 1, i, j))
            seen.extend(tr.observations[:-1])
    seen = np.array(seen, dtype=np.float64)
    assert after_one.normalizer.count == len(seen) == 600
    np.testing.assert_allclose(after_one.normalizer.mean, seen.mean(axis=0), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(after_one.normalizer.std(), seen.std(axis=0), rtol=1e-10)
    # The later iterations merged in more, so the mean moved on.
    assert not np.allclose(after_one.normalizer.mean, policy.normalizer.mean)


def test_a_normalizing_run_is_the_same_for_any_worker_count():
    one, opt1, evs1 = normalizing_run(1)
    two, opt2, evs2 = normalizing_run(2)
    for a, b in zip(evs1, evs2):
        np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(one.normalizer.mean, two.normalizer.mean)
    np.testing.assert_array_equal(one.normalizer.m2, two.normalizer.m2)
    np.testing.assert_array_equal(opt1.mean, opt2.mean)


def test_a_saved_policy_acts_the_same_after_loading(tmp_path):
    policy, opt, _ = normalizing_run(1)
    path = tmp_path / "policy.json"
    policy.save(path, opt.mean)
    loaded, theta = cce.MlpPolicy.load(path, pendulum().action_space)
    np.testing.assert_array_equal(theta, opt.mean)
    obs = np.random.default_rng(2).normal(size=(20, 3))
    a, b = policy.bind(opt.mean), loaded.bind(theta)
    for o in obs:
        np.testing.assert_array_equal(a(o), b(o))
    # and the normalizer matters: without it the actions differ
    plain = cce.MlpPolicy.for_env(pendulum(), hidden=()).bind(opt.mean)
    assert any(not np.array_equal(plain(o), a(o)) for o in obs)


def test_a_normalizing_run_certifies_only_its_final_mean():
    policy, opt, _ = normalizing_run(1)
    assert len(opt.archive) > 0  # there is an archive, and it is left out
    with cce.Evaluator(pendulum, policy, episodes=1) as ev:
        c = cce.certify_run(opt, ev, trajectories=5, cost_support=("interval", 0.0, 200.0))
    assert [x["label"] for x in c["candidates"]] == ["mean"]
    np.testing.assert_array_equal(c["theta"], opt.mean)
    # without normalisation the archive is still certified beside the mean
    plain = cce.MlpPolicy.for_env(pendulum(), hidden=())
    with cce.Evaluator(pendulum, plain, episodes=1) as ev:
        c = cce.certify_run(opt, ev, trajectories=5, cost_support=("interval", 0.0, 200.0))
    assert len(c["candidates"]) == 1 + len(opt.archive)
