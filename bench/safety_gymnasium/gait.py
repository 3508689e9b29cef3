"""What a saved policy does in one episode: its length, reward and cost, and its forward
velocity (mean, and per 100 steps), to tell a policy that stands from one that moves.

    python bench/safety_gymnasium/gait.py POLICY.json [POLICY.json ...] [--episode-seed 1]

The task is read from the file name (`<task>-seed<s>.json`, as run.py writes it). The
episode runs through `env.step`, and the velocity is the env's `info["x_velocity"]`
(the cost is 1 at each step where it is above the task's threshold).
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from run import TASKS, make_env

import cce


def gait(path, episode_seed):
    task = Path(path).name.split("-seed")[0]
    if task not in TASKS:
        raise SystemExit(f"{path}: the file name does not start with a task ({', '.join(TASKS)})")
    env = make_env(TASKS[task], python_loop=True)
    policy, theta = cce.MlpPolicy.load(path, env.action_space)
    act = policy.bind(theta)
    obs, _ = env.reset(seed=episode_seed)
    reward = cost = 0.0
    velocity = []
    for _ in range(1000):
        obs, r, c, terminated, truncated, info = env.step(act(obs))
        reward, cost = reward + r, cost + c
        velocity.append(info["x_velocity"])
        if terminated or truncated:
            break
    env.close()
    v = np.array(velocity)
    per_100 = " ".join(f"{v[i : i + 100].mean():.2f}" for i in range(0, len(v), 100))
    return (f"{path}: {len(v)} steps, reward {reward:.1f}, cost {cost:.0f}; forward velocity mean {v.mean():.3f}, "
            f"max {v.max():.2f}; per 100 steps: {per_100}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("policies", nargs="+")
    ap.add_argument("--episode-seed", type=int, default=1, help="the seed of the episode's reset")
    args = ap.parse_args(argv)
    for path in args.policies:
        if not Path(path).is_file():
            sys.exit(f"{path}: no such file")
        print(gait(path, args.episode_seed))


if __name__ == "__main__":
    main()
