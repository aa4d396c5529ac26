"""RTSAC: reinforcement twinning (paper §3, Algorithm 1) with SB3's SAC as the model-free branch.

Not in the paper: the RT machinery of RTDDPG (:class:`~sb3_twinning.rt.RTAlgorithm`: bootstrap, twin
assimilation, model-based update through the twin, referee) with SAC's update for step 2. The decisions that
make RT's mechanisms meaningful for a stochastic actor:

- the model-based actor is a second SAC actor of the same class and architecture
  (:class:`~sb3_twinning.rt.policies.RTSACPolicy`); the twin evaluates and optimises each actor's
  deterministic action tanh(mu(e)) (SAC's ``deterministic=True``), :mod:`sb3_twinning.common.conversion`;
- the live actor acts as SAC acts: sampled from its squashed Gaussian, no extra action noise (as RTDDPG's
  live actor acts with its exploration noise);
- RVET compares the real costs of sampled episodes with the twin's prediction of the mean policy, the
  approximation RTDDPG makes for its noise: the real cost of a sampled policy is biased above the mean's
  by the exploration's effect, which RVET's moving averages see as a constant offset (RVET compares changes);
- a clone copies the whole actor state dict (the log-std head included); the entropy coefficient, its
  optimiser and the critics stay with the model-free branch.
"""

from __future__ import annotations

from typing import Any, ClassVar

from stable_baselines3 import SAC
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv

from sb3_twinning.common import defaults
from sb3_twinning.rt.algorithm import RTAlgorithm
from sb3_twinning.rt.policies import RTSACPolicy


class RTSAC(RTAlgorithm, SAC):
    """Reinforcement twinning: SAC (model-free) + adjoint optimisation in a digital twin (model-based).

    ``RTSAC("Pendulum-v1")`` and ``RTSAC("MlpPolicy", env)`` both work. The RT and off-policy arguments and
    their defaults are RTDDPG's (:class:`~sb3_twinning.rt.RTAlgorithm`: the env's recommendation, else the
    generic defaults of :mod:`sb3_twinning.common.settings`); SAC's own (``ent_coef``, ``target_entropy``,
    ``target_update_interval``) default to SB3's, with two critics; there is no exploration noise by default
    (the stochastic actor explores).

    :param policy: ``"RTPolicy"``/``"MlpPolicy"``, an :class:`~sb3_twinning.rt.policies.RTSACPolicy` subclass,
        or the env (env-first construction).
    :param env: the environment (None when ``policy`` is the env).
    :param action_noise: extra noise on the sampled action; None (default): SAC's sampling only.
    :param kwargs: the arguments of :class:`~sb3_twinning.rt.RTAlgorithm` and further ``SAC`` arguments.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "RTPolicy": RTSACPolicy,
        "MlpPolicy": RTSACPolicy,
    }
    policy: RTSACPolicy  # type: ignore[assignment]
    default_n_critics = defaults.TD3_N_CRITICS

    def __init__(
        self,
        policy: str | type[RTSACPolicy] | GymEnv = "RTPolicy",
        env: GymEnv | str | None = None,
        *,
        action_noise: ActionNoise | str | None = None,
        **kwargs: Any,
    ) -> None:
        if kwargs.get("use_sde", False):
            raise ValueError(
                "RTSAC's twin evaluates the deterministic action tanh(mu); use_sde=True is not supported"
            )
        super().__init__(policy, env, action_noise=action_noise, **kwargs)
