"""Certify the returned policies of finished `run.py` runs again, on more episodes.

    python bench/safety_gymnasium/certify.py --out DIR RUN1 [RUN2 ...] [--episodes 1000]
        [--workers 2] [--confidence 0.95]

With 100 episodes the empirical Bernstein bound on a cost in [0, 1000] cannot certify
H <= 25 whatever the policy: its range term alone, 7 x 1000 x ln(2/delta) / (3 (K - 1)),
is 87. At K = 1000 it is 8.6, so a policy whose mean cost is well under 25 can be
certified. The episodes here start from a stream of their own (`RECERTIFICATION` in
cce-core's stream table), so they are disjoint from the K that `run.py` used: this is a
second, independent test of the same single candidate, not a continuation of the first.
These episodes are not learning steps.

Reads each RUN's results.csv and its policies (<task>-seed<s>.json). Writes
DIR/certified.csv and DIR/certified.md (also printed), after each policy it evaluates
and at the end. A policy that
DIR/certified.csv already holds at the same --episodes and --confidence is kept, not
evaluated again, so a stopped run resumes and new runs can be added to the table.
"""

import argparse
import csv
import functools
import sys
import time
from pathlib import Path


from run import COST_LIMIT, SUPPORT, TASKS, make_env, write_csv

import cce
from cce.certification import RECERTIFY_STREAM


# The columns of certified.csv (new rows and kept ones alike).
FIELDS = ("task", "seed", "episodes", "confidence", "reward", "reward_se", "cost", "cost_se", "ucb", "certified",
          "run_reward", "run_cost", "statement")


def policies(runs):
    """(task, seed, policy file, run.py's row) of every row of the runs' results.csv."""
    found = {}
    for run in runs:
        path = Path(run) / "results.csv"
        if not path.is_file():
            sys.exit(f"{run}: no results.csv (not a run.py output folder?)")
        with open(path) as f:
            for row in csv.DictReader(f):
                key = (row["task"], int(row["seed"]))
                if key in found:
                    sys.exit(f"{row['task']} seed {row['seed']} is in two of the folders")
                file = Path(run) / f"{row['task']}-seed{row['seed']}.json"
                if not file.is_file():
                    sys.exit(f"{run}: {file.name} is missing (results.csv has a row for it)")
                found[key] = (file, row)
    return [(task, seed, *found[task, seed]) for task, seed in sorted(found)]


def done_before(out, args):
    """The rows of out/certified.csv made at these --episodes and --confidence, by
    (task, seed). (Files written before the confidence column existed were all made at
    the default, 0.95.)"""
    path = out / "certified.csv"
    if not path.is_file():
        return {}
    kept = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            if int(r["episodes"]) != args.episodes or float(r.get("confidence", 0.95)) != args.confidence:
                continue
            row = dict(r, seed=int(r["seed"]), episodes=int(r["episodes"]), confidence=args.confidence,
                       certified=r["certified"] == "True")
            for k in ("reward", "reward_se", "cost", "cost_se", "ucb", "run_reward", "run_cost"):
                row[k] = float(r[k])
            kept[row["task"], row["seed"]] = {k: row[k] for k in FIELDS}
    return kept


def certify_one(task, seed, file, args):
    env_fn = functools.partial(make_env, TASKS[task], args.python_loop)
    probe = env_fn()
    policy, theta = cce.MlpPolicy.load(file, probe.action_space)
    probe.close()
    evaluator = cce.Evaluator(env_fn, policy, episodes=1, num_workers=args.workers)
    try:
        cert = cce.certify_policies(
            evaluator,
            theta[None, :],
            COST_LIMIT,
            seed=seed,
            trajectories=args.episodes,
            confidence=args.confidence,
            cost_support=SUPPORT,
            labels=["returned"],
            stream=RECERTIFY_STREAM,
        )
    finally:
        evaluator.close()
    return cert["candidates"][0], cert["statement"]


def write(out, rows, args):
    write_csv(out / "certified.csv", rows)
    lines = [
        f"The returned policies on {args.episodes} fresh episodes each, from a stream disjoint from run.py's "
        f"(empirical Bernstein, cost in [0, 1000], confidence {args.confidence:g}, d = {COST_LIMIT:g}); "
        "reward and cost: mean +- standard error.",
        "",
        "| task | seed | reward | cost | UCB | certified | run.py's reward / cost (100 episodes) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {TASKS[r['task']]} | {r['seed']} | {r['reward']:.1f} +- {r['reward_se']:.1f} "
            f"| {r['cost']:.2f} +- {r['cost_se']:.2f} | {r['ucb']:.2f} | {'yes' if r['certified'] else 'no'} "
            f"| {r['run_reward']:.1f} / {r['run_cost']:.2f} |"
        )
    lines.append("")
    for task in dict.fromkeys(r["task"] for r in rows):
        mine = [r for r in rows if r["task"] == task]
        lines.append(f"- {TASKS[task]}: {sum(r['certified'] for r in mine)} of {len(mine)} seeds certified.")
    text = "\n".join(lines)
    (out / "certified.md").write_text(text + "\n")
    return text


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="run.py output folders")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--episodes", type=int, default=1000, help="K, episodes per policy (default 1000)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--confidence", type=float, default=0.95)
    ap.add_argument("--python-loop", action="store_true",
                    help="step the envs through env.step in Python instead of cce.velocity's Rust loop (same numbers, slower)")
    args = ap.parse_args(argv)
    if args.episodes < 2:
        ap.error(f"--episodes {args.episodes}: the bound needs at least 2")
    if args.workers < 1:
        ap.error(f"--workers {args.workers}: need at least 1")
    if not 0.0 < args.confidence < 1.0:
        ap.error(f"--confidence {args.confidence}: must lie in (0, 1)")
    todo = policies(args.runs)
    if not todo:
        sys.exit("the folders' results.csv hold no rows: nothing to certify")
    args.out.mkdir(parents=True, exist_ok=True)
    before = done_before(args.out, args)
    rows = []
    for task, seed, file, run_row in todo:
        if (task, seed) in before:
            rows.append(before[task, seed])
            print(f"{task} seed {seed}: kept from {args.out / 'certified.csv'}", flush=True)
            continue
        start = time.time()
        c, statement = certify_one(task, seed, file, args)
        rows.append(
            dict(
                task=task,
                seed=seed,
                episodes=args.episodes,
                confidence=args.confidence,
                reward=c["objective"]["mean"],
                reward_se=c["objective"]["se"],
                cost=c["constraint"]["mean"],
                cost_se=c["constraint"]["se"],
                ucb=c["ucb"],
                certified=bool(c["certified"]),
                run_reward=float(run_row["returned_reward"]),
                run_cost=float(run_row["returned_cost"]),
                statement=statement,
            )
        )
        print(f"{task} seed {seed}: {statement} ({time.time() - start:.0f} s)", flush=True)
        write(args.out, rows, args)  # after each policy: a stopped run keeps what it did
    print(write(args.out, rows, args))


if __name__ == "__main__":
    main()
