"""The Python layer's overhead and evaluation throughput on this machine.

1. ask/tell round trip for D = 1142, n = 100 (diag and full covariance), against the
   same loop in Rust (examples/golden/src/bin/ask_tell_timing.rs, run with cargo).
2. Evaluation throughput (episodes/s) of MLP policies 3 -> 30 -> 30 -> 1 on
   Pendulum-v1 cut to 30 steps (the nav horizon), locally with 1 and 2 processes and
   on a local Ray runtime with 2 CPUs; and of the nav Gymnasium env (cce.envs.Nav)
   stepped from Python.
3. The built-in nav scenario's batched evaluation through Python
   (cce.envs.evaluate, 1000 policies x 10 trajectories x 30 steps, best of 5), in
   env-steps/s, to set beside `cce bench rollout` of the CLI.

    python crates/cce-py/examples/bench.py [--no-ray] [--no-rust] [--quick]

`--quick` runs every measurement on tiny sizes (CI checks that the script works; its
figures then mean nothing).
"""

import argparse
import json
import os
import pathlib
import subprocess
import time

import gymnasium as gym
import numpy as np

import cce
import cce.envs

CRATE = pathlib.Path(__file__).resolve().parents[1]


class TorqueCost(gym.Wrapper):
    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["cost"] = float(np.sum(np.square(action)))
        return obs, reward, terminated, truncated, info


def make_env():
    return TorqueCost(gym.make("Pendulum-v1", max_episode_steps=30))


def round_trip_ms(covariance, repeats):
    opt = cce.CCE(np.zeros(1142), 1.0, bound=0.0, n=100, seed=1, covariance=covariance)
    started = time.perf_counter()
    for _ in range(repeats):
        thetas = opt.ask()
        opt.tell(np.exp(-thetas[:, 0] ** 2), thetas[:, 1])
    return (time.perf_counter() - started) * 1e3 / repeats


def throughput(evaluator, thetas, episodes, rounds=3):
    evaluator.evaluate(thetas[:4], seed=0, iteration=1)  # warm up: workers, envs
    started = time.perf_counter()
    for r in range(rounds):
        evaluator.evaluate(thetas, seed=0, iteration=r + 2)
    return rounds * len(thetas) * episodes / (time.perf_counter() - started)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--no-rust", action="store_true")
    parser.add_argument("--quick", action="store_true", help="tiny sizes, to check that the script runs")
    args = parser.parse_args()
    # (round trips diag, full; policies; episodes; batched policies; best of)
    repeats, full_repeats, n, episodes, batched, best_of = (2, 1, 8, 2, 20, 1) if args.quick else (200, 5, 100, 5, 1000, 5)
    out = {
        "python_diag_ms": round_trip_ms("diag", repeats),
        "python_full_ms": round_trip_ms("full", full_repeats),
    }
    if not args.no_rust:
        manifest = CRATE / "examples" / "golden" / "Cargo.toml"
        cmd = ["cargo", "run", "--release", "--quiet", "--manifest-path", str(manifest), "--bin", "ask_tell_timing"]
        rust = subprocess.run(cmd, check=True, capture_output=True, text=True)
        out.update({f"rust_{k}": v for k, v in json.loads(rust.stdout).items()})

    policy = cce.MlpPolicy.for_env(make_env(), hidden=(30, 30))
    thetas = np.random.default_rng(0).normal(scale=0.3, size=(n, policy.num_params))
    for workers in (1, 2):
        with cce.Evaluator(make_env, policy, episodes=episodes, num_workers=workers) as ev:
            out[f"local_{workers}_episodes_per_s"] = throughput(ev, thetas, episodes)
    if not args.no_ray:
        import ray

        from cce.ray import RayEvaluator

        ray.init(num_cpus=2, include_dashboard=False, logging_level="ERROR")
        ev = RayEvaluator(make_env, policy, episodes=episodes, num_workers=2)
        out["ray_2_episodes_per_s"] = throughput(ev, thetas, episodes)
        ray.shutdown()
    nav = cce.MlpPolicy([4, 30, 30, 2])  # outputs in [-1, 1] are nav's actions
    nav_thetas = np.random.default_rng(0).normal(scale=0.2, size=(n, nav.num_params))
    with cce.Evaluator(cce.envs.Nav, nav, episodes=episodes) as ev:
        out["nav_gym_1_episodes_per_s"] = throughput(ev, nav_thetas, episodes)

    task = cce.envs.task(1, trajectories=10)
    thetas = np.random.default_rng(0).normal(scale=0.2, size=(batched, task.dim))
    task.evaluate(thetas[:10], 0, 1)
    best = float("inf")
    for r in range(best_of):
        started = time.perf_counter()
        cce.envs.evaluate(1, thetas, trajectories=10, seed=0, iteration=r + 1)
        best = min(best, time.perf_counter() - started)
    out["nav_batched_env_steps_per_s"] = batched * 10 * task.horizon / best
    out["cpus"] = os.cpu_count()
    print(json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in out.items()}, indent=1))


if __name__ == "__main__":
    main()
