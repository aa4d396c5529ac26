"""Exploration noise: the named noise types (rl-zoo3's ``noise_type`` values) and RT's default.

One registry, :data:`ACTION_NOISES`, is what every consumer reads: the YAML reader
(:mod:`sb3_twinning.hyperparams.reader`), the rl-zoo3 samplers (:mod:`sb3_twinning.zoo`) and the
constructors' ``action_noise="default"`` (N(0, :data:`NOISE_STD`²) per entry of the scaled action).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, OrnsteinUhlenbeckActionNoise

from sb3_twinning.common.validation import is_real

#: Exploration noise σ on the scaled action in [−1, 1] (chosen; the paper does not give it).
NOISE_STD = 0.1

#: rl-zoo3's ``noise_type`` values → SB3's action noise classes.
ACTION_NOISES: dict[str, type[ActionNoise]] = {
    "normal": NormalActionNoise,
    "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise,
}


def make_action_noise(noise_type: str, noise_std: float, action_dim: int) -> ActionNoise:
    """The SB3 action noise of a named type with σ = ``noise_std`` on every action entry.

    :param noise_type: a key of :data:`ACTION_NOISES`.
    :param noise_std: σ ≥ 0 (finite).
    :param action_dim: number of actions.
    :raises ValueError: naming the bad value and what is allowed.
    """
    if not isinstance(noise_type, str) or noise_type not in ACTION_NOISES:
        raise ValueError(f"noise_type {noise_type!r} is not supported; use one of {', '.join(ACTION_NOISES)}")
    if not is_real(noise_std) or noise_std < 0:
        raise ValueError(f"noise_std must be a finite number >= 0, got {noise_std!r}")
    return ACTION_NOISES[noise_type](mean=np.zeros(action_dim), sigma=float(noise_std) * np.ones(action_dim))


def resolve_action_noise(action_noise: ActionNoise | str | None, action_dim: int) -> ActionNoise | None:
    """The exploration noise of RT and the baseline: ``"default"`` is N(0, NOISE_STD²) per scaled action.

    :param action_noise: ``"default"``, an SB3 ``ActionNoise`` or None (no noise).
    :param action_dim: number of actions.
    """
    if action_noise is None or isinstance(action_noise, ActionNoise):
        return action_noise
    if not isinstance(action_noise, str) or action_noise != "default":
        raise ValueError(
            f"action_noise must be an SB3 ActionNoise, None or 'default', got {action_noise!r} (the noise "
            f"types {', '.join(ACTION_NOISES)} are YAML's noise_type/noise_std, or make_action_noise)"
        )
    return NormalActionNoise(np.zeros(action_dim), NOISE_STD * np.ones(action_dim))
