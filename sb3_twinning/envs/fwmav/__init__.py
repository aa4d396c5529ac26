"""FWMAV-v0, the flapping-wing drone (paper §2, §4.1), and its digital twin (§4.2), in one place.

The env: :mod:`config` (every constant), :mod:`frames` (g2, frames), :mod:`kinematics`, :mod:`aerodynamics`
(blade elements), :mod:`dynamics` (numba RK4), :mod:`env` (``FWMAVEnv``), :mod:`rendering`,
:mod:`database` (GP trajectory database), :mod:`analysis` (trim and pitch authority).
The twin: :mod:`closure` (M1–M5), :mod:`twin` (``FWMAVTwin`` = the generic polynomial twin configured with
them), :mod:`twin_io` (JSON), :mod:`default_twin` (what ``RTDDPG("FWMAV-v0")`` uses, offline calibration).
"""

from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.env import FWMAVEnv

__all__ = ["FWMAVConfig", "FWMAVEnv"]
