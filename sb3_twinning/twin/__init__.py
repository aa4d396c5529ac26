"""Moved in 0.2: the interface to :mod:`sb3_twinning.common.twin`, the drone's surrogate to
:mod:`sb3_twinning.envs.fwmav.twin` (``FWMAVTwin``, formerly ``PolynomialTwin``), its file format to
:mod:`sb3_twinning.envs.fwmav.twin_io`, the calibration to :mod:`sb3_twinning.twins.calibration`.
These aliases keep 0.1 imports working."""

from sb3_twinning.envs.fwmav.twin import FWMAVTwin as PolynomialTwin
from sb3_twinning.envs.fwmav.twin_io import load_twin, save_twin
from sb3_twinning.twins.calibration import calibrate

__all__ = ["PolynomialTwin", "calibrate", "load_twin", "save_twin"]
