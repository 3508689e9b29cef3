"""The example scripts run (tiny budgets)."""

import json
import math
import pathlib
import subprocess
import sys

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def test_cartpole_example_runs():
    out = subprocess.run(
        [
            sys.executable,
            str(EXAMPLES / "cartpole.py"),
            *("--iterations", "2", "--workers", "2", "--certify-trajectories", "20"),
        ],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    ).stdout
    assert "iteration  2:" in out and "mean policy: E[J] =" in out
    assert "on 20 fresh trajectories, empirical Bernstein" in out and "\n-> " in out


def test_bench_example_runs():
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "bench.py"), "--quick", "--no-ray", "--no-rust"],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    ).stdout
    figures = json.loads(out)
    for key in ("python_diag_ms", "python_full_ms", "local_1_episodes_per_s", "local_2_episodes_per_s",
                "nav_gym_1_episodes_per_s", "nav_batched_env_steps_per_s"):
        assert math.isfinite(figures[key]) and figures[key] > 0, (key, figures[key])


def test_portfolio_example_runs():
    out = subprocess.run(
        [
            sys.executable,
            str(EXAMPLES / "portfolio.py"),
            *("--budget", "120000", "--select-at", "20000", "--checkpoint-every", "10000"),
            *("--workers", "2", "--certify-trajectories", "20"),
        ],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    ).stdout
    assert "start 2: mean policy on 5 episodes" in out and "learns on" in out and "<- returned" in out
    assert "on 20 fresh trajectories, empirical Bernstein, best of 1 candidate" in out
