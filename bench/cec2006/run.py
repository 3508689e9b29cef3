"""CCE against pycma's ConstrainedFitnessAL on CEC-2006 problems, in one run.

    python bench/cec2006/run.py --out DIR [--seeds 10] [--budgets 5000,20000,50000]
        [--problems g01,g04,...] [--methods cce-diag,cce-full,cce-cma,cce-sep-cma,pycma]

Every method searches the normalised box u in [0, 1]^D, x = lo + u (hi - lo), from
u0 = 0.5 (the box centre) with initial standard deviation 0.3 in u, and sees the same
constraints, the problem's g_j(x) <= 0. The box is kept by each method's own means
(--box native, the default: CCE clips its samples onto it, cce.CCE(lower=0, upper=1);
pycma is given bounds=[0, 1]) or told to every method as 2D more linear constraints
-u <= 0, u - 1 <= 0 (--box constraints). Each run goes up to the largest budget; at each budget B it records the
point it would return had it stopped before the first population that does not fit
in B evaluations: the best feasible point evaluated so far, else the final mean. A run
that stops on its own (pycma's termination criteria, a failed CCE update) returns its
last point for every larger budget; results.csv says why in its column "stopped".
Writes DIR/results.csv (one row per run and budget), DIR/table.md (also printed) and
DIR/errors.png; prints one progress line per finished method and problem to stderr.
See README.md for the methods' settings.
"""

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from problems import PROBLEMS

METHODS = ("cce-diag", "cce-full", "cce-cma", "cce-sep-cma", "pycma")
COVARIANCE = {"cce-diag": "diag", "cce-full": "full", "cce-cma": "cma", "cce-sep-cma": "sep_cma"}
U0, STD0 = 0.5, 0.3
SOLVED_REL = 1e-4
WORST = -1e300  # the objective CCE is told where -f is not finite


def to_x(p, u):
    """Problem coordinates of normalised points u (..., D)."""
    return p.lo + np.asarray(u, dtype=float) * (p.hi - p.lo)


def constraints(p, u, box=True):
    """The constraint vector a method sees: g_j(x), then (if box) -u and u - 1."""
    u = np.asarray(u, dtype=float)
    g = p.g(to_x(p, u))
    return np.concatenate([g, -u, u - 1.0], axis=-1) if box else g


class CceRun:
    """cce.CCE with ask/tell; it maximises, so it is told G = -f."""

    def __init__(self, p, method, seed, settings):
        import cce

        if COVARIANCE[method] in ("cma", "sep_cma"):
            # CMA-ES's default population times --cma-popsize, the better half as elites,
            # c_m = alpha = 1.
            n = settings.cma_popsize * (4 + int(3 * math.log(p.dim)))
            rho, alpha = 0.5, 1.0
        else:
            n, rho, alpha = settings.moment_n, settings.moment_rho, settings.moment_alpha
        self.p, self.box_constraints = p, settings.box == "constraints"
        m = len(constraints(p, np.full(p.dim, U0), self.box_constraints))
        # --box native: every sample is clipped onto [0, 1]^D before it is evaluated,
        # and the update learns from the clipped points.
        box = {} if self.box_constraints else {"lower": 0.0, "upper": 1.0}
        self.opt = cce.CCE(np.full(p.dim, U0), STD0, bound=[0.0] * m, rho=rho, n=n, alpha=alpha,
                           weights="rank", covariance=COVARIANCE[method], seed=seed,
                           variance_floor=settings.variance_floor, **box)
        self.popsize = n
        self.error = ""

    def step(self):
        u = self.opt.ask()
        # CCE needs finite objectives, but f is unbounded outside the box at a few
        # points (g08: -inf at its pole x1 + x2 = 0, nan at x1 = 0). Such points count
        # as the worst; all but x1 = 0 lie outside the box, where they are infeasible
        # and ranked by their violation anyway.
        objective = -self.p.f(to_x(self.p, u))
        objective[~np.isfinite(objective)] = WORST
        try:
            self.opt.tell(objective, constraints(self.p, u, self.box_constraints))
        except ValueError as e:  # the update broke down (e.g. a covariance overflowed)
            self.error = f"tell failed: {e}"

    def stop_reason(self):
        """Why the run stopped ("" while it goes on): a failed update."""
        return self.error

    def returned(self):
        best = self.opt.best_feasible
        return np.array(best["theta"] if best is not None else self.opt.mean)


