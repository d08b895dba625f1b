"""The scripts in examples/ run as a user would run them, and say what they did."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run(script: str, *args: str) -> str:
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_own_robot_and_point_cloud(tmp_path):
    out = run("own_robot_point_cloud.py", str(tmp_path))
    assert "plan: converged, free on the sensed map: True" in out
    assert (tmp_path / "arm4_trajectory.json").exists() and (tmp_path / "arm4_trajectory.csv").exists()


@pytest.mark.parametrize(
    "script, expect", [("custom_critic.py", "query 1: "), ("custom_learner.py", "nearby-penalty (ours): ")]
)
def test_custom_critic_and_learner(script, expect):
    assert expect in run(script)
