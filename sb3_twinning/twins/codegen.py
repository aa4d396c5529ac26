"""Turn the sympy Jacobians of one (system, model) into numba kernels (compiled once, cached on disk).

:func:`compiled` prints the expressions of :func:`sb3_twinning.twins.symbolic.derive` (with common
sub-expression elimination) as the five kernel functions of :mod:`sb3_twinning.twins.integrator`, appends
that module's RK4/adjoint loops, writes the result to
``$SB3_TWINNING_CACHE_DIR`` (default ``~/.cache/sb3_twinning``) and imports it with every function
decorated ``numba.njit(cache=True)``. The file name hashes the *inputs* of the generated code
(:func:`source_key`: the system, the model's monomials and the source text of the modules that determine
the output), so a warm cache is found without running sympy: a new process neither re-derives (sympy is
only imported to write a missing module) nor recompiles (numba's on-disk cache) an unchanged model.

The generated text contains only the printed expressions, fixed code and the hexadecimal key: no name or
other string from the model (which may come from a file) reaches it.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
import tempfile
from functools import cache
from importlib.metadata import version
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import sb3_twinning.twins.integrator as integrator
from sb3_twinning.common.atomic import atomic_write_text
from sb3_twinning.twins.library import ClosureModel
from sb3_twinning.twins.reward import SymbolicReward
from sb3_twinning.twins.system import PolynomialSystem

if TYPE_CHECKING:  # sympy is imported only when a module has to be generated (see compiled)
    import sympy as sp

    from sb3_twinning.twins.symbolic import SymbolicDynamics, SymbolicRewardTerms

#: Modules whose source text determines the generated code of every system (with the model's monomials
#: and the system's own ``source_modules``).
SOURCE_MODULES = (
    "sb3_twinning.twins.symbolic",
    "sb3_twinning.twins.codegen",
    "sb3_twinning.twins.integrator",
    "sb3_twinning.twins.reward",
)

_DECORATOR = "@numba.njit(cache=True)\n"
#: The small generated kernels are inlined into the loops at numba-IR level (≈ 1.5× faster loops).
_KERNEL_DECORATOR = '@numba.njit(cache=True, inline="always")\n'


def _function(name: str, args: str, targets: list[tuple[str, str, sp.Expr]]) -> str:
    """Source of one kernel: CSE over all right-hand sides, then ``target op expr`` lines."""
    import sympy as sp
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({"fully_qualified_modules": True, "standard": "python3"})
    temps, reduced = sp.cse([expr for _, _, expr in targets], symbols=sp.numbered_symbols("t_"))
    lines = [f"def {name}({args}):"]
    lines += [f"    {printer.doprint(sym)} = {printer.doprint(expr)}" for sym, expr in temps]
    for (target, op, _), expr in zip(targets, reduced, strict=True):
        lines.append(f"    {target} {op} {printer.doprint(expr)}")
    return _KERNEL_DECORATOR + "\n".join(lines) + "\n"


def _transpose_product(jac: tuple[tuple[sp.Expr, ...], ...], lam: sp.IndexedBase, col: int) -> sp.Expr:
    import sympy as sp

    return sp.Add(*[lam[i] * jac[i][col] for i in range(len(jac)) if jac[i][col] != 0])


def kernel_source(sym: SymbolicDynamics) -> str:
    """Python source of ``rhs``, ``vjp_w``, ``vjp_a``, ``observe``, ``observe_vjp`` for one (system, model).

    :param sym: the derived expressions.
    """
    import sympy as sp

    lam, v = sp.IndexedBase("lam"), sp.IndexedBase("v")
    n_s, n_a = len(sym.f), len(sym.jac_a[0])
    s_bar = [(f"s_bar[{j}]", "=", _transpose_product(sym.jac_s, lam, j)) for j in range(n_s)]
    w_bar = [
        (f"w_bar[{k}]", "+=", _transpose_product(sym.jac_w, lam, k))
        for k in range(sym.n_weights)
        if any(sym.jac_w[i][k] != 0 for i in range(n_s))
    ]
    a_bar = [(f"a_bar[{k}]", "+=", _transpose_product(sym.jac_a, lam, k)) for k in range(n_a)]
    y_bar = [(f"s_bar[{j}]", "+=", _transpose_product(sym.jac_y, v, j)) for j in range(n_s)]
    y_bar = [t for t in y_bar if t[2] != 0]
    return "\n\n".join(
        [
            _function("rhs", "s, a, wp, c, out", [(f"out[{i}]", "=", e) for i, e in enumerate(sym.f)]),
            _function("vjp_w", "s, a, wp, c, lam, s_bar, w_bar", s_bar + w_bar),
            _function("vjp_a", "s, a, wp, c, lam, s_bar, a_bar", s_bar + a_bar),
            _function("observe", "s, out", [(f"out[{i}]", "=", e) for i, e in enumerate(sym.y)]),
            _function("observe_vjp", "s, v, s_bar", y_bar),
        ]
    )


def reward_source(terms: SymbolicRewardTerms) -> str:
    """Python source of ``reward_value`` and ``reward_vjp`` (:mod:`sb3_twinning.twins.reward`).

    :param terms: the derived reward and its gradients.
    """
    import sympy as sp

    scale = sp.Symbol("scale")
    vjp = [(f"y_bar[{i}]", "+=", scale * g) for i, g in enumerate(terms.grad_y) if g != 0]
    vjp += [(f"a_bar[{k}]", "+=", scale * g) for k, g in enumerate(terms.grad_a) if g != 0]
    vjp += [(f"y1_bar[{i}]", "+=", scale * g) for i, g in enumerate(terms.grad_y1) if g != 0]
    if not vjp:  # a constant reward: nothing flows back
        vjp = [("y_bar[0]", "+=", sp.Integer(0))]
    return "\n\n".join(
        [
            _function("reward_value", "y, a, y1, rp, c, out", [("out[0]", "=", terms.r)]),
            _function("reward_vjp", "y, a, y1, rp, c, scale, y_bar, a_bar, y1_bar", vjp),
        ]
    )


def loop_source() -> str:
    """Source of the model-independent loops of :mod:`sb3_twinning.twins.integrator` (not its stubs)."""
    functions = [
        obj
        for name, obj in vars(integrator).items()
        if inspect.isfunction(obj)
        and name not in integrator.KERNELS
        and obj.__module__ == integrator.__name__
    ]
    return "\n\n".join(_DECORATOR + inspect.getsource(fn) for fn in functions)


def module_source(system: PolynomialSystem, model: ClosureModel, reward: SymbolicReward) -> str:
    """Complete generated module (runs the sympy derivation of eqs. 23, 25, the reward, and CSE).

    :param system: the twin's structure.
    :param model: the closure model.
    :param reward: the twin's reward.
    """
    from sb3_twinning.twins.symbolic import derive, derive_reward

    header = f'"""Generated by sb3_twinning.twins.codegen, key {source_key(system, model, reward)}."""\n'
    header += "import math\n\nimport numba\nimport numpy as np\n\n\n"
    header += f"N_STATE = {int(system.state_dim)}\nN_ACTION = {int(system.action_dim)}\n\n\n"
    kernels = kernel_source(derive(system, model)) + "\n\n" + reward_source(derive_reward(system, reward))
    return header + kernels + "\n\n" + loop_source()


def cache_dir(kind: str = "kernels") -> Path:
    """Folder ``kind`` of the package's disk cache: under ``$SB3_TWINNING_CACHE_DIR``, else
    ``~/.cache/sb3_twinning``, else (home not writable) the system temporary directory.

    :param kind: sub-folder (``"kernels"``: generated modules; ``"offline"``: calibrated weights).
    """
    root = os.environ.get("SB3_TWINNING_CACHE_DIR") or os.path.join(Path.home(), ".cache", "sb3_twinning")
    try:
        path = Path(root) / kind
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        path = Path(tempfile.gettempdir()) / "sb3_twinning" / kind
        path.mkdir(parents=True, exist_ok=True)
    return path


@cache
def source_key(system: PolynomialSystem, model: ClosureModel, reward: SymbolicReward) -> str:
    """Hash of everything the generated module depends on, computed without sympy.

    Inputs: the system's name, dimensions and closure rows, the model's variables, outputs and monomials,
    the reward's structure (name, builder text, parameter count), the source text of :data:`SOURCE_MODULES`
    and of the system's ``source_modules`` (derivation, printing, loops, the system's known terms) and the
    sympy version (CSE output).

    :param system: the twin's structure.
    :param model: the closure model.
    :param reward: the twin's reward.
    """
    digest = hashlib.sha256()
    identity = (system.name, system.state_dim, system.action_dim, system.n_constants, system.closure_rows)
    structure = (identity, model.variables, model.n_outputs, model.monomials, reward.key, version("sympy"))
    digest.update(repr(structure).encode())
    for name in SOURCE_MODULES + tuple(system.source_modules):
        digest.update(Path(importlib.util.find_spec(name).origin).read_bytes())
    return digest.hexdigest()[:16]


@cache
def compiled(system: PolynomialSystem, model: ClosureModel, reward: SymbolicReward) -> ModuleType:
    """Import (writing it first if needed) the numba module of (system, model, reward); functions compile
    lazily.

    The sympy derivation (:func:`module_source`) runs only if the cache has no module for
    :func:`source_key`, i.e. once per machine and change of the inputs.

    :param system: the twin's structure.
    :param model: the closure model.
    :param reward: the twin's reward.
    """
    name = f"sb3_twinning_kernels_{source_key(system, model, reward)}"
    path = cache_dir() / f"{name}.py"
    if not path.exists():
        atomic_write_text(path, module_source(system, model, reward))
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
