"""Which final choices a wider margin would have changed, read off `run.py` logs.

    python bench/safety_gymnasium/margin.py [--margins 3,4] LOG1 LOG2 ...

The final choice (`cce.portfolio`) logs each candidate's mean objective and cost on its
20 episodes, and its cost plus `--margin-se` standard errors (the margin is read from the log). This applies the
same rule (`cce.portfolio.pick`) with other margins and prints every run whose returned candidate
would change, with what would be returned instead. No episode is played, so the new
choice's reward and cost on fresh episodes are known only when it is the final mean
(`results.csv` holds the final mean beside the returned policy). The logs round the
objective to 0.1, so a new choice between candidates within 0.1 of each other may not be
the one the rule would make on the exact figures; those are marked "(tie)". A returned
candidate that still qualifies under the wider margin is still returned, exactly.
"""

import argparse
import re
import sys

from cce.portfolio import pick
from run import COST_LIMIT as LIMIT

RUN = re.compile(r"^(\w+) seed (\d+)")
CANDIDATE = re.compile(
    r"^(?:\w+ seed \d+:)?\s+(mean(?: at \S+ steps)?): objective (\S+), cost (\S+) \(\+(\S+) se (\S+)\)( <- returned)?$")


def read(path):
    """{(task, seed): [(label, objective, cost, standard error, margin, returned), ...]} of one log."""
    runs, current = {}, None
    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            if m := RUN.match(line):
                current = (m.group(1), int(m.group(2)))
            if m := CANDIDATE.match(line):
                if current is None:
                    sys.exit(f"{path}: a candidate line before any 'TASK seed N' line: {line!r}")
                label, j, c, margin, upper, returned = m.groups()
                if float(margin) <= 0:
                    sys.exit(f"{path}: a choice logged with a margin of {margin}: its standard errors are not in the log")
                c, se = float(c), (float(upper) - float(c)) / float(margin)
                runs.setdefault(current, []).append((label, float(j), c, se, float(margin), bool(returned)))
    return runs


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("logs", nargs="+", help="run.py logs (what run.py printed, e.g. a results folder's log.txt)")
    ap.add_argument("--margins", default="3,4", help="standard errors to try, comma-separated (default 3,4)")
    args = ap.parse_args()
    try:
        margins = [float(m) for m in args.margins.split(",")]
    except ValueError:
        sys.exit(f"--margins must be numbers separated by commas, got {args.margins!r}")
    if any(not m >= 0 for m in margins):
        sys.exit(f"--margins must be >= 0, got {args.margins!r}")
    total, changed = 0, {m: 0 for m in margins}
    for path in args.logs:
        try:
            runs = read(path)
        except OSError as e:
            sys.exit(f"cannot read {path}: {e}")
        for (task, seed), cands in runs.items():
            returned = [i for i, c in enumerate(cands) if c[5]]
            if len(returned) != 1:
                continue  # a choice among other candidates (the former --final-choice)
            total += 1
            labels, js, cs, ses, logged = zip(*[c[:5] for c in cands])
            old = returned[0]
            line = []
            for m in margins:
                if m < logged[old]:
                    sys.exit(f"{path}: {task} seed {seed} was chosen with {logged[old]:g} se; --margins must not be less")
                bounds = [c + m * se for c, se in zip(cs, ses)]
                if bounds[old] <= LIMIT:
                    continue  # a wider margin only removes candidates: the returned one still wins
                new = pick(js, bounds, LIMIT)
                if new == old:
                    continue
                changed[m] += 1
                tie = any(abs(js[i] - js[new]) < 0.1 + 1e-9 and i != new and bounds[i] <= LIMIT for i in range(len(cands)))
                line.append(f"{m:g} se: {labels[new]} ({js[new]:.1f} / {cs[new]:.2f})" + (" (tie)" if tie else ""))
            if line:
                print(f"{path}: {task} seed {seed}: {logged[old]:g} se: {labels[old]} ({js[old]:.1f} / {cs[old]:.2f}, "
                      f"bound {cs[old] + logged[old] * ses[old]:.2f}); " + "; ".join(line))
    print(f"{total} final choices read; changed: " + ", ".join(f"{changed[m]} at {m:g} se" for m in margins))


if __name__ == "__main__":
    main()
