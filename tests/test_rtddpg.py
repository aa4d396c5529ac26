"""RTDDPG on the drone-free toy: modes, bootstrap, event order, logging, faults, baseline, construction."""

import numpy as np
import pytest
from rt_toy import N_STEPS, DivergentTwin, ToyLinearEnv, ToyTwin, make_toy_rt, toy_bootstrap
from stable_baselines3 import DDPG
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.monitor import Monitor

from sb3_twinning import RTDDPG, RTPolicy
from sb3_twinning.common.baseline import make_ddpg_baseline


class Rows(KVWriter):
    """Keeps every logged row in memory."""

    def __init__(self) -> None:
        self.rows: list[dict] = []

    def write(self, key_values, key_excluded, step=0) -> None:
        self.rows.append({**key_values, "_step": step})


def with_rows(model) -> Rows:
    rows = Rows()
    model.set_logger(Logger(None, [rows]))
    return rows


def rt_rows(rows: Rows) -> list[dict]:
    return [r for r in rows.rows if "rt/episode" in r]


def test_smoke_rt_logs_every_episode():
    model = make_toy_rt()
    rows = with_rows(model)
    model.learn(8 * N_STEPS)
    episodes = rt_rows(rows)
    assert [r["rt/episode"] for r in episodes] == list(range(1, 9))
    assert [r["_step"] for r in episodes] == [N_STEPS * k for k in range(1, 9)]
    required = {
        "rt/live_model_based",
        "rt/switch",
        "rt/clone",
        "rt/rvet_fail",
        "rt/model_failure",
        "rt/real_cost",
        "twin/j_live",
        "twin/j_idle",
        "twin/assimilation_cost",
        "twin/buffer_changed",
        "twin/mb_cost",
    }
    for row in episodes:
        assert required <= row.keys()
    assert "rt/mean_q" not in episodes[1] and "rt/mean_q" in episodes[3]  # DDPG starts after bootstrap + 1
    assert any("rt/rvet" in r for r in episodes)
    assert all(np.isfinite(r["twin/j_live"]) for r in episodes)


