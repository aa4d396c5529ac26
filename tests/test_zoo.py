"""rl-zoo3 integration (optional extra ``[zoo]``): train RTDDPG and DDPG on a tiny budget, enjoy RTDDPG;
Optuna tuning (``-optimize``, docs/tuning.md): a 2-trial study end to end, the samplers and the tunable classes."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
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
        ("ddpg_bootstrap", "FWMAV-v0", 60),  # 5 bootstrap episodes when built, then 2 of DDPG
        ("rtddpg", "Pendulum-v1", 1200),  # 5 bootstrap episodes of 200 steps, then one RT episode
        ("rttd3", "Pendulum-v1", 1200),
    ],
)
def test_zoo_train_and_enjoy(algo, env, steps, tmp_path):
    conf = str(HYPERPARAMS / f"{algo}.yml")
    train = zoo(
        "train",
        "--algo",
        algo,
        "--env",
        env,
        "-conf",
        conf,
        "-n",
        str(steps),
        "--log-folder",
        "logs",
        "--eval-freq",
        "-1",
        "--seed",
        "0",
        cwd=tmp_path,
    )
    assert train.returncode == 0, train.stderr[-3000:]
    assert (tmp_path / "logs" / algo / f"{env}_1" / f"{env}.zip").exists()
    if algo.startswith("rt"):
        enjoy = zoo(
            "enjoy",
            "--algo",
            algo,
            "--env",
            env,
            "-f",
            "logs",
            "--no-render",
            "-n",
            "60" if env == "FWMAV-v0" else "210",
            "--exp-id",
            "1",
            cwd=tmp_path,
        )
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


# -- files are data (issue 19, item 2; docs/security.md) -------------------------------------------------
PLANT = '"touch PWNED"'
#: The same as a Python call, for a double-quoted YAML string.
PLANT_CALL = "__import__('os').system('touch PWNED')"


def _refused(out: subprocess.CompletedProcess, *words: str) -> None:
    """Exit status 2 and one line on stderr that names the file and what is refused."""
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2, out.stderr[-3000:]
    assert len(lines) == 1 and lines[0].startswith("sb3_twinning.zoo: refused: "), out.stderr[-3000:]
    for word in words:
        assert word in lines[0], (word, lines[0])


@needs_zoo
@pytest.mark.parametrize(
    ("entry", "refusal"),
    [
        (f'policy_kwargs: "{PLANT_CALL}"', " [FWMAV-v0]: policy_kwargs: "),
        (
            f"policy: !!python/object/apply:os.system [{PLANT}]",
            ", line 4: the YAML tag !!python/object/apply:os.system",
        ),
        (f"callback:\n    - subprocess.getoutput: {{cmd: {PLANT}}}", " [FWMAV-v0]: callback = "),
        (f'normalize: "{PLANT_CALL}"', " [FWMAV-v0]: normalize = "),
    ],
    ids=["policy_kwargs", "python-tag", "callback", "normalize"],
)
def test_zoo_train_refuses_a_conf_that_runs_code(tmp_path, entry, refusal):
    conf = tmp_path / "received.yml"
    conf.write_text(f"# a file someone sent\nFWMAV-v0:\n  n_timesteps: 60\n  {entry}\n")
    out = zoo("train", "--algo", "ddpg", "--env", "FWMAV-v0", "-conf", str(conf), "-n", "60", cwd=tmp_path)
    assert not (tmp_path / "PWNED").exists()
    _refused(out, f"{conf}{refusal}")


@needs_zoo
def test_zoo_train_refuses_a_python_conf(tmp_path):
    conf = tmp_path / "received.py"
    conf.write_text("open('PWNED', 'w').close()\nhyperparams = {}\n")
    out = zoo("train", "--algo", "ddpg", "--env", "FWMAV-v0", "-conf", str(conf), cwd=tmp_path)
    assert not (tmp_path / "PWNED").exists()
    _refused(out, str(conf), "YAML files (.yml, .yaml) only")


@needs_zoo
def test_zoo_train_refuses_a_stray_vecnormalize_pickle(tmp_path):
    """Without -i, rl-zoo3 unpickles ``<env>/vecnormalize.pkl`` of the current folder."""
    import pickle

    class Plant:
        def __reduce__(self):
            return __import__("os").system, ("touch PWNED",)

    (tmp_path / "FWMAV-v0").mkdir()
    (tmp_path / "FWMAV-v0" / "vecnormalize.pkl").write_bytes(pickle.dumps(Plant()))
    conf = str(HYPERPARAMS / "ddpg.yml")
    out = zoo("train", "--algo", "ddpg", "--env", "FWMAV-v0", "-conf", conf, "-n", "60", cwd=tmp_path)
    assert not (tmp_path / "PWNED").exists()
    _refused(out, str(Path("FWMAV-v0", "vecnormalize.pkl")), "would unpickle")


@needs_zoo
@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("config.yml", f"!!python/object/apply:os.system [{PLANT}]\n"),
        (
            "args.yml",
            f"!!python/object/apply:collections.OrderedDict\n- - - env\n    - !!python/object/apply:os.system [{PLANT}]\n",
        ),
        (
            "config.yml",
            f"!!python/object/apply:collections.OrderedDict\n- - - env_wrapper\n    - - pydoc.pipepager: {{cmd: {PLANT}}}\n",
        ),
    ],
    ids=["config-tag", "args-nested-tag", "config-wrapper"],
)
def test_zoo_enjoy_refuses_a_run_folder_that_runs_code(tmp_path, name, text):
    """A received run folder (rl-zoo3 reads its config.yml and args.yml with yaml's unsafe loader, and imports
    the wrappers config.yml names) is refused before anything of it is loaded."""
    run = tmp_path / "logs" / "ddpg" / "FWMAV-v0_1"
    (run / "FWMAV-v0").mkdir(parents=True)
    (run / "FWMAV-v0.zip").write_bytes(b"")  # refused before the model (pickles, docs/security.md) is read
    (run / "FWMAV-v0" / name).write_text(text)
    out = zoo("enjoy", "--algo", "ddpg", "--env", "FWMAV-v0", "-f", "logs", "--no-render", cwd=tmp_path)
    assert not (tmp_path / "PWNED").exists()
    _refused(out, str(Path("logs", "ddpg", "FWMAV-v0_1", "FWMAV-v0", name)))


def test_a_saved_run_reads_as_data_with_rl_zoo3s_own_tags(tmp_path):
    """What rl-zoo3 writes (an OrderedDict; an activation class from --hyperparams) reads as plain data."""
    from collections import OrderedDict

    import yaml
    from torch import nn

    from sb3_twinning.zoo import check_saved_run, read_yaml

    saved = OrderedDict(policy="RTPolicy", policy_kwargs={"activation_fn": nn.Tanh}, normalize=False)
    (tmp_path / "config.yml").write_text(yaml.dump(saved))
    (tmp_path / "args.yml").write_text(yaml.dump(OrderedDict(env="FWMAV-v0", env_kwargs=None)))
    assert read_yaml(tmp_path / "config.yml") == dict(saved)
    check_saved_run(tmp_path)
    (tmp_path / "args.yml").write_text(yaml.dump({"x": nn.Sigmoid}))
    with pytest.raises(ValueError, match=r"args.yml, line 1: the YAML tag !!python/name:torch.nn.*Sigmoid"):
        check_saved_run(tmp_path)


def _save_run(folder: Path, config: dict, args: dict) -> None:
    """Write ``config.yml`` and ``args.yml`` as rl-zoo3's training does (its own ``_save_config``)."""
    from argparse import Namespace
    from collections import OrderedDict
    from types import SimpleNamespace

    from rl_zoo3.exp_manager import ExperimentManager

    folder.mkdir(parents=True, exist_ok=True)
    manager = SimpleNamespace(params_path=str(folder), save_path=str(folder.parent), args=Namespace(**args))
    ExperimentManager._save_config(manager, OrderedDict(sorted(config.items())))


