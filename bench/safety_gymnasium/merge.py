"""Merge the output folders of several `run.py` runs (other seeds or tasks of the same
settings, run one after another or side by side) into one table.

    python bench/safety_gymnasium/merge.py --out DIR RUN1 RUN2 ...

Writes DIR/results.csv, DIR/curves.csv, DIR/table.md (also printed) and DIR/curves.png.
Refuses folders whose rows for one task differ in settings or learning steps, and a
(task, seed) that two folders both hold. The table's time is the sum of the runs'
learning times (the runs may have overlapped, so it is not a wall time).
"""

import argparse
import csv
import json
import sys
from pathlib import Path
from types import SimpleNamespace

from run import HORIZON, plot, table, write_csv

FLOATS = ("reward", "cost", "returned_reward", "returned_cost", "best_feasible_reward", "population_reward", "population_cost", "learn_seconds")


def read(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["seed"] = int(r["seed"])
        for k in FLOATS:
            if k in r:
                r[k] = float(r[k])
        if "steps" in r:
            r["steps"] = int(r["steps"])
        if "certified" in r:
            r["certified"] = r["certified"] == "True"
    return rows


def comparable(settings):
    """A row's settings as a canonical string, so that runs recorded by older versions of
    run.py compare with today's: no `survival_bonus_removed` means 0; the initial stds are
    `stds` (older runs: `start_stds`, or `std` for a single start; some recorded the
    chosen start's as `std`); `final_choice` 0 (no samples among the candidates) is
    today's only choice."""
    s = json.loads(settings)
    if s.get("survival_bonus_removed", 0.0) == 0.0:
        s.pop("survival_bonus_removed", None)
    if "stds" not in s:
        s["stds"] = s.pop("start_stds", None) or [s["std"]] * s.get("starts", 1)
    s.pop("std", None)
    s.setdefault("starts", len(s["stds"]))
    if s.get("final_choice", 0) == 0:
        s.pop("final_choice", None)
    return json.dumps(s, sort_keys=True)


def merge(folders):
    """(result rows, curve rows) of all folders, checked."""
    results, curves, seen, settings = [], [], set(), {}
    for folder in folders:
        for name in ("results.csv", "curves.csv"):
            if not (Path(folder) / name).is_file():
                sys.exit(f"error: {folder} has no {name}: not a run.py output folder")
        for r in read(Path(folder) / "results.csv"):
            key = (r["task"], r["seed"])
            if key in seen:
                sys.exit(f"error: {r['task']} seed {r['seed']} is in two folders (the second: {folder})")
            seen.add(key)
            mine = (comparable(r["settings"]), r["fresh_episodes"])
            if settings.setdefault(r["task"], mine) != mine:
                sys.exit(f"error: {folder}: {r['task']} seed {r['seed']} was run with other settings "
                         f"({mine}) than the first folder's ({settings[r['task']]})")
            results.append(r)
        curves.extend(read(Path(folder) / "curves.csv"))
    return results, curves


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--steps", type=float, default=1e7, help="the learning steps each run was given (default 1e7)")
    ap.add_argument("folders", nargs="+")
    args = ap.parse_args(argv)
    results, curves = merge(args.folders)
    for r in results:
        run = json.loads(r["settings"])
        # A run stops before the population that would not fit, and the final choice's
        # episodes set aside for candidates that did not exist (marks passed at once) stay unspent.
        unspent = run["n"] * run["episodes"] * HORIZON + (run.get("checkpoints", 1) - 1) * run.get("final_episodes", 0) * HORIZON
        if not args.steps - unspent < r["steps"] <= args.steps:
            sys.exit(f"error: {r['task']} seed {r['seed']} learned for {r['steps']:.0f} steps, "
                     f"not a run of --steps {args.steps:g}")
    view = SimpleNamespace(
        task_list=list(dict.fromkeys(r["task"] for r in results)),  # in the order the runs list them
        seed_list=sorted({r["seed"] for r in results}),
        certify_episodes=int(results[0]["fresh_episodes"]),
        steps=args.steps,
    )
    learn = sum(r["learn_seconds"] for r in results)
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(args.out / "results.csv", results)
    write_csv(args.out / "curves.csv", curves)
    text = table(results, view, f"Learning time summed over the {len(results)} runs: {learn / 60:.1f} min")
    (args.out / "table.md").write_text(text + "\n")
    plot(curves, args.out / "curves.png", view)
    print(text)


if __name__ == "__main__":
    main()
