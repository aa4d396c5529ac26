"""SB3's TD3 and SAC as model-free baselines of cases 1 and 2: the DDPG baseline's bootstrap and update
schedule, SB3's defaults otherwise; in the tables and the figures next to DDPG."""

from __future__ import annotations

import inspect

import gymnasium as gym
import numpy as np
import pytest
from runner_jobs import TickSink
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.noise import NormalActionNoise

from sb3_twinning.common.baseline import BootstrappedDDPG, make_baseline, make_ddpg_baseline
from sb3_twinning.common.critic_q import MeanQMonitor
from sb3_twinning.common.defaults import N_BOOTSTRAP
from sb3_twinning.common.envs.toy import N_STEPS, ToyLinearEnv
from sb3_twinning.experiments import figures
from sb3_twinning.experiments.paper import CASES, PAPER_JOBS
from sb3_twinning.experiments.runner import Job
from sb3_twinning.experiments.study import build_model

EPISODES = N_BOOTSTRAP + 2
N_CYCLES = 30


def sb3_default(algorithm: type, name: str):
    return inspect.signature(algorithm.__init__).parameters[name].default


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_cases_1_and_2_have_td3_and_sac_as_extra_baselines(case):
    assert CASES[case].extra_baselines == ("td3", "sac")
    assert [CASES[case].methods[m].algorithm for m in ("td3", "sac")] == ["td3", "sac"]
    for method in ("td3", "sac"):
        assert "SB3's defaults otherwise" in CASES[case].methods[method].description
    assert "td3" not in CASES[case].paper_methods() and CASES[case].baseline in CASES[case].paper_methods()


def test_td3_and_sac_start_from_the_ddpg_baselines_bootstrap_with_sb3_defaults():
    models = {m: build_model(CASES["case1"].methods[m], 3) for m in ("ddpg", "td3", "sac")}
    assert type(models["td3"]) is TD3 and type(models["sac"]) is SAC and type(models["ddpg"]) is DDPG
    bootstrap = {m: np.array(model.env.envs[0].get_episode_rewards()) for m, model in models.items()}
    assert bootstrap["ddpg"].shape == (N_BOOTSTRAP,)
    for method, model in models.items():
        np.testing.assert_array_equal(bootstrap[method], bootstrap["ddpg"])  # the same GP episodes
        assert model.replay_buffer.size() == N_BOOTSTRAP * N_CYCLES
        np.testing.assert_array_equal(
            model.replay_buffer.actions[: N_BOOTSTRAP * N_CYCLES],
            models["ddpg"].replay_buffer.actions[: N_BOOTSTRAP * N_CYCLES],
        )
        # the DDPG baseline's update schedule: 30 updates after every episode, no random warm-up
        assert model.gradient_steps == 30 and model.learning_starts == 0
        assert (model.train_freq.frequency, model.train_freq.unit.value) == (1, "episode")
    for method in ("td3", "sac"):
        model, algorithm = models[method], type(models[method])
        for name in ("learning_rate", "batch_size", "buffer_size", "tau", "gamma"):
            assert getattr(model, name) == sb3_default(algorithm, name), name
    assert models["td3"].policy.net_arch == [400, 300] and models["sac"].policy.net_arch == [256, 256]
    assert models["td3"].learning_rate == 1e-3 and models["sac"].learning_rate == 3e-4  # as described
    assert models["td3"].policy_delay == 2 and models["sac"].ent_coef == "auto"
    noise = models["td3"].action_noise
    assert isinstance(noise, NormalActionNoise) and noise._sigma == pytest.approx([0.1] * 3)
    assert models["sac"].action_noise is None  # SB3's default: the stochastic policy explores
    assert models["ddpg"].batch_size == 128 and models["ddpg"].buffer_size == 2000  # unchanged


def test_one_constructor_for_every_baseline():
    env = ToyLinearEnv()
    ddpg = make_ddpg_baseline(env, seed=0, n_bootstrap_episodes=0)
    same = make_baseline(DDPG, ToyLinearEnv(), seed=0, n_bootstrap_episodes=0)
    for a, b in zip(ddpg.policy.parameters(), same.policy.parameters(), strict=True):
        assert np.array_equal(a.detach().numpy(), b.detach().numpy())
    with pytest.raises(ValueError, match="batch_size must be an integer >= 1, got 0"):
        make_baseline(TD3, ToyLinearEnv(), n_bootstrap_episodes=0, batch_size=0)
    with pytest.raises(ValueError, match="tau must be in"):
        make_baseline(SAC, ToyLinearEnv(), n_bootstrap_episodes=0, tau=2.0)


def test_a_baseline_has_rts_settings_on_the_same_env():
    """On the drone, Table 1 (the paper's baseline); on any other env, RT's generic defaults."""
    from sb3_twinning import RTDDPG
    from sb3_twinning.common import defaults

    drone = make_ddpg_baseline("FWMAV-v0", seed=0, n_bootstrap_episodes=0)
    assert (drone.buffer_size, drone.batch_size, drone.gradient_steps, drone.tau) == (2000, 128, 30, 0.01)
    assert (
        drone.policy.actor.mu[0].in_features == 6 and len(drone.policy.actor.mu) == 2
    )  # eq. (6): no hidden layer
    env = gym.make("Pendulum-v1")
    generic, rt = make_ddpg_baseline(env, seed=0, n_bootstrap_episodes=0), RTDDPG(gym.make("Pendulum-v1"))
    for key in ("buffer_size", "batch_size", "gradient_steps", "tau", "learning_rate", "gamma"):
        assert getattr(generic, key) == getattr(rt, key) == defaults.GENERIC_SETTINGS[key], key
    assert generic.policy.net_arch == defaults.GENERIC_SETTINGS["net_arch"]
    td3 = make_baseline(TD3, gym.make("Pendulum-v1"), seed=0, n_bootstrap_episodes=0)
    assert td3.gradient_steps == -1 and td3.buffer_size == sb3_default(TD3, "buffer_size")


