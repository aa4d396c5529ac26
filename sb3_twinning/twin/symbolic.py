"""Symbolic state equation of the twin and its Jacobians ∂f/∂s, ∂f/∂a, ∂f/∂w_p (paper eqs. 11–14, 23–25).

The right-hand side f(s^b, a; w_p) = ḡ1(s^b, a; w_p) + g2(s^b) (eq. 23) is built by calling the shared
:func:`sb3_twinning.envs.frames.g2` on sympy symbols, so env and twin use one implementation of the
inertial/gravity terms. The observation map Y(s^b) = [ẋ, ż, q, x, z, θ] (z up) uses the shared
:func:`~sb3_twinning.envs.frames.inertial_velocity`. Everything is derived once per model set
(``functools.lru_cache``) and handed to :mod:`sb3_twinning.twin.codegen`.

Symbols are ``sympy.IndexedBase`` entries so the generated code reads arrays directly:
``s[0..5]`` = [u, w, q, x, z, θ], ``a[0..2]`` = [A_φ, β, A_off], ``wp[k]`` the closure weights and
``c[0..9]`` = [g, 1/a_ref (3), 1/U, 1/U, 1/Q, o (3)] the constants (reciprocal scales: the kernels
multiply instead of divide; see :meth:`~.closure.FeatureScaling.kernel_constants`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from sb3_twinning.envs.frames import g2, inertial_velocity
from sb3_twinning.twin.closure import ClosureModel

S = sp.IndexedBase("s")
A = sp.IndexedBase("a")
WP = sp.IndexedBase("wp")
C = sp.IndexedBase("c")
#: Number of entries of the constants vector ``c``.
N_CONSTANTS = 10


@dataclass(frozen=True)
class SymbolicDynamics:
    """Expressions of one model set.

    :param f: the 6 rows of f(s, a; w_p).
    :param jac_s: ∂f/∂s, 6 × 6 nested tuples.
    :param jac_a: ∂f/∂a, 6 × 3.
    :param jac_w: ∂f/∂w_p, 6 × n_w.
    :param y: the 6 rows of the observation map Y(s).
    :param jac_y: ∂Y/∂s, 6 × 6.
    :param n_weights: n_w.
    """

    f: tuple[sp.Expr, ...]
    jac_s: tuple[tuple[sp.Expr, ...], ...]
    jac_a: tuple[tuple[sp.Expr, ...], ...]
    jac_w: tuple[tuple[sp.Expr, ...], ...]
    y: tuple[sp.Expr, ...]
    jac_y: tuple[tuple[sp.Expr, ...], ...]
    n_weights: int


def closure_features(model: ClosureModel) -> list[sp.Expr]:
    """φ_j(â, v̂) of eq. (25) for the model's monomials, in scaled variables.

    :param model: the model set.
    """
    scaled = [A[k] * C[1 + k] for k in range(3)] + [S[k] * C[4 + k] for k in range(3)]
    features = []
    for mono in model.monomials:
        term = sp.Integer(1)
        for var, power in zip(scaled, mono, strict=True):
            term *= var**power
        features.append(term)
    return features


def _jacobian(rows: tuple[sp.Expr, ...], wrt: list[sp.Expr]) -> tuple[tuple[sp.Expr, ...], ...]:
    return tuple(tuple(sp.diff(r, v) for v in wrt) for r in rows)


@cache
def derive(model: ClosureModel) -> SymbolicDynamics:
    """Build f = ḡ1 + g2 (eq. 23 with the closure of eq. 25), Y, and their Jacobians — once per model.

    :param model: the model set.
    """
    u, w, q, theta = S[0], S[1], S[2], S[5]
    phi = closure_features(model)
    nf = len(phi)
    g2_rows = g2(u, w, q, sp.sin(theta), sp.cos(theta), C[0])
    g1_rows = [C[7 + i] * sum(WP[i * nf + j] * phi[j] for j in range(nf)) for i in range(3)]
    f = tuple(sp.sympify(g2_rows[i] + (g1_rows[i] if i < 3 else 0)) for i in range(6))
    xdot, zdot = inertial_velocity(u, w, sp.sin(theta), sp.cos(theta))
    y = (xdot, zdot, q, S[3], S[4], theta)
    s_vars = [S[k] for k in range(6)]
    return SymbolicDynamics(
        f=f,
        jac_s=_jacobian(f, s_vars),
        jac_a=_jacobian(f, [A[k] for k in range(3)]),
        jac_w=_jacobian(f, [WP[k] for k in range(3 * nf)]),
        y=y,
        jac_y=_jacobian(y, s_vars),
        n_weights=3 * nf,
    )
