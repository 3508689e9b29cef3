"""A robust search with `cce.portfolio.search`: several starts, and a checkpoint returned.

The constrained CartPole of `cartpole.py` (H = E[steps right of x = 0.3] <= 5), on one
budget of simulated steps: three starts of initial std 0.1, 0.3 and 1.0 learn
`--select-at` steps each; the one whose mean earns most within the bound on 5 episodes
learns on; the returned policy is the best of its last four means (checkpoints
`--checkpoint-every` steps apart) whose cost plus 2 standard errors is within the bound
on 10 episodes. The returned policy is then certified on fresh episodes.

    python crates/cce-py/examples/portfolio.py [--budget 400000] [--workers 2]
"""

import argparse

import numpy as np

import cce
from cartpole import make_env

BOUND = 5.0
HORIZON = 500  # CartPole-v1's episodes end by step 500


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--budget", type=float, default=4e5, help="simulated steps in all")
    parser.add_argument("--select-at", type=float, default=5e4, help="steps of each start before the choice")
    parser.add_argument("--checkpoint-every", type=float, default=2e4)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--certify-trajectories", type=int, default=2000)
    args = parser.parse_args()

    n, episodes = 20, 1
    starts = []
    for k, std in enumerate((0.1, 0.3, 1.0)):
        policy = cce.MlpPolicy.for_env(make_env(), hidden=(8,))
        seed = cce.portfolio.start_seed(args.seed, k)
        opt = cce.CCE(np.zeros(policy.num_params), std, bound=BOUND, n=n, rho=0.2, weights="rank", seed=seed)
        evaluator = cce.Evaluator(make_env, policy, episodes=episodes, num_workers=args.workers)
        starts.append(cce.portfolio.Start(opt, policy, evaluator))

    def progress(k, steps, report, ev):
        if report["iteration"] % 5 == 0:
            print(f"start {k}, iteration {report['iteration']:2}, {steps:7d} steps: population E[J] "
                  f"{report['population_reported']:5.1f}, E[cost] {report['population_constraints'][0]:5.1f}")

    result = cce.portfolio.search(
        starts, budget=args.budget, episode_steps=HORIZON, population_steps=n * episodes * HORIZON, bound=BOUND,
        select_at=args.select_at, select_episodes=5, checkpoints=4, checkpoint_every=args.checkpoint_every,
        final_episodes=10, on_iteration=progress, log=print,
    )
    returned = result.returned
    print(f"{result.steps} steps; start {result.winner} learned on; returned: {returned.label}")
    with result.start.evaluator as evaluator:
        certificate = cce.certify_policies(
            evaluator, returned.theta[None, :], BOUND, seed=result.start.opt.seed,
            trajectories=args.certify_trajectories, cost_support=("interval", 0.0, float(HORIZON)),
            labels=[returned.label],
        )
    print(cce.format_certificate(certificate))


if __name__ == "__main__":
    main()
