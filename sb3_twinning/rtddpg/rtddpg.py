"""RTDDPG: reinforcement twinning (paper §3, Algorithm 1) on top of SB3's DDPG.

The RT machinery is :class:`~sb3_twinning.rt.RTAlgorithm` (shared with
:class:`~sb3_twinning.rttd3.RTTD3`); the model-free branch (step 2) is SB3's ``DDPG`` update: n_a = n_q
updates of the critic and the model-free actor per episode (eq. 9), one critic, no target smoothing.
"""

from __future__ import annotations

from stable_baselines3 import DDPG

from sb3_twinning.rt.algorithm import RTAlgorithm
from sb3_twinning.rt.policies import RTPolicy


class RTDDPG(RTAlgorithm, DDPG):
    """Reinforcement twinning: DDPG (model-free) + adjoint optimisation in a digital twin (model-based).

    The paper's algorithm. ``RTDDPG("FWMAV-v0")`` (env first) and ``RTDDPG("RTPolicy", env)`` (SB3 order)
    both work; the arguments (DDPG's and the RT ones, with the defaults the env recommends — ``FWMAV-v0``:
    Table 1 — or the generic ones, :mod:`sb3_twinning.common.settings`) are documented on
    :class:`~sb3_twinning.rt.RTAlgorithm`. Further ``DDPG`` arguments
    (``replay_buffer_class``, ``replay_buffer_kwargs``, ``optimize_memory_usage``, ``n_steps``) are passed
    through.
    """

    policy: RTPolicy
