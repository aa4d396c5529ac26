"""Moved to :mod:`sb3_twinning.common.gp_actions` in 0.2; this alias keeps 0.1 imports working."""

from sb3_twinning.common.gp_actions import GP_LENGTH_SCALE, GP_STD_FRACTION, gp_action_sequences

__all__ = ["GP_LENGTH_SCALE", "GP_STD_FRACTION", "gp_action_sequences"]
