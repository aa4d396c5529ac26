"""sb3_twinning.rttd3: reinforcement twinning on SB3's TD3, laid out like ``sb3_contrib.tqc``.

The RT machinery is :mod:`sb3_twinning.rt` (shared with :mod:`sb3_twinning.rtddpg`).
"""

from sb3_twinning.rttd3.policies import MlpPolicy, RTPolicy
from sb3_twinning.rttd3.rttd3 import RTTD3

__all__ = ["RTTD3", "MlpPolicy", "RTPolicy"]
