"""Test-only reference: vectorised numpy evaluation of a twin's f and Jacobians (``sympy.lambdify``).

An independent check of the generated numba kernels: both come from :func:`sb3_twinning.twins.symbolic.derive`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import sympy as sp

from sb3_twinning.twins.library import ClosureModel
from sb3_twinning.twins.symbolic import WP, A, C, S, derive
from sb3_twinning.twins.system import PolynomialSystem


@dataclass(frozen=True)
class NumpyDynamics:
    """``f`` (..., n), ``jac_s`` (..., n, n), ``jac_a`` (..., n, m), ``jac_w`` (..., n, n_w), all taking
    ``s`` (..., n), ``a`` (..., m), ``wp`` (n_w,), ``c`` (n_c,) and broadcasting over the leading axes."""

    f: Callable[..., np.ndarray]
    jac_s: Callable[..., np.ndarray]
    jac_a: Callable[..., np.ndarray]
    jac_w: Callable[..., np.ndarray]


def _lambdify(rows: tuple, system: PolynomialSystem, n_weights: int) -> Callable[..., np.ndarray]:
    is_matrix = isinstance(rows[0], tuple)
    matrix = [list(r) for r in rows] if is_matrix else [list(rows)]
    shape = (len(matrix), len(matrix[0]))
    sizes = (
        (S, "s", system.state_dim),
        (A, "a", system.action_dim),
        (WP, "wp", n_weights),
        (C, "c", system.n_constants),
    )
    plain = {base[k]: sp.Symbol(f"{name}{k}") for base, name, size in sizes for k in range(size)}
    args = [[plain[base[k]] for k in range(size)] for base, _, size in sizes]
    fn = sp.lambdify(args, [sp.sympify(e).xreplace(plain) for row in matrix for e in row], modules="numpy")

    def evaluate(s: np.ndarray, a: np.ndarray, wp: np.ndarray, c: np.ndarray) -> np.ndarray:
        s, a = np.asarray(s, dtype=np.float64), np.asarray(a, dtype=np.float64)
        batch = np.broadcast_shapes(s.shape[:-1], a.shape[:-1])
        values = fn(np.moveaxis(s, -1, 0), np.moveaxis(a, -1, 0), wp, c)
        out = np.stack([np.broadcast_to(v, batch) for v in values], axis=-1).reshape(batch + shape)
        return out if is_matrix else out[..., 0, :]

    return evaluate


def numpy_dynamics(system: PolynomialSystem, model: ClosureModel) -> NumpyDynamics:
    """The lambdified f and Jacobians of (system, model).

    :param system: the twin's structure.
    :param model: the closure model.
    """
    sym = derive(system, model)
    n_w = sym.n_weights
    return NumpyDynamics(*(_lambdify(rows, system, n_w) for rows in (sym.f, sym.jac_s, sym.jac_a, sym.jac_w)))
