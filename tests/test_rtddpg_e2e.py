"""RT end to end on the toy env/twin: the referee's decisions reach the model, RVET fail pauses the
model-based branch, a diverging model-based policy is reset, mean-Q logging, interrupted episodes."""

import math
import warnings

import numpy as np
import pytest
import torch as th
from rt_toy import N_STEPS, ToyTwin, make_toy_rt
from stable_baselines3.common.callbacks import BaseCallback, StopTrainingOnMaxEpisodes
from stable_baselines3.td3.td3 import TD3
from test_rtddpg import rt_rows, with_rows

from sb3_twinning.common.conversion import actor_to_policy
from sb3_twinning.common.twin_policies import LinearTanhPolicy

MF, MB = "model_free", "model_based"


class Probe(BaseCallback):
    """Snapshots the policy right after the referee (user ``on_rollout_start`` runs after the RT callbacks)
    and records, at every step, the action taken next to what each actor would have done."""

    def __init__(self, rows) -> None:
        super().__init__()
        self.rows = rows
        self.after_referee: list[dict] = []
        self.steps: list[dict] = []

    def _on_rollout_start(self) -> None:
        rows = rt_rows(self.rows)
        if not rows:
            return
        policy = self.model.policy
        assert rows[-1]["rt/episode"] == self.model.n_real_episodes  # the row of the episode just closed
        self.after_referee.append(
            {
                "row": rows[-1],
                "live": policy.live,
                MF: policy.flat_weights(MF),
                MB: policy.flat_weights(MB),
                "target": actor_to_policy(policy.actor_target, policy.action_space).params,
            }
        )

    def _on_step(self) -> bool:
        model, obs = self.model, self.model._last_obs  # the observation the action was chosen for
        self.steps.append(
            {
                "episode": model.n_real_episodes + 1,
                "bootstrap": model.in_bootstrap,
                "action": np.array(self.locals["actions"], dtype=np.float64),
                MF: model.policy.get_twin_policy(MF)(obs.astype(np.float64)),
                MB: model.policy.get_twin_policy(MB)(obs.astype(np.float64)),
            }
        )
        return True


def test_referee_switch_and_clone_are_applied_to_the_model():
    # exact twin: the model-based policy is better in the twin, so it is switched in after C_π = 2
    # episodes and then cloned into the model-free one after C_w = 2; no noise, so actions are the actor's
    model = make_toy_rt(referee={"c_pi": 2, "c_w": 2}, action_noise=None)
    rows = with_rows(model)
    probe = Probe(rows)
    model.learn(6 * N_STEPS, callback=probe)
    snaps = probe.after_referee
    switches = [s for s in snaps if s["row"]["rt/switch"] == 1.0]
    assert switches and switches[0]["live"] == MB and switches[0]["row"]["rt/live_model_based"] == 1.0
    # the next real episode acts with the model-based actor (and not with the model-free one)
    episode = int(switches[0]["row"]["rt/episode"]) + 1
    steps = [s for s in probe.steps if s["episode"] == episode]
    assert len(steps) == N_STEPS and not any(s["bootstrap"] for s in steps)
    for s in steps:
        np.testing.assert_allclose(s["action"], s[MB], rtol=1e-5, atol=1e-5)
    assert not all(np.allclose(s["action"], s[MF], atol=1e-4) for s in steps)
    # a clone into the model-free actor: both actors and the model-free target are equal right after it
    clones = [s for s in snaps if s["row"]["rt/clone"] == 1.0 and s["row"]["rt/clone_into_model_based"] == 0]
    assert clones
    for s in clones:
        np.testing.assert_array_equal(s[MF], s[MB])
        np.testing.assert_array_equal(s["target"], s[MF])
    previous = snaps[snaps.index(clones[0]) - 1]
    assert not np.array_equal(previous[MF], previous[MB])  # they differed before the clone


class BlindTwin(ToyTwin):
    """Predicts the same small J_a for every policy: its predictions disagree with any real change."""

    def policy_cost(self, policy: LinearTanhPolicy) -> float:
        self.calls.append("policy_cost")
        return 1e-3


def test_model_based_training_is_paused_during_a_genuine_rvet_fail():
    # the twin predicts no change (J = 1e-3) while the real cost changes by ~0.1 per episode:
    # RVET = |ΔJ̌| / δ ≫ 40 from the second paired episode on, so RVET fail after C_M + 1 = 3 violations
    model = make_toy_rt(twin=BlindTwin())
    rows = with_rows(model)
    probe = Probe(rows)
    model.learn(10 * N_STEPS, callback=probe)
    episodes = rt_rows(rows)
    assert not any(r["rt/model_failure"] for r in episodes)  # a genuine RVET fail, not a model failure
    fails = [i for i, r in enumerate(episodes) if r["rt/rvet_fail"] == 1.0]
    assert fails and fails[0] < len(episodes) - 2
    assert all(episodes[i]["rt/rvet"] > 40.0 for i in range(fails[0] - 2, fails[0] + 1))
    assert all(r["twin/mb_paused"] == 0.0 for r in episodes[: fails[0] + 1])
    # the model-based actor was being trained before the fail ...
    snaps = probe.after_referee
    assert not np.array_equal(snaps[0][MB], snaps[fails[0]][MB])
    # ... and from the episode after the fail on it is paused and its weights do not move
    for i in range(fails[0] + 1, len(episodes)):
        assert episodes[i]["twin/mb_paused"] == 1.0 and episodes[i]["rt/live_model_based"] == 0.0
        if i < len(snaps):
            np.testing.assert_array_equal(snaps[i][MB], snaps[fails[0]][MB])
    assert "twin/mb_cost" not in episodes[-1]


