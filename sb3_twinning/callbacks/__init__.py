"""sb3_twinning.callbacks: the steps of Algorithm 1 that run around DDPG's update, as SB3 callbacks.

``RTDDPG.learn`` composes them, in this order, in front of the user's callbacks:
:class:`RefereeCallback` (step 7, closes the previous episode), :class:`TwinAssimilationCallback`
(steps 3–4), :class:`ModelBasedUpdateCallback` (steps 5–6).
"""

from sb3_twinning.callbacks.model_based_update import ModelBasedUpdateCallback
from sb3_twinning.callbacks.referee import RefereeCallback
from sb3_twinning.callbacks.twin_assimilation import TwinAssimilationCallback

__all__ = ["ModelBasedUpdateCallback", "RefereeCallback", "TwinAssimilationCallback"]
