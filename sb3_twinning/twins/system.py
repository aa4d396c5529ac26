"""The structure of a polynomial twin's state equation, the part a user (or the drone) supplies.

A polynomial twin integrates ds/dt = f(s, a; w_p) with

    f_r(s, a; w_p) = known_r(s; c) + [r ∈ closure_rows] o_i(c) Σ_j W_ij φ_j(v(s, a; c))     (eqs. 23, 25)

where ``known`` are terms the user knows (the drone's gravity and inertial terms g2), φ_j the monomials of
a :class:`~sb3_twinning.twins.library.ClosureModel` evaluated on the (scaled) closure variables v, o_i the
output scale of closure row i, and c a vector of constants. It reports y = Y(s) (the observation map):
the recorded states of :class:`~sb3_twinning.common.trajectories.Trajectories` are y, and
``internal_state`` maps a recorded y back to s (for initial states).

The three symbolic callables are called once on sympy objects (``IndexedBase`` entries ``S[i]``, ``A[k]``,
``C[m]``) when the kernels are generated; they must be plain arithmetic and ``sympy`` functions.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class PolynomialSystem:
    """Known structure of a polynomial twin (see the module docstring).

    :param name: short identifier (kernel cache file names), e.g. ``"fwmav"``.
    :param state_dim: dimension of the integrated state s (and of the reported y).
    :param action_dim: dimension of the action a.
    :param n_constants: length of the constants vector c.
    :param closure_rows: the rows of f that the closure adds to, one per closure output.
    :param variables: ``(S, A, C) -> [v_0, …]``, the closure variables in the model's variable order.
    :param output_scale: ``(C, i) -> o_i``, the scale of closure output i.
    :param known_terms: ``(S, C) -> (known_0, …, known_{state_dim-1})``, or None: no known part.
    :param observation: ``(S) -> (Y_0, …, Y_{state_dim-1})``.
    :param internal_state: numpy ``(n, state_dim)`` recorded states → integrated states, vectorised.
    :param source_modules: modules whose source text defines the callables (part of the kernel cache key).
    :param generic: the closure acts on every row on the variables z = [s, a] ∘ c[:d + m] with output
        scales o = c[d + m : 2d + m], and Y = identity: the generic kernels
        (:mod:`~sb3_twinning.twins.monomial_kernels`) evaluate it from tables, with no code generated but
        for the known terms (the box twin); False: everything is derived with sympy and generated (the
        drone's M1–M5).
    """

    name: str
    state_dim: int
    action_dim: int
    n_constants: int
    closure_rows: tuple[int, ...]
    variables: Callable[[Any, Any, Any], Sequence[Any]]
    output_scale: Callable[[Any, int], Any]
    known_terms: Callable[[Any, Any], Sequence[Any]] | None
    observation: Callable[[Any], Sequence[Any]]
    internal_state: Callable[[np.ndarray], np.ndarray]
    source_modules: tuple[str, ...]
    generic: bool = False

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"PolynomialSystem.name must be an identifier, got {self.name!r}")
        for field_name in ("state_dim", "action_dim", "n_constants"):
            value = getattr(self, field_name)
            if int(value) != value or value < 1:
                raise ValueError(f"PolynomialSystem.{field_name} must be an integer >= 1, got {value!r}")
        rows = tuple(self.closure_rows)
        if not rows or len(set(rows)) != len(rows) or not all(0 <= r < self.state_dim for r in rows):
            raise ValueError(
                f"closure_rows must be distinct rows in [0, {self.state_dim}), got {self.closure_rows!r}"
            )
        if self.generic and (
            rows != tuple(range(self.state_dim)) or self.n_constants < 2 * self.state_dim + self.action_dim
        ):
            raise ValueError(
                "a generic system closes every row in order and has at least 2 state_dim + action_dim "
                f"constants (the variable and output scales), got rows {rows}, {self.n_constants} constants"
            )
