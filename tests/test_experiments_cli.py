"""``sb3-twinning``: bad paths, ids and values end with one line on stderr and exit status 2."""

from __future__ import annotations

import pytest

from sb3_twinning.experiments.cli import main


def exit_message(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """Run ``main(argv)``, check it exits with status 2, and return its one-line stderr message."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as caught:
        main(argv)
    assert caught.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("sb3-twinning: error: "), err
    return err


def test_missing_conf_file(capsys, tmp_path):
    missing = tmp_path / "nope.yml"
    assert str(missing) in exit_message(["train", "--conf", str(missing)], capsys)


def test_unknown_env_id(capsys):
    assert "--env Foo-v0" in exit_message(["train", "--env", "Foo-v0"], capsys)


def test_conf_without_the_env_key(capsys, tmp_path):
    conf = tmp_path / "other.yml"
    conf.write_text("CartPole-v1:\n  gamma: 0.9\n")
    err = exit_message(["train", "--conf", str(conf)], capsys)
    assert str(conf) in err and "'FWMAV-v0'" in err and "CartPole-v1" in err


def test_conf_that_does_not_parse(capsys, tmp_path):
    conf = tmp_path / "broken.yml"
    conf.write_text("FWMAV-v0:\n  gamma: [0.9\n  tau: 0.01\n")
    err = exit_message(["train", "--conf", str(conf)], capsys)
    assert str(conf) in err and "not valid YAML" in err


def test_conf_with_a_bad_value(capsys, tmp_path):
    conf = tmp_path / "bad.yml"
    conf.write_text("FWMAV-v0:\n  gamma: 1.5\n")
    err = exit_message(["train", "--conf", str(conf)], capsys)
    assert "gamma = 1.5" in err and "[0, 1]" in err


def test_conf_with_code_in_policy_kwargs(capsys, tmp_path):
    conf = tmp_path / "evil.yml"
    conf.write_text("FWMAV-v0:\n  policy_kwargs: \"__import__('os').system('x')\"\n")
    err = exit_message(["train", "--conf", str(conf)], capsys)
    assert "__import__('os').system('x')" in err and "is not allowed" in err


def test_default_conf_is_the_packaged_file_of_the_algo(capsys, monkeypatch, tmp_path):
    asked = []

    def fake_default_path(algo):
        asked.append(algo)
        return tmp_path / f"packaged_{algo}.yml"

    monkeypatch.setattr("sb3_twinning.hyperparams.default_path", fake_default_path)
    err = exit_message(["train", "--algo", "ddpg"], capsys)
    assert asked == ["ddpg"] and "packaged_ddpg.yml" in err


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["reproduce", "case1", "--seeds", "0"], "--seeds 0"),
        (["reproduce", "case1", "--episodes", "5"], "--episodes 5"),
        (["reproduce", "case1", "--episodes", "0"], "--episodes 0"),
        (["train", "--episodes", "3"], "--episodes 3"),
    ],
)
def test_bad_budgets(capsys, argv, named):
    assert named in exit_message(argv, capsys)


def test_out_that_is_a_file(capsys, tmp_path):
    taken = tmp_path / "results.txt"
    taken.write_text("not a folder")
    err = exit_message(["reproduce", "case1", "--out", str(taken)], capsys)
    assert f"--out {taken}: exists and is not a folder" in err


def test_out_below_a_file(capsys, tmp_path):
    taken = tmp_path / "results.txt"
    taken.write_text("not a folder")
    err = exit_message(["reproduce", "case1", "--out", str(taken / "run")], capsys)
    assert f"--out {taken / 'run'}: cannot write there (Not a directory)" in err


def test_bad_worker_count(capsys):
    assert "--workers 0" in exit_message(["reproduce", "case1", "--workers", "0"], capsys)


def test_an_env_rt_cannot_use_is_one_line(capsys):
    err = exit_message(["train", "--env", "CartPole-v1"], capsys)
    assert (
        "RTDDPG needs 1-D Box observation and action spaces; the env CartPole-v1 has action space Discrete(2)"
        in err
    )


def test_train_any_registered_box_env(tmp_path, capsys):
    """Pendulum-v1 with the shipped entry of rttd3.yml; MountainCarContinuous-v0 (no shipped entry) with the
    generic defaults; DDPG (SB3's) needs a budget."""
    main(
        ["train", "--algo", "rttd3", "--env", "Pendulum-v1", "--steps", "400", "--save", str(tmp_path / "p")]
    )
    out = capsys.readouterr().out
    assert "rttd3: 2 episodes" in out and (tmp_path / "p.zip").exists()
    assert "rttd3: training on Pendulum-v1 for 400 env steps" in out  # not a terminal: progress lines
    assert "rttd3: 200/400 steps, 1 episode, last episode return" in out and "rttd3: 400/400 steps" in out
    main(
        [
            "train",
            "--algo",
            "rtddpg",
            "--env",
            "MountainCarContinuous-v0",
            "--steps",
            "999",
            "--save",
            str(tmp_path / "m"),
        ]
    )
    out = capsys.readouterr().out
    assert "no shipped settings for MountainCarContinuous-v0 in rtddpg.yml; using the defaults" in out
    assert (
        "rtddpg: 3 episodes" in out and (tmp_path / "m.zip").exists()
    )  # GP episodes that reach the goal end early
    err = exit_message(["train", "--algo", "td3", "--env", "Pendulum-v1"], capsys)
    assert "give --steps or --episodes" in err


def test_help_is_plain_text_with_every_default(capsys):
    pages = []
    for argv in (["--help"], ["train", "--help"], ["reproduce", "--help"]):
        with pytest.raises(SystemExit) as caught:
            main(argv)
        assert caught.value.code == 0
        pages.append(capsys.readouterr().out)
    text = " ".join("\n".join(pages).split())  # as one line: argparse wraps to the terminal's width
    for markup in ("``", "::", ":class:", ":func:", "(default: None)", "(default: True)"):
        assert markup not in text, markup
    for said in (
        "--out OUT output folder, created if needed (default: out/reproduce)",
        "(default: auto)",  # --backend
        "--seed SEED random seed (default: 0)",
        "--side-studies, --no-side-studies",
        "(default: on)",
        "--overwrite",
        "--fresh",
    ):
        assert said in text, said
    assert "--ablation" not in text
    with pytest.raises(SystemExit):
        main(["reproduce", "case1", "--no-ablation"])  # one flag pair, no aliases


def test_train_refuses_to_overwrite_a_model(capsys, tmp_path):
    saved = tmp_path / "m.zip"
    saved.write_bytes(b"an earlier model")
    err = exit_message(["train", "--save", str(tmp_path / "m")], capsys)
    assert f"--save {saved}: exists; give --overwrite to replace it, or another --save" in err
    assert saved.read_bytes() == b"an earlier model"


@pytest.mark.parametrize(
    ("setting", "said"),
    [
        (
            'policy_kwargs: "dict(net_arch=[-1])"',
            "RuntimeError: Trying to create tensor with negative dimension",
        ),
        ("nope: 1", "TypeError: DDPG.__init__() got an unexpected keyword argument 'nope'"),
    ],
)
def test_a_constructor_error_is_one_line(capsys, tmp_path, setting, said):
    conf = tmp_path / "c.yml"
    conf.write_text(f"Pendulum-v1:\n  {setting}\n")
    argv = ["train", "--algo", "ddpg", "--env", "Pendulum-v1", "--conf", str(conf), "--steps", "10"]
    err = exit_message([*argv, "--save", str(tmp_path / "m")], capsys)
    assert f"DDPG on Pendulum-v1: {said}" in err


def test_reproduce_without_an_extra_is_one_line(capsys, tmp_path, monkeypatch):
    import runner_jobs

    from sb3_twinning.experiments import cli, runner

    def no_ray(*args, **kwargs):
        raise ImportError("the Ray backend needs the extra: pip install 'sb3-twinning[ray]'")

    monkeypatch.setattr(cli, "JOB_FUNCTION", runner_jobs.records)
    monkeypatch.setattr(runner, "_run_ray", no_ray)
    capsys.readouterr()
    with pytest.raises(SystemExit) as caught:
        main(f"reproduce case1 --seeds 1 --episodes 6 --out {tmp_path} --backend ray".split())
    err = capsys.readouterr().err
    assert caught.value.code == 2 and "Traceback" not in err
    assert (
        err.splitlines()[-1]
        == "sb3-twinning: error: the Ray backend needs the extra: pip install 'sb3-twinning[ray]'"
    )


def test_progress_lines_count_the_steps_of_this_learn(capsys):
    """A model that already has steps (a resumed run): done and total both count from this learn's start."""
    import re

    from stable_baselines3 import DDPG

    from sb3_twinning.experiments.cli import ProgressLines

    model = DDPG("MlpPolicy", "Pendulum-v1", learning_starts=10_000, policy_kwargs={"net_arch": [8]}, seed=0)
    model.learn(200)
    capsys.readouterr()
    model.learn(400, callback=ProgressLines("ddpg"), reset_num_timesteps=False)
    lines = capsys.readouterr().out.splitlines()
    counts = [tuple(int(n) for n in re.match(r"ddpg: (\d+)/(\d+) steps", line).groups()) for line in lines]
    assert counts == [(done, 400) for done in range(40, 401, 40)]
    assert lines[-1].startswith("ddpg: 400/400 steps, 2 episodes, last episode return")


def test_the_model_selection_alone_says_nothing_of_runs(tmp_path, monkeypatch, capsys):
    from sb3_twinning.experiments import model_selection

    def fake_selection(argv):
        folder = argv[argv.index("--out") + 1]
        with open(f"{folder}/table.csv", "w") as table:
            table.write("model,n_weights,rho_x,rho_z,rho_theta,test_error\nM3,39,1,1,1,0\n")

    monkeypatch.setattr(model_selection, "main", fake_selection)
    main(["reproduce", "model-selection", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "| M3 | 39 |" in out and "no training runs" in out and "ran all" not in out
    assert "Runs: no training runs." in (tmp_path / "report.md").read_text()