def test_bootstrap_acts_with_the_sequences_and_ddpg_waits():
    model = make_toy_rt(n_bootstrap_episodes=2)
    mf_before = model.policy.flat_weights("model_free")
    model.learn(2 * N_STEPS)
    buffer = model.replay_buffer
    stored = model.policy.unscale_action(buffer.actions[: 2 * N_STEPS, 0])
    np.testing.assert_allclose(stored, model._bootstrap_sequences.reshape(-1, 1), rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(model.policy.flat_weights("model_free"), mf_before)  # no update yet
    model.learn(N_STEPS, reset_num_timesteps=False)  # first DDPG update after episode N_e + 1
    assert not np.array_equal(model.policy.flat_weights("model_free"), mf_before)


def test_model_based_mode_never_updates_ddpg():
    model = make_toy_rt(mode="model_based")
    critic_before = [p.detach().clone() for p in model.critic.parameters()]
    mf_before, mb_before = model.policy.flat_weights("model_free"), model.policy.flat_weights("model_based")
    model.learn(5 * N_STEPS)
    assert model.policy.live == "model_based"
    np.testing.assert_array_equal(model.policy.flat_weights("model_free"), mf_before)
    critic_after = list(model.critic.parameters())
    assert all(np.array_equal(a, b.detach()) for a, b in zip(critic_before, critic_after, strict=True))
    assert not np.array_equal(model.policy.flat_weights("model_based"), mb_before)


@pytest.mark.parametrize("strategy", ["max_variance", "min_error"])
def test_both_buffer_strategies_run(strategy):
    model = make_toy_rt(assimilation_strategy=strategy, assimilation_size=2)
    rows = with_rows(model)
    model.learn(6 * N_STEPS)
    assert len(model.assimilation_buffer) == 2 and model.assimilation_buffer.strategy == strategy
    changed = [r["twin/buffer_changed"] for r in rt_rows(rows)]
    assert changed[:2] == [1.0, 1.0] and len(changed) == 6


class Order(BaseCallback):
    """Records SB3 hook calls next to the twin's calls and DDPG's train()."""

    def __init__(self, events: list) -> None:
        super().__init__()
        self.events = events

    def _on_rollout_start(self) -> None:
        self.events.append("user.rollout_start")

    def _on_step(self) -> bool:
        if not self.events or self.events[-1] != "user.step":
            self.events.append("user.step")
        return True

    def _on_rollout_end(self) -> None:
        self.events.append("user.rollout_end")

    def _on_training_end(self) -> None:
        self.events.append("user.training_end")


def test_event_order():
    events: list[str] = []
    twin = ToyTwin()
    twin.calls = events
    model = make_toy_rt(twin=twin, n_bootstrap_episodes=1)
    train = model.train

    def traced_train(*args, **kwargs):
        events.append("ddpg.train")
        return train(*args, **kwargs)

    model.train = traced_train
    model.learn(3 * N_STEPS, callback=Order(events))
    bootstrap = ["user.step", "fit", "optimize_policy", "user.rollout_end", "ddpg.train"]
    # a policy episode ends with the twin's prediction of it (RVET's pair), before the twin learns from it
    episode = ["user.step", "policy_cost", "fit", "optimize_policy", "user.rollout_end", "ddpg.train"]
    referee = ["policy_cost", "policy_cost"]
    expected = (
        ["user.rollout_start", *bootstrap]
        + [*referee, "user.rollout_start", *episode]
        + [*referee, "user.rollout_start", *episode]
        + [*referee, "user.training_end"]
    )
    assert events == expected


def test_divergent_twin_never_breaks_training():
    model = make_toy_rt(twin=DivergentTwin())
    rows = with_rows(model)
    model.learn(6 * N_STEPS)
    episodes = rt_rows(rows)
    assert all(r["rt/model_failure"] == 1.0 and r["rt/rvet_fail"] == 1.0 for r in episodes)
    assert all(r["twin/fit_diverged"] == 1.0 for r in episodes)
    assert model.policy.live == "model_free"
    assert np.all(np.isfinite(model.twin.get_weights()))  # the NaN fit was undone
    for which in ("model_free", "model_based"):
        assert np.all(np.isfinite(model.policy.flat_weights(which)))
    assert "rt/mean_q" in episodes[-1]  # DDPG carries on


def test_sb3_callbacks_and_functional_callback(tmp_path):
    model = make_toy_rt()
    calls = []
    eval_cb = EvalCallback(Monitor(ToyLinearEnv()), eval_freq=2 * N_STEPS, n_eval_episodes=1, verbose=0)
    ckpt = CheckpointCallback(save_freq=3 * N_STEPS, save_path=str(tmp_path), name_prefix="rt")
    model.learn(4 * N_STEPS, callback=[eval_cb, ckpt, lambda _l, _g: calls.append(1) or True])
    assert eval_cb.n_calls > 0 and len(calls) == 4 * N_STEPS
    saved = sorted(tmp_path.glob("rt_*.zip"))
    assert saved
    loaded = RTDDPG.load(saved[0], env=ToyLinearEnv(), device="cpu")
    assert loaded.twin is not None and loaded.n_real_episodes >= 2


@pytest.mark.filterwarnings("ignore:rich is experimental")
def test_progress_bar_and_env_first_construction():
    model = RTDDPG(
        ToyLinearEnv(),
        twin=ToyTwin,
        bootstrap_actions=toy_bootstrap,
        n_bootstrap_episodes=1,
        n_twin_iterations=1,
        n_mb_iterations=1,
        gradient_steps=1,
        seed=0,
        device="cpu",
    )
    # env first: the env went to the env slot and the policy is the default RTPolicy
    assert type(model.policy) is RTPolicy and isinstance(model.get_env().envs[0].unwrapped, ToyLinearEnv)
    assert model.twin_factory is ToyTwin
    model.learn(2 * N_STEPS, progress_bar=True, tb_log_name="toy")
    action, _ = model.predict(np.zeros(2, dtype=np.float32), deterministic=True)
    assert action.shape == (1,)
    params = model.get_parameters()
    assert "policy" in params and "live_model_based" in params["policy"]
    model.set_parameters(params)


def test_twin_start_random_and_file(tmp_path):
    weights = np.arange(6, dtype=np.float64) * 0.01
    np.save(tmp_path / "w.npy", weights)
    model = make_toy_rt(twin_start=tmp_path / "w.npy", twin=ToyTwin())
    np.testing.assert_array_equal(model.twin.get_weights(), weights)
    np.savez(tmp_path / "w.npz", weights=2 * weights)
    model = make_toy_rt(twin_start=str(tmp_path / "w.npz"), twin=ToyTwin())
    np.testing.assert_array_equal(model.twin.get_weights(), 2 * weights)
    a = make_toy_rt(twin_start="random", twin=ToyTwin(), seed=3).twin.get_weights()
    b = make_toy_rt(twin_start="random", twin=ToyTwin(), seed=3).twin.get_weights()
    np.testing.assert_array_equal(a, b)
    assert np.abs(a).max() < 0.01


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mode": "model_free"}, "mode"),
        ({"train_freq": (5, "step")}, "train_freq"),
        ({"twin_start": "offline-ish"}, "twin_start"),
        ({"twin": 3}, "twin"),
        ({"assimilation_strategy": "fifo"}, "strategy"),
        ({"referee": {"c_pi": 0}}, "c_pi"),
        ({"action_noise": "ou"}, "action_noise"),
        ({"bootstrap_actions": lambda rng, n, k, lo, hi: np.full((n, k, 1), 99.0)}, "bootstrap_actions"),
        ({"n_twin_iterations": -1}, "n_twin_iterations"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_toy_rt(**kwargs)


def test_policy_must_be_an_rt_policy():
    from stable_baselines3.td3.policies import TD3Policy

    with pytest.raises(ValueError, match="RTPolicy"):
        make_toy_rt(policy=TD3Policy)


def test_an_env_without_a_twin_gets_the_generic_polynomial_twin():
    import gymnasium as gym

    from sb3_twinning.twins.box import BoxTwin

    model = RTDDPG("Pendulum-v1", seed=0, twin_kwargs={"horizon": 20, "reward": "pendulum"})
    assert (
        isinstance(model.twin, BoxTwin) and model.twin.horizon == 20 and model.twin.reward.name == "pendulum"
    )
    assert model.episode_steps == 200 and model._bootstrap_sequences.shape == (5, 200, 1)
    assert model.twin.dt == gym.make("Pendulum-v1").unwrapped.dt
    with pytest.raises(ValueError, match="unknown twin reward 'cartpole'"):
        RTDDPG("Pendulum-v1", twin_kwargs={"reward": "cartpole"})
    with pytest.raises(
        ValueError, match=r"twin_kwargs \['horizon'\]: .*unexpected keyword argument 'horizon'"
    ):
        RTDDPG("RTPolicy", ToyLinearEnv(), bootstrap_actions=toy_bootstrap, twin_kwargs={"horizon": 5})
    toy = RTDDPG("RTPolicy", ToyLinearEnv(), bootstrap_actions=toy_bootstrap, twin_kwargs={"policy_lr": 0.5})
    assert toy.twin.policy_lr == 0.5  # the env's own twin takes its options too


def test_an_env_that_provides_a_twin_gets_its_own():
    model = RTDDPG("RTPolicy", ToyLinearEnv(), bootstrap_actions=toy_bootstrap, twin_start="random", seed=1)
    assert (
        isinstance(model.twin, ToyTwin) and model.twin_factory is ToyTwin
    )  # the env's own, started randomly
    assert not np.allclose(model.twin.get_weights(), ToyTwin().get_weights())


def test_baseline_is_plain_ddpg_with_the_same_bootstrap():
    seed = 4
    baseline = make_ddpg_baseline(
        ToyLinearEnv(),
        seed=seed,
        n_bootstrap_episodes=2,
        bootstrap_actions=toy_bootstrap,
        episode_steps=N_STEPS,
        batch_size=16,
        gradient_steps=5,
        policy_kwargs=dict(net_arch=dict(pi=[], qf=[32, 32]), n_critics=1),
        device="cpu",
    )
    assert type(baseline) is DDPG and baseline.replay_buffer.pos == 2 * N_STEPS
    rt = make_toy_rt(seed=seed, n_bootstrap_episodes=2)
    rt.learn(2 * N_STEPS)
    for name in ("observations", "next_observations", "actions", "rewards", "dones"):
        np.testing.assert_array_equal(
            getattr(baseline.replay_buffer, name)[: 2 * N_STEPS],
            getattr(rt.replay_buffer, name)[: 2 * N_STEPS],
        )
    np.testing.assert_array_equal(  # same initial actor for the same seed
        baseline.actor.mu[0].weight.detach().numpy(), rt.actor.mu[0].weight.detach().numpy()
    )
    baseline.learn(2 * N_STEPS)
    assert len(baseline.env.envs[0].get_episode_rewards()) == 4


def test_hyperparam_files_match_the_defaults():
    from dataclasses import asdict
    from pathlib import Path

    import yaml

    from sb3_twinning.common import defaults
    from sb3_twinning.common.noise import NOISE_STD
    from sb3_twinning.common.referee import RefereeConfig
    from sb3_twinning.hyperparams.reader import parse_policy_kwargs

    root = Path(__file__).resolve().parents[1] / "hyperparams"
    files = {
        name: yaml.safe_load((root / f"{name}.yml").read_text())["FWMAV-v0"] for name in ("rtddpg", "ddpg")
    }
    for h in files.values():
        assert {
            k: tuple(h[k]) if isinstance(h[k], list) else h[k] for k in defaults.DDPG_KWARGS
        } == defaults.DDPG_KWARGS
        assert parse_policy_kwargs(h["policy_kwargs"]) == defaults.policy_kwargs()
        assert h["noise_std"] == NOISE_STD and h["n_timesteps"] == defaults.N_EPISODES * 30
    # Table 1's referee, every field of the paper's written out (trust_tol is not the paper's: its default, off)
    assert files["rtddpg"]["referee"] == {
        k: v for k, v in asdict(RefereeConfig()).items() if k != "trust_tol"
    }
    assert RefereeConfig(**files["rtddpg"]["referee"]) == RefereeConfig()
    model = make_toy_rt(train_freq=[1, "episode"], referee=files["rtddpg"]["referee"])
    assert model.referee.config == RefereeConfig()


def test_log_rows_follow_log_interval_one_row_per_logged_episode():
    """RT writes SB3's row (rollout/ and time/ with rt/, twin/, train/) every log_interval episodes, once
    each is closed, at the step where it ended; None writes none (SB3's cadence)."""
    model = make_toy_rt()
    rows = with_rows(model)
    model.learn(7 * N_STEPS, log_interval=3)
    assert [r["rt/episode"] for r in rows.rows] == [3, 6]  # every row is an RT episode row
    assert [r["_step"] for r in rows.rows] == [3 * N_STEPS, 6 * N_STEPS]
    assert all(
        "rollout/ep_rew_mean" in r and "twin/j_live" in r and "train/critic_loss" in r for r in rows.rows
    )
    quiet = make_toy_rt()
    silent = with_rows(quiet)
    quiet.learn(3 * N_STEPS, log_interval=None)
    assert silent.rows == []
    with pytest.raises(ValueError, match="log_interval must be an integer >= 1 or None, got 0"):
        quiet.learn(N_STEPS, log_interval=0)


def test_tensorboard_has_one_point_per_episode(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    model = make_toy_rt(tensorboard_log=str(tmp_path))
    model.learn(4 * N_STEPS, tb_log_name="toy")
    (run,) = list(tmp_path.iterdir())
    events = EventAccumulator(str(run)).Reload()
    tags = set(events.Tags()["scalars"])
    for tag in ("rt/live_model_based", "rt/switch", "twin/j_live", "twin/assimilation_cost", "rt/real_cost"):
        assert tag in tags
        assert [e.step for e in events.Scalars(tag)] == [N_STEPS * k for k in range(1, 5)]


def test_baseline_infers_the_episode_length_of_a_time_limited_env():
    import gymnasium as gym

    from sb3_twinning.common.baseline import episode_length

    baseline = make_ddpg_baseline(gym.make("Pendulum-v1"), n_bootstrap_episodes=1, seed=0)
    assert episode_length(baseline) == 200 and baseline.replay_buffer.size() == 200  # one whole episode


def test_rvet_pairs_each_real_episode_with_the_twins_prediction_of_it():
    """For a fixed start the prediction is the twin cost of the weights that flew: the live policy's J_a at
    the previous referee step (the paper's pairing), unless a switch, clone or reset changed them."""
    model = make_toy_rt(n_bootstrap_episodes=1)
    rows = with_rows(model)
    model.learn(8 * N_STEPS)
    episodes = rt_rows(rows)
    assert "twin/predicted_cost" not in episodes[0]  # a bootstrap episode has no policy to predict
    compared = 0
    for before, row in zip(episodes[:-1], episodes[1:], strict=True):
        assert row["rt/real_cost"] > 0 and np.isfinite(row["twin/predicted_cost"])
        unchanged = not (before.get("rt/switch") or before.get("rt/clone") or before.get("rt/mb_reset"))
        if unchanged:
            assert row["twin/predicted_cost"] == before["twin/j_live"]
            compared += 1
    assert compared >= 4
