"""Twin implementations on the generic polynomial machinery (paper §3.3): library, sympy Jacobians, code
generation, the RK4 integrator and its adjoint. The drone's M1–M5 are one configuration of it
(:mod:`sb3_twinning.envs.fwmav.twin`)."""

from sb3_twinning.twins.calibration import calibrate
from sb3_twinning.twins.library import ClosureModel
from sb3_twinning.twins.polynomial import PolynomialTwin, TwinDivergenceError
from sb3_twinning.twins.system import PolynomialSystem

__all__ = ["ClosureModel", "PolynomialSystem", "PolynomialTwin", "TwinDivergenceError", "calibrate"]
