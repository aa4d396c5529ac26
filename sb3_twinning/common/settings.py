"""Where an RT argument the user leaves out comes from: the env's recommendation, else the generic default.

An env may recommend the settings RT should use on it (:class:`SettingsProvider`: ``FWMAV-v0`` recommends the
paper's Table 1, :data:`~sb3_twinning.common.defaults.PAPER_SETTINGS`, so ``RTDDPG("FWMAV-v0")`` is the
paper's algorithm); every other env gets :data:`~sb3_twinning.common.defaults.GENERIC_SETTINGS`. An
argument the user gives always wins.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from stable_baselines3.common.vec_env import VecEnv

from sb3_twinning.common.defaults import GENERIC_SETTINGS


@runtime_checkable
class SettingsProvider(Protocol):
    """An env that recommends RT's settings on it (the drone does; the toy env does)."""

    def recommended_settings(self) -> dict[str, Any]:
        """RT's settings for this env: keys of :data:`~sb3_twinning.common.defaults.GENERIC_SETTINGS`."""


def default_settings(unwrapped: object | None) -> tuple[dict[str, Any], str]:
    """The settings RT uses where the user gives none, and where they come from.

    :param unwrapped: the unwrapped env, or None (a model being loaded: its saved settings follow).
    :return: (settings, ``"recommended by <Env>"`` or ``"generic"``).
    """
    if isinstance(unwrapped, SettingsProvider):
        recommended = dict(unwrapped.recommended_settings())
        unknown = sorted(set(recommended) - set(GENERIC_SETTINGS))
        if unknown:
            raise ValueError(f"{type(unwrapped).__name__} recommends unknown settings {unknown}")
        return {**GENERIC_SETTINGS, **recommended}, f"recommended by {type(unwrapped).__name__}"
    return dict(GENERIC_SETTINGS), "generic"


def unwrapped_env(env: object | None) -> object | None:
    """The unwrapped env of a gymnasium env or of a VecEnv (its first env), or None.

    :param env: a gymnasium env, a VecEnv or None.
    """
    if env is None:
        return None
    if isinstance(env, VecEnv):
        return env.get_attr("unwrapped")[0]
    return getattr(env, "unwrapped", None)
