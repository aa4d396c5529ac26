"""sb3_twinning.rt: the RT algorithm every ``RT<algo>`` shares (paper §3, Algorithm 1).

:class:`RTAlgorithm` (acting, recording, the RT callbacks, save/load of the RT state) comes first in the
bases of an RT algorithm, before the SB3 algorithm whose update is the model-free branch:
``RTDDPG(RTAlgorithm, DDPG)`` (:mod:`sb3_twinning.rtddpg`), ``RTTD3(RTAlgorithm, TD3)``
(:mod:`sb3_twinning.rttd3`). :class:`RTPolicy` is their dual-actor policy. This floor may import
:mod:`sb3_twinning.common` and :mod:`sb3_twinning.callbacks`; the algorithm packages import it.
"""

from sb3_twinning.rt.algorithm import MODES, STATE_INFO_KEY, RTAlgorithm
from sb3_twinning.rt.policies import MlpPolicy, RTPolicy

__all__ = ["MODES", "STATE_INFO_KEY", "MlpPolicy", "RTAlgorithm", "RTPolicy"]
