"""Safe policy search on a Gymnasium environment with CCE.

CartPole-v1 with a cost: 1 for every step the cart spends right of x = 0.3. The task:
keep the pole up as long as possible (J = steps survived, up to 500) while spending
at most 5 steps per episode in that region (H = E[cost] <= 5).

After learning, the final mean and the archive of the best feasible samples are
re-evaluated on fresh episodes and certified (`cce.certify_run`). An episode's cost
lies in [0, 500], and the empirical Bernstein bound pays about
7 * 500 * ln(2 m / delta) / (3 K) for that range: with m = 5 candidates at 95% it
stays above d = 5 until K ~ 1240 episodes, hence the default of 2000.

    python crates/cce-py/examples/cartpole.py [--workers 2] [--ray] [--certify-trajectories 2000]
"""

import argparse

import gymnasium as gym
import numpy as np

import cce


class RightSideCost(gym.Wrapper):
    """Report info["cost"] = 1 when the cart is right of x = 0.3 (as Safety-Gymnasium does)."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["cost"] = float(obs[0] > 0.3)
        return obs, reward, terminated, truncated, info


def make_env():
    return RightSideCost(gym.make("CartPole-v1"))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=25)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--ray", action="store_true", help="evaluate on a local Ray runtime")
    parser.add_argument("--certify-trajectories", type=int, default=2000, help="fresh episodes per candidate")
    args = parser.parse_args()

    policy = cce.MlpPolicy.for_env(make_env(), hidden=(8,))  # 4 -> 8 -> 2, argmax action
    opt = cce.CCE(
        np.zeros(policy.num_params),
        0.5,
        bound=5.0,  # H = E[steps right of x = 0.3] <= 5
        n=40,
        rho=0.2,
        seed=args.seed,
        max_iterations=args.iterations,
    )
    options = dict(episodes=3, temperature=50.0)  # G = E[exp(J / 50)], reported E[J]
    if args.ray:
        import ray

        from cce.ray import RayEvaluator

        ray.init(num_cpus=args.workers)
        evaluator = RayEvaluator(make_env, policy, num_workers=args.workers, **options)
    else:
        evaluator = cce.Evaluator(make_env, policy, num_workers=args.workers, **options)

    with evaluator:
        while not opt.stop_reasons:
            r = cce.step(opt, evaluator)
            print(
                f"iteration {r['iteration']:2}: population E[J] {r['population_reported']:6.1f}, "
                f"E[cost] {r['population_constraints'][0]:5.1f}, feasible {r['feasible_fraction']:.0%}"
            )
        # The mean policy, on fresh episodes (iteration 0 is never used by the run).
        final = evaluator.evaluate(opt.mean[None, :], seed=opt.seed, iteration=0)
        # The cost counts steps, at most 500 (CartPole-v1's limit): Z in [0, 500].
        certificate = cce.certify_run(
            opt, evaluator, trajectories=args.certify_trajectories, cost_support=("interval", 0.0, 500.0)
        )
    print(f"mean policy: E[J] = {final.reported[0]:.1f}, E[cost] = {final.constraints[0, 0]:.1f} (bound 5)")
    best = opt.best_feasible
    if best is not None:
        print(f"best feasible sample: E[J] = {best['evaluation']['reported']:.1f}, iteration {best['iteration']}")
    print(cce.format_certificate(certificate))  # "->" marks the returned policy


if __name__ == "__main__":
    main()
