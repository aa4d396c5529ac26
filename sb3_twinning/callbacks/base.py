"""What every RT step callback shares: the checked view of the RT model, the pending episode, no per-step work."""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback

from sb3_twinning.common.episode import PendingEpisode
from sb3_twinning.common.rt_model import RTModel, as_rt_model


class RTStepCallback(BaseCallback):
    """Base of the RT step callbacks (:mod:`sb3_twinning.callbacks`): they act on episode events only.

    :param verbose: SB3 verbosity.
    """

    rt: RTModel

    def _init_callback(self) -> None:
        self.rt = as_rt_model(self.model)  # TypeError naming what a non-RT model lacks

    def _on_step(self) -> bool:
        return True

    @property
    def pending(self) -> PendingEpisode | None:
        """The finished real episode whose RT steps are due, or None."""
        return self.rt.pending_episode
