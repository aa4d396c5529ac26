"""Checks of the off-policy settings: every value SB3's DDPG/TD3 accept passes (``tau=0``, ``gamma=0``,
``gradient_steps=0`` included); what fails only later inside SB3, or silently gives nonsense (a NaN rate, a
batch of 0, a τ of 2), is refused at once.

Each raises a ValueError naming the setting, its value and the allowed range.

The one definition of a count and of a number, for every entry point (constructor arguments, the
``FWMAV-v0`` config, files read):

- a count (:func:`is_integer`, :func:`check_count`) is an ``int`` or a numpy integer, not a bool and not a
  float: ``5.0`` is refused like ``True``, ``2.9`` and ``"5"`` (SB3 itself accepts ``buffer_size=1e6`` and
  then crashes allocating the buffer);
- a number (:func:`is_real`) is a finite real number (an int or a float, Python or numpy) that a float64
  holds, not a bool and not a string (``10**400`` is not one); :func:`real_array` reads arrays of them.

The rl-zoo3 YAML reader (:mod:`sb3_twinning.hyperparams.reader`) is the one place that converts: YAML has
no way to write a big int but ``!!float 1e6`` (or ``1.0e+6``; PyYAML reads a bare ``1e6`` as a string), so a
whole float count there becomes its int before the same strict check.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np


def is_integer(value: Any) -> bool:
    """An integer (Python or numpy), not a bool: ``2.0``, ``2.9``, ``True`` and ``"2"`` are not.

    :param value: any value.
    """
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def check_count(name: str, value: Any, minimum: int, allowed: str | None = None) -> int:
    """``value`` as an int if it is a count (:func:`is_integer`) >= ``minimum``, else a ValueError naming
    ``name``, the value, its type and what is allowed.

    :param name: the setting, for the message (e.g. ``"buffer_size"``, ``"FWMAVConfig.n_cycles"``).
    :param value: its value.
    :param minimum: the smallest allowed value.
    :param allowed: what is allowed, for the message; default ``"an integer >= {minimum}"``.
    """
    if not is_integer(value) or value < minimum:
        allowed = f"an integer >= {minimum}" if allowed is None else allowed
        raise ValueError(f"{name} must be {allowed}, got {value!r} ({type(value).__name__})")
    return int(value)


def _is_number(value: Any) -> bool:
    """A real number (Python or numpy), finite or not, not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def is_real(value: Any) -> bool:
    """A finite real number (an int or a float, Python or numpy) that a float64 holds, not a bool:
    ``10**400`` (an int no float reaches) is not one.

    :param value: any value.
    """
    if not _is_number(value):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int beyond float64
        return False


def real_array(value: Any, what: str) -> np.ndarray:
    """``value`` as a float64 array: a number, or a rectangular (nested) list or numeric array of numbers
    (non-finite entries are kept, for the caller to refuse).

    :param value: the value read.
    :param what: its name, for the message.
    :raises ValueError: naming ``what`` and the first entry that is not a number (a bool, a string, a list
        where a number belongs, an int beyond float64).
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        return value.astype(np.float64)
    try:
        cells = np.asarray(value, dtype=object)
        entries = list(cells.flat)
    except (ValueError, RuntimeError) as exc:  # numpy's dimension limit (a deeply nested list)
        raise ValueError(
            f"{what} must be numbers (a number or a rectangular nested list of them): {exc}"
        ) from exc
    for cell in entries:
        if not _is_number(cell):
            raise ValueError(
                f"{what} must be numbers (a number or a rectangular nested list of them); found {cell!r}"
            )
        if isinstance(cell, numbers.Integral) and not is_real(cell):
            raise ValueError(f"{what} must be numbers a float64 holds; found an integer beyond ±1.8e308")
    return np.array(entries, dtype=np.float64).reshape(cells.shape)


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
    if not callable(learning_rate) and not (is_real(learning_rate) and learning_rate >= 0):
        raise ValueError(f"learning_rate must be a finite number >= 0 or a schedule, got {learning_rate!r}")
    check_count("buffer_size", buffer_size, 1)
    check_count("batch_size", batch_size, 1)
    for name, value in (("tau", tau), ("gamma", gamma)):
        if not (is_real(value) and 0 <= value <= 1):
            raise ValueError(f"{name} must be in [0, 1], got {value!r}")
    check_count("gradient_steps", gradient_steps, -1, "an integer >= 0, or -1 (one per env step)")


def check_td3_settings(policy_delay: Any, target_policy_noise: Any, target_noise_clip: Any) -> None:
    """ValueError naming the setting, for TD3 settings SB3 accepts silently (and fails on later, or never).

    :param policy_delay: integer >= 1 (0 would divide by zero in the first update).
    :param target_policy_noise: σ of the target smoothing noise, finite and >= 0.
    :param target_noise_clip: its clip, finite and >= 0.
    """
    check_count("policy_delay", policy_delay, 1)
    for name, value in (
        ("target_policy_noise", target_policy_noise),
        ("target_noise_clip", target_noise_clip),
    ):
        if not (is_real(value) and value >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
