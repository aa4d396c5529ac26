"""FWMAV-v0 as a gymnasium environment: registration, spaces, info, determinism, bad input."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_twinning  # noqa: F401  (registers FWMAV-v0)
from sb3_twinning.common.gp_actions import gp_action_sequences
from sb3_twinning.common.reward import TrackingReward
from sb3_twinning.envs.fwmav.config import DEG, FWMAVConfig
from sb3_twinning.envs.fwmav.database import generate_database
from sb3_twinning.envs.fwmav.env import FWMAVEnv

HOVER = np.array([63 * DEG, 0.0, 0.0])


@pytest.mark.parametrize("env_id", ["FWMAV-v0", "sb3_twinning:FWMAV-v0"])
def test_registered(env_id):
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    assert isinstance(env.unwrapped, FWMAVEnv)
    assert obs.dtype == np.float32 and obs.shape == (6,)
    np.testing.assert_array_equal(obs, [0, 0, 0, 0, -1, 0])  # e_0 = s_0 − s̃ at rest
    np.testing.assert_allclose(env.action_space.low, np.array([50, -30, -0.5]) * DEG, rtol=1e-6)
    np.testing.assert_allclose(env.action_space.high, np.array([88, 30, 0.5]) * DEG, rtol=1e-6)


def test_checkers_pass():
    # Only the advisory "use a normalised Box" warning is expected: the paper's actions are radians.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(FWMAVEnv(), skip_render_check=True)
    assert all("symmetric and normalized" in str(w.message) for w in caught), [str(w.message) for w in caught]
    sb3_check_env(FWMAVEnv(), warn=False)


def test_episode_is_30_cycles_truncated():
    env = gym.make("FWMAV-v0")
    env.reset(seed=0)
    for k in range(30):
        _, reward, terminated, truncated, info = env.step(HOVER)
        assert not terminated
        assert truncated == (k == 29)
        assert reward == pytest.approx(info["reward_position"] + info["reward_velocity"])
        assert info["reward_position"] <= 0 and info["reward_velocity"] <= 0
    for key in ("state", "end_state", "body_state", "action", "diverged"):
        assert key in info


def test_reward_is_eq2_of_observation():
    env = FWMAVEnv()
    env.reset()
    reward_fn = TrackingReward(env.config.reward_eta, env.config.reward_sigma)
    obs, reward, *_ = env.step(np.array([80 * DEG, 0.1, 0.0]))
    assert reward == pytest.approx(float(reward_fn(obs.astype(np.float64))), rel=1e-5)
    e = np.array([0.3, -0.2, 0.1, 0.05, -0.4, 0.02])
    h = np.exp(-(e[3:] ** 2) / np.asarray(env.config.reward_sigma) ** 2)
    expected = -np.sum(e[3:] ** 2) - env.config.reward_eta * np.sum((e[:3] * h) ** 2)
    assert float(reward_fn(e)) == pytest.approx(expected)


def test_reward_gradient_matches_finite_differences():
    reward_fn = TrackingReward(0.1, (0.2, 0.3, 0.25))
    e = np.random.default_rng(0).normal(size=(5, 6)) * 0.3
    eps = 1e-6
    fd = np.stack([(reward_fn(e + eps * d) - reward_fn(e - eps * d)) / (2 * eps) for d in np.eye(6)], axis=-1)
    np.testing.assert_allclose(reward_fn.gradient(e), fd, atol=1e-8)


def test_seeded_runs_identical():
    def run() -> np.ndarray:
        env = gym.make("FWMAV-v0")
        env.reset(seed=123)
        env.action_space.seed(123)
        return np.array([env.step(env.action_space.sample())[0] for _ in range(30)])

    np.testing.assert_array_equal(run(), run())


@pytest.mark.parametrize("bad", [[np.nan, 0, 0], [1.0, np.inf, 0.0]])
def test_non_finite_action_raises(bad):
    env = FWMAVEnv()
    env.reset()
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array(bad))


@pytest.mark.parametrize("bad", [[1.0, 0.0], np.zeros((1, 3)), "abc", [[1, 2, 3], [4, 5, 6]]])
def test_wrong_shape_raises(bad):
    env = FWMAVEnv()
    env.reset()
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_out_of_bounds_is_clipped_and_reported():
    env = FWMAVEnv()
    env.reset()
    _, _, _, _, info = env.step(np.array([2.0, -1.0, 0.3]))
    np.testing.assert_allclose(info["action"], [88 * DEG, -30 * DEG, 0.5 * DEG])
    env2 = FWMAVEnv()
    env2.reset()
    _, _, _, _, info2 = env2.step(info["action"])
    np.testing.assert_array_equal(info["state"], info2["state"])


@pytest.mark.parametrize("overrides", [{"max_abs_state": 0.5}, {"lift_slope": 1e200}])
def test_divergence_ends_episode_with_flag(overrides):
    env = FWMAVEnv(**overrides)
    obs, _ = env.reset()
    for _ in range(30):
        obs, reward, terminated, _, info = env.step(np.array([88 * DEG, 0.0, 0.0]))
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        if terminated:
            break
    assert terminated and info["diverged"]
    for key in ("state", "end_state", "body_state"):
        assert np.all(np.isfinite(info[key])), key


def test_info_has_the_same_keys_on_normal_and_diverged_steps():
    # Both are built by FWMAVEnv._step_info: a diverged step reports the same fields, not a reduced set.
    env = FWMAVEnv(max_abs_state=0.5)
    env.reset()
    normal = diverged = None
    for _ in range(30):
        _, _, terminated, _, info = env.step(np.array([88 * DEG, 0.0, 0.0]))
        if terminated:
            diverged = info
            break
        normal = info
    assert normal is not None and not normal["diverged"]
    assert diverged is not None and diverged["diverged"]
    assert set(diverged) == set(normal)
    for key, value in normal.items():
        assert np.shape(diverged[key]) == np.shape(value), key


def test_config_overrides_and_validation():
    env = gym.make(
        "FWMAV-v0", mass_scale=1.33, cop_shift=0.003, lift_slope=2.4, drag_base=0.1, drag_slope=2.0
    )
    cfg = env.unwrapped.config
    assert (cfg.mass, cfg.cop_shift, cfg.lift_slope, cfg.drag_base, cfg.drag_slope) == pytest.approx(
        (3.99e-3, 0.003, 2.4, 0.1, 2.0)
    )
    with pytest.raises(TypeError, match="unknown FWMAV-v0 parameter"):
        gym.make("FWMAV-v0", mass_scael=1.3)
    with pytest.raises(ValueError, match="mass_scale"):
        FWMAVConfig(mass_scale=-1.0)
    with pytest.raises(ValueError, match="substeps"):
        FWMAVConfig(substeps=0)
    with pytest.raises(ValueError, match="render_mode"):
        FWMAVEnv(render_mode="human")
    with pytest.raises(AttributeError):
        cfg.body_mass = 1.0  # frozen


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"n_cycles": 30.0}, "n_cycles must be an integer >= 1, got 30.0 \\(float\\)"),
        ({"n_cycles": True}, "n_cycles must be an integer"),
        ({"max_abs_state": 0.0}, "max_abs_state must be a finite positive number"),
        ({"max_abs_state": -5.0}, "max_abs_state must be a finite positive number"),
        ({"pitch_amplitude": float("nan")}, "pitch_amplitude must be a finite number, got nan"),
        ({"action_high": (1.5, 0.5, float("inf"))}, "action_high must be finite numbers"),
        ({"target": (0, 0, 0, 0, float("nan"), 0)}, "target must be finite numbers"),
        ({"pitch_amplitude": 2.0}, "pitch_amplitude must be in"),
        ({"mass_scale": True}, "mass_scale must be a finite number, got True"),
        ({"gravity": "9.81"}, "gravity must be a finite number, got '9.81'"),
        ({"gravity": 10**400}, "gravity must be a finite number, got 1000"),  # no float64 holds it
        ({"action_low": (True, 0.0, 0.0)}, "action_low must be numbers .* found True"),
        ({"action_low": (10**400, 0.0, 0.0)}, "action_low must be numbers a float64 holds"),
        (
            {"action_low": (-1e300, -1.0, -1.0)},
            "action_low = \\(-1e\\+300, -1.0, -1.0\\) is not allowed: the action space is float32, so every "
            "bound must lie within ±3.4028235e\\+38",
        ),
        ({"action_high": (1e300, 1.0, 1.0)}, "action_high = \\(1e\\+300, 1.0, 1.0\\) is not allowed"),
        (
            {"action_low": (1.0, -1.0, -1.0), "action_high": (1.0 + 1e-12, 1.0, 1.0)},
            "action_low must be < action_high also in float32",
        ),
        (
            {"reward_eta": 1e308},
            "reward_eta = 1e\\+308 is not allowed: .* reward_eta must be in \\[0, 1.13427e\\+32\\]",
        ),
        (
            {"max_abs_state": 1e300},
            "max_abs_state = 1e\\+300 .* max_abs_state \\+ max\\|target\\| must be <= 3.40",
        ),
        ({"target": (0, 0, 0, 0, 1e39, 0)}, "max_abs_state = 1000.0 with target .* beyond float32"),
        ({"max_abs_state": 2e19}, "max_abs_state = 2e\\+19 is not allowed: the reward can reach"),
    ],
)
def test_config_gaps_are_closed(overrides, message):
    with pytest.raises(ValueError, match=message):
        FWMAVConfig(**overrides)


def test_float32_bounds_and_finite_rewards_are_checked_through_gym_make():
    with pytest.raises(ValueError, match="action_low = .* float32"):
        gym.make("FWMAV-v0", action_low=(-1e300, -1.0, -1.0))
    with pytest.raises(ValueError, match="reward_eta = 1e\\+308"):
        gym.make("FWMAV-v0", reward_eta=1e308)
    # the limits leave every reachable observation and reward finite in float32
    env = FWMAVEnv(reward_eta=1e32, max_abs_state=0.5)
    env.reset()
    for _ in range(30):
        obs, reward, terminated, _, _ = env.step(np.array([88 * DEG, 0.0, 0.0]))
        assert np.all(np.isfinite(obs)) and np.isfinite(np.float32(reward))
        if terminated:
            break


def test_numpy_integers_are_integers():
    assert FWMAVConfig(n_cycles=np.int64(12)).n_cycles == 12


def test_record_trajectory_shapes():
    env = FWMAVEnv(record_trajectory=True)
    env.reset()
    _, _, _, _, info = env.step(HOVER)
    n = env.config.substeps + 1
    assert info["trajectory"].shape == (n, 6) and info["trajectory_time"].shape == (n,)
    assert info["trajectory_time"][-1] == pytest.approx(env.config.dt)
    assert "trajectory" not in FWMAVEnv().step(HOVER)[4]


def test_render_rgb_array():
    env = gym.make("FWMAV-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(3):
        env.step(HOVER)
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert image.std() > 10  # something is drawn


def test_gp_actions_bounded_smooth_seeded():
    low, high = np.array([50, -30, -0.5]) * DEG, np.array([88, 30, 0.5]) * DEG
    a = gp_action_sequences(np.random.default_rng(5), 200, 30, low, high)
    b = gp_action_sequences(np.random.default_rng(5), 200, 30, low, high)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (200, 30, 3) and np.all(a >= low) and np.all(a <= high)
    # Smooth in time: consecutive cycles are far closer than random draws.
    step = np.mean(np.abs(np.diff(a, axis=1)), axis=(0, 1))
    spread = np.mean(np.abs(a[:, None, 0] - a[None, :, 0]), axis=(0, 1))
    assert np.all(step < 0.3 * spread)
    with pytest.raises(ValueError, match="low < high"):
        gp_action_sequences(np.random.default_rng(0), 1, 30, high, low)


def test_database_seeded_and_shaped():
    d1, d2 = generate_database(4, seed=2), generate_database(4, seed=2)
    np.testing.assert_array_equal(d1.states, d2.states)
    assert d1.states.shape == (4, 31, 6) and d1.actions.shape == (4, 30, 3)
    assert np.all(d1.states[:, 0] == 0)
    assert not np.array_equal(d1.states, generate_database(4, seed=3).states)