class PycmaRun:
    """cma.CMAEvolutionStrategy on cma.ConstrainedFitnessAL (an augmented Lagrangian),
    with pycma's default population and stopping rules."""

    def __init__(self, p, method, seed, settings):
        import cma

        self.p = p
        box = settings.box == "constraints"
        # pycma takes seed 0 as "seed from the clock", hence seed + 1.
        # verb_log=0 and logging=0: no log files in ./outcmaes; archives=False: the
        # archives are bookkeeping only and would need the `moarchiving` package.
        # --box native: pycma's own bounds option (its default BoundTransform).
        options = {"seed": seed + 1, "verbose": -9, "verb_log": 0}
        if not box:
            options["bounds"] = [0.0, 1.0]
        self.es = cma.CMAEvolutionStrategy(np.full(p.dim, U0), STD0, options)
        self.fun = cma.ConstrainedFitnessAL(lambda u: float(p.f(to_x(p, u))), lambda u: constraints(p, u, box),
                                            logging=0, archives=False)
        self.popsize = self.es.popsize

    def step(self):
        u = self.es.ask()
        self.es.tell(u, [self.fun(x) for x in u])
        self.fun.update(self.es)

    def stop_reason(self):
        """Why the run stopped ("" while it goes on): pycma's termination criteria."""
        return ", ".join(f"{k}={v}" for k, v in self.es.stop().items())

    def returned(self):
        best = self.fun.best_feas.x
        return np.array(best if best is not None else self.es.result.xfavorite)


def run_one(p, method, seed, budgets, settings):
    """One run up to max(budgets), or until it stops on its own:
    {budget: (returned u, evaluations used, why it stopped before the budget or "")}."""
    opt = (PycmaRun if method == "pycma" else CceRun)(p, method, seed, settings)
    pending, evaluations, out = sorted(budgets), 0, {}
    while pending:
        while pending and (evaluations + opt.popsize > pending[0] or opt.stop_reason()):
            out[pending.pop(0)] = (opt.returned(), evaluations, opt.stop_reason())
        if pending:
            opt.step()
            evaluations += opt.popsize
    return out


def assess(p, u):
    """f, f - f*, feasible (no tolerance), solved and the largest violation at u."""
    f = float(p.f(to_x(p, u)))
    c = constraints(p, u)
    feasible = bool(np.all(c <= 0.0))
    solved = feasible and abs(f - p.f_best) <= SOLVED_REL * abs(p.f_best)
    return f, f - p.f_best, feasible, solved, float(max(0.0, c.max()))


def check_settings(methods, settings):
    """Build each requested CCE method once on g06, so that bad settings (a --moment-n
    too small for --moment-rho, say) fail before any run, with cce's own message."""
    for method in methods:
        if method != "pycma":
            CceRun(PROBLEMS["g06"], method, 0, settings)


def summarise(rows):
    """{(problem, method, budget): (median error, feasible count, solved count)}."""
    cells = {}
    for r in rows:
        cells.setdefault((r["problem"], r["method"], r["budget"]), []).append(r)
    return {key: (float(np.median([r["error"] for r in rs])), sum(r["feasible"] for r in rs),
                  sum(r["solved"] for r in rs))
            for key, rs in cells.items()}


