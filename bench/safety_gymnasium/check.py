"""Check a `run.py --quick` output folder (CI): every seed's row is complete and within
its budget, the saved policies load and act, and, given a second folder run with another
worker count, the rows of the tasks both ran are the same numbers.

    python bench/safety_gymnasium/check.py OUT [OTHER_OUT]
"""

import csv
import sys
from pathlib import Path

import numpy as np

import cce

NUMBERS = ("steps", "iterations", "reward", "cost", "returned_reward", "returned_cost", "ucb")


def rows(out):
    with open(Path(out) / "results.csv") as f:
        return list(csv.DictReader(f))


def check(out):
    got = rows(out)
    assert got, f"{out}: results.csv has no rows"
    for r in got:
        steps = int(r["steps"])
        assert 0 < steps <= 16000, f"{r['task']} seed {r['seed']}: {steps} steps is outside (0, 16000]"
        for k in ("cost", "returned_cost"):
            assert 0.0 <= float(r[k]) <= 1000.0, f"{k} {r[k]} is outside [0, 1000]"
        assert int(r["fresh_episodes"]) == 8
        policy, theta = cce.MlpPolicy.load(Path(out) / f"{r['task']}-seed{r['seed']}.json")
        assert policy.normalizer is not None and policy.normalizer.count > 0
        u = policy.bind(theta)(np.zeros(policy.sizes[0]))
        assert u.shape == (policy.sizes[-1],) and np.all(np.abs(u) <= 1.0)
    table = (Path(out) / "table.md").read_text()
    for task in {r["task"] for r in got}:
        assert task.lower() in table.lower(), f"table.md has no row for {task}"
    curves = list(csv.DictReader(open(Path(out) / "curves.csv")))
    assert len(curves) == sum(int(r["iterations"]) for r in got)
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
