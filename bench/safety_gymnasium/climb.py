"""Is the start that learns on still climbing when the budget ends? Per seed, the winner's
population mean reward (over its iterations in a window of learning steps) just after
the choice, 1e6 steps before the end, and at the end.

    python climb.py [--task hopper] FOLDER [FOLDER ...]

Reads each folder's `results.csv` (which start learned on) and `curves.csv` (each start's
curve in its own learning steps, as `escape.py` reads it). A window is 2.5e5 steps wide. With one
start, "after the choice" is the start of learning.
Then a bound on what a restart rule (a fresh start when the winner stalls) could add:
the mean returned reward if every seed that returned less than `--standing` (a policy
that stands) returned instead the mean of the others.
"""

import argparse
import csv
import json
import os

import numpy as np

from escape import starts

# run.py's task names (not imported: run.py needs safety-gymnasium, this reads CSV files only)
TASKS = ("halfcheetah", "hopper", "swimmer")

WINDOW = 2.5e5


def mean_in(curve, lo, hi):
    r = [reward for steps, reward in curve if lo <= steps < hi]
    return float(np.mean(r)) if r else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="hopper")
    ap.add_argument("--standing", type=float, default=None,
                    help="a returned reward below this stands (default: 1300 on Hopper, no bound on other tasks)")
    ap.add_argument("folders", nargs="+")
    args = ap.parse_args()
    if args.standing is None and args.task == "hopper":
        args.standing = 1300.0
    print(f"{args.task}: the winner's population mean reward over {WINDOW:g} steps")
    print("| folder | seed | start | after the choice | 1e6 before the end | at the end | gain in the last 1e6 | returned |")
    print("|---|---|---|---|---|---|---|---|")
    gains, returned = [], []
    for folder in args.folders:
        try:
            with open(os.path.join(folder, "results.csv")) as f:
                results = {int(r["seed"]): r for r in csv.DictReader(f) if r["task"] == args.task}
            # each start's curve in its own steps (escape.py's reading of curves.csv)
            found = starts([os.path.join(folder, "curves.csv")], args.task)
            curves = {(int(seed), int(k)): curve for (seed, k, _, _), (_, curve, _) in found.items()}
        except OSError as e:
            raise SystemExit(f"{folder}: {e.strerror} ({e.filename}); give run.py output folders")
        # a folder is labelled by its name, results-1e7-NAME/TASK/ (this directory's layout) by NAME
        path = os.path.abspath(folder)
        label = os.path.basename(path)
        if label in TASKS:
            label = os.path.basename(os.path.dirname(path)).removeprefix("results-1e7-")
        for seed, row in sorted(results.items()):
            winner = int(row.get("start") or 0)
            curve = curves.get((seed, winner))
            if not curve:
                raise SystemExit(f"{folder}: curves.csv has no rows for {args.task} seed {seed} start {winner}")
            # The choice: the winner's first iteration past --select-at (its last rung) of its own steps.
            select_at = json.loads(row.get("settings") or "{}").get("select_at", 0.0)
            select_at = select_at[-1] if isinstance(select_at, list) else select_at
            choice = next((steps for steps, _ in curve if steps >= select_at), curve[-1][0])
            end = curve[-1][0]
            cells = [mean_in(curve, choice, choice + WINDOW), mean_in(curve, end - 1e6 - WINDOW, end - 1e6),
                     mean_in(curve, end - WINDOW, end + 1)]
            gains.append(cells[2] - cells[1])
            returned.append(float(row["returned_reward"]))
            print(f"| {label} | {seed} "
                  f"| {winner} | " + " | ".join(f"{c:.0f}" for c in cells)
                  + f" | {gains[-1]:+.0f} | {float(row['returned_reward']):.0f} |")
    if not gains:
        raise SystemExit(f"no {args.task} rows in {', '.join(args.folders)}")
    g = np.array(gains)
    print(f"\ngain in the last 1e6 steps: mean {g.mean():+.0f}, median {np.median(g):+.0f}, "
          f"{int(np.sum(g > 0))}/{len(g)} positive")
    if args.standing is None:
        return
    r = np.array(returned)
    moving = r[r >= args.standing]
    if not moving.size:
        print(f"returned: mean {r.mean():.1f} over {len(r)} seeds, every one below {args.standing:g}")
        return
    print(f"returned: mean {r.mean():.1f} over {len(r)} seeds; {len(r) - len(moving)} below {args.standing:g}; "
          f"with those at the others' mean ({moving.mean():.1f}): {np.where(r < args.standing, moving.mean(), r).mean():.1f}")


if __name__ == "__main__":
    main()
