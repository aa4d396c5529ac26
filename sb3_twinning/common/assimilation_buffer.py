"""The assimilation buffer D_A of paper §3.1: the n_e real trajectories the twin is fitted to (step 3).

When full, a new trajectory competes with the stored ones and the buffer keeps the n_e that are best by
one of two rules:

- ``"max_variance"``: the subset maximising the buffer variance ξ of eq. (7),
  ξ = 1/n_A Σ_i Tr[(S̄ − S_i)(S̄ − S_i)^T] with n_A = n_e N_c, S_i the state matrix of trajectory i and S̄
  their mean — diversity of the state–action pairs used for model learning;
- ``"min_error"``: the trajectories closest to the target, i.e. with the lowest real episode cost J̌_a.

Each :meth:`AssimilationBuffer.add` reports whether the buffer content changed. Episodes may have any length
(an episode that ended early): the batch pads them to the longest (:meth:`Trajectories.padded`), and ξ is
computed on that batch (a padded episode rests at its last state).
"""

from __future__ import annotations

import numpy as np

from sb3_twinning.common.trajectories import Trajectories

STRATEGIES = ("max_variance", "min_error")


def buffer_variance(states: np.ndarray) -> float:
    """ξ of eq. (7) for stacked state matrices.

    :param states: shape (n_e, N_c + 1, state_dim), the S_i.
    """
    mean = states.mean(axis=0)
    n_a = states.shape[0] * (states.shape[1] - 1)
    return float(np.sum((states - mean) ** 2) / n_a)


class AssimilationBuffer:
    """Fixed-capacity store of real trajectories with max-variance or min-error replacement.

    :param capacity: n_e, the number of trajectories kept (Table 1: 5).
    :param strategy: ``"max_variance"`` (eq. 7, the paper's default) or ``"min_error"``.
    """

    def __init__(self, capacity: int = 5, strategy: str = "max_variance") -> None:
        if int(capacity) != capacity or capacity < 1:
            raise ValueError(f"assimilation buffer capacity must be an integer >= 1, got {capacity!r}")
        if strategy not in STRATEGIES:
            raise ValueError(f"assimilation buffer strategy must be one of {STRATEGIES}, got {strategy!r}")
        self.capacity = int(capacity)
        self.strategy = strategy
        self._episodes: list[Trajectories] = []
        self._costs: list[float] = []

    def __len__(self) -> int:
        return len(self._episodes)

    @property
    def costs(self) -> np.ndarray:
        """Real episode costs J̌_a of the stored trajectories."""
        return np.asarray(self._costs, dtype=np.float64)

    def trajectories(self) -> Trajectories:
        """The stored trajectories as one batch (what the twin is fitted to), padded to the longest."""
        if not self._episodes:
            raise ValueError("the assimilation buffer is empty")
        lengths = {int(e.actions.shape[1]) for e in self._episodes}
        if len(lengths) == 1:
            rewards = (
                None
                if any(e.rewards is None for e in self._episodes)
                else np.concatenate([e.rewards for e in self._episodes])
            )
            return Trajectories(
                np.concatenate([e.states for e in self._episodes]),
                np.concatenate([e.actions for e in self._episodes]),
                rewards,
            )
        return Trajectories.padded(self._episodes)

    def add(self, trajectory: Trajectories, cost: float) -> bool:
        """Offer one real trajectory; returns True if the buffer content changed.

        :param trajectory: a single episode (``len(trajectory) == 1``) of any length, with the stored ones'
            state and action dimensions.
        :param cost: its real episode cost J̌_a (finite; used by ``"min_error"``).
        """
        if len(trajectory) != 1:
            raise ValueError(f"add one trajectory at a time, got a batch of {len(trajectory)}")
        if not np.isfinite(cost):
            raise ValueError(f"the episode cost must be finite, got {cost!r}")
        episode = trajectory.by_length()[0]  # without padding
        if self._episodes and (
            episode.states.shape[2] != self._episodes[0].states.shape[2]
            or episode.actions.shape[2] != self._episodes[0].actions.shape[2]
        ):
            raise ValueError(
                f"trajectory dimensions {episode.states.shape[2]}/{episode.actions.shape[2]} differ from the "
                f"buffer's {self._episodes[0].states.shape[2]}/{self._episodes[0].actions.shape[2]}"
            )
        self._episodes.append(episode)
        self._costs.append(float(cost))
        if len(self._episodes) <= self.capacity:
            return True
        drop = self._choose_drop()
        del self._episodes[drop], self._costs[drop]
        return drop != self.capacity

    def _choose_drop(self) -> int:
        """Index (among the n_e + 1 candidates, the new one last) whose removal the strategy prefers.

        Ties drop the newest candidate, so an equally good newcomer does not churn the buffer.
        """
        if self.strategy == "min_error":
            score = np.asarray(self._costs)
        else:
            stacked = Trajectories.padded(self._episodes).states
            score = np.array([buffer_variance(np.delete(stacked, i, axis=0)) for i in range(len(stacked))])
        return int(len(score) - 1 - np.argmax(score[::-1]))
