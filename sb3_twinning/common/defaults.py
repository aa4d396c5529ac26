"""Default hyperparameters of RT (paper Table 1) and the choices for what Table 1 leaves open.

Shared by every RT algorithm (:class:`~sb3_twinning.rtddpg.RTDDPG`, :class:`~sb3_twinning.rttd3.RTTD3`) and
the model-free baseline (:func:`~sb3_twinning.common.baseline.make_ddpg_baseline`) so that the comparison
uses the same DDPG, and mirrored in ``sb3_twinning/hyperparams/rtddpg.yml`` / ``ddpg.yml``. Both also
resolve their exploration noise (:func:`resolve_action_noise`) and their bootstrap sequences
(:func:`bootstrap_sequences`) here.

From Table 1: N_ep = 250 episodes of N_c = 30 cycles, replay buffer N_R = 2000 (FIFO), n_a = n_q = 30
actor/critic updates per episode, N_e = 5 assimilation trajectories and bootstrap episodes, n_G = 50,
n_mb = 30, the referee thresholds (:class:`~sb3_twinning.common.referee.RefereeConfig`).

Chosen (not in the paper): learning rate 1e-3 for actor and critic (SB3's DDPG default); mini-batch 128;
γ = 0.99; τ = ζ = 0.01 (with only 30 updates per episode SB3's 0.005 would lag the critic by ~7 episodes);
Gaussian exploration noise σ = 0.1 on the scaled action in [−1, 1]; the referee's moving-average window 5
and RVET denominator guard 1e-2 (see ``RefereeConfig``). The twin's α_p and ADAM learning rates are the
twin's own defaults (``FWMAVTwin``).

RTTD3 (not in the paper) uses the same settings plus TD3's own (:data:`TD3_KWARGS`, SB3's defaults):
policy delay 2, target policy smoothing noise 0.2 clipped at 0.5, and two critics (clipped double Q).
With n_a = n_q = 30 critic updates per episode the delayed actor then gets 15.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise

from sb3_twinning.common.gp_actions import gp_action_sequences

#: eq. (6) actor (no hidden layer) and the §3.2 critic (2 × 256 ReLU).
DEFAULT_NET_ARCH: dict[str, list[int]] = {"pi": [], "qf": [256, 256]}

#: ``f(rng, n, n_steps, low, high) -> (n, n_steps, action_dim)`` physical bootstrap actions.
BootstrapFn = Callable[[np.random.Generator, int, int, np.ndarray, np.ndarray], np.ndarray]

#: N_ep, episodes of ``RTDDPG.learn()`` without ``total_timesteps``.
N_EPISODES = 250
#: N_e, GP bootstrap episodes (also the assimilation buffer capacity).
N_BOOTSTRAP = 5
#: Exploration noise σ on the scaled action.
NOISE_STD = 0.1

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


def check_ddpg_settings(
    learning_rate: Any, buffer_size: Any, batch_size: Any, tau: Any, gamma: Any, gradient_steps: Any
) -> None:
    """ValueError naming the setting, its value and the allowed range, for DDPG settings SB3 accepts silently.

    :param learning_rate: > 0 (or a schedule: a callable).
    :param buffer_size: integer >= 1.
    :param batch_size: integer >= 1.
    :param tau: ζ in (0, 1].
    :param gamma: γ in (0, 1].
    :param gradient_steps: integer >= 1, or -1 (as many as environment steps).
    """
    if not callable(learning_rate) and not (math.isfinite(float(learning_rate)) and float(learning_rate) > 0):
        raise ValueError(f"learning_rate must be a finite number > 0 or a schedule, got {learning_rate!r}")
    for name, value in (("buffer_size", buffer_size), ("batch_size", batch_size)):
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    for name, value in (("tau", tau), ("gamma", gamma)):
        if not (math.isfinite(float(value)) and 0 < float(value) <= 1):
            raise ValueError(f"{name} must be in (0, 1], got {value!r}")
    if (
        isinstance(gradient_steps, bool)
        or int(gradient_steps) != gradient_steps
        or not (gradient_steps >= 1 or gradient_steps == -1)
    ):
        raise ValueError(f"gradient_steps must be an integer >= 1 or -1, got {gradient_steps!r}")


def check_td3_settings(policy_delay: Any, target_policy_noise: Any, target_noise_clip: Any) -> None:
    """ValueError naming the setting, for TD3 settings SB3 accepts silently (and fails on later, or never).

    :param policy_delay: integer >= 1 (0 would divide by zero in the first update).
    :param target_policy_noise: σ of the target smoothing noise, finite and >= 0.
    :param target_noise_clip: its clip, finite and >= 0.
    """
    if isinstance(policy_delay, bool) or int(policy_delay) != policy_delay or policy_delay < 1:
        raise ValueError(f"policy_delay must be an integer >= 1, got {policy_delay!r}")
    for name, value in (
        ("target_policy_noise", target_policy_noise),
        ("target_noise_clip", target_noise_clip),
    ):
        if not (math.isfinite(float(value)) and float(value) >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


def policy_kwargs(n_critics: int = DDPG_N_CRITICS) -> dict[str, Any]:
    """``policy_kwargs`` of RT and the baseline: eq. (6) actor, 2 × 256 ReLU critic(s).

    :param n_critics: one for DDPG (RTDDPG, the baseline), :data:`TD3_N_CRITICS` for RTTD3.
    """
    return {"net_arch": {k: list(v) for k, v in DEFAULT_NET_ARCH.items()}, "n_critics": n_critics}


def rt_rngs(seed: int | None) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent generators for the random twin start and the bootstrap sequences, derived from ``seed``.

    :param seed: the model's seed.
    """
    twin_seq, bootstrap_seq = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(twin_seq), np.random.default_rng(bootstrap_seq)


