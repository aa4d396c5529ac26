"""The batch of recorded episodes that twins are fitted to and replay (paper §3.1, the data of D_A).

Convention: ``states[k]`` is the state s_k the environment reports after step k (``states[0]`` the initial
state) and ``actions[k]`` the physical action applied during step k + 1, so ``states`` has one more row.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Trajectories:
    """A batch of recorded episodes.

    :param states: shape (n, N_c + 1, state_dim), cycle-averaged states incl. the initial one.
    :param actions: shape (n, N_c, action_dim), physical (unscaled) actions.
    """

    states: np.ndarray
    actions: np.ndarray

    def __post_init__(self) -> None:
        self.states = np.asarray(self.states, dtype=np.float64)
        self.actions = np.asarray(self.actions, dtype=np.float64)
        if self.states.ndim == 2:
            self.states = self.states[None]
        if self.actions.ndim == 2:
            self.actions = self.actions[None]
        if self.states.ndim != 3 or self.actions.ndim != 3:
            raise ValueError(
                "states must be (n, N+1, ds) and actions (n, N, da), "
                f"got {self.states.shape} / {self.actions.shape}"
            )
        n, n1, _ = self.states.shape
        if self.actions.shape[:2] != (n, n1 - 1):
            raise ValueError(
                f"actions shape {self.actions.shape} does not match states shape {self.states.shape}: "
                "expected actions (n, N, da) with states (n, N+1, ds)"
            )
        if not (np.all(np.isfinite(self.states)) and np.all(np.isfinite(self.actions))):
            raise ValueError("trajectories contain NaN or inf")

    def __len__(self) -> int:
        return self.states.shape[0]

    def __getitem__(self, index: int | slice | np.ndarray) -> Trajectories:
        return Trajectories(self.states[index], self.actions[index])

    def save(self, path: str | Path) -> None:
        """Write to a ``.npz`` file with arrays ``states`` and ``actions``.

        :param path: destination file.
        """
        np.savez(path, states=self.states, actions=self.actions)

    @classmethod
    def load(cls, path: str | Path) -> Trajectories:
        """Read a file written by :meth:`save`.

        :param path: source file.
        """
        with np.load(path) as data:
            return cls(data["states"], data["actions"])
