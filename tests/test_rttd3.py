"""RTTD3: the shared RT machinery with TD3's update; its defaults, learning on the toy, save/load, zoo."""

import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit
from rt_toy import N_STEPS, ToyLinearEnv, ToyTwin, make_toy_rt, toy_bootstrap
from stable_baselines3 import TD3
from stable_baselines3.td3.policies import TD3Policy
from test_rtddpg import rt_rows, with_rows
from test_save_load import assert_same_state, continue_after_load_equals_not_stopping
from torch import nn

from sb3_twinning import RTDDPG, RTTD3, RTPolicy
from sb3_twinning.common import defaults


def make_toy_td3(seed: int = 0, **kwargs) -> RTTD3:
    return make_toy_rt(seed=seed, algorithm=RTTD3, **kwargs)


def test_defaults_are_rt_plus_td3():
    model = RTTD3(ToyLinearEnv(), bootstrap_actions=toy_bootstrap, seed=0, device="cpu")
    assert isinstance(model, TD3) and type(model.policy) is RTPolicy
    assert (model.policy_delay, model.target_policy_noise, model.target_noise_clip) == (2, 0.2, 0.5)
    assert len(model.critic.q_networks) == 2  # clipped double Q
    assert [type(m) for m in model.actor.mu] == [nn.Linear, nn.Tanh]  # eq. (6), as RTDDPG
    rt = RTDDPG(ToyLinearEnv(), bootstrap_actions=toy_bootstrap, seed=0, device="cpu")
    for name in (
        "learning_rate",
        "buffer_size",
        "learning_starts",
        "batch_size",
        "tau",
        "gamma",
        "gradient_steps",
    ):
        assert getattr(model, name) == getattr(rt, name) == defaults.DDPG_KWARGS[name], name
    assert (model.n_bootstrap_episodes, model.n_twin_iterations, model.n_mb_iterations) == (5, 50, 30)
    assert model.referee.config == rt.referee.config and model.action_noise is not None
    assert (rt.policy_delay, rt.target_noise_clip, len(rt.critic.q_networks)) == (1, 0.0, 1)
    other = RTTD3(ToyLinearEnv(), bootstrap_actions=toy_bootstrap, policy_delay=3, target_noise_clip=0.1)
    assert (other.policy_delay, other.target_noise_clip) == (3, 0.1)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("policy_delay", 0, "policy_delay must be an integer >= 1, got 0"),
        ("policy_delay", 1.5, "policy_delay must be an integer"),
        ("target_policy_noise", -0.1, "target_policy_noise must be a finite number >= 0"),
        ("target_noise_clip", float("inf"), "target_noise_clip must be a finite number >= 0"),
        ("gradient_steps", -3, "gradient_steps must be an integer >= 0, or -1"),
    ],
)
def test_out_of_range_td3_settings_are_refused(key, value, message):
    with pytest.raises(ValueError, match=message):
        make_toy_td3(**{key: value})


def test_rttd3_learns_with_delayed_actor_updates():
    model = make_toy_td3(gradient_steps=5)
    rows = with_rows(model)
    steps = {"actor": 0, "critic": 0}
    for name in steps:
        optimizer = getattr(model, name).optimizer
        step = optimizer.step

        def counted(*args, _name=name, _step=step, **kwargs):
            steps[_name] += 1
            return _step(*args, **kwargs)

        optimizer.step = counted
    mf = model.policy.flat_weights("model_free")
    model.learn(5 * N_STEPS)
    assert [r["rt/episode"] for r in rt_rows(rows)] == [1, 2, 3, 4, 5]
    assert "rt/mean_q" in rt_rows(rows)[-1] and "rt/mean_q" not in rt_rows(rows)[1]
    # episodes 3-5 train (after the 2 bootstrap episodes + 1): 15 critic updates, every 2nd moves the actor
    assert steps == {"critic": 15, "actor": 7} and model._n_updates == 15
    assert not np.array_equal(model.policy.flat_weights("model_free"), mf)


def test_rttd3_with_an_mlp_actor_learns():
    model = make_toy_td3(policy_kwargs=dict(net_arch=dict(pi=[16], qf=[32])))
    model.learn(4 * N_STEPS)
    assert len(model.critic.q_networks) == 2 and model.n_real_episodes == 4
    assert all(np.all(np.isfinite(model.policy.flat_weights(w))) for w in ("model_free", "model_based"))


@pytest.mark.parametrize("algorithm", [RTDDPG, RTTD3])
def test_gradient_steps_minus_one_is_one_update_per_step_of_the_episode(algorithm):
    # 6-step episodes (shorter than the twin's N_STEPS = 10): -1 follows the episode actually flown
    model = make_toy_rt(algorithm=algorithm, env=TimeLimit(ToyLinearEnv(), 6), gradient_steps=-1)
    model.learn(5 * 6)
    assert model.n_real_episodes == 5
    assert model._n_updates == 3 * 6  # episodes 3, 4, 5 train


def test_save_load_round_trip(tmp_path):
    model = make_toy_td3(seed=1)
    model.learn(5 * N_STEPS)
    model.policy.set_live("model_based")  # the non-default live flag must survive
    model.save(tmp_path / "rt.zip")
    loaded = RTTD3.load(tmp_path / "rt.zip", env=ToyLinearEnv(), device="cpu")
    assert type(loaded) is RTTD3 and loaded.policy.live == "model_based" and loaded.twin is not model.twin
    assert (loaded.policy_delay, loaded.target_policy_noise, len(loaded.critic.q_networks)) == (2, 0.2, 2)
    assert loaded._n_updates == model._n_updates  # TD3's delay counter continues where it stopped
    assert_same_state(model, loaded)


def test_continuing_after_load_equals_not_stopping(tmp_path):
    continue_after_load_equals_not_stopping(make_toy_td3, RTTD3, tmp_path)


def test_messages_and_log_names_name_the_algorithm(tmp_path):
    with pytest.raises(ValueError, match="no RTTD3 save file"):
        RTTD3.load(tmp_path / "missing")
    with pytest.raises(ValueError, match="RTTD3 needs an RTPolicy"):
        make_toy_td3(policy=TD3Policy)
    for algorithm in (RTDDPG, RTTD3):
        model = make_toy_rt(algorithm=algorithm, twin=ToyTwin, tensorboard_log=str(tmp_path))
        model.learn(N_STEPS)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["RTDDPG_1", "RTTD3_1"]


def test_zoo_registers_rttd3():
    pytest.importorskip("rl_zoo3")
    from rl_zoo3.utils import ALGOS

    from sb3_twinning.zoo import register_algorithms

    register_algorithms()
    assert ALGOS["rttd3"] is RTTD3 and ALGOS["rtddpg"] is RTDDPG
