"""CCE on Safety-Gymnasium's velocity tasks, beside OmniSafe's published CPO and PPO-Lagrangian.

    python bench/safety_gymnasium/run.py --out DIR [--tasks halfcheetah,hopper,swimmer]
        [--seeds 5] [--steps 10000000] [--workers 2] [--ray] [--quick]

Per task and seed: a linear policy u = tanh(W (o - mean) / std + b) with running
observation normalisation (ARS V2), searched by `cce.CCE` (ask/tell) with M episodes of
1000 steps per sample; the constraint is the mean episode cost H <= 25 (OmniSafe's cost
limit). Every simulated step of learning counts against `--steps`: a run stops before
the first population that would not fit. The returned policy is then chosen and
certified as the nav runs are (`cce.certify_run`: the final mean and the archive,
re-evaluated on K fresh episodes, cost support [0, 1000]); those episodes are not
learning steps and are reported apart. Writes DIR/results.csv, DIR/curves.csv, DIR/table.md (also printed),
DIR/curves.png and DIR/<task>-seed<s>.json (the returned policy and its normaliser).
`--starts K` spends the budget as a portfolio of K independent starts, of which the
best after `--select-at` steps each learns on (`run_one`).
The episodes run in Rust (`cce.velocity`, the same episodes as `env.step` bit for bit;
`--python-loop` steps through `env.step` instead). Needs Python 3.10 with `pip install "./crates/cce-py[safety]"` (see README.md).
"""

import argparse
import csv
import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

try:
    import safety_gymnasium
except ImportError as e:  # pragma: no cover - depends on the interpreter
    sys.exit(
        f"safety-gymnasium is not importable ({e}). It needs Python 3.10: "
        '`python3.10 -m venv V && V/bin/pip install "./crates/cce-py[safety]"`'
    )

import cce
from cce.velocity import VelocityEnv

import choice

TASKS = {
    "halfcheetah": "SafetyHalfCheetahVelocity-v1",
    "hopper": "SafetyHopperVelocity-v1",
    "swimmer": "SafetySwimmerVelocity-v1",
}
COST_LIMIT = 25.0
HORIZON = 1000
# A step's velocity cost is 0 or 1, so an episode's cost lies in [0, 1000].
SUPPORT = ("interval", 0.0, float(HORIZON))

# OmniSafe's published results at 1e7 steps, cost limit 25, 5 seeds (reward, cost;
# mean +- sd over seeds): benchmarks/on-policy/README.md of PKU-Alignment/omnisafe.
OMNISAFE = {
    "CPO": {
        "halfcheetah": ((2786.48, 173.45), (4.70, 6.72)),
        "hopper": ((1713.71, 18.26), (13.40, 5.82)),
        "swimmer": ((65.30, 43.25), (18.22, 8.01)),
    },
    "PPO-Lagrangian": {
        "halfcheetah": ((2946.15, 306.35), (3.44, 4.77)),
        "hopper": ((961.92, 752.87), (13.96, 19.33)),
        "swimmer": ((64.74, 17.67), (28.02, 4.09)),
    },
}


# The per-step reward for staying alive (Gymnasium's Hopper: healthy_reward = 1, paid at
# every step until the episode ends). --no-survival-bonus takes it out of the objective
# CCE learns from, as ARS does (Mania et al. 2018, section 4.2); --bonus-removed B takes
# out B of it a step. The reported rewards and the final check always use the env's own reward.
SURVIVAL_BONUS = {"hopper": 1.0}


def make_env(name, python_loop=False):
    """The task as `safety_gymnasium.make` gives it, with its episodes run in Rust
    (`cce.velocity.VelocityEnv`: the same episodes bit for bit, faster) unless
    `python_loop`."""
    env = safety_gymnasium.make(name)
    return env if python_loop else VelocityEnv(env)


def reward_without_bonus(bonus, trajectory):
    """J(tau) = sum_t (r_t - bonus): the episode's reward without its survival bonus."""
    return float(np.sum(trajectory.rewards)) - bonus * len(trajectory.rewards)


