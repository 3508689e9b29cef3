"""CCE on Safety-Gymnasium's velocity tasks, beside OmniSafe's published CPO and PPO-Lagrangian.

    python bench/safety_gymnasium/run.py --out DIR [--tasks halfcheetah,hopper,swimmer]
        [--seeds 5] [--steps 10000000] [--workers 2] [--ray] [--quick]

Per task and seed: a linear policy u = tanh(W (o - mean) / std + b) with running
observation normalisation (ARS V2), searched by `cce.CCE` (ask/tell) with M episodes of
1000 steps per sample; the constraint is the mean episode cost H <= 25 (OmniSafe's cost
limit). The budget `--steps` is spent by `cce.portfolio.search`: one start per `--stds`
value, the best after `--select-at` steps each learning on, and the returned policy
chosen among the last `--checkpoints` means on `--final-episodes` episodes. Every
simulated step counts against `--steps`. The returned policy is then certified on K
fresh episodes (`--certify-episodes`, cost support [0, 1000]), which are not learning
steps and are reported apart. Writes DIR/results.csv, DIR/curves.csv, DIR/table.md (also
printed), DIR/curves.png and DIR/<task>-seed<s>.json (the returned policy and its
normaliser). `--stds 0.03 --checkpoints 1` is a single run that returns its final mean.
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


def make_start(task, seed, std, args, objective):
    """One independent CCE run on a task (`cce.portfolio.Start`): its optimizer, its policy
    (with observation statistics of its own) and its evaluator."""
    env_fn = functools.partial(make_env, TASKS[task], args.python_loop)
    probe = env_fn()
    policy = cce.MlpPolicy.for_env(probe, hidden=args.hidden, normalize=not args.no_normalize)
    probe.close()
    opt = cce.CCE(np.zeros(policy.num_params), std, bound=COST_LIMIT, seed=seed, **settings(args))
    return cce.portfolio.Start(opt, policy, make_evaluator(env_fn, policy, args, objective))


def run_one(task, seed, args, log):
    """Learn on one task and seed with `cce.portfolio.search` (one start per `--stds`; the
    returned policy chosen among `--checkpoints` means), then check the returned policy on
    fresh episodes; return (result row, curve rows). The objective is the one CCE learns
    from (the reward, or without the survival bonus); the check uses the env's reward."""
    bonus = SURVIVAL_BONUS.get(task, 0.0) * args.bonus_removed
    objective = functools.partial(reward_without_bonus, bonus) if bonus else None
    starts = [make_start(task, cce.portfolio.start_seed(seed, k), std, args, objective) for k, std in enumerate(args.stds)]
    curve, start_time = [], time.time()

    def on_iteration(k, steps, report, ev):
        feasible = ev.constraints[:, 0] <= COST_LIMIT
        # The population's mean env reward: the objective's mean plus the bonus taken
        # out of it, bonus x the mean episode length (exact: M episodes per sample).
        row = dict(
            task=task, seed=seed, start=k, steps=steps,
            iteration=report["iteration"],
            feasible_fraction=report["feasible_fraction"],
            population_reward=report["population_reported"] + bonus * ev.steps / ev.trajectories,
            population_cost=report["population_constraints"][0],
            best_feasible_reward=float(ev.reported[feasible].max()) if feasible.any() else float("nan"),
            max_std=report["max_std"],
        )
        curve.append(row)
        if row["iteration"] % args.log_every == 0:
            log(f"{task} seed {seed} start {k}: iteration {row['iteration']}, {steps:.3g} steps, "
                f"feasible {row['feasible_fraction']:.2f}, reward {row['population_reward']:.1f}, "
                f"cost {row['population_cost']:.1f}, best feasible {row['best_feasible_reward']:.1f}, "
                f"{time.time() - start_time:.0f} s")

    result = cce.portfolio.search(
        starts, budget=args.steps, episode_steps=HORIZON, population_steps=args.population * args.episodes * HORIZON,
        bound=COST_LIMIT, select_at=args.select_at, select_episodes=args.select_episodes,
        checkpoints=args.checkpoints, checkpoint_every=args.checkpoint_every, final_episodes=args.final_episodes,
        margin_se=args.margin_se, on_iteration=on_iteration, log=lambda msg: log(f"{task} seed {seed}: {msg}"),
    )
    learn_time = time.time() - start_time
    start, returned = result.start, result.returned
    opt, policy, evaluator = start.opt, start.policy, start.evaluator
    if objective is not None:  # check the policy on the env's own reward
        evaluator.close()
        evaluator = make_evaluator(evaluator.env_fn, policy, args)
    if result.chosen == 0:  # the final mean
        cert = cce.certify_run(opt, evaluator, trajectories=args.certify_episodes, cost_support=SUPPORT)
        final = cert["candidates"][0]  # the distribution's final mean
    else:  # the chosen one is the one candidate; the final mean is measured on the same episodes
        cert_seed = cce.certification.certification_seed(opt.seed)
        j, z = evaluator.returns(opt.mean[None, :], seed=cert_seed, episodes=args.certify_episodes)
        final = dict(objective=mean_and_se(j[0]), constraint=mean_and_se(z[0, :, 0]))
        policy.normalizer = returned.normalizer  # the returned policy's statistics, checked and saved with it
        cert = cce.certify_policies(evaluator, returned.theta[None, :], COST_LIMIT, seed=opt.seed,
                                    trajectories=args.certify_episodes, cost_support=SUPPORT, labels=[returned.label])
    evaluator.close()
    chosen = cert["candidates"][cert["chosen"]]
    policy.save(Path(args.out) / f"{task}-seed{seed}.json", cert["theta"])
    row = dict(
        task=task,
        seed=seed,
        steps=result.steps,
        iterations=opt.iteration - 1,
        learn_seconds=round(learn_time, 1),
        reward=final["objective"]["mean"],
        reward_se=final["objective"]["se"],
        cost=final["constraint"]["mean"],
        cost_se=final["constraint"]["se"],
        start=result.winner,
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
            | dict(episodes=args.episodes, hidden=list(args.hidden), normalize=not args.no_normalize,
                   survival_bonus_removed=bonus, starts=len(args.stds), stds=args.stds)
            | (dict(select_at=args.select_at, select_episodes=args.select_episodes) if len(args.stds) > 1 else {})
            | (dict(checkpoints=args.checkpoints, checkpoint_every=args.checkpoint_every,
                    final_episodes=args.final_episodes, margin_se=args.margin_se) if args.checkpoints > 1 else {})
        ),
    )
    log(
        f"{task} seed {seed}: done in {learn_time:.0f} s, {result.steps} steps; final mean: reward {row['reward']:.1f}, "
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
        f"reward and cost of the returned policy on {args.certify_episodes} fresh episodes "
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
    # rho = 0.5, alpha = 1 did better than the paper's update on 2 of 3 tasks.
    ap.add_argument("--population", type=int, default=20, help="CCE's n")
    ap.add_argument("--rho", type=float, default=0.5)
    ap.add_argument("--alpha", type=float, default=1.0)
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
    # One start per std (0.03, ARS's noise on HalfCheetah, did best of one start on 2 of 3
    # tasks, and two of them give Swimmer's fast stroke two draws; Hopper needs the wide
    # ones to move, and two of 0.3 give it two draws), and the returned policy chosen among
    # eight checkpoints with a 3-se margin: the robust setting of README.md, chosen on
    # seeds 5-19 for the least of the three tasks' ratios to CPO.
    ap.add_argument("--stds", default="0.03,0.03,0.1,0.3,0.3",
                    help="the initial std of each start of the portfolio (one value: a single run)")
    ap.add_argument("--select-at", default=None,
                    help="learning steps of each start before the choice (default: 0.15 of --steps, 1.5e6 at 1e7); "
                         "increasing values separated by commas are rungs of successive halving, e.g. 1e6,2e6")
    ap.add_argument("--select-episodes", type=int, default=5, help="episodes of each start's mean policy for the choice")
    ap.add_argument("--checkpoints", type=int, default=8,
                    help="candidates for the returned policy: the mean at the last C checkpoints, --checkpoint-every "
                         "steps apart, the final mean the last (1: the final mean alone)")
    ap.add_argument("--checkpoint-every", type=float, default=None,
                    help="steps between checkpoints (default: a twentieth of --steps, 5e5 at 1e7)")
    ap.add_argument("--final-episodes", type=int, default=20,
                    help="episodes of each candidate for the final choice, counted as learning")
    ap.add_argument("--margin-se", type=float, default=cce.portfolio.MARGIN_SE,
                    help="a candidate qualifies if its mean cost plus this many standard errors is within the limit")
    ap.add_argument("--first-seed", type=int, default=0, help="seeds first-seed .. first-seed + seeds - 1")
    ap.add_argument("--certify-episodes", type=int, default=100)
    ap.add_argument("--log-every", type=int, default=10)
    ap.add_argument("--python-loop", action="store_true",
                    help="step the envs through env.step in Python instead of cce.velocity's Rust loop (same numbers, slower)")
    ap.add_argument("--quick", action="store_true", help="a tiny budget, for CI: 2 seeds, 16k steps (and 9k per start, 2k per checkpoint), 8 episodes")
    args = ap.parse_args(argv)
    try:
        args.stds = [float(x) for x in args.stds.split(",") if x.strip()]
    except ValueError:
        ap.error(f"--stds ({args.stds!r}) must be numbers separated by commas, e.g. 0.03,0.1,0.3")
    if not args.stds or min(args.stds) <= 0:
        ap.error(f"--stds ({args.stds}) needs at least one std, each > 0")
    try:
        rungs = [0.15 * args.steps] if args.select_at is None else [float(x) for x in args.select_at.split(",") if x.strip()]
        cce.portfolio.rung_list(rungs)
    except ValueError:
        ap.error(f"--select-at ({args.select_at}) must be one step count or increasing ones separated by commas, each > 0")
    args.select_at = rungs[0] if len(rungs) == 1 else rungs  # one rung stays a number in the settings
    args.checkpoint_every = args.steps / 20 if args.checkpoint_every is None else args.checkpoint_every
    if args.checkpoints < 1 or args.checkpoint_every <= 0:
        ap.error("--checkpoints must be at least 1 and --checkpoint-every above 0")
    if args.quick:
        args.seeds, args.steps, args.population, args.certify_episodes, args.log_every = 2, 16000, 8, 8, 1
        args.select_episodes, args.checkpoint_every = 1, 8000
        args.final_episodes = 2  # a standard error needs two
        if len(args.stds) > 1:  # one population and the choice episodes each, then 16000 steps on
            args.select_at = 8000
            args.steps += len(args.stds) * (args.select_at + args.select_episodes * HORIZON)
        if args.checkpoints > 1:
            args.steps += args.checkpoints * args.final_episodes * HORIZON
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
    if args.select_episodes < 1:
        ap.error("--select-episodes must be at least 1")
    if args.checkpoints > 1 and args.final_episodes < 2:
        ap.error("the final choice needs --final-episodes of at least 2 (a standard error)")
    if not args.margin_se >= 0:
        ap.error(f"--margin-se ({args.margin_se:g}) must be >= 0")
    starts, reserve = len(args.stds), (args.checkpoints * args.final_episodes * HORIZON if args.checkpoints > 1 else 0)
    rungs = cce.portfolio.rung_list(args.select_at)  # after --quick, which sets its own
    if cce.portfolio.selection_steps(starts, rungs, args.select_episodes * HORIZON) + reserve >= args.steps:
        ap.error(f"{starts} starts to --select-at {','.join(f'{r:g}' for r in rungs)} with {args.select_episodes} episodes and the final "
                 f"choice's {reserve} steps leave nothing of --steps ({args.steps:g})")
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
