"""RT on any Box env and any episode: any size, the spaces the agent sees, early-ending episodes, no spec time
limit, termination in the twin, no silent degradation, the values SB3 accepts, the actor that flies."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from box_envs import DictObservationEnv, DriftingEnv, FlaggedDivergenceEnv, LinearBoxEnv
from gymnasium.wrappers import FlattenObservation, TimeLimit
from rt_toy import DivergentTwin
from stable_baselines3.common.logger import KVWriter, Logger

from sb3_twinning import RTDDPG, RTTD3
from sb3_twinning.common.health import DEGRADED_AFTER
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.twins.box import BoxTwin, box_twin
from sb3_twinning.twins.reward import SymbolicTermination

FAST = {
    "n_twin_iterations": 2,
    "n_mb_iterations": 2,
    "batch_size": 16,
    "n_bootstrap_episodes": 2,
    "device": "cpu",
    "policy_kwargs": {"net_arch": {"pi": [8], "qf": [16]}},
}


@pytest.mark.parametrize(("d", "m"), [(3, 1), (10, 2), (17, 6)])
def test_rt_learns_on_box_envs_of_any_size(d, m):
    """The generic twin of a (d, m) env is built, fitted and differentiated in every episode."""
    model = RTDDPG(TimeLimit(LinearBoxEnv(d, m, length=1000), 12), seed=0, **FAST)
    model.learn(4 * 12)
    assert isinstance(model.twin, BoxTwin) and model.twin.state_dim == d and model.twin.action_dim == m
    assert model.episode_steps == 12 and len(model.assimilation_buffer) == 4
    assert np.all(np.isfinite(model.twin.get_weights()))


def test_the_twin_is_built_on_the_spaces_the_agent_sees():
    """A Dict env behind FlattenObservation: the agent and its twin see the flat 3-D Box."""
    model = RTDDPG(FlattenObservation(DictObservationEnv()), seed=0, **FAST)
    assert model.twin.state_dim == 3 and model.observation_space.shape == (3,)
    model.learn(3 * 20)
    assert model.assimilation_buffer.trajectories().states.shape[2] == 3


def test_early_ending_episodes_are_assimilated_and_the_model_based_branch_runs():
    """An env whose episodes end after a few steps: every episode reaches D_A, and with the env's termination
    condition in the twin (given here; termination="learned" learns it, tests/test_learned_termination.py; without one
    the twin's H-step episodes of this unstable system diverge: a model failure every episode, and RT warns)
    the model-based update runs."""
    import sympy

    rows = []
    stop = SymbolicTermination("drift", lambda y: sympy.Max(sympy.Abs(y[0]), sympy.Abs(y[1])) > 0.6)
    model = RTDDPG(DriftingEnv(), twin_kwargs={"termination": stop}, seed=0, **FAST)
    assert model.episode_steps == 0  # no TimeLimit, no twin of its own: the episodes say how long they are

    class Rows(KVWriter):
        def write(self, key_values, key_excluded, step=0):
            rows.append(dict(key_values))

    model.set_logger(Logger(None, [Rows()]))
    model.learn(60)
    steps = model.assimilation_buffer.trajectories().steps
    assert len(model.assimilation_buffer) == 5 and np.all(steps < 50)  # every episode ended early
    episodes = [r for r in rows if "rt/episode" in r]
    assert len(episodes) >= 8 and all(r["twin/episode_length"] < 50 for r in episodes)
    assert sum(r["twin/mb_paused"] == 0.0 for r in episodes) >= len(episodes) // 2  # the update ran
    assert all(np.isfinite(r["twin/j_live"]) for r in episodes)  # the twin's episodes stop, as the env's do


class Rows(KVWriter):
    """The logger rows of a run, as dicts."""

    def __init__(self) -> None:
        self.rows: list[dict] = []

    def write(self, key_values, key_excluded, step=0):
        self.rows.append(dict(key_values))


def test_an_episode_the_env_flags_diverged_is_not_assimilated():
    """Its last step stands in for a lost state: every second episode of the env is skipped, the rest kept."""
    model = RTDDPG(FlaggedDivergenceEnv(), seed=0, assimilation_size=10, **FAST)
    rows = Rows()
    model.set_logger(Logger(None, [rows]))
    model.learn(3 * (10 + 3))
    episodes = [r for r in rows.rows if "rt/episode" in r]
    assert [r["twin/episode_skipped"] for r in episodes] == [0.0, 1.0] * 3
    assert [r["twin/episode_length"] for r in episodes] == [10, 3] * 3
    assert len(model.assimilation_buffer) == 3 and np.all(
        model.assimilation_buffer.trajectories().steps == 10
    )


def test_an_env_without_a_spec_time_limit_and_a_time_limit_instance():
    unlimited = RTDDPG(LinearBoxEnv(3, 1, length=70), seed=0, **FAST)
    assert unlimited.episode_steps == 0 and unlimited._bootstrap_sequences.shape == (2, 1000, 1)
    unlimited.learn(3 * 70)
    assert unlimited.n_real_episodes == 3
    with pytest.raises(ValueError, match="episode length is unknown"):
        unlimited.learn()
    limited = RTTD3(TimeLimit(LinearBoxEnv(3, 1, length=10_000), 200), seed=0, **FAST)
    assert limited.env.get_attr("spec")[0] is None and limited.episode_steps == 200
    limited.learn(3 * 200)  # the bootstrap lasts the whole 200 steps (it crashed at step 51)
    assert limited.n_real_episodes == 3


def test_a_termination_condition_ends_the_twins_episodes():
    env = LinearBoxEnv(2, 1)
    stop = SymbolicTermination("beyond", lambda y: abs(y[0]) > 0.3)
    twin = box_twin(env.observation_space, env.action_space, dt=0.1, horizon=30, termination=stop)
    free = box_twin(env.observation_space, env.action_space, dt=0.1, horizon=30)
    rng = np.random.default_rng(0)
    data = Trajectories(rng.uniform(-0.2, 0.2, (3, 11, 2)), rng.uniform(-1, 1, (3, 10, 1)), -np.ones((3, 10)))
    drift = np.zeros(2 * twin.model.n_features)
    drift[0] = 2.0  # dy0/dt = 2 y0 (in scaled units): |y0| grows
    for t in (twin, free):
        t.fit(data, 0)
        t.set_weights(drift)
    from sb3_twinning.common.twin_policies import LinearTanhPolicy

    policy = LinearTanhPolicy(np.zeros((1, 2)), np.zeros(1), env.action_space.low, env.action_space.high)
    ended = twin.rollout(policy)
    assert np.all(ended.steps < 30) and np.all(np.abs(ended.states[np.arange(3), ended.steps, 0]) > 0.3)
    assert free.rollout(policy).lengths is None
    assert twin.policy_cost(policy) < free.policy_cost(policy)  # a reward of −1 per step, fewer steps
    assert twin._kernels is not free._kernels  # the condition is printed into its own small module


def test_a_replay_covers_the_steps_each_episode_has():
    """An early-ended episode is replayed for its own steps: a divergence in its padding is not its own, and
    its padding repeats its last state, as the recorded one does."""
    env = LinearBoxEnv(2, 1)
    twin = box_twin(env.observation_space, env.action_space, dt=0.1, horizon=10, max_abs_state=1.0)
    drift = np.zeros(2 * twin.model.n_features)
    drift[0] = 2.0  # dy0/dt = 2 y0 (scaled units): from 0.2, |y0| passes 1 after about 8 steps
    twin.set_weights(drift)
    long, short = (Trajectories(np.full((1, n + 1, 2), 0.2), np.zeros((1, n, 1))) for n in (10, 2))
    data = Trajectories.padded([long, short])
    states, ok = twin.replay(data)
    assert ok.tolist() == [False, True]
    np.testing.assert_array_equal(states[1, 3:], np.repeat(states[1, 2:3], 8, axis=0))
    assert twin.simulate(data[1:]).lengths.tolist() == [2]


def test_a_termination_condition_turns_off_the_whole_horizon_kernels():
    """The eq.-(6) fast path (linear policy, tracking reward, one start) runs every episode for the whole
    horizon: a generic twin with a termination condition takes the general path, which stops."""
    from sb3_twinning.common.reward import TrackingReward
    from sb3_twinning.common.twin_policies import LinearTanhPolicy

    env = LinearBoxEnv(6, 3)  # a drone-like state: TrackingReward weighs its entries 3..5
    policy = LinearTanhPolicy(np.zeros((3, 6)), np.zeros(3), env.action_space.low, env.action_space.high)
    stop = SymbolicTermination("beyond", lambda y: abs(y[0]) > 0.3)
    tracking = TrackingReward(0.1, (1.0, 1.0, 1.0))
    twins = [
        box_twin(env.observation_space, env.action_space, reward=tracking, termination=t)
        for t in (None, stop)
    ]
    for twin in twins:
        twin.start_states = "initial"
    assert twins[0]._fast_path(policy) and not twins[1]._fast_path(policy)


def test_a_paused_model_based_branch_says_so_once():
    model = RTDDPG(TimeLimit(LinearBoxEnv(2, 1), 5), twin=DivergentTwin(), seed=0, **FAST)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.learn((DEGRADED_AFTER + 4) * 5)
    messages = [
        str(w.message)
        for w in caught
        if issubclass(w.category, RuntimeWarning) and "paused" in str(w.message)
    ]
    assert (
        len(messages) == 1
        and "the twin fit diverged" in messages[0]
        and "model-free algorithm alone" in messages[0]
    )
    assert model.mb_health.degraded and model.mb_health.paused_streak >= DEGRADED_AFTER


def test_values_sb3_accepts_are_accepted():
    model = RTDDPG(
        TimeLimit(LinearBoxEnv(2, 1), 5),
        tau=0.0,
        gamma=0.0,
        gradient_steps=0,
        learning_rate=0.0,
        seed=0,
        **FAST,
    )
    model.learn(4 * 5)
    assert model.tau == 0.0 and model.gradient_steps == 0
    with pytest.raises(ValueError, match="RT runs once per real episode"):
        RTDDPG(LinearBoxEnv(2, 1), train_freq=1)
    with pytest.raises(
        ValueError,
        match="RTDDPG needs 1-D Box observation and action spaces; the env CartPole-v1 has action space Discrete",
    ):
        RTDDPG("CartPole-v1")


def test_the_actor_that_flies_is_live_actor():
    """``policy.actor`` stays the model-free actor (SB3's update trains it); after a switch ``predict``, the
    policy's ``forward`` and ``policy.live_actor`` are the model-based one."""
    model = RTDDPG(TimeLimit(LinearBoxEnv(3, 1), 5), seed=0, **FAST)
    obs = np.random.default_rng(0).normal(size=(4, 3)).astype(np.float32)
    model.policy.set_live("model_based")
    assert (
        model.policy.live_actor is model.policy.mb_actor and model.policy.actor is not model.policy.mb_actor
    )
    with th.no_grad():
        exported = model.policy(th.as_tensor(obs), deterministic=True).numpy()
        flying = model.policy.live_actor(th.as_tensor(obs)).numpy()
    np.testing.assert_allclose(exported, flying)
    action, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(action, model.policy.unscale_action(flying), rtol=1e-6)


def test_defaults_come_from_the_env_or_the_generic_settings():
    from sb3_twinning.common.defaults import GENERIC_SETTINGS, PAPER_SETTINGS

    drone = RTDDPG("FWMAV-v0")
    assert drone.settings_source == "recommended by FWMAVEnv"
    assert (drone.buffer_size, drone.gradient_steps, drone.tau) == tuple(
        PAPER_SETTINGS[k] for k in ("buffer_size", "gradient_steps", "tau")
    )
    generic = RTTD3(gym.make("Pendulum-v1"))
    assert generic.settings_source == "generic" and generic.buffer_size == GENERIC_SETTINGS["buffer_size"]
    assert generic.gradient_steps == -1 and generic.policy_kwargs["net_arch"] == GENERIC_SETTINGS["net_arch"]
    assert RTDDPG("MlpPolicy", gym.make("Pendulum-v1"), buffer_size=5000).buffer_size == 5000  # given wins


def test_the_referee_defaults_come_from_the_env_and_a_given_dict_keeps_them():
    """The generic referee has the trust test; the drone's is Table 1's; a YAML's referee dict replaces only
    its own fields, a RefereeConfig is taken whole."""
    from sb3_twinning.common.defaults import GENERIC_REFEREE
    from sb3_twinning.common.referee import RefereeConfig

    assert RTDDPG("FWMAV-v0").referee.config == RefereeConfig()
    generic = RTDDPG("MlpPolicy", gym.make("Pendulum-v1"))
    assert generic.referee.config == RefereeConfig(**GENERIC_REFEREE) and GENERIC_REFEREE["trust_tol"] == 5.0
    given = RTDDPG("MlpPolicy", gym.make("Pendulum-v1"), referee={"t_j": 1.2})
    assert given.referee.config == RefereeConfig(t_j=1.2, trust_tol=5.0)
    whole = RTDDPG("MlpPolicy", gym.make("Pendulum-v1"), referee=RefereeConfig(t_j=1.2))
    assert whole.referee.config.trust_tol is None
