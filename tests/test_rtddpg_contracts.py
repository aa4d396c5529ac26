"""SB3 contracts RT cannot honour are refused with a clear error: wrappers and extractors that change what
the policy sees, several envs, corrupt save files, out-of-range DDPG settings."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from rt_toy import N_STEPS, ToyLinearEnv, make_toy_rt
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecMonitor, VecNormalize

from sb3_twinning import RTDDPG, make_ddpg_baseline
from sb3_twinning.common.validation import is_integer, is_real, real_array


class Scaled(BaseFeaturesExtractor):
    """A features extractor that multiplies the observation by 10."""

    def __init__(self, observation_space, features_dim: int = 2) -> None:
        super().__init__(observation_space, features_dim)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return 10.0 * observations


def test_a_features_extractor_is_refused():
    kwargs = dict(net_arch=dict(pi=[], qf=[8]), n_critics=1, features_extractor_class=Scaled)
    with pytest.raises(ValueError, match="features extractor \\(Scaled\\)"):
        make_toy_rt(policy_kwargs=kwargs)


@pytest.mark.parametrize(
    ("wrap", "name"),
    [
        (lambda v: VecNormalize(v), "VecNormalize"),
        (lambda v: VecFrameStack(v, 4), "VecFrameStack"),
    ],
)
def test_observation_changing_vec_wrappers_are_refused(wrap, name):
    env = wrap(DummyVecEnv([ToyLinearEnv]))
    with pytest.raises(ValueError, match=f"RT cannot train through {name}"):
        make_toy_rt(env=env)


def test_transparent_wrappers_and_a_plain_env_are_accepted():
    model = make_toy_rt(env=VecMonitor(DummyVecEnv([ToyLinearEnv])))
    model.learn(20)


def test_several_envs_are_refused_at_construction_load_and_set_env(tmp_path):
    two = DummyVecEnv([ToyLinearEnv, ToyLinearEnv])
    with pytest.raises(ValueError, match="n_envs=2"):
        make_toy_rt(env=two)
    model = make_toy_rt()
    with pytest.raises(ValueError, match="n_envs=2"):
        model.set_env(two)
    with pytest.raises(ValueError, match="RT cannot train through VecNormalize"):
        model.set_env(VecNormalize(DummyVecEnv([ToyLinearEnv])))
    model.save(tmp_path / "toy")
    with pytest.raises(ValueError, match="n_envs=2"):
        RTDDPG.load(tmp_path / "toy", env=two, twin=model.twin)


def test_corrupt_save_files_raise_one_error_naming_the_file(tmp_path):
    model = make_toy_rt()
    model.save(tmp_path / "good")
    whole = (tmp_path / "good.zip").read_bytes()
    (tmp_path / "truncated.zip").write_bytes(whole[: len(whole) // 2])
    (tmp_path / "garbage.zip").write_bytes(b"not a zip at all" * 10)
    for name in ("truncated", "garbage"):
        with pytest.raises(ValueError, match=f"{name}.zip"):
            RTDDPG.load(tmp_path / name, twin=model.twin)
    with pytest.raises(ValueError, match="no RTDDPG save file"):
        RTDDPG.load(tmp_path / "missing")
    import zipfile

    with zipfile.ZipFile(tmp_path / "good.zip") as src, zipfile.ZipFile(tmp_path / "partial.zip", "w") as dst:
        for item in src.namelist():
            if item != "policy.pth":
                dst.writestr(item, src.read(item))
    with pytest.raises(
        ValueError, match=r"partial.zip is not a complete RTDDPG save: it has no \['policy.pth'\]"
    ):
        RTDDPG.load(tmp_path / "partial.zip", twin=model.twin)
    assert RTDDPG.load(tmp_path / "good", twin=model.twin).n_real_episodes == model.n_real_episodes


def _rewrite_member(source, target, name, content):
    import zipfile

    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.namelist():
            dst.writestr(item, content if item == name else src.read(item))


def test_a_save_whose_data_is_not_json_or_not_rt_is_named(tmp_path):
    from stable_baselines3 import DDPG

    model = make_toy_rt()
    model.save(tmp_path / "good")
    _rewrite_member(tmp_path / "good.zip", tmp_path / "nojson.zip", "data", b"{not json")
    with pytest.raises(ValueError, match=r"nojson.zip: its 'data' member is not JSON"):
        RTDDPG.load(tmp_path / "nojson.zip", twin=model.twin)
    _rewrite_member(tmp_path / "good.zip", tmp_path / "deep.zip", "data", b"[" * 100_000 + b"]" * 100_000)
    with pytest.raises(
        ValueError, match=r"deep.zip: its 'data' member is not JSON SB3 can read \(nested too deeply"
    ):
        RTDDPG.load(tmp_path / "deep.zip", twin=model.twin)
    _rewrite_member(tmp_path / "good.zip", tmp_path / "latin.zip", "data", b"\xff{}")
    with pytest.raises(ValueError, match=r"latin.zip: its 'data' member is not UTF-8 text"):
        RTDDPG.load(tmp_path / "latin.zip", twin=model.twin)
    _rewrite_member(tmp_path / "good.zip", tmp_path / "list.zip", "data", b"[1, 2]")
    with pytest.raises(
        ValueError, match=r"list.zip is not an RTDDPG save: its 'data' has no \['policy_class'"
    ):
        RTDDPG.load(tmp_path / "list.zip", twin=model.twin)
    DDPG("MlpPolicy", ToyLinearEnv()).save(tmp_path / "plain")
    with pytest.raises(
        ValueError, match=r"plain.zip is not a complete RTDDPG save: it has no \['rt_state.pth'\]"
    ):
        RTDDPG.load(tmp_path / "plain")


def test_load_does_not_hide_programming_errors(tmp_path, monkeypatch):
    """A bug inside loading (here a KeyError planted in the twin's set_state) is not reported as a bad file."""
    model = make_toy_rt()
    model.learn(2 * N_STEPS)
    model.save(tmp_path / "good")

    def broken(self, state):
        raise KeyError("planted")

    monkeypatch.setattr(type(model.twin), "set_state", broken)
    with pytest.raises(KeyError, match="planted"):
        RTDDPG.load(tmp_path / "good")


def test_the_rt_state_goes_through_sb3s_save_hooks(tmp_path):
    import json
    import zipfile

    from rt_toy import ToyTwin

    model = make_toy_rt(twin=ToyTwin)  # a factory: the twin is rebuilt at load, its state saved apart
    model.learn(2 * N_STEPS)
    assert "rt_state" in model._get_torch_save_params()[0]
    assert "twin" in model._excluded_save_params()  # rebuilt from its factory at load
    model.save(tmp_path / "m")
    with zipfile.ZipFile(tmp_path / "m.zip") as archive:
        assert "rt_state.pth" in archive.namelist()
        data = json.loads(archive.read("data"))
    assert "twin" not in data and "_rt_saved" not in data and "twin_factory" in data
    assert not hasattr(model, "_rt_saved")


def test_a_twin_state_that_a_save_cannot_hold_is_named(tmp_path):
    model = make_toy_rt()
    model.twin.get_state = lambda: {"w": object()}
    with pytest.raises(TypeError, match=r"\['w'\] is a object"):
        model.save(tmp_path / "m")


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("gamma", -3.0, "gamma must be in \\[0, 1\\], got -3.0"),
        ("tau", 1.5, "tau must be in"),
        ("batch_size", 0, "batch_size must be an integer >= 1"),
        ("learning_rate", float("nan"), "learning_rate must be a finite number"),
        ("learning_rate", 10**400, "learning_rate must be a finite number"),  # no float holds it
        ("tau", "0.5", "tau must be in \\[0, 1\\], got '0.5'"),
        ("gradient_steps", -2, "gradient_steps must be an integer >= 0, or -1"),
        ("gradient_steps", 2.0, "gradient_steps must be an integer >= 0, or -1 .*, got 2.0 \\(float\\)"),
        ("buffer_size", 1e6, "buffer_size must be an integer >= 1, got 1000000.0 \\(float\\)"),
        ("buffer_size", True, "buffer_size must be an integer >= 1, got True \\(bool\\)"),
    ],
)
def test_out_of_range_ddpg_settings_are_refused(key, value, message):
    """The constructors' rule (``sb3_twinning.common.validation``): a count is an int, never a float."""
    with pytest.raises(ValueError, match=message):
        make_toy_rt(**{key: value})
    with pytest.raises(ValueError, match=message):
        make_ddpg_baseline(ToyLinearEnv(), n_bootstrap_episodes=0, **{key: value})


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("assimilation_size", True, "assimilation_size must be an integer >= 1, got True \\(bool\\)"),
        ("assimilation_size", 0, "assimilation_size must be an integer >= 1, got 0"),
        ("n_bootstrap_episodes", 5.0, "n_bootstrap_episodes must be an integer >= 0, got 5.0 \\(float\\)"),
        ("n_mb_iterations", "3", "n_mb_iterations must be an integer >= 0, got '3' \\(str\\)"),
    ],
)
def test_rt_counts_are_integers(key, value, message):
    with pytest.raises(ValueError, match=message):
        make_toy_rt(**{key: value})


