"""Moved to :mod:`sb3_twinning.envs.fwmav.database` in 0.2; this alias keeps 0.1 imports working."""

from sb3_twinning.envs.fwmav.database import generate_database

__all__ = ["generate_database"]