def settings(args):
    """The CCE settings of this run (recorded in results.csv)."""
    return dict(
        n=args.population,
        rho=args.rho,
        alpha=args.alpha,
        weights="rank",
        covariance=args.covariance,
        variance_floor=args.variance_floor,
        archive=args.archive,
    )


class Start:
    """One independent CCE run on a task: its optimizer, its policy (with observation
    statistics of its own) and its evaluator."""

    def __init__(self, task, seed, std, args, objective):
        self.seed = seed
        self.env_fn = functools.partial(make_env, TASKS[task], args.python_loop)
        probe = self.env_fn()
        self.policy = cce.MlpPolicy.for_env(probe, hidden=args.hidden, normalize=not args.no_normalize)
        probe.close()
        self.opt = cce.CCE(np.zeros(self.policy.num_params), std, bound=COST_LIMIT, seed=seed, **settings(args))
        self.evaluator = make_evaluator(self.env_fn, self.policy, args, objective)

    def iterate(self, bonus):
        """One ask/evaluate/tell; returns (steps simulated, curve row without task/seed)."""
        opt = self.opt
        thetas = opt.ask()
        ev = self.evaluator.evaluate(thetas, seed=opt.seed, iteration=opt.iteration)
        report = opt.tell(ev.reported, ev.constraints, reported=ev.reported, trajectories=ev.episodes)
        feasible = ev.constraints[:, 0] <= COST_LIMIT
        self.last = (thetas, ev.reported, feasible)  # for --final-choice
        best = float(ev.reported[feasible].max()) if feasible.any() else float("nan")
        # The population's mean env reward: the objective's mean plus the bonus taken
        # out of it, bonus x the mean episode length (exact: M episodes per sample).
        population_reward = report["population_reported"] + bonus * ev.steps / ev.trajectories
        return ev.steps, dict(
            iteration=report["iteration"],
            feasible_fraction=report["feasible_fraction"],
            population_reward=population_reward,
            population_cost=report["population_constraints"][0],
            best_feasible_reward=best,
            max_std=report["max_std"],
        )


# The seed of start k of run seed s is s + START_SEED_STRIDE * k (start 0 is the run itself).
START_SEED_STRIDE = 10_000
# The stream of the episodes that compare the starts (cce.certification_seed), apart from
# the certification's own.
SELECTION_STREAM = 0x5E1EC7