@needs_zoo
def test_zoo_enjoy_replays_a_run_whose_files_hold_tuples(tmp_path):
    """rl-zoo3 writes ``!!python/tuple`` for a tuple among the hyperparameters (``train_freq: (1, 'episode')``)
    or the arguments (``--hyperparams``, ``--env-kwargs``): such a run reads as data and enjoys."""
    from stable_baselines3 import DDPG

    from sb3_twinning.zoo import check_saved_run, read_yaml

    run = tmp_path / "logs" / "ddpg" / "Pendulum-v1_1"
    config = {"policy": "MlpPolicy", "train_freq": (1, "episode"), "n_timesteps": 200}
    args = {"env": "Pendulum-v1", "env_kwargs": {"g": 9.81}, "hyperparams": {"train_freq": (1, "episode")}}
    _save_run(run / "Pendulum-v1", config, args)
    assert "!!python/tuple" in (run / "Pendulum-v1" / "config.yml").read_text()
    assert "!!python/tuple" in (run / "Pendulum-v1" / "args.yml").read_text()
    assert read_yaml(run / "Pendulum-v1" / "config.yml")["train_freq"] == (1, "episode")
    check_saved_run(run / "Pendulum-v1")
    DDPG("MlpPolicy", "Pendulum-v1", train_freq=(1, "episode"), seed=0).save(run / "Pendulum-v1.zip")
    out = zoo(
        "enjoy",
        "--algo",
        "ddpg",
        "--env",
        "Pendulum-v1",
        "-f",
        "logs",
        "--no-render",
        "-n",
        "5",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]