def test_the_bootstrapped_ddpg_class_is_the_ddpg_baseline(tmp_path):
    """``BootstrappedDDPG`` (rl-zoo3's ``ddpg_bootstrap``) with the baseline's settings is the baseline:
    the same bootstrap transitions and initial weights for a seed; a loaded save does not replay them."""
    from sb3_twinning.common import defaults

    settings = {**defaults.DDPG_KWARGS, "policy_kwargs": defaults.policy_kwargs()}
    noise = NormalActionNoise(np.zeros(3), 0.1 * np.ones(3))
    model = BootstrappedDDPG("MlpPolicy", "FWMAV-v0", seed=4, action_noise=noise, **settings)
    reference = make_ddpg_baseline("FWMAV-v0", seed=4)
    n = N_BOOTSTRAP * N_CYCLES
    assert model.replay_buffer.size() == reference.replay_buffer.size() == n
    for name in ("observations", "actions", "rewards"):
        np.testing.assert_array_equal(
            getattr(model.replay_buffer, name)[:n], getattr(reference.replay_buffer, name)[:n]
        )
    for a, b in zip(model.policy.parameters(), reference.policy.parameters(), strict=True):
        assert np.array_equal(a.detach().numpy(), b.detach().numpy())
    model.save(tmp_path / "m")
    loaded = BootstrappedDDPG.load(tmp_path / "m", env=gym.make("FWMAV-v0"))
    assert loaded.replay_buffer.size() == 0 and loaded.n_bootstrap_episodes == N_BOOTSTRAP
    assert BootstrappedDDPG("MlpPolicy", ToyLinearEnv(), n_bootstrap_episodes=0).replay_buffer.size() == 0
    with pytest.raises(ValueError, match="n_bootstrap_episodes must be an integer >= 0, got -1"):
        BootstrappedDDPG("MlpPolicy", ToyLinearEnv(), n_bootstrap_episodes=-1)


@pytest.mark.parametrize("algorithm", [SAC, TD3])
def test_mean_q_counts_the_critic_loss_passes_only(algorithm):
    model = make_baseline(algorithm, ToyLinearEnv(), seed=0, n_bootstrap_episodes=1, episode_steps=N_STEPS)
    monitor = MeanQMonitor(model.critic)
    model.learn(2 * N_STEPS)
    updates = model._n_updates
    # one critic-loss pass per update; SAC's actor loss runs the critic too (on the actor's actions, which
    # need gradients), TD3's uses q1_forward, which the hook never sees
    assert updates == 2 * 30 and len(monitor.values) == updates
    monitor.remove()


@pytest.mark.parametrize("method", ["td3", "sac"])
def test_job_of_an_extra_baseline(method):
    sink = TickSink()
    arrays = PAPER_JOBS(Job("case1", method, 0, EPISODES), sink)
    reference = PAPER_JOBS(Job("case1", "ddpg", 0, EPISODES), None)
    assert sum(sink.ticks) == EPISODES and arrays["reward"].shape == (EPISODES,)
    np.testing.assert_array_equal(arrays["reward"][:N_BOOTSTRAP], reference["reward"][:N_BOOTSTRAP])
    assert np.all(np.isnan(arrays["mean_q"][:N_BOOTSTRAP])) and np.isfinite(arrays["mean_q"][-1])
    assert np.all(arrays["live_model_free"] == 1) and "buffer_real" not in arrays


def test_the_extra_baselines_are_next_to_ddpg_in_the_reward_figures(tmp_path, monkeypatch):
    from test_experiments_cases import case_results

    drawn = {}

    def record(results, path, title, n_bootstrap):
        drawn[title] = list(results)
        assert n_bootstrap == N_BOOTSTRAP  # shaded: every drawn group has a method with the GP bootstrap
        return path

    monkeypatch.setattr(figures, "plot_rewards", record)
    case1 = CASES["case1"]
    figures.case_figures(
        case1, case_results(case1, {"rt": -7.0, "ddpg": -10.0, "td3": -9.0, "sac": -8.0}), tmp_path
    )
    case2 = CASES["case2"]
    finals = {m: -8.0 - i for i, m in enumerate(case2.methods)}
    results = case_results(case2, finals)
    figures.case_figures(case2, results, tmp_path)
    figures.study_figures(case2, results, tmp_path)
    assert drawn == {
        "case1: cumulative reward (Fig. 6a)": ["ddpg", "rt", "sac", "td3"],
        "case2: cumulative reward (Fig. 8a)": [
            "model_based",
            "model_free",
            "rt_max_variance",
            "rt_min_error",
            "sac",
            "td3",
        ],
        "case2 ablation: cumulative reward (Fig. 8a)": [
            "model_based",
            "model_based_no_bootstrap",
            "model_based_wide_twin",
            "model_free",
        ],
        "case2 tuned DDPG settings: cumulative reward (Fig. 8a)": [
            "model_free",
            "model_free_tuned",
            "rt_max_variance",
            "rt_max_variance_tuned",
            "rt_min_error",
            "rt_min_error_tuned",
        ],
        "case2 generic model-based update: cumulative reward (Fig. 8a)": [
            "model_based",
            "model_based_generic_update",
            "rt_max_variance",
            "rt_max_variance_generic_update",
        ],
        "case2 RT and DDPG each with its own tuned settings: cumulative reward (Fig. 8a)": [
            "model_free",
            "model_free_tuned",
            "rt_max_variance",
            "rt_max_variance_own_tuned",
            "rt_max_variance_own_tuned_paper_twin_fit",
        ],
    }
