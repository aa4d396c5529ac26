"""Recording of one real episode (Algorithm 1 step 1): state–action pairs for D_A and the real cost J̌_a.

:class:`PendingEpisode` carries a finished episode from the rollout to the RT steps 3–7 that close it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sb3_twinning.common.trajectories import Trajectories

#: Non-finite entries a message lists at most, per value.
SHOWN_ENTRIES = 4


def non_finite_entries(values: dict[str, Any]) -> str:
    """The non-finite entries of named values as text (``"observation[1] = nan, reward = inf"``); empty if
    every entry is finite.

    :param values: name → a number or an array of numbers (its entries are indexed flat).
    """
    parts = []
    for name, value in values.items():
        flat = np.asarray(value, dtype=np.float64).ravel()
        bad = np.flatnonzero(~np.isfinite(flat))
        if np.ndim(value) == 0 and bad.size:
            parts.append(f"{name} = {flat[0]}")
        elif bad.size:
            shown = ", ".join(f"{name}[{i}] = {flat[i]}" for i in bad[:SHOWN_ENTRIES])
            parts.append(
                shown + (f" (and {bad.size - SHOWN_ENTRIES} more)" if bad.size > SHOWN_ENTRIES else "")
            )
    return ", ".join(parts)


@dataclass
class EpisodeRecord:
    """A finished real episode.

    :param trajectory: states (1, N + 1, ds) incl. the initial one, physical actions (1, N, da).
    :param cost: J̌_a = −Σ_k ř_k, the real episode cost (eq. 8 with the sign flipped).
    :param bootstrap: the actions came from a GP bootstrap sequence, not from the live policy.
    :param live: policy type that was live (and acted unless ``bootstrap``).
    :param diverged: the env flagged its last step ``info["diverged"]``: the system left its valid range and
        the step's data stand in for the lost state (the twin is not fitted to such an episode).
    """

    trajectory: Trajectories
    cost: float
    bootstrap: bool
    live: str
    diverged: bool = False


class EpisodeRecorder:
    """Accumulates the cycle-averaged states, applied actions and rewards of the running episode."""

    def __init__(self) -> None:
        self.states: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []
        self.rewards: list[float] = []
        self.diverged = False

    def __len__(self) -> int:
        return len(self.actions)

    def clear(self) -> None:
        """Forget the running episode (the environment was reset)."""
        self.states, self.actions, self.rewards = [], [], []
        self.diverged = False

    def add(
        self,
        state: np.ndarray,
        action: np.ndarray,
        reward: float,
        next_state: np.ndarray,
        diverged: bool = False,
    ) -> None:
        """Record one step.

        :param state: state before the step (used only for the first step of an episode).
        :param action: physical action applied.
        :param reward: ř_k.
        :param next_state: state after the step.
        :param diverged: the env flagged this step ``info["diverged"]`` (see :class:`EpisodeRecord`).
        """
        self.diverged = self.diverged or bool(diverged)
        if not self.states:
            self.states.append(np.array(state, dtype=np.float64))
        self.actions.append(np.array(action, dtype=np.float64))
        self.rewards.append(float(reward))
        self.states.append(np.array(next_state, dtype=np.float64))

    def finish(self, bootstrap: bool, live: str) -> EpisodeRecord | None:
        """Close the episode and clear the recorder; None if its data are not finite (never stored then).

        :param bootstrap: the episode used GP bootstrap actions.
        :param live: policy type live during the episode.
        """
        states, actions, rewards = np.array(self.states), np.array(self.actions), np.array(self.rewards)
        diverged = self.diverged
        self.clear()
        if not (
            np.all(np.isfinite(states)) and np.all(np.isfinite(actions)) and np.all(np.isfinite(rewards))
        ):
            return None
        return EpisodeRecord(
            Trajectories(states[None], actions[None], rewards[None]),
            float(-rewards.sum()),
            bootstrap,
            live,
            diverged,
        )


@dataclass(frozen=True)
class AssimilationOutcome:
    """What steps 3–4 (the twin assimilation) did with a pending episode.

    :param buffer_changed: D_A changed.
    :param fitted: the twin was fitted (D_A was not empty).
    :param fit_failed: the fit diverged and was undone (a model failure for the referee).
    """

    buffer_changed: bool
    fitted: bool
    fit_failed: bool


@dataclass
class PendingEpisode:
    """A finished real episode whose RT steps 3–7 are not complete yet; each step writes its own part
    (the contract is in :mod:`sb3_twinning.callbacks`).

    :param record: the episode (None if its data were not finite); written by the rollout.
    :param weights_before: w_a of both actors at the end of the episode, before any update; by the rollout.
    :param predicted_cost: the twin's prediction of this episode's cost, made before the twin learned from
        it (:meth:`~sb3_twinning.common.twin.DigitalTwin.predict_episode_cost`; RVET's pair of the real
        cost); None for a bootstrap or invalid episode, inf if the twin diverged; by the rollout.
    :param assimilation: what the twin assimilation did (steps 3–4), None until it ran (and for an invalid
        episode, which it skips).
    """

    record: EpisodeRecord | None
    weights_before: dict[str, np.ndarray]
    predicted_cost: float | None = None
    assimilation: AssimilationOutcome | None = None

    @property
    def twin_failed(self) -> bool:
        """The twin fit of this episode diverged (read by the model-based update and the referee)."""
        return self.assimilation is not None and self.assimilation.fit_failed
