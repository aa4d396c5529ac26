"""sb3_twinning.callbacks: the steps of Algorithm 1 that run around the model-free update, as SB3 callbacks.

Every RT algorithm's ``learn`` (:meth:`sb3_twinning.rt.RTAlgorithm.learn`: RTDDPG, RTTD3) composes them, in
this order, in front of the user's callbacks:
:class:`RefereeCallback` (step 7, closes the previous episode), :class:`TwinAssimilationCallback`
(steps 3–4), :class:`ModelBasedUpdateCallback` (steps 5–6).
"""

from sb3_twinning.callbacks.model_based_update import ModelBasedUpdateCallback
from sb3_twinning.callbacks.referee import RefereeCallback
from sb3_twinning.callbacks.twin_assimilation import TwinAssimilationCallback

__all__ = ["ModelBasedUpdateCallback", "RefereeCallback", "TwinAssimilationCallback"]
