"""cce.portfolio: the choice rules against hand computations, the budget against a hand
count of its steps, and checkpoints that keep the observation statistics of their moment."""

import functools

import gymnasium as gym
import numpy as np
import pytest

import cce
from cce.portfolio import Candidate, Start, choose, search

LENGTH = 5  # every episode of the test env lasts 5 steps


class Flat(gym.Env):
    """Episodes of LENGTH steps with reward `reward` and cost `cost` at every step, whatever
    the action; the observation is drawn from the reset seed (so the statistics move)."""

    observation_space = gym.spaces.Box(-10.0, 10.0, (2,), np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)

    def __init__(self, reward, cost):
        self.reward, self.cost, self.t = reward, cost, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.np_random.normal(size=2), {}

    def step(self, action):
        self.t += 1
        obs = self.np_random.normal(size=2)
        return obs, self.reward, False, self.t >= LENGTH, {"cost": self.cost}


def flat_start(reward, cost, seed, workers=1):
    env_fn = functools.partial(Flat, reward, cost)
    policy = cce.MlpPolicy.for_env(env_fn(), hidden=(), normalize=True)
    opt = cce.CCE(np.zeros(policy.num_params), 0.1, bound=25.0, n=4, rho=0.5, weights="rank", seed=seed)
    return Start(opt, policy, cce.Evaluator(env_fn, policy, episodes=1, num_workers=workers))


class Scripted:
    """An evaluator whose `returns` gives fixed per-episode J and Z for each candidate
    (found by its theta[0]), and records the policy's statistics at each call."""

    def __init__(self, policy, table):
        self.policy, self.table, self.seen = policy, table, []

    def returns(self, thetas, *, seed, episodes):
        j, z = self.table[int(thetas[0, 0])]
        self.seen.append(self.policy.normalizer)
        return np.array([j], float), np.array(z, float).reshape(1, episodes, 1)


def candidates(count):
    return [Candidate(f"c{i}", np.array([float(i)]), normalizer=f"stats {i}") for i in range(count)]


def test_the_final_choice_takes_the_best_objective_whose_cost_bound_is_within():
    policy = cce.MlpPolicy([1, 1], normalize=True)
    own = policy.normalizer
    table = {
        # mean cost 25 is within, but sd = sqrt(200/3), se = sd/2, bound 25 + 3 x 4.08 = 37.2 (the default 3 se) is not
        0: ([100.0] * 4, [15.0, 25.0, 25.0, 35.0]),
        1: ([50.0] * 4, [24.0] * 4),  # bound 24: qualifies, the best of those that do
        2: ([40.0] * 4, [0.0] * 4),
    }
    evaluator = Scripted(policy, table)
    best, summary = choose(candidates(3), policy, evaluator, seed=1, episodes=4, bound=25.0)
    assert best == 1
    assert summary[0]["cost_bound"] == pytest.approx(25.0 + 3.0 * np.sqrt(200.0 / 3.0) / 2.0)
    assert summary[1] == dict(objective=50.0, cost=24.0, cost_bound=24.0)
    # each candidate played under its own statistics; the policy's own are back afterwards
    assert evaluator.seen == ["stats 0", "stats 1", "stats 2"]
    assert policy.normalizer is own


def test_a_wider_margin_passes_over_a_candidate_near_the_bound():
    policy = cce.MlpPolicy([1, 1], normalize=True)
    table = {
        # costs 20 and 26: mean 23, sd sqrt(18), se 3: bound 23 at 0 se (in), 29 at 2 se (out)
        0: ([60.0] * 2, [20.0, 26.0]),
        # costs 18 and 22: mean 20, sd sqrt(8), se 2: bound 24 at 2 se (in), 26 at 3 se (out)
        1: ([55.0] * 2, [18.0, 22.0]),
        2: ([30.0] * 2, [0.0, 0.0]),
    }
    picks = {m: choose(candidates(3), policy, Scripted(policy, table), seed=1, episodes=2, bound=25.0,
                       margin_se=m)[0] for m in (0.0, 2.0, 3.0)}
    assert picks == {0.0: 0, 2.0: 1, 3.0: 2}


