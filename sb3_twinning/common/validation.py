"""Checks of the off-policy settings: every value SB3's DDPG/TD3 accept passes (``tau=0``, ``gamma=0``,
``gradient_steps=0`` included); what fails only later inside SB3, or silently gives nonsense (a NaN rate, a
batch of 0, a τ of 2), is refused at once.

Each raises a ValueError naming the setting, its value and the allowed range.
"""

from __future__ import annotations

import math
from typing import Any


def check_ddpg_settings(
    learning_rate: Any, buffer_size: Any, batch_size: Any, tau: Any, gamma: Any, gradient_steps: Any
) -> None:
    """ValueError naming the setting, its value and the allowed range, for DDPG settings that make no sense.

    :param learning_rate: finite and >= 0 (0: no learning), or a schedule (a callable).
    :param buffer_size: integer >= 1.
    :param batch_size: integer >= 1.
    :param tau: ζ in [0, 1] (0: the targets never move).
    :param gamma: γ in [0, 1].
    :param gradient_steps: integer >= 0 (0: no update), or -1 (as many as environment steps).
    """
    if not callable(learning_rate) and not (
        math.isfinite(float(learning_rate)) and float(learning_rate) >= 0
    ):
        raise ValueError(f"learning_rate must be a finite number >= 0 or a schedule, got {learning_rate!r}")
    for name, value in (("buffer_size", buffer_size), ("batch_size", batch_size)):
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    for name, value in (("tau", tau), ("gamma", gamma)):
        if not (math.isfinite(float(value)) and 0 <= float(value) <= 1):
            raise ValueError(f"{name} must be in [0, 1], got {value!r}")
    if isinstance(gradient_steps, bool) or int(gradient_steps) != gradient_steps or gradient_steps < -1:
        raise ValueError(
            f"gradient_steps must be an integer >= 0, or -1 (one per env step), got {gradient_steps!r}"
        )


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
