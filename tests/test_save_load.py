"""save()/load() keep the whole RT state, and training continued after a load equals not stopping."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from rt_toy import N_STEPS, ToyLinearEnv, ToyTwin, make_toy_rt

from sb3_twinning import RTDDPG
from sb3_twinning.common.referee import RefereeConfig


def assert_same_state(a: RTDDPG, b: RTDDPG) -> None:
    sa, sb = a.policy.state_dict(), b.policy.state_dict()
    assert sa.keys() == sb.keys()
    for key in sa:
        assert th.equal(sa[key], sb[key]), key
    for name in ("actor", "critic"):
        oa, ob = getattr(a, name).optimizer.state_dict(), getattr(b, name).optimizer.state_dict()
        for idx in oa["state"]:
            for k in ("exp_avg", "exp_avg_sq"):
                assert th.equal(oa["state"][idx][k], ob["state"][idx][k]), (name, idx, k)
    ta, tb = a.twin.get_state(), b.twin.get_state()
    for key in ta:
        np.testing.assert_array_equal(ta[key], tb[key])
    np.testing.assert_array_equal(
        a.assimilation_buffer.trajectories().states, b.assimilation_buffer.trajectories().states
    )
    np.testing.assert_array_equal(a.assimilation_buffer.costs, b.assimilation_buffer.costs)
    assert a.referee.state_dict() == b.referee.state_dict()
    assert a.policy.live == b.policy.live
    assert a.n_real_episodes == b.n_real_episodes and a.num_timesteps == b.num_timesteps


@pytest.mark.parametrize("twin", [ToyTwin, "instance"])
def test_round_trip(tmp_path, twin):
    model = make_toy_rt(twin=ToyTwin() if twin == "instance" else twin, seed=1)
    model.learn(7 * N_STEPS)
    model.policy.set_live("model_based")  # the non-default live flag must survive
    model.save(tmp_path / "rt.zip")
    loaded = RTDDPG.load(tmp_path / "rt.zip", env=ToyLinearEnv(), device="cpu")
    assert_same_state(model, loaded)
    assert loaded.policy.live == "model_based" and loaded.mode == "rt"
    assert loaded.pending_episode is None and loaded.referee.state_dict()["real_costs"]
    assert loaded.twin is not model.twin


def continue_after_load_equals_not_stopping(make, cls, tmp_path) -> None:
    """Training 4 episodes, saving, loading and training 5 more equals training 9 straight.

    :param make: ``make(seed=...)`` of a toy RT model.
    :param cls: its class (``RTDDPG``, ``RTTD3``).
    :param tmp_path: a folder for the files.
    """
    straight = make(seed=2)
    straight.learn(9 * N_STEPS)

    first = make(seed=2)
    first.learn(4 * N_STEPS)
    first.save(tmp_path / "rt.zip")
    first.save_replay_buffer(tmp_path / "rb.pkl")
    del first
    th.manual_seed(123)  # whatever happens in between must not matter
    np.random.seed(123)  # noqa: NPY002
    resumed = cls.load(tmp_path / "rt.zip", env=ToyLinearEnv(), device="cpu")
    resumed.load_replay_buffer(tmp_path / "rb.pkl")
    resumed.learn(5 * N_STEPS, reset_num_timesteps=False)
    assert_same_state(straight, resumed)


def test_continuing_after_load_equals_not_stopping(tmp_path):
    continue_after_load_equals_not_stopping(make_toy_rt, RTDDPG, tmp_path)


def test_load_with_a_replacement_twin_gets_the_saved_state(tmp_path):
    model = make_toy_rt(seed=3)
    model.learn(3 * N_STEPS)
    model.save(tmp_path / "rt.zip")
    replacement = ToyTwin(weights=np.zeros(6))
    loaded = RTDDPG.load(tmp_path / "rt.zip", env=ToyLinearEnv(), twin=replacement)
    assert loaded.twin is replacement
    np.testing.assert_array_equal(replacement.get_weights(), model.twin.get_weights())


def test_load_without_env_predicts_with_the_live_actor(tmp_path):
    model = make_toy_rt(seed=4)
    model.learn(2 * N_STEPS)
    model.policy.set_live("model_based")
    model.save(tmp_path / "rt.zip")
    loaded = RTDDPG.load(tmp_path / "rt.zip")
    e = np.array([[0.3, -0.2]], dtype=np.float32)
    np.testing.assert_allclose(loaded.predict(e)[0], model.predict(e)[0])
    np.testing.assert_allclose(
        loaded.predict(e)[0], model.policy.get_twin_policy("model_based")(e), rtol=1e-5
    )


def test_load_with_a_referee_configuration(tmp_path):
    """rl-zoo3's ``train -i`` passes the YAML's ``referee`` dict to ``load``; SB3 would set it as the attribute."""
    model = make_toy_rt(seed=5, referee={"t_j": 1.1})
    model.learn(4 * N_STEPS)
    model.save(tmp_path / "rt.zip")
    same = RTDDPG.load(tmp_path / "rt.zip", env=ToyLinearEnv(), referee={"t_j": 1.1})
    assert same.referee.state_dict() == model.referee.state_dict()  # the saved referee, counters and all
    other = RTDDPG.load(tmp_path / "rt.zip", env=ToyLinearEnv(), referee={"t_j": 1.3})
    assert other.referee.config.t_j == 1.3 and not other.referee.real_costs  # a fresh referee
    other.learn(2 * N_STEPS, reset_num_timesteps=False)
    assert other.referee.real_costs


def test_load_keeps_the_envs_referee_settings_under_the_given_fields(tmp_path):
    """Pendulum-v1 gets the generic referee (the trust test); a ``referee`` dict at load replaces one field."""
    from sb3_twinning.common.defaults import GENERIC_REFEREE

    model = RTDDPG("MlpPolicy", gym.make("Pendulum-v1"), seed=0, device="cpu")
    model.save(tmp_path / "rt.zip")
    loaded = RTDDPG.load(tmp_path / "rt.zip", env=gym.make("Pendulum-v1"), referee={"t_j": 1.3})
    assert loaded.referee.config == RefereeConfig(**{**GENERIC_REFEREE, "t_j": 1.3})
    assert loaded.referee.config.trust_tol is not None


def test_the_non_finite_option_is_saved_and_checked_at_load(tmp_path):
    model = make_toy_rt(seed=6, non_finite="skip")
    model.learn(3 * N_STEPS)
    model.save(tmp_path / "rt.zip")
    loaded = RTDDPG.load(tmp_path / "rt.zip", env=ToyLinearEnv())
    assert loaded.non_finite == "skip" and loaded.n_skipped_transitions == 0
    assert RTDDPG.load(tmp_path / "rt.zip", non_finite="raise").non_finite == "raise"
    with pytest.raises(ValueError, match=r"non_finite must be one of \('raise', 'skip'\), got 'ignore'"):
        RTDDPG.load(tmp_path / "rt.zip", non_finite="ignore")
