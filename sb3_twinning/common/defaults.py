"""RT's default hyperparameters: the paper's (Table 1 and the choices for what it leaves open), which an env
may recommend (``FWMAV-v0`` does: :data:`PAPER_SETTINGS`), and the generic defaults of any other Box env
(:data:`GENERIC_SETTINGS`); :mod:`sb3_twinning.common.settings` picks between them.

Shared by every RT algorithm (:class:`~sb3_twinning.rtddpg.RTDDPG`, :class:`~sb3_twinning.rttd3.RTTD3`) and
the model-free baseline (:func:`~sb3_twinning.common.baseline.make_ddpg_baseline`) so that the comparison
uses the same DDPG, and mirrored in ``sb3_twinning/hyperparams/rtddpg.yml`` / ``ddpg.yml``.

From Table 1: N_ep = 250 episodes of N_c = 30 cycles, replay buffer N_R = 2000 (FIFO), n_a = n_q = 30
actor/critic updates per episode, N_e = 5 assimilation trajectories and bootstrap episodes, n_G = 50,
n_mb = 30, the referee thresholds (:class:`~sb3_twinning.common.referee.RefereeConfig`).

Chosen (not in the paper): learning rate 1e-3 for actor and critic (SB3's DDPG default); mini-batch 128;
γ = 0.99; τ = ζ = 0.01 (with only 30 updates per episode SB3's 0.005 would lag the critic by ~7 episodes);
Gaussian exploration noise σ = 0.1 on the scaled action in [−1, 1] (:mod:`sb3_twinning.common.noise`); the
referee's moving-average window 5 and RVET denominator guard 1e-2 (see ``RefereeConfig``). The twin's α_p
and ADAM learning rates are the twin's own defaults (``FWMAVTwin``).

RTTD3 (not in the paper) uses the same settings plus TD3's own (:data:`TD3_KWARGS`, SB3's defaults):
policy delay 2, target policy smoothing noise 0.2 clipped at 0.5, and two critics (clipped double Q).
With n_a = n_q = 30 critic updates per episode the delayed actor then gets 15.
"""

from __future__ import annotations

from typing import Any

#: eq. (6) actor (no hidden layer) and the §3.2 critic (2 × 256 ReLU).
DEFAULT_NET_ARCH: dict[str, list[int]] = {"pi": [], "qf": [256, 256]}

#: N_ep, episodes of ``RTDDPG.learn()`` without ``total_timesteps``.
N_EPISODES = 250
#: N_e, GP bootstrap episodes (also the assimilation buffer capacity).
N_BOOTSTRAP = 5
#: n_G, ADAM iterations of the twin fit per episode.
N_TWIN_ITERATIONS = 50
#: n_mb, ADAM iterations of the model-based policy per episode.
N_MB_ITERATIONS = 30

#: DDPG settings shared by RT and the baseline.
DDPG_KWARGS: dict[str, Any] = {
    "learning_rate": 1e-3,
    "buffer_size": 2000,
    "learning_starts": 0,
    "batch_size": 128,
    "tau": 0.01,
    "gamma": 0.99,
    "train_freq": (1, "episode"),
    "gradient_steps": 30,
}

#: TD3's additions to DDPG, used by RTTD3 unless overridden (SB3's TD3 defaults).
TD3_KWARGS: dict[str, Any] = {"policy_delay": 2, "target_policy_noise": 0.2, "target_noise_clip": 0.5}
#: Critics of DDPG (one) and of TD3 (clipped double Q, two).
DDPG_N_CRITICS, TD3_N_CRITICS = 1, 2


#: RT's settings on the paper's drone (Table 1 and the documented choices): what ``FWMAV-v0`` recommends.
PAPER_SETTINGS: dict[str, Any] = {
    **DDPG_KWARGS,
    "n_bootstrap_episodes": N_BOOTSTRAP,
    "assimilation_size": N_BOOTSTRAP,
    "n_twin_iterations": N_TWIN_ITERATIONS,
    "n_mb_iterations": N_MB_ITERATIONS,
    "net_arch": DEFAULT_NET_ARCH,
    "model_based": {},  # the paper's update (common/model_based.py: ModelBasedConfig())
    "referee": {},  # Table 1 (common/referee.py: RefereeConfig())
}

