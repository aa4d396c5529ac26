"""Hyperparameter YAML files: literal-only ``policy_kwargs``, value checks, the shipped files' values."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.noise import NormalActionNoise
from torch import nn

from sb3_twinning.hyperparams import default_path
from sb3_twinning.hyperparams.reader import load_hyperparams, parse_policy_kwargs

DDPG_BLOCK = {
    "n_timesteps": 7500,
    "policy_kwargs": {"net_arch": {"pi": [], "qf": [256, 256]}, "n_critics": 1},
    "learning_rate": 1e-3,
    "buffer_size": 2000,
    "learning_starts": 0,
    "batch_size": 128,
    "tau": 0.01,
    "gamma": 0.99,
    "train_freq": (1, "episode"),
    "gradient_steps": 30,
}
RT_BLOCK = {
    "mode": "rt",
    "twin_start": "offline",
    "n_bootstrap_episodes": 5,
    "assimilation_size": 5,
    "assimilation_strategy": "max_variance",
    "n_twin_iterations": 50,
    "n_mb_iterations": 30,
    "referee": {
        "c_m": 2,
        "c_pi": 5,
        "c_w": 5,
        "t_j": 1.0,
        "t_ji": 0.8,
        "t_w": 0.05,
        "rvet_low": 0.0,
        "rvet_high": 40.0,
        "window": 5,
        "rvet_rel_tol": 1e-2,
    },
}


@pytest.mark.parametrize(
    ("algo", "expected"),
    [
        ("ddpg", {**DDPG_BLOCK, "policy": "MlpPolicy"}),
        ("rtddpg", {**DDPG_BLOCK, "policy": "RTPolicy", **RT_BLOCK}),
    ],
)
def test_shipped_files_parse_to_their_values(algo, expected):
    params = load_hyperparams(default_path(algo), "FWMAV-v0", 3)
    noise = params.pop("action_noise")
    assert params == expected
    assert isinstance(noise, NormalActionNoise)
    np.testing.assert_array_equal(noise._mu, np.zeros(3))
    np.testing.assert_array_equal(noise._sigma, np.full(3, 0.1))


def test_policy_kwargs_literals_dicts_and_activations():
    text = "dict(net_arch=dict(pi=[], qf=[256, 256]), n_critics=1, activation_fn=nn.Tanh)"
    assert parse_policy_kwargs(text) == {
        "net_arch": {"pi": [], "qf": [256, 256]},
        "n_critics": 1,
        "activation_fn": nn.Tanh,
    }
    text = "{'a': (-1, 2.5), 'b': {1, 2}, 'c': None, 'd': th.nn.ELU, 'e': torch.nn.LeakyReLU, 'f': nn.ReLU}"
    assert parse_policy_kwargs(text) == {
        "a": (-1, 2.5),
        "b": {1, 2},
        "c": None,
        "d": nn.ELU,
        "e": nn.LeakyReLU,
        "f": nn.ReLU,
    }


@pytest.mark.parametrize(
    ("text", "offending"),
    [
        ("().__class__.__base__.__subclasses__()", "().__class__.__base__.__subclasses__()"),
        ("__import__('os').system('x')", "__import__('os').system('x')"),
        ("dict(a=__import__('os'))", "__import__('os')"),
        ("dict(a=nn.Sigmoid)", "nn.Sigmoid"),
        ("dict(a=1 + 2)", "1 + 2"),
        ("dict(**other)", "dict(**other)"),
        ("dict([('a', 1)])", "dict([('a', 1)])"),
        ("dict(a=-nn.ReLU)", "-nn.ReLU"),
        ("dict(a=lambda: 0)", "lambda: 0"),
    ],
)
def test_policy_kwargs_code_is_rejected(text, offending):
    with pytest.raises(ValueError, match="is not allowed") as caught:
        parse_policy_kwargs(text)
    message = str(caught.value)
    assert repr(offending) in message and "nn.ReLU" in message and "literals" in message


def test_policy_kwargs_payload_never_runs(tmp_path):
    marker = tmp_path / "ran"
    conf = tmp_path / "evil.yml"
    payload = f"dict(x=__import__('pathlib').Path({str(marker)!r}).touch())"
    conf.write_text(f'FWMAV-v0:\n  policy_kwargs: "{payload}"\n')
    with pytest.raises(ValueError, match="is not allowed"):
        load_hyperparams(conf, "FWMAV-v0", 3)
    assert not marker.exists()


@pytest.mark.parametrize(
    ("text", "match"),
    [("dict(a=", "not a Python expression"), ("[1, 2]", "must be a dict"), ("{[1]: 2}", "unhashable")],
)
def test_policy_kwargs_must_be_a_dict_expression(text, match):
    with pytest.raises(ValueError, match=match):
        parse_policy_kwargs(text)


@pytest.mark.parametrize(
    ("key", "text", "value", "allowed"),
    [
        ("gamma", "-0.1", -0.1, "[0, 1]"),
        ("gamma", "1.5", 1.5, "[0, 1]"),
        ("gamma", "true", True, "[0, 1]"),
        ("gamma", "'0.9'", "0.9", "[0, 1]"),
        ("tau", "1.01", 1.01, "[0, 1]"),
        ("learning_rate", "-1.0e-3", -1e-3, ">= 0"),
        ("learning_rate", ".inf", float("inf"), ">= 0"),
        ("batch_size", "0", 0, ">= 1"),
        ("buffer_size", "-5", -5, ">= 1"),
        ("n_timesteps", "0", 0, ">= 1"),
        ("learning_starts", "-1", -1, ">= 0"),
        ("noise_std", "-0.1", -0.1, ">= 0"),
        ("gradient_steps", "2.9", 2.9, "an integer >= 0, or -1"),
        ("gradient_steps", "-2", -2, "an integer >= 0, or -1"),
        ("n_bootstrap_episodes", "true", True, "an integer >= 0"),
        ("assimilation_size", "0", 0, "an integer >= 1"),
        ("n_mb_iterations", "-1", -1, "an integer >= 0"),
        ("policy_delay", "0", 0, "an integer >= 1"),
        ("buffer_size", "1e6", "1e6", "an integer >= 1"),  # PyYAML reads a bare 1e6 as a string
        ("gamma", "1" + "0" * 400, 10**400, "[0, 1]"),  # an int no float64 holds
    ],
)
def test_values_out_of_range_are_rejected(tmp_path, key, text, value, allowed):
    conf = tmp_path / "conf.yml"
    conf.write_text(f"FWMAV-v0:\n  {key}: {text}\n")
    with pytest.raises(ValueError) as caught:
        load_hyperparams(conf, "FWMAV-v0", 3)
    message = str(caught.value)
    assert f"{key} = {value!r}" in message and allowed in message and str(conf) in message


def test_values_on_the_boundary_are_accepted(tmp_path):
    conf = tmp_path / "conf.yml"
    conf.write_text(
        "FWMAV-v0:\n  gamma: 1.0\n  tau: 1\n  learning_starts: 0\n  noise_type: normal\n  noise_std: 0\n"
    )
    params = load_hyperparams(conf, "FWMAV-v0", 2)
    assert params["gamma"] == 1.0 and params["tau"] == 1 and params["learning_starts"] == 0
    np.testing.assert_array_equal(params["action_noise"]._sigma, np.zeros(2))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("FWMAV-v0: [1, 2\n", "is not valid YAML.*line"),
        ("- 1\n- 2\n", "must map env ids"),
        ("FWMAV-v0: 3\n", "must map names to values"),
        ("FWMAV-v0:\n  noise_type: ou\n", "noise_type 'ou'"),
        ("FWMAV-v0:\n  noise_type: normal\n", "needs noise_std"),
        (
            "FWMAV-v0:\n  noise_std: 0.1\n",
            "noise_std = 0.1 needs noise_type \\(one of normal, ornstein-uhlenbeck\\)",
        ),
        (
            "FWMAV-v0:\n  noise_type: [normal]\n  noise_std: 0.1\n",
            "noise_type \\['normal'\\] is not supported; use one of",
        ),
        (
            "FWMAV-v0:\n  noise_type: {normal: 1}\n  noise_std: 0.1\n",
            "noise_type \\{'normal': 1\\} is not supported",
        ),
    ],
)
def test_malformed_files_are_rejected(tmp_path, text, match):
    conf = tmp_path / "conf.yml"
    conf.write_text(text)
    with pytest.raises(ValueError, match=match) as caught:
        load_hyperparams(conf, "FWMAV-v0", 3)
    assert str(conf) in str(caught.value)


def test_whole_float_counts_become_ints(tmp_path):
    """rl-zoo3 files write ``n_timesteps: !!float 1e6``; a whole float count is that int, never a float (the
    constructors, which refuse floats, get ints)."""
    conf = tmp_path / "conf.yml"
    conf.write_text(
        "FWMAV-v0:\n  n_timesteps: !!float 1e4\n  batch_size: 128.0\n  gradient_steps: -1.0\n"
        "  buffer_size: 1.0e+6\n  n_bootstrap_episodes: 5.0\n"
    )
    params = load_hyperparams(conf, "FWMAV-v0", 3)
    assert params == {
        "n_timesteps": 10000,
        "batch_size": 128,
        "gradient_steps": -1,
        "buffer_size": 1_000_000,
        "n_bootstrap_episodes": 5,
    }
    assert all(type(value) is int for value in params.values())


@pytest.mark.parametrize("value", [["normal"], "normal", 0.1])
def test_an_action_noise_that_is_not_one_is_refused(value):
    from sb3_twinning.common.noise import resolve_action_noise

    with pytest.raises(ValueError, match="action_noise must be an SB3 ActionNoise, None or 'default', got "):
        resolve_action_noise(value, 3)
