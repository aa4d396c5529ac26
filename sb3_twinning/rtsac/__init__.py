"""sb3_twinning.rtsac: reinforcement twinning on SB3's SAC, laid out like ``sb3_contrib.tqc``.

The RT machinery is :mod:`sb3_twinning.rt` (shared with :mod:`sb3_twinning.rtddpg` and
:mod:`sb3_twinning.rttd3`).
"""

from sb3_twinning.rtsac.policies import MlpPolicy, RTSACPolicy
from sb3_twinning.rtsac.rtsac import RTSAC

__all__ = ["RTSAC", "MlpPolicy", "RTSACPolicy"]
