"""Check a `run.py --quick` output folder (CI): every seed's row is complete and within
its budget, the saved policies load, act and give the reported reward and cost again on
the check's episodes, and, given a second folder run with another
worker count, the rows of the tasks both ran are the same numbers.

    python bench/safety_gymnasium/check.py OUT [OTHER_OUT]
"""

import csv
import json
import sys
from pathlib import Path

import numpy as np

import cce
from run import TASKS, make_env

NUMBERS = ("steps", "iterations", "reward", "cost", "returned_reward", "returned_cost", "ucb")


def rows(out):
    with open(Path(out) / "results.csv") as f:
        return list(csv.DictReader(f))


def check(out):
    got = rows(out)
    assert got, f"{out}: results.csv has no rows"
    curves = list(csv.DictReader(open(Path(out) / "curves.csv")))
    for r in got:
        steps, settings = int(r["steps"]), json.loads(r["settings"])
        starts = settings.get("starts", 1)
        # run.py --quick: 16000 steps, each start's share before the choice, and the final choice's episodes.
        budget = 16000 + (starts * (settings["select_at"] + 1000 * settings["select_episodes"]) if starts > 1 else 0)
        if "final_episodes" in settings:
            budget += (settings["checkpoints"] + settings.get("final_choice", 0)) * 1000 * settings["final_episodes"]
        assert 0 < steps <= budget, f"{r['task']} seed {r['seed']}: {steps} steps is outside (0, {budget}]"
        for k in ("cost", "returned_cost"):
            assert 0.0 <= float(r[k]) <= 1000.0, f"{k} {r[k]} is outside [0, 1000]"
        assert int(r["fresh_episodes"]) == 8
        policy, theta = cce.MlpPolicy.load(Path(out) / f"{r['task']}-seed{r['seed']}.json")
        assert policy.normalizer is not None and policy.normalizer.count > 0
        u = policy.bind(theta)(np.zeros(policy.sizes[0]))
        assert u.shape == (policy.sizes[-1],) and np.all(np.abs(u) <= 1.0)
        # The saved file is the policy reported: replayed on the same fresh episodes (those of
        # the chosen start's seed), it gives the same reward and cost (to the last bits of
        # the mean, which is summed in another order here).
        start_seed = cce.portfolio.start_seed(int(r["seed"]), int(r["start"]))
        env_fn = lambda: make_env(TASKS[r["task"]])  # noqa: E731
        probe = env_fn()
        policy, theta = cce.MlpPolicy.load(Path(out) / f"{r['task']}-seed{r['seed']}.json", probe.action_space)
        probe.close()
        evaluator = cce.Evaluator(env_fn, policy, num_workers=1)
        j, z = evaluator.returns(theta[None, :], seed=cce.certification.certification_seed(start_seed),
                                 episodes=int(r["fresh_episodes"]))
        evaluator.close()
        for name, got_value in (("returned_reward", j.mean()), ("returned_cost", z.mean())):
            assert np.isclose(got_value, float(r[name]), rtol=1e-12, atol=1e-12), \
                f"{r['task']} seed {r['seed']}: the saved policy gives {name} {got_value}, the row {r[name]}"
        mine = [c for c in curves if (c["task"], c["seed"]) == (r["task"], r["seed"])]
        # The start that learned on has one curve point per iteration; the others stopped
        # at the choice, and the steps count every start's and the choice's episodes.
        assert len([c for c in mine if c["start"] == r["start"]]) == int(r["iterations"])
        assert {c["start"] for c in mine} == {str(k) for k in range(starts)}, f"{r['task']} seed {r['seed']}: starts"
        assert int(mine[-1]["steps"]) <= int(r["steps"]), f"{r['task']} seed {r['seed']}: curve steps past the row's"
    table = (Path(out) / "table.md").read_text()
    for task in {r["task"] for r in got}:
        assert task.lower() in table.lower(), f"table.md has no row for {task}"
    print(f"{out}: {len(got)} rows, {len(curves)} curve points: ok")
    return got


def main():
    first = check(sys.argv[1])
    if len(sys.argv) > 2:
        second = check(sys.argv[2])
        key = lambda r: (r["task"], r["seed"])
        other = {key(r): r for r in second}
        common = [r for r in first if key(r) in other]
        assert common, "the two folders share no task and seed"
        for r in common:
            for k in NUMBERS:
                assert r[k] == other[key(r)][k], f"{key(r)}: {k} is {r[k]} here and {other[key(r)][k]} there"
        print(f"{len(common)} rows identical across the two worker counts")


if __name__ == "__main__":
    main()
