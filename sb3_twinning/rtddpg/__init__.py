"""sb3_twinning.rtddpg: reinforcement twinning on SB3's DDPG (paper §3), laid out like ``sb3_contrib.tqc``.

The RT algorithm it shares with RTTD3 is in :mod:`sb3_twinning.rt` (``RTAlgorithm``, ``RTPolicy``), the
machinery that runs (twin interface, buffers, referee, callbacks) in :mod:`sb3_twinning.common` and
:mod:`sb3_twinning.callbacks`; the names below that live there are re-exported for code written against 0.1.
"""

from sb3_twinning.common.assimilation_buffer import AssimilationBuffer
from sb3_twinning.common.baseline import make_ddpg_baseline
from sb3_twinning.common.referee import Referee, RefereeConfig, RefereeDecision
from sb3_twinning.rtddpg.policies import MlpPolicy, RTPolicy
from sb3_twinning.rtddpg.rtddpg import RTDDPG

__all__ = [
    "RTDDPG",
    "AssimilationBuffer",
    "MlpPolicy",
    "RTPolicy",
    "Referee",
    "RefereeConfig",
    "RefereeDecision",
    "make_ddpg_baseline",
]
