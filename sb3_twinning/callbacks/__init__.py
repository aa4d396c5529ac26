"""sb3_twinning.callbacks: the steps of Algorithm 1 that run around the model-free update, as SB3 callbacks.

Every RT algorithm's ``learn`` (:meth:`sb3_twinning.rt.RTAlgorithm.learn`) puts them, in this order, in
front of the user's callbacks. They see the algorithm only through
:class:`~sb3_twinning.common.rt_model.RTModel` and hand the finished episode on through its
:class:`~sb3_twinning.common.episode.PendingEpisode`: each step reads what the rollout and the steps
before it wrote, and writes only its own part. The contract, in running order for real episode k:

=====  ==========================  =====================  ==============================  ===============================
order  callback                    SB3 event              reads                           writes
=====  ==========================  =====================  ==============================  ===============================
1      :class:`TwinAssimilation`   ``on_rollout_end`` k   ``pending.record``              D_A, the twin's weights,
       ``Callback`` (steps 3–4)                                                           ``pending.assimilation``
2      :class:`ModelBased`         ``on_rollout_end`` k   ``pending.assimilation``,       the model-based actor
       ``UpdateCallback`` (5–6)                           ``referee.rvet_fail``, D_A
—      SB3's ``train()`` (step 2)  after the rollout      the replay buffer               the model-free actor, critic
3      :class:`RefereeCallback`    ``on_rollout_start``   the whole ``pending`` episode   switch/clone on the policy, the
       (step 7)                    k+1 (or                (record, prediction, weights    referee's state; clears
                                   ``on_training_end``)   before, assimilation)           ``pending``; the log row
=====  ==========================  =====================  ==============================  ===============================

The rollout (``RTAlgorithm._finish_episode``) writes ``pending`` (record, both actors' weights at the end
of the episode, the twin's prediction of the episode). Steps 2 and 3–6 touch different weights, so running
3–6 before 2 is the same algorithm. The referee writes SB3's log row of the episode (``dump_logs``: rollout/,
train/, rt/ and twin/ values, at the step where the episode ended) every ``log_interval`` episodes of
``learn``, once the episode is closed: RT follows SB3's dump cadence, moved after the update so that one
row holds one episode.
"""

from sb3_twinning.callbacks.base import RTStepCallback
from sb3_twinning.callbacks.model_based_update import ModelBasedUpdateCallback
from sb3_twinning.callbacks.referee import RefereeCallback
from sb3_twinning.callbacks.twin_assimilation import TwinAssimilationCallback

__all__ = ["ModelBasedUpdateCallback", "RTStepCallback", "RefereeCallback", "TwinAssimilationCallback"]
