"""rl-zoo3 integration (optional extra ``[zoo]``): train RTDDPG and DDPG on a tiny budget, enjoy RTDDPG."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rl_zoo3")

HYPERPARAMS = Path(__file__).resolve().parents[1] / "hyperparams"


def zoo(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "sb3_twinning.zoo", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize("algo", ["rtddpg", "ddpg"])
def test_zoo_train_and_enjoy(algo, tmp_path):
    conf = str(HYPERPARAMS / f"{algo}.yml")
    train = zoo("train", "--algo", algo, "--env", "FWMAV-v0", "-conf", conf, "-n", "210",
                "--log-folder", "logs", "--eval-freq", "-1", "--seed", "0", cwd=tmp_path)  # fmt: skip
    assert train.returncode == 0, train.stderr[-3000:]
    assert (tmp_path / "logs" / algo / "FWMAV-v0_1" / "FWMAV-v0.zip").exists()
    if algo == "rtddpg":
        enjoy = zoo("enjoy", "--algo", algo, "--env", "FWMAV-v0", "-f", "logs", "--no-render", "-n", "60",
                    "--exp-id", "1", cwd=tmp_path)  # fmt: skip
        assert enjoy.returncode == 0, enjoy.stderr[-3000:]
        assert "Mean reward" in enjoy.stdout


def test_unknown_command():
    from sb3_twinning.zoo import main

    with pytest.raises(SystemExit, match="usage"):
        main(["fly"])