@needs_zoo
def test_rl_zoo3_reads_yaml_through_the_checks_while_the_entry_point_runs(tmp_path):
    """Checked, then swapped before rl-zoo3 reads it: rl-zoo3's own reads (``yaml.load`` with
    ``yaml.UnsafeLoader``) go through the same loader and checks, so the swapped file is refused, not run;
    yaml is rl-zoo3's again afterwards, and other modules' yaml is never changed."""
    from collections import OrderedDict

    import rl_zoo3.enjoy
    import rl_zoo3.utils
    import yaml

    from sb3_twinning.zoo import RefusedFile, check_saved_data, check_saved_run, checked_yaml_reads

    (tmp_path / "config.yml").write_text(yaml.dump(OrderedDict(normalize=False, train_freq=(1, "episode"))))
    check_saved_run(tmp_path)
    swaps = {
        "config.yml": f'!!python/object/apply:collections.OrderedDict\n- - - normalize\n    - "{PLANT_CALL}"\n',
        "args.yml": f"!!python/object/apply:os.system [{PLANT}]\n",
    }
    with checked_yaml_reads(check_saved_data):
        assert yaml.UnsafeLoader is not rl_zoo3.enjoy.yaml.UnsafeLoader  # only rl-zoo3's view changes
        assert rl_zoo3.utils.get_saved_hyperparams(str(tmp_path))[0]["train_freq"] == (1, "episode")
        (tmp_path / "config.yml").write_text(swaps["config.yml"])
        with pytest.raises(RefusedFile, match=r"config.yml: normalize = .* would evaluate"):
            rl_zoo3.utils.get_saved_hyperparams(str(tmp_path))
        (tmp_path / "args.yml").write_text(swaps["args.yml"])
        with (
            open(tmp_path / "args.yml") as f,
            pytest.raises(RefusedFile, match="args.yml, line 1: .*os.system"),
        ):
            rl_zoo3.enjoy.yaml.load(f, Loader=rl_zoo3.enjoy.yaml.UnsafeLoader)
    assert not (tmp_path / "PWNED").exists() and not Path("PWNED").exists()
    assert rl_zoo3.enjoy.yaml is yaml and rl_zoo3.utils.yaml is yaml