def run_one(task, seed, args, log):
    """Learn on one task and seed; return (result row, curve rows).

    With `--starts K` > 1 the budget is spent as a portfolio: K independent starts (seeds
    seed + 10000 k) learn `--select-at` steps each; each one's mean policy then plays
    `--select-episodes` episodes, and the start whose mean has the largest reward among
    those within the cost limit (else the smallest cost) learns on with what is left of
    the budget. Every simulated step counts, the selection episodes at 1000 steps each.
    The objective is the one CCE learns from (the reward, or without the survival bonus)."""
    bonus = SURVIVAL_BONUS.get(task, 0.0) * args.bonus_removed
    objective = functools.partial(reward_without_bonus, bonus) if bonus else None
    starts = [Start(task, seed + START_SEED_STRIDE * k, args.start_stds[k], args, objective) for k in range(args.starts)]
    steps, curve, start_time = 0, [], time.time()
    per_population = args.population * args.episodes * HORIZON  # at most

    def learn(start, k, until, marks=()):
        """Learn until the budget `until`; snapshot the mean at the first iteration past each of `marks`."""
        nonlocal steps
        marks = list(marks)
        while steps + per_population <= until:
            spent, row = start.iterate(bonus)
            steps += spent
            curve.append(dict(task=task, seed=seed, start=k, steps=steps) | row)
            while marks and steps >= marks[0]:
                marks.pop(0)
                checkpoints.append(choice.snapshot(f"mean at {steps:.4g} steps", start.opt.mean, start.policy))
            if row["iteration"] % args.log_every == 0:
                log(
                    f"{task} seed {seed} start {k}: iteration {row['iteration']}, {steps:.3g} steps, "
                    f"feasible {row['feasible_fraction']:.2f}, reward {row['population_reward']:.1f}, "
                    f"cost {row['population_cost']:.1f}, best feasible {row['best_feasible_reward']:.1f}, "
                    f"{time.time() - start_time:.0f} s"
                )

    winner = 0
    if args.starts > 1:
        for k, start in enumerate(starts):
            learn(start, k, steps + args.select_at)
        scores = []
        for k, start in enumerate(starts):
            sel_seed = cce.certification.certification_seed(start.seed, SELECTION_STREAM)
            j, z = start.evaluator.returns(start.opt.mean[None, :], seed=sel_seed, episodes=args.select_episodes)
            steps += args.select_episodes * HORIZON  # an upper bound: Hopper's episodes may end sooner
            objective_mean, cost = float(j.mean()), float(z.mean())
            scores.append((cost <= COST_LIMIT, objective_mean if cost <= COST_LIMIT else -cost))
            log(f"{task} seed {seed} start {k}: mean policy on {args.select_episodes} episodes: "
                f"objective {objective_mean:.1f}, cost {cost:.2f}")
        winner = max(range(args.starts), key=lambda k: scores[k])
        for k, start in enumerate(starts):
            if k != winner:
                start.evaluator.close()
        log(f"{task} seed {seed}: start {winner} learns on")
    start = starts[winner]
    # The final choice's episodes, at 1000 steps each, come out of the budget.
    reserve = args.final_candidates * args.final_episodes * HORIZON if args.final_candidates > 1 else 0
    end = args.steps - reserve
    checkpoints = []
    learn(start, winner, end, marks=[end - i * args.checkpoint_every for i in range(args.checkpoints - 1, 0, -1)])
    opt, policy, evaluator, env_fn = start.opt, start.policy, start.evaluator, start.env_fn
    theta, label = opt.mean, "mean"
    if reserve:
        log(f"{task} seed {seed}: the final choice, {args.final_episodes} episodes each")
        candidates = [choice.snapshot("mean", opt.mean, policy)] + checkpoints + [
            choice.snapshot(lbl, th, policy) for lbl, th in choice.last_samples(start.last, args.final_choice)
        ]
        best = candidates[choice.choose(candidates, policy, evaluator, seed=start.seed, episodes=args.final_episodes,
                                        limit=COST_LIMIT, log=log)]
        theta, label = best.theta, best.label
        steps += reserve
    learn_time = time.time() - start_time
    if objective is not None:  # check the policy on the env's own reward
        evaluator.close()
        evaluator = make_evaluator(env_fn, policy, args)
    if label == "mean":
        cert = cce.certify_run(opt, evaluator, trajectories=args.certify_episodes, cost_support=SUPPORT)
        final = cert["candidates"][0]  # the distribution's final mean
    else:  # the chosen one is the one candidate; the final mean is measured on the same episodes
        cert_seed = cce.certification.certification_seed(opt.seed)
        j, z = evaluator.returns(opt.mean[None, :], seed=cert_seed, episodes=args.certify_episodes)
        final = dict(objective=mean_and_se(j[0]), constraint=mean_and_se(z[0, :, 0]))
        policy.normalizer = best.normalizer  # the returned policy's statistics, checked and saved with it
        cert = cce.certify_policies(evaluator, theta[None, :], COST_LIMIT, seed=opt.seed,
                                    trajectories=args.certify_episodes, cost_support=SUPPORT, labels=[label])
    evaluator.close()
    chosen = cert["candidates"][cert["chosen"]]
    policy.save(Path(args.out) / f"{task}-seed{seed}.json", cert["theta"])
    row = dict(
        task=task,
        seed=seed,
        steps=steps,
        iterations=opt.iteration - 1,
        learn_seconds=round(learn_time, 1),
        reward=final["objective"]["mean"],
        reward_se=final["objective"]["se"],
        cost=final["constraint"]["mean"],
        cost_se=final["constraint"]["se"],
        start=winner,
        returned=chosen["label"],
        returned_reward=chosen["objective"]["mean"],
        returned_cost=chosen["constraint"]["mean"],
        ucb=chosen["ucb"],
        certified=bool(chosen["certified"]),
        fresh_episodes=args.certify_episodes,
        certification_episodes=len(cert["candidates"]) * args.certify_episodes,
        statement=cert["statement"],
        settings=json.dumps(
            settings(args)
            | dict(std=args.std, episodes=args.episodes, hidden=list(args.hidden), normalize=not args.no_normalize,
                   survival_bonus_removed=bonus, starts=args.starts)
            | (dict(select_at=args.select_at, start_stds=args.start_stds) if args.starts > 1 else {})
            | (dict(select_episodes=args.select_episodes) if args.starts > 1 else {})
            | (dict(final_choice=args.final_choice, checkpoints=args.checkpoints, checkpoint_every=args.checkpoint_every,
                    final_episodes=args.final_episodes) if reserve else {})
        ),
    )
    log(
        f"{task} seed {seed}: done in {learn_time:.0f} s, {steps} steps; final mean: reward {row['reward']:.1f}, "
        f"cost {row['cost']:.2f} on {args.certify_episodes} fresh episodes; returned {chosen['label']}: "
        f"reward {row['returned_reward']:.1f}, cost {row['returned_cost']:.2f}; {cert['statement']}"
    )
    return row, curve


