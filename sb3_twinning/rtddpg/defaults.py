"""Default hyperparameters of RT (paper Table 1) and the choices for what Table 1 leaves open.

Shared by :class:`~sb3_twinning.rtddpg.RTDDPG` and the model-free baseline
(:func:`~sb3_twinning.rtddpg.baseline.make_ddpg_baseline`) so that the comparison uses the same DDPG, and
mirrored in ``hyperparams/rtddpg.yml`` / ``hyperparams/ddpg.yml``.

From Table 1: N_ep = 250 episodes of N_c = 30 cycles, replay buffer N_R = 2000 (FIFO), n_a = n_q = 30
actor/critic updates per episode, N_e = 5 assimilation trajectories and bootstrap episodes, n_G = 50,
n_mb = 30, the referee thresholds (:class:`~sb3_twinning.rtddpg.referee.RefereeConfig`).

Chosen (not in the paper): learning rate 1e-3 for actor and critic (SB3's DDPG default); mini-batch 128;
γ = 0.99; τ = ζ = 0.01 (with only 30 updates per episode SB3's 0.005 would lag the critic by ~7 episodes);
Gaussian exploration noise σ = 0.1 on the scaled action in [−1, 1]; the referee's moving-average window 5
and RVET denominator guard 1e-2 (see ``RefereeConfig``). The twin's α_p and ADAM learning rates are the
twin's own defaults (``PolynomialTwin``).
"""

from __future__ import annotations

from typing import Any

from sb3_twinning.rtddpg.policies import DEFAULT_NET_ARCH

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


def policy_kwargs() -> dict[str, Any]:
    """``policy_kwargs`` of both RT and the baseline: eq. (6) actor, 2 × 256 ReLU critic, one critic."""
    return {"net_arch": {k: list(v) for k, v in DEFAULT_NET_ARCH.items()}, "n_critics": 1}
