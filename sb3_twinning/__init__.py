"""sb3-twinning: reinforcement twinning for Stable-Baselines3 and the flapping-wing drone FWMAV-v0.

Layout (``docs/architecture.md``): :mod:`sb3_twinning.common` is the drone-free RT core,
:mod:`sb3_twinning.callbacks` the RT steps as SB3 callbacks, :mod:`sb3_twinning.rt` the RT algorithm they
share, :mod:`sb3_twinning.rtddpg` (the paper's), :mod:`sb3_twinning.rttd3` and :mod:`sb3_twinning.rtsac` the
algorithms,
:mod:`sb3_twinning.twins` the generic polynomial twin, :mod:`sb3_twinning.envs.fwmav` the drone (env and
its twin), :mod:`sb3_twinning.experiments` the paper's studies.
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.2.0.dev0"

if "FWMAV-v0" not in registry:
    register(id="FWMAV-v0", entry_point="sb3_twinning.envs.fwmav.env:FWMAVEnv")

from sb3_twinning.common.baseline import make_baseline, make_ddpg_baseline  # noqa: E402
from sb3_twinning.rtddpg import RTDDPG, RTPolicy  # noqa: E402
from sb3_twinning.rtsac import RTSAC  # noqa: E402
from sb3_twinning.rttd3 import RTTD3  # noqa: E402

__all__ = ["RTDDPG", "RTSAC", "RTTD3", "RTPolicy", "__version__", "make_baseline", "make_ddpg_baseline"]
