"""Moved to :mod:`sb3_twinning.common.twin` and :mod:`sb3_twinning.common.trajectories` in 0.2; this alias
keeps 0.1 imports working."""

from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.common.twin import DigitalTwin, FitReport, LinearTanhPolicy, PolicyReport

__all__ = ["DigitalTwin", "FitReport", "LinearTanhPolicy", "PolicyReport", "Trajectories"]