#: RT's defaults on an env that recommends no settings, chosen once for Box envs and never per env: SB3's
#: off-policy habits (a replay buffer of 10⁶, one update per env step, τ = 0.005, mini-batch 256; the
#: GP bootstrap episodes are the warm-up, so the updates start after them), an MLP actor of 64 × 64 ReLU
#: units (the twin differentiates it: its cost grows with the actor) and SB3's 400 × 300 critic, the paper's
#: RT loop (N_e = 5 bootstrap episodes and D_A, n_G = 50, the referee's Table 1), and the model-based update
#: that won the ablation of ``docs/any-env.md`` (``reproduce pendulum-mb``): n_mb = 30 ADAM iterations per
#: episode (:data:`GENERIC_N_MB_ITERATIONS`) from 32 start states drawn from the replay buffer, with the
#: model-free critic's terminal value, the guard that keeps an update only if the twin's cost over a whole
#: episode does not rise, and the referee's twin costs from replay-buffer states the update did not draw
#: (:data:`GENERIC_MODEL_BASED`).
#: n_mb of the generic defaults: the paper's 30. With the guard and the fitted reward's ridge, 100 iterations
#: swing Pendulum-v1 up no sooner (6 seeds: −118 vs −139 at 1 200 steps, −114 vs −115 at 4 000) at 1.6× the
#: time per env step (16.5 vs 10.3 ms).
GENERIC_N_MB_ITERATIONS = 30
#: The generic model-based update (:class:`~sb3_twinning.common.model_based.ModelBasedConfig` fields).
GENERIC_MODEL_BASED: dict[str, Any] = {
    "starts": "replay",
    "n_starts": 32,
    "terminal_value": True,
    "guard": True,
    "referee_starts": "replay",
}
#: The generic referee: Table 1 with the trust test (:class:`~sb3_twinning.common.referee.RefereeConfig`'s
#: ``trust_tol``): switch and clone judge on twin costs only while the twin's errors on the live policy's real
#: episodes stay within 5 × the real costs' size. MountainCarContinuous-v0 (RTDDPG seeds 4 and 1): a fitted
#: reward that misses the goal bonus predicts −4 · 10⁴ for episodes that cost −93 (ε from 16 to 2 200 until the
#: twin learns, 0.3–0.7 after), and the referee locked both actors onto the model-based one; Pendulum-v1
#: (seed 0): ε ≤ 2.6 in every episode, where the early switch to the model-based actor is what swings it up
#: (a tolerance of 0.5 delayed it from episode 5 to 14).
GENERIC_REFEREE: dict[str, Any] = {"trust_tol": 5.0}
GENERIC_SETTINGS: dict[str, Any] = {
    "learning_rate": 1e-3,
    "buffer_size": 1_000_000,
    "learning_starts": 0,
    "batch_size": 256,
    "tau": 0.005,
    "gamma": 0.99,
    "train_freq": (1, "episode"),
    "gradient_steps": -1,
    "n_bootstrap_episodes": N_BOOTSTRAP,
    "assimilation_size": N_BOOTSTRAP,
    "n_twin_iterations": N_TWIN_ITERATIONS,
    "n_mb_iterations": GENERIC_N_MB_ITERATIONS,
    "net_arch": {"pi": [64, 64], "qf": [400, 300]},
    "model_based": GENERIC_MODEL_BASED,
    "referee": GENERIC_REFEREE,
}


def policy_kwargs(n_critics: int = DDPG_N_CRITICS) -> dict[str, Any]:
    """``policy_kwargs`` of RT and the baseline: eq. (6) actor, 2 × 256 ReLU critic(s).

    :param n_critics: one for DDPG (RTDDPG, the baseline), :data:`TD3_N_CRITICS` for RTTD3.
    """
    return {"net_arch": {k: list(v) for k, v in DEFAULT_NET_ARCH.items()}, "n_critics": n_critics}