def bootstrap_rng(seed: int | None) -> np.random.Generator:
    """The generator an RT model with ``seed`` draws its bootstrap sequences from (shared with the baseline).

    :param seed: the model's seed.
    """
    return rt_rngs(seed)[1]


def resolve_action_noise(action_noise: ActionNoise | str | None, action_dim: int) -> ActionNoise | None:
    """The exploration noise of RT and the baseline: ``"default"`` is N(0, NOISE_STD²) per scaled action.

    :param action_noise: ``"default"``, an SB3 ``ActionNoise`` or None (no noise).
    :param action_dim: number of actions.
    """
    if not isinstance(action_noise, str):
        return action_noise
    if action_noise != "default":
        raise ValueError(f"action_noise must be an ActionNoise, None or 'default', got {action_noise!r}")
    return NormalActionNoise(np.zeros(action_dim), NOISE_STD * np.ones(action_dim))


def bootstrap_sequences(
    bootstrap_actions: BootstrapFn | None,
    rng: np.random.Generator,
    n_episodes: int,
    n_steps: int,
    action_space: spaces.Box,
) -> np.ndarray:
    """The open-loop actions of the N_e bootstrap episodes (Algorithm 1, before step 1), checked.

    :param bootstrap_actions: the sequence generator; None for the GP sequences
        (:func:`sb3_twinning.common.gp_actions.gp_action_sequences`).
    :param rng: the generator to draw from (:func:`bootstrap_rng`).
    :param n_episodes: N_e.
    :param n_steps: N_c, actions per episode.
    :param action_space: the Box of physical actions [a_min, a_max].
    :return: finite physical actions of shape (n_episodes, n_steps, action_dim) within the bounds.
    """
    if bootstrap_actions is None:
        bootstrap_actions = gp_action_sequences
    low, high = action_space.low.astype(np.float64), action_space.high.astype(np.float64)
    shape = (n_episodes, n_steps, int(action_space.shape[0]))
    seqs = np.asarray(bootstrap_actions(rng, n_episodes, n_steps, low, high), dtype=np.float64)
    if seqs.shape != shape or not np.all(np.isfinite(seqs)) or np.any(seqs < low) or np.any(seqs > high):
        raise ValueError(
            f"bootstrap_actions must return finite actions of shape {shape} within the bounds, "
            f"got shape {seqs.shape}"
        )
    return seqs
