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

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np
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


@dataclass(frozen=True)
class NumpyDynamics:
    """Vectorised numpy evaluation of f and its Jacobians (``sympy.lambdify`` of :func:`derive`).

    Every function takes ``s`` (..., 6), ``a`` (..., 3), ``wp`` (n_w,), ``c`` (10,) and broadcasts over the
    leading axes: ``f`` returns (..., 6), ``jac_s`` (..., 6, 6), ``jac_a`` (..., 6, 3) and
    ``jac_w`` (..., 6, n_w).
    The twin's loops use the compiled kernels; these are for analysis (linearisation, stability) and
    as an independent check of the kernels.
    """

    f: Callable[..., np.ndarray]
    jac_s: Callable[..., np.ndarray]
    jac_a: Callable[..., np.ndarray]
    jac_w: Callable[..., np.ndarray]


def _lambdify(rows: tuple, n_weights: int) -> Callable[..., np.ndarray]:
    is_matrix = isinstance(rows[0], tuple)
    matrix = [list(r) for r in rows] if is_matrix else [list(rows)]
    shape = (len(matrix), len(matrix[0]))
    plain = {
        **{S[k]: sp.Symbol(f"s{k}") for k in range(6)},
        **{A[k]: sp.Symbol(f"a{k}") for k in range(3)},
        **{WP[k]: sp.Symbol(f"wp{k}") for k in range(n_weights)},
        **{C[k]: sp.Symbol(f"c{k}") for k in range(N_CONSTANTS)},
    }
    args = [[plain[S[k]] for k in range(6)], [plain[A[k]] for k in range(3)],
            [plain[WP[k]] for k in range(n_weights)], [plain[C[k]] for k in range(N_CONSTANTS)]]  # fmt: skip
    entries = [sp.sympify(e).xreplace(plain) for row in matrix for e in row]
    fn = sp.lambdify(args, entries, modules="numpy")

    def evaluate(s: np.ndarray, a: np.ndarray, wp: np.ndarray, c: np.ndarray) -> np.ndarray:
        s, a = np.asarray(s, dtype=np.float64), np.asarray(a, dtype=np.float64)
        batch = np.broadcast_shapes(s.shape[:-1], a.shape[:-1])
        values = fn(np.moveaxis(s, -1, 0), np.moveaxis(a, -1, 0), wp, c)
        out = np.stack([np.broadcast_to(v, batch) for v in values], axis=-1).reshape(batch + shape)
        return out if is_matrix else out[..., 0, :]

    return evaluate


@cache
def numpy_dynamics(model: ClosureModel) -> NumpyDynamics:
    """The vectorised numpy functions of ``model`` (derived and lambdified once per process).

    :param model: the model set.
    """
    sym = derive(model)
    n_w = sym.n_weights
    return NumpyDynamics(
        f=_lambdify(sym.f, n_w), jac_s=_lambdify(sym.jac_s, n_w), jac_a=_lambdify(sym.jac_a, n_w),
        jac_w=_lambdify(sym.jac_w, n_w),
    )  # fmt: skip
