"""Every example runs as a script at a tiny budget."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: script → (arguments, text or texts its standard output must contain).
CASES: dict[str, tuple[list[str], str | tuple[str, ...]]] = {
    "quickstart.py": (["--episodes", "7"], "trained flight after 1.5 s"),
    "rt_vs_ddpg.py": (
        ["--seeds", "1", "--episodes", "7", "--out", "fig.png"],
        ("seed 0: RT\n", "seed 0: DDPG\n", "wrote fig.png"),  # progress, then the figure
    ),
    "model_selection.py": (["--iterations", "20", "--trajectories", "25", "--out", "ms"], "M3"),
    "case1_offline_twin.py": (["--episodes", "7", "--calibration-iterations", "20", "--out", "c1"], "DDPG"),
    "case2_online_twin.py": (["--episodes", "7"], "RT min-error"),
    "pendulum_twin.py": (["--train", "3", "--test", "3", "--steps", "60", "--iterations", "50"], "true ODE"),
    "case3_biased_drone.py": (
        ["--episodes", "7", "--calibration-iterations", "20", "--out", "c3"],
        "RT cop bias",
    ),
}


@pytest.mark.parametrize("script", sorted(CASES))
def test_example_runs(script, tmp_path):
    args, expected = CASES[script]
    result = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    for text in (expected,) if isinstance(expected, str) else expected:
        assert text in result.stdout, result.stdout[-3000:]


def test_every_example_is_covered():
    scripts = {p.name for p in EXAMPLES.glob("*.py") if not p.name.startswith("_")}
    assert scripts == set(CASES)