def test_train_hands_rl_zoo3_a_parsed_policy_kwargs_and_no_code():
    from torch import nn

    from sb3_twinning.zoo import RefusedFile, safe_hyperparams

    params = {
        "policy": "RTPolicy",
        "policy_kwargs": "dict(net_arch=dict(pi=[], qf=[8]), activation_fn=nn.ReLU)",
    }
    safe = safe_hyperparams(params, "f.yml [X]")
    assert safe["policy_kwargs"] == {"net_arch": {"pi": [], "qf": [8]}, "activation_fn": nn.ReLU}
    assert safe_hyperparams({"normalize": {"norm_obs": True}}, "f") == {"normalize": {"norm_obs": True}}
    for key, value, message in [
        ("policy", "evil.Policy", "names a module rl-zoo3 would import"),
        ("env_wrapper", "gymnasium.wrappers.TimeLimit", "names code rl-zoo3 would import and call"),
        ("vec_env_wrapper", "x.Y", "names code rl-zoo3 would import and call"),
        ("replay_buffer_class", "HerReplayBuffer", "is a string rl-zoo3 would evaluate as Python"),
        ("monitor_kwargs", "dict(a=1)", "is a string rl-zoo3 would evaluate as Python"),
    ]:
        with pytest.raises(RefusedFile, match=re.escape(f"f.yml [X]: {key} = {value!r} {message}")):
            safe_hyperparams({key: value}, "f.yml [X]")


# -- hyperparameter tuning (-optimize, docs/tuning.md) ----------------------------------------------------
RT_KEYS = {
    "n_twin_iterations",
    "n_mb_iterations",
    "twin_lr",
    "twin_policy_lr",
    "referee_t_j",
    "referee_t_ji",
    "referee_t_w",
    "gradient_steps",
}


def _check_in_space(params, space):
    """Every declared parameter was sampled, as an int where declared, inside its [low, high] or among its
    options."""
    from sb3_twinning.algorithms import INT_PARAMS, Choice
    from sb3_twinning.common.noise import ACTION_NOISES

    assert set(space) | {"noise_type"} == set(params)
    assert params["noise_type"] in ACTION_NOISES
    for name, spec in space.items():
        if isinstance(spec, Choice):
            assert params[name] in spec.options and type(params[name]) in map(type, spec.options), name
            continue
        low, high, _log = spec
        assert low <= params[name] <= high, (name, params[name], low, high)
        assert isinstance(params[name], int) == (name in INT_PARAMS), name


