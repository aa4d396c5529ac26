"""The batch of recorded episodes that twins are fitted to and replay (paper §3.1, the data of D_A).

Convention: ``states[k]`` is the state s_k the environment reports after step k (``states[0]`` the initial
state) and ``actions[k]`` the physical action applied during step k + 1, so ``states`` has one more row.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sb3_twinning.common.atomic import atomic_write


@dataclass
class Trajectories:
    """A batch of recorded episodes.

    :param states: shape (n, N_c + 1, state_dim), cycle-averaged states incl. the initial one.
    :param actions: shape (n, N_c, action_dim), physical (unscaled) actions.
    :param rewards: shape (n, N_c), the rewards r_k the env gave for the steps, or None if not recorded
        (a twin that models the reward needs them).
    """

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray | None = None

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
        if self.rewards is not None:
            self.rewards = np.asarray(self.rewards, dtype=np.float64)
            if self.rewards.ndim == 1:
                self.rewards = self.rewards[None]
            if self.rewards.shape != self.actions.shape[:2]:
                raise ValueError(
                    f"rewards shape {self.rewards.shape} does not match actions shape {self.actions.shape}"
                )
            if not np.all(np.isfinite(self.rewards)):
                raise ValueError("trajectory rewards contain NaN or inf")
        if not (np.all(np.isfinite(self.states)) and np.all(np.isfinite(self.actions))):
            raise ValueError("trajectories contain NaN or inf")

    def __len__(self) -> int:
        return self.states.shape[0]

    def __getitem__(self, index: int | slice | np.ndarray) -> Trajectories:
        rewards = None if self.rewards is None else self.rewards[index]
        return Trajectories(self.states[index], self.actions[index], rewards)

    def windows(self, length: int) -> Trajectories:
        """The episodes cut into consecutive windows of ``length`` steps, each starting from its recorded
        state (multiple shooting: a twin replays every window from where the real system was).

        A trailing part shorter than ``length`` is dropped; episodes of at most ``length`` steps are
        returned as they are.

        :param length: steps per window (≥ 1).
        """
        if int(length) != length or length < 1:
            raise ValueError(f"window length must be an integer >= 1, got {length!r}")
        n_steps = self.actions.shape[1]
        if n_steps <= length:
            return self
        count = n_steps // length
        starts = np.arange(count) * length
        index = starts[:, None] + np.arange(length + 1)[None, :]
        states = self.states[:, index].reshape(-1, length + 1, self.states.shape[2])
        actions = self.actions[:, index[:, :-1]].reshape(-1, length, self.actions.shape[2])
        rewards = None if self.rewards is None else self.rewards[:, index[:, :-1]].reshape(-1, length)
        return Trajectories(states, actions, rewards)

    def save(self, path: str | Path) -> None:
        """Write to a ``.npz`` file with arrays ``states``, ``actions`` (and ``rewards`` if recorded).

        :param path: destination file.
        """
        arrays = {"states": self.states, "actions": self.actions}
        if self.rewards is not None:
            arrays["rewards"] = self.rewards
        atomic_write(path, lambda handle: np.savez(handle, **arrays))

    @classmethod
    def load(cls, path: str | Path) -> Trajectories:
        """Read a file written by :meth:`save`.

        :param path: source file.
        """
        with np.load(path) as data:
            return cls(data["states"], data["actions"], data["rewards"] if "rewards" in data else None)
