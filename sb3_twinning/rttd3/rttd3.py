"""RTTD3: reinforcement twinning (paper §3, Algorithm 1) with SB3's TD3 as the model-free branch.

Not in the paper: the same RT machinery as RTDDPG (:class:`~sb3_twinning.rt.RTAlgorithm`: bootstrap,
twin assimilation, model-based update through the twin, referee) with TD3's update for step 2: clipped
double-Q critics (``n_critics=2``), target policy smoothing (Gaussian noise σ = 0.2 on the target action,
clipped at 0.5) and a delayed actor and target update (every ``policy_delay = 2`` critic updates).
"""

from __future__ import annotations

from typing import Any

from stable_baselines3 import TD3
from stable_baselines3.common.type_aliases import GymEnv

from sb3_twinning.common import defaults
from sb3_twinning.common.validation import check_td3_settings
from sb3_twinning.rt.algorithm import RTAlgorithm
from sb3_twinning.rt.policies import RTPolicy


class RTTD3(RTAlgorithm, TD3):
    """Reinforcement twinning: TD3 (model-free) + adjoint optimisation in a digital twin (model-based).

    ``RTTD3("FWMAV-v0")`` and ``RTTD3("RTPolicy", env)`` both work. The RT and off-policy arguments and their
    defaults are RTDDPG's (:class:`~sb3_twinning.rt.RTAlgorithm`: the env's recommendation, ``FWMAV-v0``'s
    Table 1 with ``gradient_steps=30`` critic updates per episode, hence 15 actor updates with the default
    delay; else the generic defaults, :mod:`sb3_twinning.common.settings`); TD3's own settings default to
    SB3's (:data:`~sb3_twinning.common.defaults.TD3_KWARGS`), and the default ``policy_kwargs`` have two
    critics.

    :param policy: ``"RTPolicy"``/``"MlpPolicy"``, an :class:`~sb3_twinning.rt.policies.RTPolicy` subclass, or
        the env (env-first construction).
    :param env: the environment (None when ``policy`` is the env).
    :param policy_delay: critic updates per actor (and target) update.
    :param target_policy_noise: σ of the Gaussian noise on the target action (scaled action space).
    :param target_noise_clip: clip of that noise.
    :param kwargs: the arguments of :class:`~sb3_twinning.rt.RTAlgorithm` and further ``TD3`` arguments.
    """

    policy: RTPolicy
    default_n_critics = defaults.TD3_N_CRITICS

    def __init__(
        self,
        policy: str | type[RTPolicy] | GymEnv = "RTPolicy",
        env: GymEnv | str | None = None,
        *,
        policy_delay: int = defaults.TD3_KWARGS["policy_delay"],
        target_policy_noise: float = defaults.TD3_KWARGS["target_policy_noise"],
        target_noise_clip: float = defaults.TD3_KWARGS["target_noise_clip"],
        **kwargs: Any,
    ) -> None:
        check_td3_settings(policy_delay, target_policy_noise, target_noise_clip)
        super().__init__(
            policy,
            env,
            policy_delay=policy_delay,
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
            **kwargs,
        )
