"""A non-finite observation, reward or action never reaches the agent's weights: RT refuses the transition with
an error naming the step, or (``non_finite="skip"``) leaves it out of the replay buffer and its episode out of
the twin; a non-finite action never reaches the env. The plain SB3 baselines check through ``VecCheckNan``."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from box_envs import LinearBoxEnv, NonFiniteAt
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecCheckNan, VecMonitor
from test_any_episode import FAST

from sb3_twinning import RTDDPG, RTTD3
from sb3_twinning.common.baseline import make_ddpg_baseline

#: Steps per episode of the test env; the fault comes at step 5 of the third episode (the first after the
#: two bootstrap episodes, so the model-free actor has been updated once).
LENGTH, AT = 10, 25
FAULTS = [("observation", np.nan), ("observation", -np.inf), ("reward", np.nan), ("reward", np.inf)]


def faulty_env(where: str, value: float, at: int = AT) -> NonFiniteAt:
    return NonFiniteAt(TimeLimit(LinearBoxEnv(3, 1, length=1000), LENGTH), at, where, value)


def assert_finite_agent(model: RTDDPG) -> None:
    """Every weight (actors, critics, targets) and everything in the replay buffer is finite."""
    for name, parameter in model.policy.named_parameters():
        assert th.isfinite(parameter).all(), name
    size = model.replay_buffer.size()
    for field in ("observations", "next_observations", "actions", "rewards"):
        assert np.all(np.isfinite(getattr(model.replay_buffer, field)[:size])), field
    assert np.all(np.isfinite(model.predict(np.zeros(3, dtype=np.float32), deterministic=True)[0]))


@pytest.mark.parametrize("algorithm", [RTDDPG, RTTD3])
@pytest.mark.parametrize(("where", "value"), FAULTS)
def test_a_non_finite_transition_is_refused_naming_the_step(algorithm, where, value):
    model = algorithm(faulty_env(where, value), seed=0, **FAST)
    entry = r"observation\[1\]" if where == "observation" else "reward"
    with pytest.raises(
        ValueError, match=rf"env step 25 \(step 5 of real episode 3\): {entry} = -?(nan|inf);"
    ):
        model.learn(6 * LENGTH)
    assert model.replay_buffer.size() == AT - 1  # the refused transition is not stored
    assert_finite_agent(model)


@pytest.mark.parametrize(("where", "value"), FAULTS)
def test_skip_leaves_the_transition_out_of_the_buffer_and_its_episode_out_of_the_twin(where, value):
    env = faulty_env(where, value)
    model = RTDDPG(env, seed=0, non_finite="skip", **FAST)
    with pytest.warns(RuntimeWarning, match=r"env step 25 \(step 5 of real episode 3\).*skipped"):
        model.learn(6 * LENGTH)
    assert model.n_skipped_transitions == 1
    assert model.replay_buffer.size() == model.num_timesteps - 1
    # episodes 1, 2 and 4, 5, ...: the twin never saw the third (its buffer keeps 5)
    assert len(model.assimilation_buffer) == min(5, model.n_real_episodes - 1)
    assert np.all(np.isfinite(model.assimilation_buffer.trajectories().states))
    # after a non-finite observation the policy has nothing to act on: the episode ends there; after a
    # non-finite reward it goes on
    ended_early = where == "observation"
    assert model.num_timesteps == 6 * LENGTH + (LENGTH - 5 if ended_early else 0)
    assert env.resets == model.n_real_episodes + 1
    assert_finite_agent(model)


@pytest.mark.parametrize("monitor", ["Monitor", "VecMonitor"])
@pytest.mark.parametrize(("where", "value"), FAULTS)
def test_skip_keeps_the_monitor_and_sb3_counting_the_episodes_rt_counts(tmp_path, where, value, monitor):
    """An episode a non-finite observation ends is ended as SB3 ends one: the env's monitor records it (a
    Monitor that refuses early resets included), SB3 counts it, and the next step acts on the reset."""
    env = faulty_env(where, value)
    if monitor == "Monitor":
        venv = DummyVecEnv([lambda: Monitor(env, str(tmp_path / "run"), allow_early_resets=False)])
    else:
        venv = VecMonitor(DummyVecEnv([lambda: env]), str(tmp_path / "run"))
    model = RTDDPG(venv, seed=0, non_finite="skip", **FAST)
    with pytest.warns(RuntimeWarning, match="skipped"):
        model.learn(6 * LENGTH)
    episodes = model.n_real_episodes
    assert episodes == (7 if where == "observation" else 6)
    counted = len(venv.envs[0].get_episode_lengths()) if monitor == "Monitor" else venv.episode_count
    assert counted == episodes
    assert model._episode_num == len(model.ep_info_buffer) == episodes
    assert [info["l"] for info in model.ep_info_buffer][2] == (5 if where == "observation" else LENGTH)
    assert sum(info["l"] for info in model.ep_info_buffer) == model.num_timesteps
    rows = (tmp_path / "run.monitor.csv").read_text().splitlines()[2:]  # the JSON header, the column names
    assert len(rows) == episodes
    assert np.all(np.isfinite(model._last_obs)) and np.all(np.isfinite(model._last_original_obs))


def test_a_non_finite_action_never_reaches_the_env():
    env = faulty_env("reward", 0.0, at=0)  # no fault: the env only records the actions it gets
    model = RTDDPG(env, seed=0, **{**FAST, "n_bootstrap_episodes": 0})
    with th.no_grad():
        next(model.policy.actor.parameters()).fill_(np.nan)
    with pytest.raises(
        ValueError,
        match=r"the model_free actor chose a non-finite action at env step 1 \(step 1 of real episode 1\): "
        r"action\[0\] = nan; its weights are not finite; it is not sent to the env",
    ):
        model.learn(2 * LENGTH)
    assert env.actions == []


@pytest.mark.parametrize("non_finite", ["raise", "skip"])
def test_a_non_finite_first_observation_is_refused_in_both_modes(non_finite):
    model = RTDDPG(faulty_env("reset", np.nan, at=3), seed=0, non_finite=non_finite, **FAST)
    with pytest.raises(
        ValueError,
        match=r"the env's reset after env step 20 gave real episode 3 a non-finite start: observation\[1\] = nan",
    ):
        model.learn(6 * LENGTH)
    assert_finite_agent(model)


@pytest.mark.parametrize("value", ["ignore", None, True, ["skip"]])
def test_the_non_finite_option_is_checked(value):
    with pytest.raises(ValueError, match=r"non_finite must be one of \('raise', 'skip'\), got "):
        RTDDPG(TimeLimit(LinearBoxEnv(), LENGTH), non_finite=value, **FAST)


def test_the_baselines_check_through_vec_check_nan():
    """Plain SB3 checks nothing; the baselines take SB3's VecCheckNan, which raises before the buffer."""
    venv = VecCheckNan(DummyVecEnv([lambda: faulty_env("observation", np.nan)]), raise_exception=True)
    model = make_ddpg_baseline(venv, seed=0, n_bootstrap_episodes=2, batch_size=16, device="cpu")
    with pytest.raises(ValueError, match="found nan in observations"):
        model.learn(4 * LENGTH)
    for name, parameter in model.policy.named_parameters():
        assert th.isfinite(parameter).all(), name
