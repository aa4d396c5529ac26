"""The tables the generic kernels of :mod:`sb3_twinning.twins.monomial_kernels` read: monomial trees and the
packed constants vector.

A monomial tree evaluates a set of monomials with one product per node: every node is its parent times one
variable (the parent: the same monomial with one power less of its first variable). Monomials whose
parents are not in the set get hidden nodes, so any set of exponent tuples works; the graded sets of
:func:`~sb3_twinning.twins.reward.monomials` need none.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Header entries of the packed constants (:func:`pack_constants`), in order.
HEADER = (
    "state_dim",
    "action_dim",
    "closure_nodes",
    "closure_features",
    "offset_scales",
    "offset_output",
    "offset_closure_tree",
    "reward_nodes",
    "reward_features",
    "offset_reward_tree",
    "closure_features_are_nodes",
)


@dataclass(frozen=True)
class MonomialTree:
    """Nodes that evaluate a set of monomials by products, parents first.

    :param parents: per node, its parent node, −1 for a single variable, −2 for the constant 1.
    :param variables: per node, the variable it multiplies its parent by (−1 for the constant).
    :param features: per monomial of the set (in its order), its node.
    """

    parents: np.ndarray
    variables: np.ndarray
    features: np.ndarray

    @classmethod
    def of(cls, exponents: np.ndarray | list[tuple[int, ...]]) -> MonomialTree:
        """The tree of a set of monomials.

        :param exponents: one tuple of non-negative powers per monomial (the constant: all zero).
        """
        table = np.asarray(exponents, dtype=np.int64)
        if table.ndim != 2 or table.shape[0] == 0 or np.any(table < 0):
            raise ValueError(f"exponents must be a non-empty table of powers >= 0, got shape {table.shape}")
        index: dict[tuple[int, ...], int] = {}
        parents: list[int] = []
        variables: list[int] = []

        def node(mono: tuple[int, ...]) -> int:
            if mono in index:
                return index[mono]
            if sum(mono) == 0:
                parent, var = -2, -1
            else:
                var = next(v for v, p in enumerate(mono) if p > 0)
                rest = tuple(p - (v == var) for v, p in enumerate(mono))
                parent = -1 if sum(rest) == 0 else node(rest)
            index[mono] = len(parents)
            parents.append(parent)
            variables.append(var)
            return index[mono]

        features = [node(tuple(int(p) for p in row)) for row in table]
        return cls(np.array(parents), np.array(variables), np.array(features))

    @property
    def n_nodes(self) -> int:
        """Nodes of the tree (the monomials and their hidden ancestors)."""
        return len(self.parents)

    def table(self) -> np.ndarray:
        """parents, variables, features concatenated (the layout the kernels read), as floats."""
        return np.concatenate([self.parents, self.variables, self.features]).astype(np.float64)

    def evaluate(self, z: np.ndarray) -> np.ndarray:
        """The monomials at rows of variables (numpy; the kernels' reference), shape (n, features).

        :param z: variables, one row per sample.
        """
        z = np.atleast_2d(np.asarray(z, dtype=np.float64))
        values = np.empty((z.shape[0], self.n_nodes))
        for q, (parent, var) in enumerate(zip(self.parents, self.variables, strict=True)):
            if parent == -2:
                values[:, q] = 1.0
            elif parent == -1:
                values[:, q] = z[:, var]
            else:
                values[:, q] = values[:, parent] * z[:, var]
        return values[:, self.features]


def pack_constants(
    system_constants: np.ndarray,
    state_dim: int,
    action_dim: int,
    scales: slice,
    output: slice,
    closure: MonomialTree,
    n_features: int,
    reward: MonomialTree | None = None,
    n_reward_features: int = 0,
) -> np.ndarray:
    """The constants vector of a generic kernel module: the system's constants, the header, the trees, and
    the header's index last (:mod:`~sb3_twinning.twins.monomial_kernels` reads the header and the trees as
    integers from there; the scales' offsets count from the start of ``c``, the trees' from the header).

    :param system_constants: c of the system (kept first: known terms read ``c[i]``).
    :param state_dim: d.
    :param action_dim: m.
    :param scales: where in ``system_constants`` the d + m variable scales are (z = [s, a] ∘ scales).
    :param output: where the d output scales o are.
    :param closure: the tree of the closure's monomials over (s, a).
    :param n_features: the closure's monomials (columns of W).
    :param reward: the tree of a fitted polynomial reward over (y, a, y'), if the twin has one.
    :param n_reward_features: its monomials (reward coefficients).
    """
    base = np.asarray(system_constants, dtype=np.float64)
    n_c = base.size
    if (scales.stop - scales.start, output.stop - output.start) != (state_dim + action_dim, state_dim):
        raise ValueError(f"scales must cover {state_dim + action_dim} constants and output {state_dim}")
    header_at = n_c
    closure_at = len(HEADER)  # the tables' offsets count from the header (the kernels' int tables)
    reward_at = closure_at + 2 * closure.n_nodes + n_features
    reward_nodes = 0 if reward is None else reward.n_nodes
    header = [
        state_dim,
        action_dim,
        closure.n_nodes,
        n_features,
        scales.start,
        output.start,
        closure_at,
        reward_nodes,
        n_reward_features,
        reward_at,
        float(closure.n_nodes == n_features and np.array_equal(closure.features, np.arange(n_features))),
    ]
    if len(header) != len(HEADER):
        raise RuntimeError(f"the packed header has {len(header)} entries, the kernels read {len(HEADER)}")
    parts = [base, np.array(header, dtype=np.float64), closure.table()]
    if reward is not None:
        parts.append(reward.table())
    return np.concatenate([*parts, [float(header_at)]])
