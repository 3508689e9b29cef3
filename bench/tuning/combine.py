"""Rank the cells of several `cce sweep` folders that share one grid: a cell's score over
the tasks is its worst certified count, then its total certified count, then its mean
E[J] relative to the best cell's on each task. Usage: python3 combine.py DIR [--top K]
(DIR holds one sweep folder per task, as bench/tuning/sweep.sh writes them)."""
import csv
import sys
from pathlib import Path

FIXED = {"seeds", "certified", "objective_mean", "objective_sd", "objective_min", "constraint_mean",
         "max_ucb", "learning_trajectories", "wall_seconds", "folder"}


def main():
    root = Path(sys.argv[1])
    top = int(sys.argv[sys.argv.index("--top") + 1]) if "--top" in sys.argv else 15
    tasks = {}
    for f in sorted(root.glob("*/sweep.csv")):
        with open(f) as fh:
            tasks[f.parent.name] = list(csv.DictReader(fh))
    keys = [k for k in next(iter(tasks.values()))[0] if k not in FIXED]
    cells = {}
    for task, rows in tasks.items():
        best = max(float(r["objective_mean"]) for r in rows)
        for r in rows:
            cell = tuple(r[k] for k in keys)
            cells.setdefault(cell, {})[task] = (int(r["certified"]), int(r["seeds"]),
                                                float(r["objective_mean"]), float(r["objective_mean"]) / best)
    complete = {c: v for c, v in cells.items() if len(v) == len(tasks)}
    ranked = sorted(complete.items(), key=lambda cv: (-min(x[0] for x in cv[1].values()),
                                                       -sum(x[0] for x in cv[1].values()),
                                                       -sum(x[3] for x in cv[1].values())))
    names = list(tasks)
    print("| " + " | ".join(keys) + " | worst certified | certified | mean E[J] / best | "
          + " | ".join(names) + " |")
    print("|" + "---|" * (len(keys) + 3 + len(names)))
    for cell, v in ranked[:top]:
        per = [f"{v[t][2]:.1f} ({v[t][0]}/{v[t][1]})" for t in names]
        rel = sum(x[3] for x in v.values()) / len(v)
        print(f"| {' | '.join(cell)} | {min(x[0] for x in v.values())} | {sum(x[0] for x in v.values())}"
              f"/{sum(x[1] for x in v.values())} | {rel:.3f} | " + " | ".join(per) + " |")


if __name__ == "__main__":
    main()
