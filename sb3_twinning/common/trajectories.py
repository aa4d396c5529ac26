"""The batch of recorded episodes that twins are fitted to and replay (paper §3.1, the data of D_A).

Convention: ``states[k]`` is the state s_k the environment reports after step k (``states[0]`` the initial
state) and ``actions[k]`` the physical action applied during step k + 1, so ``states`` has one more row.
Episodes of different lengths (an episode that ended early) share one batch padded to the longest, with
their ``lengths``: the padding repeats an episode's last state and action (reward 0) and means nothing.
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
    :param lengths: shape (n,), the steps each episode really has (≤ N_c; the rest is padding), or None:
        every episode has N_c steps.
    """

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray | None = None
    lengths: np.ndarray | None = None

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
        if self.lengths is not None:
            lengths = np.asarray(self.lengths).reshape(-1)
            if lengths.shape != (n,) or not np.all(
                (lengths >= 1) & (lengths <= n1 - 1) & (lengths == lengths // 1)
            ):
                raise ValueError(f"lengths must be {n} integers in [1, {n1 - 1}], got {self.lengths!r}")
            self.lengths = None if np.all(lengths == n1 - 1) else lengths.astype(np.int64)

    def __len__(self) -> int:
        return self.states.shape[0]

    def __getitem__(self, index: int | slice | np.ndarray) -> Trajectories:
        rewards = None if self.rewards is None else self.rewards[index]
        lengths = None if self.lengths is None else np.atleast_1d(self.lengths[index])
        return Trajectories(self.states[index], self.actions[index], rewards, lengths)

    @property
    def steps(self) -> np.ndarray:
        """The steps each episode really has (N_c for every one without ``lengths``)."""
        if self.lengths is None:
            return np.full(len(self), self.actions.shape[1], dtype=np.int64)
        return self.lengths

    @classmethod
    def padded(cls, episodes: list[Trajectories]) -> Trajectories:
        """One batch of episodes of any lengths, padded to the longest (module docstring).

        :param episodes: full-length batches or single episodes (their own ``lengths`` respected).
        """
        if not episodes:
            raise ValueError("no episodes to batch")
        longest = max(int(e.actions.shape[1]) for e in episodes)
        states, actions, rewards, lengths = [], [], [], []
        with_rewards = all(e.rewards is not None for e in episodes)
        for batch in episodes:
            for i, steps in enumerate(batch.steps):
                pad = longest - int(steps)
                states.append(
                    np.concatenate(
                        [batch.states[i, : steps + 1], np.repeat(batch.states[i, steps : steps + 1], pad, 0)]
                    )
                )
                actions.append(
                    np.concatenate(
                        [batch.actions[i, :steps], np.repeat(batch.actions[i, steps - 1 : steps], pad, 0)]
                    )
                )
                if with_rewards:
                    rewards.append(np.concatenate([batch.rewards[i, :steps], np.zeros(pad)]))
                lengths.append(int(steps))
        return cls(
            np.stack(states),
            np.stack(actions),
            np.stack(rewards) if with_rewards else None,
            np.array(lengths),
        )

    def by_length(self) -> list[Trajectories]:
        """The episodes in batches of one length each, without padding (in order of first appearance)."""
        if self.lengths is None:
            return [self]
        batches = []
        for steps in dict.fromkeys(self.lengths.tolist()):
            pick = np.flatnonzero(self.lengths == steps)
            rewards = None if self.rewards is None else self.rewards[pick, :steps]
            batches.append(Trajectories(self.states[pick, : steps + 1], self.actions[pick, :steps], rewards))
        return batches

    def windows(self, length: int) -> Trajectories:
        """The episodes cut into consecutive windows of ``length`` steps, each starting from its recorded
        state (multiple shooting: a twin replays every window from where the real system was).

        Every step is in one window: an episode of at most ``length`` steps is one window, and the trailing
        part of a longer one (fewer than ``length`` steps) is a window of its own length. Windows of several
        lengths come back padded (``lengths``, :meth:`padded`); of one length, without padding.

        :param length: steps per window (≥ 1).
        """
        if int(length) != length or length < 1:
            raise ValueError(f"window length must be an integer >= 1, got {length!r}")
        pieces = []
        for batch in self.by_length():
            n_steps = batch.actions.shape[1]
            if n_steps <= length:
                pieces.append(batch)
                continue
            count, rest = divmod(n_steps, length)
            pieces.append(batch._cut(0, count, length))
            if rest:
                pieces.append(batch._cut(count * length, 1, rest))
        return pieces[0] if len(pieces) == 1 else Trajectories.padded(pieces)

    def _cut(self, first: int, count: int, length: int) -> Trajectories:
        """``count`` consecutive windows of ``length`` steps from step ``first`` of every (full-length) episode.

        :param first: the first window's first step.
        :param count: windows per episode.
        :param length: steps per window.
        """
        index = first + np.arange(count)[:, None] * length + np.arange(length + 1)[None, :]
        states = self.states[:, index].reshape(-1, length + 1, self.states.shape[2])
        actions = self.actions[:, index[:, :-1]].reshape(-1, length, self.actions.shape[2])
        rewards = None if self.rewards is None else self.rewards[:, index[:, :-1]].reshape(-1, length)
        return Trajectories(states, actions, rewards)

    def save(self, path: str | Path) -> None:
        """Write to a ``.npz`` file with arrays ``states``, ``actions`` (and ``rewards`` if recorded,
        ``lengths`` if the episodes are padded).

        :param path: destination file.
        """
        arrays = {"states": self.states, "actions": self.actions}
        if self.rewards is not None:
            arrays["rewards"] = self.rewards
        if self.lengths is not None:
            arrays["lengths"] = self.lengths
        atomic_write(path, lambda handle: np.savez(handle, **arrays))

    @classmethod
    def load(cls, path: str | Path) -> Trajectories:
        """Read a file written by :meth:`save`.

        :param path: source file.
        """
        with np.load(path) as data:
            optional = {key: data[key] if key in data else None for key in ("rewards", "lengths")}
            return cls(data["states"], data["actions"], **optional)
