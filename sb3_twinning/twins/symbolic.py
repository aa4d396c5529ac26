"""Symbolic state equation of a polynomial twin and its Jacobians ∂f/∂s, ∂f/∂a, ∂f/∂w_p (eqs. 11–14, 23–25).

The right-hand side f(s, a; w_p) is assembled from a :class:`~sb3_twinning.twins.system.PolynomialSystem`
(known terms, closure variables, output scales, observation map Y) and a closure model; everything is
derived once per (system, model) (``functools.cache``) and handed to :mod:`sb3_twinning.twins.codegen`.

Symbols are ``sympy.IndexedBase`` entries so the generated code reads arrays directly: ``s[i]`` the state,
``a[k]`` the action, ``wp[m]`` the closure weights and ``c[m]`` the constants.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from sb3_twinning.twins.library import ClosureModel
from sb3_twinning.twins.reward import SymbolicReward
from sb3_twinning.twins.system import PolynomialSystem

S = sp.IndexedBase("s")
A = sp.IndexedBase("a")
WP = sp.IndexedBase("wp")
C = sp.IndexedBase("c")
Y = sp.IndexedBase("y")
Y1 = sp.IndexedBase("y1")
RP = sp.IndexedBase("rp")


@dataclass(frozen=True)
class SymbolicDynamics:
    """Expressions of one (system, model).

    :param f: the rows of f(s, a; w_p).
    :param jac_s: ∂f/∂s, state_dim × state_dim nested tuples.
    :param jac_a: ∂f/∂a, state_dim × action_dim.
    :param jac_w: ∂f/∂w_p, state_dim × n_w.
    :param y: the rows of the observation map Y(s).
    :param jac_y: ∂Y/∂s, state_dim × state_dim.
    :param n_weights: n_w.
    """

    f: tuple[sp.Expr, ...]
    jac_s: tuple[tuple[sp.Expr, ...], ...]
    jac_a: tuple[tuple[sp.Expr, ...], ...]
    jac_w: tuple[tuple[sp.Expr, ...], ...]
    y: tuple[sp.Expr, ...]
    jac_y: tuple[tuple[sp.Expr, ...], ...]
    n_weights: int


def closure_features(system: PolynomialSystem, model: ClosureModel) -> list[sp.Expr]:
    """φ_j of eq. (25): the model's monomials of the system's (scaled) closure variables.

    :param system: the twin's structure.
    :param model: the closure model.
    """
    variables = list(system.variables(S, A, C))
    if len(variables) != len(model.variables):
        raise ValueError(
            f"system {system.name!r} gives {len(variables)} closure variables, model {model.name!r} "
            f"has {len(model.variables)}"
        )
    features = []
    for mono in model.monomials:
        term = sp.Integer(1)
        for var, power in zip(variables, mono, strict=True):
            term *= var**power
        features.append(term)
    return features


def _jacobian(rows: tuple[sp.Expr, ...], wrt: list[sp.Expr]) -> tuple[tuple[sp.Expr, ...], ...]:
    return tuple(tuple(sp.diff(r, v) for v in wrt) for r in rows)


@cache
def derive(system: PolynomialSystem, model: ClosureModel) -> SymbolicDynamics:
    """Build f (eq. 23 with the closure of eq. 25), Y, and their Jacobians — once per (system, model).

    :param system: the twin's structure.
    :param model: the closure model (``model.n_outputs == len(system.closure_rows)``).
    """
    if model.n_outputs != len(system.closure_rows):
        raise ValueError(
            f"model {model.name!r} has {model.n_outputs} outputs, system {system.name!r} "
            f"closes {len(system.closure_rows)} rows"
        )
    n_s, n_a = system.state_dim, system.action_dim
    phi = closure_features(system, model)
    nf = len(phi)
    known = (0,) * n_s if system.known_terms is None else tuple(system.known_terms(S, C))
    closure = {
        row: system.output_scale(C, i) * sum(WP[i * nf + j] * phi[j] for j in range(nf))
        for i, row in enumerate(system.closure_rows)
    }
    f = tuple(sp.sympify(known[r] + closure.get(r, 0)) for r in range(n_s))
    y = tuple(sp.sympify(e) for e in system.observation(S))
    if len(known) != n_s or len(y) != n_s:
        raise ValueError(f"system {system.name!r} must give {n_s} known terms and {n_s} observations")
    s_vars = [S[k] for k in range(n_s)]
    return SymbolicDynamics(
        f=f,
        jac_s=_jacobian(f, s_vars),
        jac_a=_jacobian(f, [A[k] for k in range(n_a)]),
        jac_w=_jacobian(f, [WP[k] for k in range(model.n_weights)]),
        y=y,
        jac_y=_jacobian(y, s_vars),
        n_weights=model.n_weights,
    )


@dataclass(frozen=True)
class SymbolicRewardTerms:
    """r(y, a, y1; p, c) and its gradients.

    :param r: the expression.
    :param grad_y: ∂r/∂y_k.
    :param grad_a: ∂r/∂a_k.
    :param grad_y1: ∂r/∂y_{k+1}.
    """

    r: sp.Expr
    grad_y: tuple[sp.Expr, ...]
    grad_a: tuple[sp.Expr, ...]
    grad_y1: tuple[sp.Expr, ...]


@cache
def derive_reward(system: PolynomialSystem, reward: SymbolicReward) -> SymbolicRewardTerms:
    """Build the reward of a twin and its gradients with sympy — once per (system, reward structure).

    :param system: the twin's structure (dimensions).
    :param reward: the reward (its builder is called on lists of sympy entries).
    """
    y = [Y[i] for i in range(system.state_dim)]
    a = [A[k] for k in range(system.action_dim)]
    y1 = [Y1[i] for i in range(system.state_dim)]
    p = [RP[j] for j in range(reward.params.size)]
    c = [C[j] for j in range(system.n_constants)]
    r = sp.sympify(reward.builder(y, a, y1, p, c))
    return SymbolicRewardTerms(
        r=r,
        grad_y=tuple(sp.diff(r, v) for v in y),
        grad_a=tuple(sp.diff(r, v) for v in a),
        grad_y1=tuple(sp.diff(r, v) for v in y1),
    )
