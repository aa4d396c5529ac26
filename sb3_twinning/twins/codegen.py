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

import functools
import hashlib
import importlib.util
import inspect
import os
import sys
import tempfile
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path
from types import CodeType, ModuleType
from typing import TYPE_CHECKING

import numpy as np

import sb3_twinning.twins.integrator as integrator
import sb3_twinning.twins.monomial_kernels as monomial_kernels
from sb3_twinning.common.atomic import atomic_write_text
from sb3_twinning.twins.library import ClosureModel
from sb3_twinning.twins.reward import SymbolicReward, SymbolicTermination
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
            _function("rhs", "s, a, wp, c, out, work", [(f"out[{i}]", "=", e) for i, e in enumerate(sym.f)]),
            _function("vjp_w", "s, a, wp, c, lam, s_bar, w_bar, work", s_bar + w_bar),
            _function("vjp_a", "s, a, wp, c, lam, s_bar, a_bar, work", s_bar + a_bar),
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
            _function("reward_value", "y, a, y1, rp, c, out, work", [("out[0]", "=", terms.r)]),
            _function("reward_vjp", "y, a, y1, rp, c, scale, y_bar, a_bar, y1_bar, work", vjp),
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


def _plain_functions(module: ModuleType, skip: tuple[str, ...] = ()) -> list[str]:
    """The source of the module's own functions, in definition order, but ``skip``."""
    return [
        inspect.getsource(obj)
        for name, obj in vars(module).items()
        if inspect.isfunction(obj) and obj.__module__ == module.__name__ and name not in skip
    ]


#: ``kernel_scratch`` of the generated kernels, which need no scratch space.
NO_WORK = (
    _KERNEL_DECORATOR
    + """def kernel_scratch(c):
    return np.empty(1), np.empty(1, dtype=np.int64)
"""
)
#: ``terminated`` of a twin without a termination condition: its episodes last the horizon.
NEVER_TERMINATES = (
    _KERNEL_DECORATOR
    + """def terminated(y, c):
    return False
"""
)


def termination_source(termination: SymbolicTermination | None) -> str:
    """``terminated(y, c)``: :data:`NEVER_TERMINATES`, or printed from the condition's sympy expression.

    :param termination: the condition, or None.
    """
    if termination is None:
        return NEVER_TERMINATES
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({"fully_qualified_modules": True, "standard": "python3"})
    return f"{_KERNEL_DECORATOR}def terminated(y, c):\n    return bool({printer.doprint(termination.expression())})\n"


def sizes_source(state_dim: int, action_dim: int) -> str:
    """``state_size`` and ``action_size`` of a generated module: the system's dimensions as constants.

    :param state_dim: d.
    :param action_dim: m.
    """
    return "\n\n".join(
        f"{_KERNEL_DECORATOR}def {name}(x):\n    return {int(value)}\n"
        for name, value in (("state_size", state_dim), ("action_size", action_dim))
    )


#: The known part of a system without known terms (the box twin's default).
ZERO_KNOWN = (
    _KERNEL_DECORATOR
    + """def known(s, c, out):
    for j in range(out.shape[0]):
        out[j] = 0.0


"""
    + _KERNEL_DECORATOR
    + """def known_vjp(s, c, lam, s_bar):
    return None
"""
)


def known_source(system: PolynomialSystem) -> str:
    """Python source of ``known`` and ``known_vjp`` of a generic system: zero, or printed from its known
    terms (sympy; ``c`` holds the system's constants first).

    :param system: a generic system (:attr:`~sb3_twinning.twins.system.PolynomialSystem.generic`).
    """
    if system.known_terms is None:
        return ZERO_KNOWN
    import sympy as sp

    from sb3_twinning.twins.symbolic import C, S

    rows = tuple(sp.sympify(e) for e in system.known_terms(S, C))
    if len(rows) != system.state_dim:
        raise ValueError(f"system {system.name!r} must give {system.state_dim} known terms, got {len(rows)}")
    lam = sp.IndexedBase("lam")
    jac = tuple(tuple(sp.diff(r, S[j]) for j in range(system.state_dim)) for r in rows)
    vjp = [(f"s_bar[{j}]", "+=", _transpose_product(jac, lam, j)) for j in range(system.state_dim)]
    vjp = [target for target in vjp if target[2] != 0] or [("s_bar[0]", "+=", sp.Integer(0))]
    return "\n\n".join(
        [
            _function("known", "s, c, out", [(f"out[{i}]", "=", e) for i, e in enumerate(rows)]),
            _function("known_vjp", "s, c, lam, s_bar", vjp),
        ]
    )


def generic_module_source(
    system: PolynomialSystem, reward: SymbolicReward | None, termination: SymbolicTermination | None = None
) -> str:
    """The module of the generic kernels (:mod:`~sb3_twinning.twins.monomial_kernels`): the closure from
    tables, the known terms (zero or generated), the reward (the fitted polynomial from tables when
    ``reward`` is None, else generated from its expression) and the integrator's loops.

    Without known terms and with the fitted reward the text is fixed: one module, compiled once per
    machine, serves every dimension and degree.

    :param system: a generic system.
    :param reward: an exact reward to generate, or None for the fitted polynomial reward of the tables.
    :param termination: the twin's termination condition, or None (its episodes last the horizon).
    """
    skip = ("known", "known_vjp") + (() if reward is None else ("reward_value", "reward_vjp"))
    parts = [_KERNEL_DECORATOR + text for text in _plain_functions(monomial_kernels, skip)]
    parts.append(known_source(system))
    parts.append(termination_source(termination))
    if reward is not None:
        from sb3_twinning.twins.symbolic import derive_reward

        parts.append(reward_source(derive_reward(system, reward)))
    body = "\n\n".join(parts) + "\n\n" + loop_source()
    header = '"""Generated by sb3_twinning.twins.codegen: the generic kernels of a polynomial twin."""\n'
    header += "import math\n\nimport numba\nimport numpy as np\n\n\n"
    return header + body