def test_numpy_counts_and_numbers_are_accepted():
    model = make_toy_rt(n_twin_iterations=np.int64(2), batch_size=np.int32(8))
    assert model.n_twin_iterations == 2 and type(model.n_twin_iterations) is int
    baseline = make_ddpg_baseline(
        ToyLinearEnv(), n_bootstrap_episodes=np.int64(1), episode_steps=N_STEPS, buffer_size=np.int64(100)
    )
    assert baseline.replay_buffer.size() == N_STEPS


def test_the_baseline_bootstrap_count_and_log_interval_are_counts():
    with pytest.raises(ValueError, match="n_bootstrap_episodes must be an integer >= 0, got 2.0 \\(float\\)"):
        make_ddpg_baseline(ToyLinearEnv(), n_bootstrap_episodes=2.0)
    with pytest.raises(ValueError, match="log_interval must be an integer >= 1 or None, got 2.0 \\(float\\)"):
        make_toy_rt().learn(N_STEPS, log_interval=2.0)


@pytest.mark.parametrize(
    ("value", "integer", "real"),
    [
        (3, True, True),
        (np.int64(3), True, True),
        (3.0, False, True),
        (np.float32(0.5), False, True),
        (True, False, False),
        ("3", False, False),
        (float("nan"), False, False),
        (float("inf"), False, False),
        (10**400, True, False),  # an int, but no float64 holds it
    ],
)
def test_the_one_rule_for_counts_and_numbers(value, integer, real):
    assert is_integer(value) is integer and is_real(value) is real


def test_an_int_beyond_float64_in_an_array_is_named():
    with pytest.raises(ValueError, match="weights must be numbers a float64 holds; found an integer beyond"):
        real_array([1.0, 10**400], "weights")


def test_policy_needs_a_flat_box_observation():
    from gymnasium import spaces

    from sb3_twinning import RTPolicy

    with pytest.raises(ValueError, match="1-D Box observation space"):
        RTPolicy(spaces.Box(-1, 1, (2, 2)), spaces.Box(-1, 1, (1,)), lambda _: 1e-3)
    assert RTPolicy(spaces.Box(-1, 1, (2,)), spaces.Box(-1, 1, (1,)), lambda _: 1e-3).live == "model_free"