def table(summary, problems, methods, budgets, seeds, box):
    """The markdown table: one row per problem and budget, one column per method."""
    kept = "each method's own means" if box == "native" else "2D constraints"
    lines = [f"Cells: median f - f* of the returned points (feasible, solved) over {seeds} seeds; "
             f"solved = feasible and |f - f*| <= {SOLVED_REL:g} |f*|. The box is kept by {kept} (--box {box}).", "",
             "| problem | f* | evaluations | " + " | ".join(methods) + " |",
             "|---|---|---|" + "---|" * len(methods)]
    for name in problems:
        for b in budgets:
            cells = []
            for m in methods:
                err, feas, solved = summary[(name, m, b)]
                cells.append(f"{err:.3g} ({feas}, {solved})")
            lines.append(f"| {name} | {PROBLEMS[name].f_best:.10g} | {b} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(summary, problems, methods, budgets, seeds, path):
    """Median error against evaluations, one panel per problem, log axes. A median
    <= 1e-15 (or negative: an infeasible point below f*) is drawn at 1e-15; an "x"
    marks budgets where fewer than half the seeds returned a feasible point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    floor = 1e-15
    cols = min(4, len(problems))
    rows = math.ceil(len(problems) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.3 * rows), squeeze=False)
    for ax, name in zip(axes.flat, problems):
        for i, m in enumerate(methods):
            err = np.array([max(summary[(name, m, b)][0], floor) for b in budgets])
            feas = np.array([summary[(name, m, b)][1] for b in budgets])
            color = f"C{i}"
            ax.plot(budgets, err, "-", color=color, label=m)
            ok = 2 * feas >= seeds
            ax.plot(np.array(budgets)[ok], err[ok], "o", color=color)
            ax.plot(np.array(budgets)[~ok], err[~ok], "x", color=color, markersize=9)
        ax.set(xscale="log", yscale="log", title=name, xlabel="evaluations")
        ax.set_xticks(budgets, [str(b) for b in budgets])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_ylabel("median f - f*")
        ax.grid(True, which="both", alpha=0.3)
    for ax in list(axes.flat)[len(problems):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"CEC-2006, {seeds} seeds (x: fewer than half feasible; values <= {floor:g} at {floor:g})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def parse_list(text, kind):
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"empty list of {kind}")
    return items


def budgets_arg(text):
    try:
        budgets = sorted({int(s) for s in parse_list(text, "budgets")})
    except ValueError:
        raise argparse.ArgumentTypeError(f"budgets must be positive integers, got {text!r}")
    if budgets[0] < 1:
        raise argparse.ArgumentTypeError(f"budgets must be positive integers, got {text!r}")
    return budgets


def choices_arg(allowed, kind):
    def parse(text):
        items = parse_list(text, kind)
        bad = [s for s in items if s not in allowed]
        if bad:
            raise argparse.ArgumentTypeError(f"unknown {kind} {', '.join(bad)} (choose from {', '.join(allowed)})")
        return list(dict.fromkeys(items))
    return parse


def positive(cast):
    name = "integer" if cast is int else "number"

    def parse(text):
        try:
            value = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a positive {name}, got {text!r}")
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be a positive {name}, got {text!r}")
        return value
    return parse


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, type=Path, help="output folder (created)")
    ap.add_argument("--seeds", type=positive(int), default=10, help="seeds 0 .. N-1 (default 10)")
    ap.add_argument("--budgets", type=budgets_arg, default=[5000, 20000, 50000],
                    help="evaluation budgets, comma-separated (default 5000,20000,50000)")
    ap.add_argument("--problems", type=choices_arg(sorted(PROBLEMS), "problem"), default=sorted(PROBLEMS),
                    help="comma-separated (default all: " + ",".join(sorted(PROBLEMS)) + ")")
    ap.add_argument("--methods", type=choices_arg(METHODS, "method"), default=list(METHODS),
                    help="comma-separated (default all: " + ",".join(METHODS) + ")")
    ap.add_argument("--moment-n", type=positive(int), default=200,
                    help="population of cce-diag / cce-full (default 200)")
    ap.add_argument("--moment-rho", type=positive(float), default=0.2,
                    help="elite fraction of cce-diag / cce-full (default 0.2)")
    ap.add_argument("--moment-alpha", type=positive(float), default=0.5,
                    help="smoothing of cce-diag / cce-full (default 0.5)")
    ap.add_argument("--cma-popsize", type=positive(int), default=4,
                    help="population of cce-cma / cce-sep-cma, as a multiple of CMA-ES's 4 + 3 ln D (default 4)")
    ap.add_argument("--box", choices=("native", "constraints"), default="native",
                    help="how the box is kept: each method's own means (default) or as 2D constraints for all")
    ap.add_argument("--variance-floor", type=float, default=1e-30,
                    help="variance floor of every CCE method, in u (default 1e-30)")
    args = ap.parse_args(argv)
    if not args.variance_floor >= 0:
        ap.error("--variance-floor must be >= 0")
    if args.moment_rho > 1 or args.moment_alpha > 1:
        ap.error("--moment-rho and --moment-alpha must lie in (0, 1]")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        ap.error(f"cannot create --out {args.out}: {e.strerror}")
    return args


def main(argv=None):
    args = parse_args(argv)
    methods = args.methods
    try:
        check_settings(methods, args)
    except ValueError as e:
        sys.exit(f"error: {e}")
    fields = ["problem", "method", "seed", "budget", "evaluations", "f", "error", "feasible", "solved",
              "max_violation", "stopped", "run_seconds", "u"]
    rows, started = [], time.perf_counter()
    for name in args.problems:
        p = PROBLEMS[name]
        for method in methods:
            t0 = time.perf_counter()
            for seed in range(args.seeds):
                t = time.perf_counter()
                out = run_one(p, method, seed, args.budgets, args)
                seconds = time.perf_counter() - t
                for b, (u, used, stopped) in out.items():
                    f, err, feas, solved, viol = assess(p, u)
                    rows.append(dict(problem=name, method=method, seed=seed, budget=b, evaluations=used, f=f,
                                     error=err, feasible=feas, solved=solved, max_violation=viol, stopped=stopped,
                                     run_seconds=round(seconds, 3), u=" ".join(f"{v:.17g}" for v in u)))
            last = [r for r in rows[-args.seeds * len(args.budgets):] if r["budget"] == args.budgets[-1]]
            early = [r["evaluations"] for r in last if r["stopped"]]
            stops = f"; {len(early)} stopped early (median at {np.median(early):.0f} evaluations)" if early else ""
            print(f"{method} {name}: {args.seeds} seeds in {time.perf_counter() - t0:.1f} s; at {args.budgets[-1]}: "
                  f"median error {np.median([r['error'] for r in last]):.3g}, "
                  f"{sum(r['feasible'] for r in last)} feasible, {sum(r['solved'] for r in last)} solved{stops}",
                  file=sys.stderr, flush=True)
    with open(args.out / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    summary = summarise(rows)
    text = table(summary, args.problems, methods, args.budgets, args.seeds, args.box)
    (args.out / "table.md").write_text(text)
    plot(summary, args.problems, methods, args.budgets, args.seeds, args.out / "errors.png")
    print(text)
    print(f"total {time.perf_counter() - started:.0f} s; wrote {args.out}/results.csv, table.md, errors.png",
          file=sys.stderr)


if __name__ == "__main__":
    main()
