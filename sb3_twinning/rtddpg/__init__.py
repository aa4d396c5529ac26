"""sb3_twinning.rtddpg: reinforcement twinning on SB3's DDPG (paper §3)."""

from sb3_twinning.rtddpg.assimilation_buffer import AssimilationBuffer
from sb3_twinning.rtddpg.baseline import make_ddpg_baseline
from sb3_twinning.rtddpg.policies import RTPolicy
from sb3_twinning.rtddpg.referee import Referee, RefereeConfig, RefereeDecision
from sb3_twinning.rtddpg.rtddpg import RTDDPG

__all__ = [
    "RTDDPG",
    "AssimilationBuffer",
    "RTPolicy",
    "Referee",
    "RefereeConfig",
    "RefereeDecision",
    "make_ddpg_baseline",
]
