"""rl-zoo3 integration (optional extra ``[zoo]``): train RTDDPG and DDPG on a tiny budget, enjoy RTDDPG."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

HYPERPARAMS = Path(__file__).resolve().parents[1] / "sb3_twinning" / "hyperparams"
needs_zoo = pytest.mark.skipif(
    __import__("importlib").util.find_spec("rl_zoo3") is None, reason="the [zoo] extra is not installed"
)


def zoo(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "sb3_twinning.zoo", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)


@needs_zoo
@pytest.mark.parametrize(
    ("algo", "env", "steps"),
    [
        ("rtddpg", "FWMAV-v0", 210),
        ("ddpg", "FWMAV-v0", 210),
        ("rttd3", "FWMAV-v0", 210),
        ("rtddpg", "Pendulum-v1", 1200),  # 5 bootstrap episodes of 200 steps, then one RT episode
        ("rttd3", "Pendulum-v1", 1200),
    ],
)
def test_zoo_train_and_enjoy(algo, env, steps, tmp_path):
    conf = str(HYPERPARAMS / f"{algo}.yml")
    train = zoo("train", "--algo", algo, "--env", env, "-conf", conf, "-n", str(steps),
                "--log-folder", "logs", "--eval-freq", "-1", "--seed", "0", cwd=tmp_path)  # fmt: skip
    assert train.returncode == 0, train.stderr[-3000:]
    assert (tmp_path / "logs" / algo / f"{env}_1" / f"{env}.zip").exists()
    if algo.startswith("rt"):
        enjoy = zoo("enjoy", "--algo", algo, "--env", env, "-f", "logs", "--no-render", "-n", "60" if env == "FWMAV-v0" else "210",
                    "--exp-id", "1", cwd=tmp_path)  # fmt: skip
        assert enjoy.returncode == 0, enjoy.stderr[-3000:]
        assert "Mean reward" in enjoy.stdout


def test_unknown_command_is_a_usage_error(capsys):
    from sb3_twinning.zoo import main

    with pytest.raises(SystemExit) as exit_info:
        main(["fly"])
    assert exit_info.value.code == 2 and "usage" in capsys.readouterr().err


def test_help_prints_and_exits_zero():
    out = zoo("--help", cwd=Path.cwd())
    assert out.returncode == 0, out.stderr
    assert "usage: python -m sb3_twinning.zoo" in out.stdout and "rl-zoo3" in out.stdout


def test_missing_zoo_is_named(monkeypatch, capsys):
    import sb3_twinning.zoo as zoo_module

    monkeypatch.setattr(zoo_module, "_zoo_available", lambda: False)
    with pytest.raises(SystemExit) as exit_info:
        zoo_module.main(["train", "--algo", "rtddpg"])
    assert exit_info.value.code == 2 and "pip install 'sb3-twinning[zoo]'" in capsys.readouterr().err