@needs_zoo
def test_zoo_optimize_two_trials_into_a_sqlite_study(tmp_path):
    """The issue's command (no -conf: the shipped rtddpg.yml), 2 trials of 7 episodes of 30 steps (5 GP
    bootstrap + 2), one 1-episode evaluation each; the study in the sqlite file has both, with RT's
    parameters in the declared ranges."""
    optuna = pytest.importorskip("optuna")
    from sb3_twinning.algorithms import ALGORITHMS

    out = zoo(
        "train",
        "--algo",
        "rtddpg",
        "--env",
        "FWMAV-v0",
        "-optimize",
        "--n-trials",
        "2",
        "--n-timesteps",
        "210",
        "--storage",
        f"sqlite:///{tmp_path}/tune.db",
        "--study-name",
        "t",
        "--n-evaluations",
        "1",
        "--eval-episodes",
        "1",
        "--no-optim-plots",
        "--seed",
        "0",
        "--log-folder",
        "logs",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    study = optuna.load_study(study_name="t", storage=f"sqlite:///{tmp_path}/tune.db")
    complete = study.get_trials(states=[optuna.trial.TrialState.COMPLETE])
    assert len(study.trials) == 2 and len(complete) == 2, [t.state for t in study.trials]
    for trial in complete:
        assert RT_KEYS <= set(trial.params)
        _check_in_space(trial.params, ALGORITHMS["rtddpg"].search_space)
        assert trial.value is not None and trial.value > -1e6  # a real evaluation, not SB3's -inf
    assert list((tmp_path / "logs" / "rtddpg").glob("report_FWMAV-v0_2-trials-210-*.csv"))


@needs_zoo
def test_zoo_optimize_the_ddpg_baseline(tmp_path):
    """``--algo ddpg_bootstrap`` (the shipped ddpg_bootstrap.yml): 2 trials of 2 DDPG episodes after the 5
    bootstrap ones; DDPG's parameters only, in their ranges; the trial's Monitor flew the bootstrap."""
    optuna = pytest.importorskip("optuna")
    from sb3_twinning.algorithms import DDPG_SEARCH_SPACE

    out = zoo(
        "train",
        "--algo",
        "ddpg_bootstrap",
        "--env",
        "FWMAV-v0",
        "-optimize",
        "--n-trials",
        "2",
        "--n-timesteps",
        "60",
        "--storage",
        f"sqlite:///{tmp_path}/tune.db",
        "--study-name",
        "d",
        "--n-evaluations",
        "1",
        "--eval-episodes",
        "1",
        "--no-optim-plots",
        "--log-folder",
        "logs",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    study = optuna.load_study(study_name="d", storage=f"sqlite:///{tmp_path}/tune.db")
    complete = study.get_trials(states=[optuna.trial.TrialState.COMPLETE])
    assert len(complete) == 2, [t.state for t in study.trials]
    for trial in complete:
        _check_in_space(trial.params, DDPG_SEARCH_SPACE)
        assert trial.value is not None and trial.value > -1e6


@pytest.fixture
def zoo_tables():
    """rl-zoo3's algorithm and Optuna tables, restored after the test."""
    pytest.importorskip("rl_zoo3")
    from rl_zoo3 import hyperparams_opt, utils

    tables = (utils.ALGOS, hyperparams_opt.HYPERPARAMS_SAMPLER, hyperparams_opt.HYPERPARAMS_CONVERTER)
    saved = [dict(t) for t in tables]
    yield tables
    for table, before in zip(tables, saved, strict=True):
        table.clear()
        table.update(before)


def test_register_puts_the_samplers_where_the_experiment_manager_looks(zoo_tables):
    import pickle

    import rl_zoo3.exp_manager as exp_manager

    from sb3_twinning import RTDDPG, RTTD3
    from sb3_twinning.common.baseline import BootstrappedDDPG
    from sb3_twinning.tuning import tunable
    from sb3_twinning.zoo import ZOO_ALGORITHMS, convert_params, make_sampler, register_algorithms

    assert sorted(ZOO_ALGORITHMS) == [
        "ddpg_bootstrap",
        "rtddpg",
        "rtsac",
        "rttd3",
    ]  # what the registry marks in_zoo
    register_algorithms(tunable_classes=True)
    for name in ZOO_ALGORITHMS:
        assert exp_manager.HYPERPARAMS_SAMPLER[name] is make_sampler(name)
        assert exp_manager.HYPERPARAMS_CONVERTER[name] is convert_params
    assert exp_manager.ALGOS["ddpg_bootstrap"] is BootstrappedDDPG  # not an RT algorithm: no tuning keys
    assert exp_manager.ALGOS["rtddpg"] is tunable(RTDDPG) and exp_manager.ALGOS["rttd3"] is tunable(RTTD3)
    assert tunable(RTDDPG).__name__ == "TunableRTDDPG" and pickle.loads(
        pickle.dumps(tunable(RTTD3))
    ) is tunable(RTTD3)
    register_algorithms()
    assert exp_manager.ALGOS["rtddpg"] is RTDDPG and exp_manager.ALGOS["rttd3"] is RTTD3


@pytest.mark.parametrize("algo", ["rtddpg", "rttd3"])
def test_sampled_values_are_in_range_and_reach_the_model(algo):
    """Real trials of an in-memory study: values in the declared ranges, and every one of them is what the
    constructed model uses; the referee fields that were not sampled stay as configured."""
    optuna = pytest.importorskip("optuna")
    from sb3_twinning import zoo as zoo_module
    from sb3_twinning.algorithms import ALGORITHMS

    sampler, space = zoo_module.make_sampler(algo), ALGORITHMS[algo].search_space
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    for _ in range(3):
        trial = study.ask()
        hp = sampler(trial, 3, 1, {})
        p = trial.params
        _check_in_space(p, space)
        model = zoo_module.tunable(ALGORITHMS[algo].cls)(
            env="FWMAV-v0", referee={"c_pi": 7, "t_j": 9.0}, model_based={"n_starts": 5}, **hp
        )
        assert model.gamma == pytest.approx(1 - p["one_minus_gamma"]) == trial.user_attrs["gamma"]
        assert model.batch_size == 2 ** p["batch_size_pow"] == trial.user_attrs["batch_size"]
        assert model.learning_rate == p["learning_rate"] and model.tau == p["tau"]
        assert model.gradient_steps == p["gradient_steps"] and model.train_freq.frequency == 1
        assert np.allclose(model.action_noise._sigma, p["noise_std"])
        assert (
            type(model.action_noise).__name__
            == {"normal": "NormalActionNoise", "ornstein-uhlenbeck": "OrnsteinUhlenbeckActionNoise"}[
                p["noise_type"]
            ]
        )
        assert model.n_twin_iterations == p["n_twin_iterations"]
        assert model.n_mb_iterations == p["n_mb_iterations"]
        assert model.twin.lr == p["twin_lr"] and model.twin.policy_lr == p["twin_policy_lr"]
        config = model.referee.config
        assert config.t_j == p["referee_t_j"] and config.t_ji == p["referee_t_ji"]
        assert config.t_w == p["referee_t_w"]
        assert config.c_pi == 7 and config.c_m == 2  # configured / default, not sampled
        mb = model.model_based
        assert (mb.terminal_value, mb.starts) == (p["model_based_terminal_value"], p["model_based_starts"])
        assert (mb.referee_starts, mb.guard) == (p["model_based_referee_starts"], p["model_based_guard"])
        assert mb.n_starts == 5  # configured, not sampled
        if algo == "rttd3":
            assert model.policy_delay == p["policy_delay"]
            assert model.target_policy_noise == p["target_policy_noise"]
        study.tell(trial, 0.0)


def test_converter_gives_yaml_hyperparameters():
    from sb3_twinning.zoo import convert_params

    params = {
        "one_minus_gamma": 0.01,
        "batch_size_pow": 7,
        "noise_type": "normal",
        "noise_std": 0.2,
        "n_mb_iterations": 12,
        "referee_t_j": 1.1,
    }
    assert convert_params(params) == {
        "gamma": 0.99,
        "batch_size": 128,
        "noise_type": "normal",
        "noise_std": 0.2,
        "n_mb_iterations": 12,
        "referee_t_j": 1.1,
    }


def test_rt_refuses_a_sampler_call_with_several_envs():
    optuna = pytest.importorskip("optuna")
    from sb3_twinning.zoo import make_sampler

    with pytest.raises(ValueError, match="n_envs: 1"):
        make_sampler("rtddpg")(optuna.trial.FixedTrial({}), 3, 4, {})


def test_twin_rates_are_checked():
    from sb3_twinning.tuning import set_twin_rates

    class Twin:
        lr = 0.02

    twin = Twin()
    set_twin_rates(twin, twin_lr=0.5)
    assert twin.lr == 0.5
    with pytest.raises(ValueError, match="twin.policy_lr, which Twin does not have"):
        set_twin_rates(twin, twin_policy_lr=0.1)
    with pytest.raises(ValueError, match="finite number > 0"):
        set_twin_rates(twin, twin_lr=0.0)


def test_the_tunable_class_logs_and_saves_as_the_plain_algorithm(tmp_path):
    from sb3_twinning import RTDDPG
    from sb3_twinning.tuning import tunable

    model = tunable(RTDDPG)(
        "FWMAV-v0", n_bootstrap_episodes=1, tensorboard_log=str(tmp_path), twin_policy_lr=0.5
    )
    model.learn(30)  # one (bootstrap) episode
    assert [p.name for p in tmp_path.iterdir()] == ["RTDDPG_1"]
    model.save(tmp_path / "model")
    loaded = RTDDPG.load(tmp_path / "model")
    assert type(loaded) is RTDDPG and loaded.n_real_episodes == 1
