"""How soon a start leaves a plateau: per initial std, the share of starts whose population
mean reward has passed a threshold by so many of their own steps (default: Hopper, 1250,
the standing gait being 1000-1150).

    python escape.py [--task hopper] [--threshold 1250] [FOLDER ...]

It reads every `curves.csv` under the folders (default: this directory's `results-1e7*`).
A start counts at a mark if it ran to it, or stopped within one iteration of it (the
portfolio stops a start when its next population would overrun its budget), or had passed
by then. Starts met twice (the same seed, start and first iteration, as in portfolios that
share their first starts) count once, with their longest curve.
"""

import argparse
import csv
import glob
import os
from collections import defaultdict

MARKS = [5e5, 7.5e5, 1e6, 1.5e6, 2e6, 3e6]
BIG_STEP = 1e5  # a jump in the steps column this large is other starts' learning, not this one's


def starts(paths, task):
    """{(seed, start, first reward, first max_std): (initial std, [(steps of this start,
    population reward)], its longest iteration)}, a start met in several files once, with
    its longest curve."""
    found = {}
    for path in paths:
        rows = defaultdict(list)
        with open(path) as f:
            for r in csv.DictReader(f):
                if r["task"] == task:
                    rows[(r["seed"], r.get("start", "0"))].append(r)
        for (seed, k), rs in rows.items():
            # The first iteration's own steps are not in the file (the column counts the
            # run's steps); it is taken to be as long as the second.
            steps = [int(r["steps"]) for r in rs]
            own, curve = (steps[1] - steps[0]) if len(steps) > 1 else steps[0], []
            longest = own
            for i, r in enumerate(rs):
                if i and steps[i] - steps[i - 1] < BIG_STEP:
                    own += steps[i] - steps[i - 1]
                    longest = max(longest, steps[i] - steps[i - 1])
                curve.append((own, float(r["population_reward"])))
            key = (seed, k, rs[0]["population_reward"], rs[0]["max_std"])
            if key not in found or len(found[key][1]) < len(curve):
                found[key] = (float(rs[0]["max_std"]), curve, longest)
    return found


def width(std):
    """The initial std a start was given, from its first iteration's largest std."""
    return min([0.03, 0.1, 0.3, 0.5, 0.6, 1.0, 2.0], key=lambda s: abs(s - std))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="hopper")
    ap.add_argument("--threshold", type=float, default=1250.0)
    ap.add_argument("folders", nargs="*")
    args = ap.parse_args()
    here = os.path.dirname(os.path.abspath(__file__))
    folders = args.folders or sorted(glob.glob(os.path.join(here, "results-1e7*")))
    paths = [p for d in folders for p in glob.glob(os.path.join(d, "**", "curves.csv"), recursive=True)]
    if not paths:
        raise SystemExit(f"no curves.csv under {folders}")
    by_width = defaultdict(list)
    for std, curve, longest in starts(paths, args.task).values():
        passed = next((s for s, reward in curve if reward > args.threshold), None)
        by_width[width(std)].append((curve[-1][0] + longest, passed))
    print(f"{args.task}: starts whose population mean reward passed {args.threshold:g}, by their own steps")
    print("| initial std | " + " | ".join(f"by {m:.3g}" for m in MARKS) + " |")
    print("|---" * (len(MARKS) + 1) + "|")
    for w, runs in sorted(by_width.items()):
        cells = []
        for m in MARKS:
            seen = [p for length, p in runs if length >= m or (p is not None and p <= m)]
            cells.append(f"{sum(p is not None and p <= m for p in seen)}/{len(seen)}")
        print(f"| {w:g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