def test_with_no_candidate_within_the_smallest_bound_is_returned():
    policy = cce.MlpPolicy([1, 1])
    table = {0: ([9.0, 9.0], [40.0, 40.0]), 1: ([1.0, 1.0], [30.0, 34.0]), 2: ([5.0, 5.0], [31.0, 31.0])}
    # bounds at the default 3 se: 40; 32 + 3 x sqrt(8)/sqrt(2) = 38; 31
    best, summary = choose(candidates(3), policy, Scripted(policy, table), seed=1, episodes=2, bound=25.0)
    assert best == 2
    assert summary[1]["cost_bound"] == pytest.approx(38.0)


def test_the_start_chosen_is_the_best_within_the_bound_and_the_budget_is_counted_step_by_step():
    # Start 1 earns most (10 an episode) but costs 50 > 25; start 2 earns 7.5 at no cost.
    starts = [flat_start(1.0, 0.0, seed=0), flat_start(2.0, 10.0, seed=1), flat_start(1.5, 0.0, seed=2)]
    calls = []
    result = search(
        starts, budget=400, episode_steps=LENGTH, population_steps=4 * LENGTH, bound=25.0,
        select_at=60, select_episodes=2, checkpoints=3, checkpoint_every=40, final_episodes=2,
        on_iteration=lambda k, steps, report, ev: calls.append((k, steps)),
    )
    # By hand: a population is 4 x 5 = 20 steps. Each start learns while its next population
    # fits in 60 more steps: 3 populations, to 60, 120, 180. The choice: 3 x 2 episodes of
    # 5 steps, to 210. The final choice sets aside 3 x 2 x 5 = 30, so the winner learns to
    # 370 at most: 8 populations, to 370. Checkpoints at the first iteration past
    # 370 - 80 = 290 and 370 - 40 = 330: at 290 and 330. Then the 30 set aside: 400.
    assert [s["objective"] for s in result.selection] == [5.0, 10.0, 7.5]
    assert [s["cost"] for s in result.selection] == [0.0, 50.0, 0.0]
    assert result.winner == 2 and result.start is starts[2]
    assert calls == [(0, 20), (0, 40), (0, 60), (1, 80), (1, 100), (1, 120), (2, 140), (2, 160), (2, 180)] + [
        (2, s) for s in range(230, 371, 20)
    ]
    assert result.steps == 400
    assert [c.label for c in result.candidates] == ["mean", "mean at 290 steps", "mean at 330 steps"]
    # Each checkpoint holds the statistics of its moment: every observation acted on
    # (5 an episode, 4 episodes a population) of the winner's populations until then.
    counts = [c.normalizer.count for c in result.candidates]
    assert counts == [11 * 20, 7 * 20, 9 * 20]
    assert result.start.policy.normalizer.count == 11 * 20
    # All candidates earn 7.5 at no cost here, so the first (the final mean) is returned.
    assert result.chosen == 0 and [c["objective"] for c in result.choice] == [7.5] * 3
    result.start.evaluator.close()


def test_marks_passed_at_once_give_one_candidate_and_only_played_episodes_count():
    starts = [flat_start(1.0, 0.0, seed=0), flat_start(2.0, 10.0, seed=1), flat_start(1.5, 0.0, seed=2)]
    result = search(
        starts, budget=400, episode_steps=LENGTH, population_steps=20, bound=25.0,
        select_at=60, select_episodes=2, checkpoints=8, checkpoint_every=20, final_episodes=2,
    )
    # By hand: the choice ends at 210 as above; 8 x 2 x 5 = 80 set aside, so the winner
    # learns to 320 at most: to 230, 250, ..., 310. The marks are 320 - 7 x 20 = 180, 200,
    # ..., 300: 180, 200 and 220 are passed at once at 230, then one at each iteration.
    # Six candidates play 2 episodes of 5 steps: 310 + 60 = 370.
    labels = ["mean"] + [f"mean at {s} steps" for s in (230, 250, 270, 290, 310)]
    assert [c.label for c in result.candidates] == labels
    assert result.steps == 370
    result.start.evaluator.close()