@functools.cache
def generic_kernels(
    system: PolynomialSystem, reward: SymbolicReward | None, termination: SymbolicTermination | None = None
) -> ModuleType:
    """Import (writing it first if needed) the generic kernel module of a system; functions compile lazily.

    Its name is the hash of its text, so everything it depends on (known terms, exact reward and
    termination printed into it) is in the key.

    :param system: a generic system.
    :param reward: an exact reward, or None for the fitted polynomial reward.
    :param termination: the twin's termination condition, or None.
    """
    text = generic_module_source(system, reward, termination)
    return _import(f"sb3_twinning_kernels_{hashlib.sha256(text.encode()).hexdigest()[:16]}", text)


def _import(name: str, text: str | Callable[[], str]) -> ModuleType:
    """Write ``text`` as module ``name`` of the cache (if missing) and import it.

    :param name: the module's name (its file in :func:`cache_dir`).
    :param text: its source, or a function that makes it (called only if the file is missing).
    """
    path = cache_dir() / f"{name}.py"
    if not path.exists():
        atomic_write_text(path, text() if callable(text) else text)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def module_source(system: PolynomialSystem, model: ClosureModel, reward: SymbolicReward) -> str:
    """Complete generated module (runs the sympy derivation of eqs. 23, 25, the reward, and CSE).

    :param system: the twin's structure.
    :param model: the closure model.
    :param reward: the twin's reward.
    """
    from sb3_twinning.twins.symbolic import derive, derive_reward

    header = f'"""Generated by sb3_twinning.twins.codegen, key {source_key(system, model, reward)}."""\n'
    header += "import math\n\nimport numba\nimport numpy as np\n\n\n"
    kernels = kernel_source(derive(system, model)) + "\n\n" + reward_source(derive_reward(system, reward))
    kernels += (
        "\n\n"
        + NO_WORK
        + "\n\n"
        + NEVER_TERMINATES
        + "\n\n"
        + sizes_source(system.state_dim, system.action_dim)
    )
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


def _value_identity(value: object, seen: frozenset[int] = frozenset()) -> str:
    """A stable text of a value a symbolic callable reads (no memory addresses, no truncated reprs).

    :param value: a closure cell's content, a global, a constant or an argument of a partial.
    :param seen: ids of the functions being described (a recursive function is named, not expanded).
    """
    if isinstance(value, np.ndarray):
        data = np.ascontiguousarray(value)
        return f"array({data.dtype}, {data.shape}, {hashlib.sha256(data.tobytes()).hexdigest()})"
    if isinstance(value, ModuleType):
        return f"module {value.__name__}"
    if callable(value):
        return callable_identity(value, seen)
    if isinstance(value, type(callable_identity.__code__)):
        return _code_identity(value, seen)
    if isinstance(value, tuple | list):
        return f"{type(value).__name__}({', '.join(_value_identity(v, seen) for v in value)})"
    if isinstance(value, dict):
        items = sorted((repr(k), _value_identity(v, seen)) for k, v in value.items())
        return f"dict({items})"
    text = repr(value)
    if " at 0x" in text:  # a default repr: the address differs between processes
        return f"{type(value).__module__}.{type(value).__qualname__}"
    return text


def _code_identity(code: CodeType, seen: frozenset[int] = frozenset()) -> str:
    """The bytecode, names and constants of a code object (nested ones included).

    :param code: the code object.
    :param seen: as in :func:`_value_identity`.
    """
    return f"{code.co_code.hex()}:{code.co_names!r}:{_value_identity(code.co_consts, seen)}"


def callable_identity(fn: object, seen: frozenset[int] = frozenset()) -> str:
    """Text that tells two symbolic callables apart without calling them: their code, constants and the
    values they read (a ``functools.partial``'s function and arguments, a closure's cells, the module
    globals their code names, functions among them described in turn), stable across processes.

    :param fn: a function, a ``functools.partial`` of one, or None.
    :param seen: ids of the functions being described (a recursive function is named, not expanded).
    """
    if fn is None:
        return "None"
    if isinstance(fn, functools.partial):
        keywords = {k: _value_identity(v, seen) for k, v in sorted(fn.keywords.items())}
        return f"partial({callable_identity(fn.func, seen)}, {_value_identity(fn.args, seen)}, {keywords})"
    code = getattr(fn, "__code__", None)
    name = f"{getattr(fn, '__module__', type(fn).__module__)}.{getattr(fn, '__qualname__', type(fn).__qualname__)}"
    if code is None or id(fn) in seen:
        return name
    seen = seen | {id(fn)}
    cells = tuple(cell.cell_contents for cell in (getattr(fn, "__closure__", None) or ()))
    namespace = getattr(fn, "__globals__", {})
    read = {key: _value_identity(namespace[key], seen) for key in code.co_names if key in namespace}
    return f"{name}:{_code_identity(code, seen)}:{_value_identity(cells, seen)}:{sorted(read.items())}"


@functools.cache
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
    for fn in (system.variables, system.output_scale, system.known_terms, system.observation):
        digest.update(callable_identity(fn).encode())
    for name in SOURCE_MODULES + tuple(system.source_modules):
        digest.update(Path(importlib.util.find_spec(name).origin).read_bytes())
    return digest.hexdigest()[:16]


@functools.cache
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
    return _import(name, lambda: module_source(system, model, reward))
