"""Moved to :mod:`sb3_twinning.envs.fwmav.analysis` in 0.2; this alias keeps 0.1 imports working."""

from sb3_twinning.envs.fwmav.analysis import (
    cop_moment_at_hover,
    hover_amplitude,
    mean_loads_at_rest,
    pitch_authority,
)

__all__ = ["cop_moment_at_hover", "hover_amplitude", "mean_loads_at_rest", "pitch_authority"]