def test_successive_halving_keeps_the_better_half_at_each_rung_and_counts_every_step():
    # Earnings an episode: 5, 10 at cost 50 (out of the bound), 7.5 and 6.
    starts = [flat_start(1.0, 0.0, seed=0), flat_start(2.0, 10.0, seed=1), flat_start(1.5, 0.0, seed=2),
              flat_start(1.2, 0.0, seed=3)]
    calls = []
    result = search(
        starts, budget=600, episode_steps=LENGTH, population_steps=20, bound=25.0,
        select_at=[40, 80], select_episodes=2, checkpoints=1,
        on_iteration=lambda k, steps, report, ev: calls.append((k, steps)),
    )
    # By hand: rung 0, each start 2 populations of 20 steps (to 160), then 4 x 2 episodes
    # of 5 steps (200). Within the bound 7.5 > 6 > 5, so starts 2 and 3 go on (4 // 2 = 2):
    # 2 populations each to the rung at 80 of their own steps (280), 2 x 2 episodes (300).
    # Start 2 earns more and learns on to the budget: 15 populations, to 600.
    assert [(s["start"], s["rung"], s["objective"]) for s in result.selection] == [
        (0, 0, 5.0), (1, 0, 10.0), (2, 0, 7.5), (3, 0, 6.0), (2, 1, 7.5), (3, 1, 6.0)]
    assert result.winner == 2
    assert calls == [(0, 20), (0, 40), (1, 60), (1, 80), (2, 100), (2, 120), (3, 140), (3, 160),
                     (2, 220), (2, 240), (3, 260), (3, 280)] + [(2, s) for s in range(320, 601, 20)]
    assert result.steps == 600
    assert cce.portfolio.selection_steps(4, [40.0, 80.0], 2 * LENGTH) == 300
    result.start.evaluator.close()


def test_with_every_start_above_the_bound_the_cheapest_learns_on():
    starts = [flat_start(2.0, 10.0, seed=0), flat_start(1.0, 6.0, seed=1)]
    result = search(starts, budget=300, episode_steps=LENGTH, population_steps=20, bound=25.0,
                    select_at=40, select_episodes=1, checkpoints=1)
    assert [s["cost"] for s in result.selection] == [50.0, 30.0]
    assert result.winner == 1 and result.chosen == 0 and result.choice == []
    result.start.evaluator.close()


def test_the_search_is_the_same_for_any_worker_count():
    def run(workers):
        starts = [flat_start(1.0, 0.0, seed=3, workers=workers), flat_start(1.5, 0.0, seed=4, workers=workers)]
        result = search(starts, budget=300, episode_steps=LENGTH, population_steps=20, bound=25.0,
                        select_at=60, select_episodes=2, checkpoints=2, checkpoint_every=40, final_episodes=2)
        result.start.evaluator.close()
        return result.returned.theta, result.start.policy.normalizer.mean, result.steps

    one, two = run(1), run(2)
    np.testing.assert_array_equal(one[0], two[0])
    np.testing.assert_array_equal(one[1], two[1])
    assert one[2] == two[2]


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(budget=100, select_at=60), "leave nothing of the budget"),
        (dict(budget=1000, select_at=[40, 20]), "increasing ones, each > 0"),
        (dict(budget=1000, select_at=[]), "must be one step count or increasing ones"),
        (dict(budget=1000, select_at=[[40, 80]]), "must be one step count or increasing ones"),
        (dict(budget=1000, select_at="soon"), "must be one step count or increasing ones"),
        (dict(budget=1000, checkpoints=0), "checkpoints (0) must be at least 1"),
        (dict(budget=1000, checkpoints=2, final_episodes=1), "at least 2"),
        (dict(budget=1000, select_episodes=0), "select_episodes (0)"),
        (dict(budget=1000, margin_se=float("nan")), "margin_se (nan) must be >= 0"),
    ],
)
def test_bad_settings_are_refused_before_any_step(options, message):
    starts = [flat_start(1.0, 0.0, seed=0), flat_start(1.0, 0.0, seed=1)]
    options = dict(dict(episode_steps=LENGTH, population_steps=20, bound=25.0, select_at=40), **options)
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        search(starts, **options)
    assert all(s.opt.iteration == 1 for s in starts)
    for s in starts:
        s.evaluator.close()
