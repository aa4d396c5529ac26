"""The typed view of an RT algorithm that the RT callbacks read and write (drone- and algorithm-free).

Every RT algorithm (:class:`~sb3_twinning.rt.RTAlgorithm`: ``RTDDPG``, ``RTTD3``) satisfies :class:`RTModel`;
the callbacks in :mod:`sb3_twinning.callbacks` see a model only through it, so they import nothing from an
algorithm package. :func:`as_rt_model` checks the contract when a callback starts.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from sb3_twinning.common.assimilation_buffer import AssimilationBuffer
from sb3_twinning.common.episode import PendingEpisode
from sb3_twinning.common.health import ModelBasedHealth
from sb3_twinning.common.referee import Referee
from sb3_twinning.common.twin import DigitalTwin, PolicyObjective
from sb3_twinning.common.twin_policies import TwinPolicy


@runtime_checkable
class DualActorPolicy(Protocol):
    """A policy holding a model-free and a model-based actor with a live selector (``RTPolicy``)."""

    @property
    def live(self) -> str:
        """The policy type acting in the real environment."""

    @property
    def idle(self) -> str:
        """The policy type that is not live."""

    def set_live(self, which: str) -> None:
        """Make ``which`` the live policy."""

    def get_twin_policy(self, which: str) -> TwinPolicy:
        """Actor ``which`` as the policy the twin evaluates and optimises (eq. 6 or a squashed MLP)."""

    def set_twin_policy(self, which: str, policy: TwinPolicy) -> None:
        """Overwrite the weights of actor ``which``."""

    def clone(self, source: str) -> str:
        """Copy ``source``'s weights into the other actor; returns the overwritten type."""

    def flat_weights(self, which: str) -> np.ndarray:
        """w_a of actor ``which`` as one flat vector."""


class RTModel(Protocol):
    """The RT state of an algorithm, as the callbacks use it.

    :ivar policy: the dual-actor policy.
    :ivar twin: the digital twin.
    :ivar assimilation_buffer: D_A.
    :ivar referee: the policy referee.
    :ivar pending_episode: the finished real episode whose steps 3–7 are due, or None.
    :ivar mode: ``"rt"`` or ``"model_based"``.
    :ivar n_twin_iterations: n_G.
    :ivar n_mb_iterations: n_mb.
    :ivar n_real_episodes: real episodes finished so far.
    :ivar episode_steps: steps of a full real episode, 0 if unknown.
    :ivar mb_health: consecutive paused model-based updates (the warning when they last).
    :ivar num_timesteps: SB3's step counter (the TensorBoard step).
    :ivar log_interval: episodes between two log rows of the running ``learn`` (None: no rows).
    """

    policy: DualActorPolicy
    twin: DigitalTwin
    assimilation_buffer: AssimilationBuffer
    referee: Referee
    pending_episode: PendingEpisode | None
    mode: str
    n_twin_iterations: int
    n_mb_iterations: int
    n_real_episodes: int
    episode_steps: int
    mb_health: ModelBasedHealth
    num_timesteps: int
    log_interval: int | None

    def model_based_objective(self, purpose: str) -> PolicyObjective | None:
        """What the model-based update (``purpose="update"``) or the referee's twin costs (``"referee"``)
        evaluate: None for the paper's J_a from the twin's own start states."""

    def dump_logs(self) -> None:
        """Write SB3's log row (rollout/ and time/ values and everything recorded since the last row)."""


#: Attributes :func:`as_rt_model` checks.
RT_ATTRIBUTES = (*RTModel.__annotations__, "dump_logs", "model_based_objective")


def as_rt_model(model: object) -> RTModel:
    """``model`` as an :class:`RTModel`, or TypeError naming what it lacks.

    :param model: the SB3 model a callback was given.
    """
    missing = [name for name in RT_ATTRIBUTES if not hasattr(model, name)]
    if missing or not isinstance(getattr(model, "policy", None), DualActorPolicy):
        what = f"attributes {missing}" if missing else "a dual-actor policy (RTPolicy)"
        raise TypeError(
            f"the RT callbacks need an RT algorithm (e.g. RTDDPG); {type(model).__name__} lacks {what}"
        )
    return model  # type: ignore[return-value]
