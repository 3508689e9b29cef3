"""The example scripts run (tiny budgets)."""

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
