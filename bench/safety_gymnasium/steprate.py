"""Steps a second of the velocity tasks through env.step and through cce.velocity's Rust
loop, on one core, alternating the two so that both see the same machine.

    python bench/safety_gymnasium/steprate.py [--rounds 5] [--episodes 3]

Each round runs `--episodes` episodes of each task's seed-0 policy at 1e7 steps
(results-1e7-seed0/) both ways, checks that the two gave the same episodes, and prints
the steps a second of each and their ratio; the last line per task is the median over
the rounds.
"""

import argparse
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import safety_gymnasium

import cce
from cce.evaluate import run_episode
from cce.velocity import VelocityEnv

HERE = Path(__file__).parent
TASKS = {
    "halfcheetah": "SafetyHalfCheetahVelocity-v1",
    "hopper": "SafetyHopperVelocity-v1",
    "swimmer": "SafetySwimmerVelocity-v1",
}


def rate(env, act, episodes):
    start = time.perf_counter()
    trajectories = [run_episode(env, act, seed) for seed in range(episodes)]
    return trajectories, sum(len(t.rewards) for t in trajectories) / (time.perf_counter() - start)


def same(a, b):
    return all(
        x.rewards == y.rewards
        and x.costs == y.costs
        and all(np.array_equal(o, p) for o, p in zip(x.observations, y.observations))
        for x, y in zip(a, b)
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=3)
    args = ap.parse_args()
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    print(f"{platform.node()}: {cpu}, Python {platform.python_version()}")
    for key, name in TASKS.items():
        env, fast = safety_gymnasium.make(name), VelocityEnv(safety_gymnasium.make(name))
        policy, theta = cce.MlpPolicy.load(HERE / f"results-1e7-seed0/{key}/{key}-seed0.json", env.action_space)
        act = policy.bind(theta)
        ratios = []
        for r in range(args.rounds):
            slow, slow_rate = rate(env, act, args.episodes)
            quick, quick_rate = rate(fast, act, args.episodes)
            if not same(slow, quick):
                raise SystemExit(f"{key}: the two loops gave different episodes")
            ratios.append(quick_rate / slow_rate)
            print(f"{key} round {r}: env.step {slow_rate:,.0f} steps/s, cce.velocity {quick_rate:,.0f} steps/s, "
                  f"ratio {ratios[-1]:.2f}")
        print(f"{key}: median ratio {statistics.median(ratios):.2f} over {args.rounds} rounds (same episodes)")


if __name__ == "__main__":
    main()
