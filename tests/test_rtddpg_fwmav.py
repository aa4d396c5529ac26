"""RTDDPG wired to FWMAV-v0 and its M3 twin (the defaults of ``RTDDPG("FWMAV-v0")``)."""

import numpy as np
import pytest

from sb3_twinning import RTDDPG
from sb3_twinning.common.baseline import make_ddpg_baseline
from sb3_twinning.envs.fwmav.env import FWMAVEnv
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.envs.fwmav.twin_io import save_twin


def test_default_construction_and_a_few_episodes(tmp_path):
    model = RTDDPG("FWMAV-v0", seed=0, device="cpu", n_bootstrap_episodes=2)
    assert isinstance(model.twin, FWMAVTwin) and model.twin.model.name == "M3"
    assert model.twin.get_weights().size == 39
    assert model.buffer_size == 2000 and model.gradient_steps == 30 and model.n_twin_iterations == 50
    assert model.n_mb_iterations == 30 and model.assimilation_buffer.capacity == 5
    assert model._bootstrap_sequences.shape == (2, 30, 3)
    model.learn(3 * 30)
    assert model.n_real_episodes == 3 and len(model.assimilation_buffer) == 3
    model.save(tmp_path / "rt.zip")
    loaded = RTDDPG.load(tmp_path / "rt.zip", env=FWMAVEnv())
    np.testing.assert_array_equal(loaded.twin.get_weights(), model.twin.get_weights())


def test_twin_file_start_and_mode_model_based(tmp_path):
    twin = FWMAVTwin("M3", seed=5)
    save_twin(twin, tmp_path / "m3.json")
    model = RTDDPG("FWMAV-v0", twin_start=tmp_path / "m3.json", mode="model_based", n_bootstrap_episodes=1)
    np.testing.assert_allclose(model.twin.get_weights(), twin.get_weights())
    model.learn(2 * 30)
    assert model.policy.live == "model_based"


def test_baseline_on_fwmav_shares_the_bootstrap():
    baseline = make_ddpg_baseline("FWMAV-v0", seed=1, n_bootstrap_episodes=2)
    rt = RTDDPG("FWMAV-v0", seed=1, n_bootstrap_episodes=2)
    np.testing.assert_allclose(
        baseline.policy.unscale_action(baseline.replay_buffer.actions[:60, 0]),
        rt._bootstrap_sequences.reshape(60, 3),
        rtol=1e-6,
        atol=1e-6,
    )


def test_offline_start_is_calibrated():
    from sb3_twinning.envs.fwmav.database import generate_database

    model = RTDDPG("FWMAV-v0", twin_start="offline", seed=0)
    near_zero = RTDDPG("FWMAV-v0", seed=0)
    test = generate_database(10, seed=7)
    assert model.twin.assimilation_cost(test) < 1.0 < near_zero.twin.assimilation_cost(test)


@pytest.mark.slow
def test_paper_setting_converges():
    """``RTDDPG("FWMAV-v0").learn()``: 250 episodes of Table 1 (≈ 35 s)."""
    model = RTDDPG("FWMAV-v0", seed=0)
    model.learn()
    returns = np.array(model.env.envs[0].get_episode_rewards())
    assert len(returns) == 250
    assert returns[-10:].mean() > 0.2 * returns[0]  # from ≈ -44 (GP) to ≈ -7


def test_saved_model_does_not_need_the_twin_file(tmp_path):
    twin = FWMAVTwin("M3", seed=6)
    save_twin(twin, tmp_path / "m3.json")
    model = RTDDPG("FWMAV-v0", twin_start=tmp_path / "m3.json", n_bootstrap_episodes=1)
    model.save(tmp_path / "rt.zip")
    (tmp_path / "m3.json").unlink()
    loaded = RTDDPG.load(tmp_path / "rt.zip")
    np.testing.assert_allclose(loaded.twin.get_weights(), twin.get_weights())