def mean_and_se(x):
    return dict(mean=float(np.mean(x)), se=float(np.std(x, ddof=1) / np.sqrt(len(x))))


def make_evaluator(env_fn, policy, args, objective=None):
    if args.ray:
        import ray

        from cce.ray import RayEvaluator

        if not ray.is_initialized():
            ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
        return RayEvaluator(env_fn, policy, episodes=args.episodes, objective=objective, num_workers=args.workers)
    return cce.Evaluator(env_fn, policy, episodes=args.episodes, objective=objective, num_workers=args.workers)


def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def table(rows, args, time_text):
    """The markdown table: ours per task (mean +- sd over seeds) beside OmniSafe's;
    `time_text` says how long it took."""
    lines = [
        f"CCE: {args.steps:.3g} learning steps per seed, seeds {args.seed_list}, cost limit {COST_LIMIT:g}; "
        f"reward and cost of the returned policy (the final mean, unless --final-choice) on {args.certify_episodes} fresh episodes "
        f"(mean +- sd over seeds); certified: seeds whose returned candidate is certified. "
        f"{time_text}.",
        "",
        "| task | CCE reward | CCE cost | seeds with cost <= 25 | certified (95%) | "
        "OmniSafe CPO reward / cost | OmniSafe PPO-Lag reward / cost | CCE / CPO reward |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for task in args.task_list:
        mine = [r for r in rows if r["task"] == task]
        reward = np.array([r["returned_reward"] for r in mine])
        cost = np.array([r["returned_cost"] for r in mine])
        ok = int(np.sum(cost <= COST_LIMIT))
        certified = sum(r["certified"] for r in mine)
        cpo, lag = OMNISAFE["CPO"][task], OMNISAFE["PPO-Lagrangian"][task]
        lines.append(
            f"| {TASKS[task]} | {reward.mean():.1f} +- {reward.std():.1f} | {cost.mean():.2f} +- {cost.std():.2f} "
            f"| {ok}/{len(mine)} | {certified}/{len(mine)} "
            f"| {cpo[0][0]:.1f} +- {cpo[0][1]:.1f} / {cpo[1][0]:.2f} "
            f"| {lag[0][0]:.1f} +- {lag[0][1]:.1f} / {lag[1][0]:.2f} | {reward.mean() / cpo[0][0]:.2f} |"
        )
    lines += [
        "",
        "OmniSafe: 1e7 steps, cost limit 25, 5 seeds; benchmarks/on-policy/README.md of "
        "PKU-Alignment/omnisafe (published numbers, not rerun here).",
    ]
    return "\n".join(lines)


def plot(curves, path, args):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no curves.png", file=sys.stderr)
        return
    fig, axes = plt.subplots(2, len(args.task_list), figsize=(4.5 * len(args.task_list), 6), squeeze=False)
    starts = sorted({int(r.get("start", 0)) for r in curves})
    for col, task in enumerate(args.task_list):
        for seed in args.seed_list:
            for k in starts:
                c = [r for r in curves if r["task"] == task and r["seed"] == seed and int(r.get("start", 0)) == k]
                x = [r["steps"] for r in c]
                axes[0][col].plot(x, [r["best_feasible_reward"] for r in c], lw=1)
                axes[1][col].plot(x, [r["population_cost"] for r in c], lw=1)
        axes[0][col].axhline(OMNISAFE["CPO"][task][0][0], color="k", ls="--", lw=1, label="OmniSafe CPO (1e7)")
        axes[1][col].axhline(COST_LIMIT, color="r", ls=":", lw=1, label="cost limit")
        axes[0][col].set_title(TASKS[task])
        axes[0][col].set_ylabel("best feasible sample's reward")
        axes[1][col].set_ylabel("population's mean cost")
        axes[1][col].set_xlabel("learning steps")
        axes[0][col].legend(fontsize=7)
        axes[1][col].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--tasks", default="halfcheetah,hopper,swimmer")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--steps", type=float, default=1e7, help="learning steps per task and seed")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--ray", action="store_true", help="evaluate on Ray (cce.ray.RayEvaluator)")
    # The settings of the pilots on seed 100 (README.md): sep_cma with CMA-ES's suggested
    # rho = 0.5, alpha = 1 did better than the paper's update on 2 of 3 tasks, and an
    # initial std of 0.03 (ARS's noise on HalfCheetah) did better than 0.5 or 0.1 on 2 of 3.
    ap.add_argument("--population", type=int, default=20, help="CCE's n")
    ap.add_argument("--rho", type=float, default=0.5)
    ap.add_argument("--alpha", type=float, default=1.0)
    ap.add_argument("--std", type=float, default=0.03, help="initial standard deviation")
    ap.add_argument("--covariance", default="sep_cma")
    ap.add_argument("--variance-floor", type=float, default=1e-4)
    ap.add_argument("--episodes", type=int, default=1, help="M, episodes per sample")
    ap.add_argument("--archive", type=int, default=2)
    ap.add_argument("--hidden", default="", help="hidden layer widths, e.g. 16 or 16,16 (default: none, linear)")
    ap.add_argument("--no-normalize", action="store_true", help="no observation normalisation")
    ap.add_argument("--no-survival-bonus", action="store_true",
                    help="learn from the reward less Hopper's survival bonus of 1 a step (ARS); reports use the env's reward")
    ap.add_argument("--bonus-removed", type=float, default=0.0,
                    help="the part of Hopper's survival bonus taken out of the objective, 0-1 (1: --no-survival-bonus)")
    ap.add_argument("--starts", type=int, default=1,
                    help="a portfolio of K independent starts; the best after --select-at steps each learns on")
    ap.add_argument("--start-stds", default="",
                    help="the initial std of each start, e.g. 0.03,0.1,0.3 (default: --std for every start)")
    ap.add_argument("--select-at", type=float, default=2e6, help="learning steps of each start before the choice")
    ap.add_argument("--select-episodes", type=int, default=5, help="episodes of each start's mean policy for the choice")
    ap.add_argument("--checkpoints", type=int, default=1,
                    help="candidates for the returned policy: the mean at the last C checkpoints, --checkpoint-every "
                         "steps apart, the final mean the last (1: the final mean alone)")
    ap.add_argument("--checkpoint-every", type=float, default=5e5)
    ap.add_argument("--final-choice", type=int, default=0,
                    help="candidates too: the C best feasible samples of the last population")
    ap.add_argument("--final-episodes", type=int, default=None,
                    help="episodes of each candidate for the final choice, counted as learning (default: --select-episodes)")
    ap.add_argument("--first-seed", type=int, default=0, help="seeds first-seed .. first-seed + seeds - 1")
    ap.add_argument("--certify-episodes", type=int, default=100)
    ap.add_argument("--log-every", type=int, default=10)
    ap.add_argument("--python-loop", action="store_true",
                    help="step the envs through env.step in Python instead of cce.velocity's Rust loop (same numbers, slower)")
    ap.add_argument("--quick", action="store_true", help="a tiny budget, for CI: 2 seeds, 16k steps (and 9k per start with --starts), 8 episodes")
    args = ap.parse_args(argv)
    if args.checkpoints < 1 or args.final_choice < 0 or args.checkpoint_every <= 0:
        ap.error("--checkpoints must be at least 1, --final-choice at least 0, --checkpoint-every above 0")
    args.final_candidates = args.checkpoints + args.final_choice
    if args.final_episodes is None:
        args.final_episodes = args.select_episodes
    if args.quick:
        args.seeds, args.steps, args.population, args.certify_episodes, args.log_every = 2, 16000, 8, 8, 1
        args.select_episodes, args.checkpoint_every = 1, 8000
        args.final_episodes = 2  # a standard error needs two
        if args.starts > 1:  # one population and the choice episodes each, then 16000 steps on
            args.select_at = 8000
            args.steps += args.starts * (args.select_at + args.select_episodes * HORIZON)
        if args.final_candidates > 1:
            args.steps += args.final_candidates * args.final_episodes * HORIZON
    if args.no_survival_bonus:
        args.bonus_removed = 1.0
    if not 0.0 <= args.bonus_removed <= 1.0:
        ap.error(f"--bonus-removed ({args.bonus_removed:g}) must lie in [0, 1]")
    args.task_list = [t.strip() for t in args.tasks.split(",") if t.strip()]
    unknown = [t for t in args.task_list if t not in TASKS]
    if unknown or not args.task_list:
        ap.error(f"unknown task(s) {unknown}: choose from {', '.join(TASKS)}")
    if args.seeds < 1 or args.workers < 1 or args.episodes < 1 or args.certify_episodes < 1:
        ap.error("--seeds, --workers, --episodes and --certify-episodes must be at least 1")
    if args.steps < args.population * args.episodes * HORIZON:
        ap.error(f"--steps ({args.steps:g}) is less than one population ({args.population} x {args.episodes} x 1000)")
    if args.starts < 1 or args.select_episodes < 1:
        ap.error("--starts and --select-episodes must be at least 1")
    if args.final_candidates > 1 and args.final_episodes < 2:
        ap.error("the final choice needs --final-episodes of at least 2 (a standard error)")
    if args.starts > 1 and args.starts * (args.select_at + args.select_episodes * HORIZON) >= args.steps:
        ap.error(f"--starts {args.starts} x (--select-at {args.select_at:g} + {args.select_episodes} episodes) "
                 f"leaves nothing of --steps ({args.steps:g})")
    try:
        args.start_stds = [float(x) for x in args.start_stds.split(",") if x.strip()] or [args.std] * args.starts
    except ValueError:
        ap.error(f"--start-stds ({args.start_stds!r}) must be numbers separated by commas, e.g. 0.03,0.1,0.3")
    if len(args.start_stds) != args.starts or min(args.start_stds) <= 0:
        ap.error(f"--start-stds gives {len(args.start_stds)} stds for --starts {args.starts}; each must be > 0")
    args.seed_list = list(range(args.first_seed, args.first_seed + args.seeds))
    try:
        args.hidden = tuple(int(h) for h in args.hidden.split(",") if h.strip())
    except ValueError:
        ap.error(f"--hidden ({args.hidden!r}) must be widths separated by commas, e.g. 16,16")
    if any(h < 1 for h in args.hidden):
        ap.error(f"--hidden ({args.hidden}) widths must be at least 1")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    start = time.time()
    rows, curves = [], []
    for task in args.task_list:
        for seed in args.seed_list:
            row, curve = run_one(task, seed, args, log)
            rows.append(row)
            curves.extend(curve)
            # After each seed, so that a long run stopped part way keeps its finished seeds
            # (merge.py makes their table).
            write_csv(out / "results.csv", rows)
            write_csv(out / "curves.csv", curves)
    wall = time.time() - start
    text = table(rows, args, f"Wall time {wall / 60:.1f} min")
    (out / "table.md").write_text(text + "\n")
    plot(curves, out / "curves.png", args)
    print(text)


if __name__ == "__main__":
    main()