class ModelBasedDivergesTwin(ToyTwin):
    """The exact toy twin, except that a saturated policy (|b| > 4) makes J_a non-finite."""

    def policy_cost(self, policy: LinearTanhPolicy) -> float:
        self.calls.append("policy_cost")
        return math.inf if np.abs(policy.params[-1]) > 4.0 else super().policy_cost(policy)


def test_a_model_based_policy_diverging_in_the_twin_is_reset_and_recovers():
    model = make_toy_rt(twin=ModelBasedDivergesTwin(), action_noise=None)
    with th.no_grad():
        model.policy.mb_actor.mu[0].bias.fill_(10.0)  # diverges in the twin
    rows = with_rows(model)
    probe = Probe(rows)
    model.learn(7 * N_STEPS, callback=probe)
    episodes = rt_rows(rows)
    first = episodes[0]
    assert first["rt/mb_reset"] == 1.0 and first["rt/model_failure"] == 1.0 and first["rt/rvet_fail"] == 1.0
    np.testing.assert_array_equal(probe.after_referee[0][MB], probe.after_referee[0][MF])  # MF -> MB
    assert [r["rt/mb_reset"] for r in episodes[1:]] == [0.0] * (len(episodes) - 1)
    # the fail clears (RVET passes again) and model-based training resumes
    cleared = next(i for i, r in enumerate(episodes) if r["rt/rvet_fail"] == 0.0)
    assert all(np.isfinite(r["twin/j_model_based"]) for r in episodes[1:])
    assert any(r["twin/mb_paused"] == 0.0 for r in episodes[cleared + 1 :])
    assert not np.array_equal(probe.after_referee[-1][MB], probe.after_referee[0][MB])


def test_mean_q_counts_only_the_critic_loss_passes(monkeypatch):
    model = make_toy_rt()
    model.learn(3 * N_STEPS)  # past the bootstrap: train() runs
    with_rows(model)
    obs, act = th.zeros((4, 2)), th.zeros((4, 1))
    expected: list[float] = []

    def fake_train(self, gradient_steps: int, batch_size: int = 100) -> None:
        with th.no_grad():  # like the TD target: must not count
            self.critic(obs + 100.0, act + 1.0)
        expected.append(float(th.cat(self.critic(obs, act), dim=1).detach().mean()))  # critic-loss pass

    monkeypatch.setattr(TD3, "train", fake_train)
    model.train(1, 4)
    assert model.logger.name_to_value["rt/mean_q"] == pytest.approx(expected[0])

    monkeypatch.setattr(TD3, "train", lambda self, gradient_steps, batch_size=100: None)
    model.logger.name_to_value.clear()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # np.mean([]) would warn
        model.train(0, 4)
    assert "rt/mean_q" not in model.logger.name_to_value


def test_an_episode_interrupted_by_a_callback_is_discarded():
    # StopTrainingOnMaxEpisodes returns False on the last step of episode 2: SB3 skips that step's
    # _store_transition, so the episode is never closed; the next learn must start a clean episode
    model = make_toy_rt(n_bootstrap_episodes=3)
    rows = with_rows(model)
    model.learn(10 * N_STEPS, callback=StopTrainingOnMaxEpisodes(max_episodes=2))
    assert model.n_real_episodes == 1 and model.replay_buffer.pos == 2 * N_STEPS - 1
    model.learn(3 * N_STEPS, reset_num_timesteps=False)
    assert model.n_real_episodes == 4
    episodes = rt_rows(rows)
    assert [r["twin/episode_length"] for r in episodes] == [N_STEPS] * 4  # every record is N_c steps long
    assert len(model.assimilation_buffer) == 3
    # the interrupted bootstrap episode is replayed from the start of its sequence
    stored = model.policy.unscale_action(model.replay_buffer.actions[2 * N_STEPS - 1 : 3 * N_STEPS - 1, 0])
    np.testing.assert_allclose(stored, model._bootstrap_sequences[1], rtol=1e-5, atol=1e-6)


def test_clone_copies_the_better_idle_policy_into_the_live_one():
    # the idle model-based actor is optimised in the (exact) twin beforehand and then frozen (n_mb = 0,
    # so dw_idle = 0 < T_w every episode); T_J = 100 prevents a switch: the clone must go idle -> live
    model = make_toy_rt(referee={"c_w": 1, "t_j": 100.0}, n_mb_iterations=0, action_noise=None)
    good, _ = model.twin.optimize_policy(model.policy.get_twin_policy(MB), 100)
    model.policy.set_twin_policy(MB, good)
    rows = with_rows(model)
    probe = Probe(rows)
    model.learn(2 * N_STEPS, callback=probe)
    snap = probe.after_referee[0]
    row = snap["row"]
    assert row["twin/j_model_based"] < row["twin/j_model_free"]
    assert row["rt/clone"] == 1.0 and row["rt/clone_into_model_based"] == 0.0 and snap["live"] == MF
    np.testing.assert_allclose(snap[MF], good.params, rtol=1e-6)
    np.testing.assert_array_equal(snap[MB], snap[MF])
    np.testing.assert_array_equal(snap["target"], snap[MF])
