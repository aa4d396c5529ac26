"""A termination condition learned from the real episodes: the box of the states they survived.

An env whose episodes end on a state condition (InvertedPendulum-v5: the pole beyond 0.2 rad;
MountainCarContinuous-v0: the flag reached) needs the condition in the twin, else the twin's episodes run
the whole horizon past it and every policy earns the same there (`docs/any-env.md`, "Termination"). When
the condition is not known (:class:`~sb3_twinning.twins.reward.SymbolicTermination`), ``termination="learned"``
has the twin learn an axis-aligned one from the real transitions (an option, not the generic default: see
`docs/any-env.md` for what it measured):

- l_i, u_i: the smallest and largest value of state entry i over the states real episodes reached
  without ending (after a step that was not ``terminated``; a time limit's truncation does not count);
- a terminal state crosses the side (i, upper) if ȳ_i > u_i, the side (i, lower) if ȳ_i < l_i;
- the bounded sides are the fewest that every terminal state crossing any side crosses one of, chosen
  greedily (the side crossed by the most terminal states not yet explained first); the twin's episode ends
  after a step whose state crosses a bounded side. Every other side is unbounded (±∞): an env without
  terminations, or before its first one, is never terminated (Pendulum-v1's twin runs as without the
  condition).

So the learned box is that of the states seen to survive, on the sides that explain the endings: on
InvertedPendulum-v5 the pole's angle (every fall crosses |θ| > 0.2, and the surviving states' range
approaches it from inside as the data grow), not the velocities that a fall also makes larger than most
surviving ones (which an early fall's terminal state alone would bound).
The bounds are data (the twin's constants c, :func:`~sb3_twinning.twins.codegen.termination_source`): one
compiled kernel serves every value of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The name that selects the learned termination (``box_twin(termination="learned")``, ``twin_kwargs``).
LEARNED = "learned"


@dataclass(frozen=True)
class LearnedTermination:
    """The learned condition as the kernels see it: ȳ_i < l_i or ȳ_i > u_i for any entry i, with l then u
    (d each) the last constants before the kernels' tables in c (``PolynomialTwin`` writes them there)."""


class TerminationBox:
    """The running statistics of the learned condition (module docstring) and its bounds.

    :param state_dim: d, the reported state's dimension.
    """

    def __init__(self, state_dim: int) -> None:
        if int(state_dim) != state_dim or state_dim < 1:
            raise ValueError(f"state_dim must be an integer >= 1, got {state_dim!r}")
        self.state_dim = int(state_dim)
        self.low = np.full(self.state_dim, np.inf)  # l over the surviving states
        self.high = np.full(self.state_dim, -np.inf)  # u
        self.terminal = np.zeros((0, self.state_dim))  # the states real episodes ended on
        self._bounds = self._cover()

    def observe(self, state: np.ndarray, terminated: bool) -> bool:
        """Count one state a real episode reached after a step.

        :param state: the reported state after the step (finite).
        :param terminated: the env ended the episode there (not a time limit's truncation).
        :return: whether :meth:`bounds` changed.
        """
        y = np.asarray(state, dtype=np.float64).reshape(-1)
        if y.shape != (self.state_dim,) or not np.all(np.isfinite(y)):
            raise ValueError(f"a termination state must be {self.state_dim} finite numbers, got {state!r}")
        if terminated:
            self.terminal = np.concatenate([self.terminal, y[None]])
        elif np.all(y >= self.low) and np.all(y <= self.high):
            return False  # inside the surviving states' range: nothing changes
        else:
            np.minimum(self.low, y, out=self.low)
            np.maximum(self.high, y, out=self.high)
        if len(self.terminal) == 0:
            return False
        before = self._bounds
        self._bounds = self._cover()
        return not all(np.array_equal(a, b) for a, b in zip(before, self._bounds, strict=True))

    def _cover(self) -> tuple[np.ndarray, np.ndarray]:
        """The fewest sides (entry, upper or lower) that every terminal state crosses one of, greedily: the
        side crossed by the most terminal states not yet explained first (ties: the lower entry, the upper
        side), until each terminal state is beyond a chosen side or beyond none at all."""
        lower, upper = np.full(self.state_dim, -np.inf), np.full(self.state_dim, np.inf)
        if len(self.terminal) == 0:
            return lower, upper
        crossed = np.concatenate([self.terminal > self.high, self.terminal < self.low], axis=1)  # (n, 2d)
        left = crossed.any(axis=1)
        while left.any():
            side = int(np.argmax(crossed[left].sum(axis=0)))
            entry = side % self.state_dim
            if side < self.state_dim:
                upper[entry] = self.high[entry]
            else:
                lower[entry] = self.low[entry]
            left &= ~crossed[:, side]
        return lower, upper

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(l, u): per entry, the surviving states' extreme on each chosen side (:meth:`_cover`), else ±∞.

        Before the first surviving state every terminal state crosses every side, so one side is bounded at
        ±∞ of the wrong sign and the twin's episodes end at once.
        """
        return self._bounds[0].copy(), self._bounds[1].copy()

    @property
    def n_terminal(self) -> int:
        """Terminal states seen."""
        return len(self.terminal)

    def get_state(self) -> dict:
        """The statistics (arrays: a save file's state)."""
        return {"low": self.low.copy(), "high": self.high.copy(), "terminal": self.terminal.copy()}

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state`.

        :param state: a dict from :meth:`get_state` of a box of the same dimension.
        """
        low, high = (np.array(state[key], dtype=np.float64) for key in ("low", "high"))
        terminal = np.array(state["terminal"], dtype=np.float64)
        if terminal.ndim != 2 or terminal.shape[1] != self.state_dim:
            raise ValueError(
                f"termination state 'terminal' must be (n, {self.state_dim}), got {terminal.shape}"
            )
        for key, value in (("low", low), ("high", high)):
            if value.shape != (self.state_dim,) or np.any(np.isnan(value)):
                raise ValueError(f"termination state {key!r} must be {self.state_dim} numbers, got {value!r}")
        if not np.all(np.isfinite(terminal)):
            raise ValueError("termination state 'terminal' must hold finite states")
        self.low, self.high, self.terminal = low, high, terminal
        self._bounds = self._cover()
