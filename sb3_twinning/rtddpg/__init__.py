"""sb3_twinning.rtddpg: reinforcement twinning on SB3's DDPG (paper §3), laid out like ``sb3_contrib.tqc``.

The RT algorithm it shares with the other ``RT<algo>`` is in :mod:`sb3_twinning.rt` (``RTAlgorithm``,
``RTPolicy``), the machinery that runs (twin interface, buffers, referee, callbacks) in
:mod:`sb3_twinning.common` and :mod:`sb3_twinning.callbacks`.
"""

from sb3_twinning.rtddpg.policies import MlpPolicy, RTPolicy
from sb3_twinning.rtddpg.rtddpg import RTDDPG

__all__ = ["RTDDPG", "MlpPolicy", "RTPolicy"]
