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

A module is imported only from files no other user can write (:func:`check_trusted`, ``docs/security.md``):
the cache folders, the module, its bytecode and numba's cache files (pickles) must be yours, else
:class:`PermissionError`, and are made not writable by group or others (``chmod go-w``: earlier versions and
the umask made them 0o775); when the configured folder cannot be created or written, the cache is a private
temporary folder (:func:`cache_dir`).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import inspect
import os
import stat
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterable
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
from sb3_twinning.twins.termination import LearnedTermination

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


#: ``terminated(y, c)`` of the learned box (:class:`~sb3_twinning.twins.termination.LearnedTermination`): its
#: bounds l, u are the 2d constants just before the tables, which start at ``int(c[-1])``; fixed text, so one
#: module serves every dimension.
LEARNED_TERMINATION = (
    _KERNEL_DECORATOR
    + """def terminated(y, c):
    n = y.shape[0]
    at = int(c[c.shape[0] - 1]) - 2 * n
    for i in range(n):
        if y[i] < c[at + i] or y[i] > c[at + n + i]:
            return True
    return False
"""
)


def termination_source(termination: SymbolicTermination | LearnedTermination | None) -> str:
    """``terminated(y, c)``: :data:`NEVER_TERMINATES`, :data:`LEARNED_TERMINATION`, or printed from the
    condition's sympy expression.

    :param termination: the condition, the learned one, or None.
    """
    if termination is None:
        return NEVER_TERMINATES
    if isinstance(termination, LearnedTermination):
        return LEARNED_TERMINATION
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
    system: PolynomialSystem,
    reward: SymbolicReward | None,
    termination: SymbolicTermination | LearnedTermination | None = None,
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
    system: PolynomialSystem,
    reward: SymbolicReward | None,
    termination: SymbolicTermination | LearnedTermination | None = None,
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
    """Write ``text`` as module ``name`` of the cache (if missing) and import it, once its files are
    trusted (:func:`check_module`).

    :param name: the module's name (its file in :func:`cache_dir`).
    :param text: its source, or a function that makes it (called only if the file is missing).
    :raises PermissionError: the module, its bytecode or numba cache files may be another user's.
    """
    path = cache_dir() / f"{name}.py"
    if not path.exists():
        atomic_write_text(path, text() if callable(text) else text)
    check_module(path)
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


#: Whether files have owners and permission bits to check (not on Windows).
_POSIX = os.name == "posix"
#: Write permission of the group and of others: a cache folder or file with either is not trusted.
_WRITE_BY_OTHERS = stat.S_IWGRP | stat.S_IWOTH
#: Search permission of the group and of others on a folder: without it they cannot reach its files.
_SEARCH_BY_OTHERS = stat.S_IXGRP | stat.S_IXOTH


def cache_dir(kind: str = "kernels") -> Path:
    """Folder ``kind`` of the package's disk cache: under ``$SB3_TWINNING_CACHE_DIR``, else
    ``~/.cache/sb3_twinning``; if that cannot be created or written, under a private temporary folder
    (:func:`_private_folder`, with a warning). Missing levels are created with mode 0o700
    (:func:`_make_folders`); the root and ``kind`` are checked (:func:`check_trusted`: a folder of yours
    that the group or others can write, as earlier versions and the umask made them, is tightened).

    :param kind: sub-folder (``"kernels"``: generated modules; ``"offline"``: calibrated weights).
    :raises PermissionError: the root or the folder may be another user's (owned by another user, or
        writable by the group or others and not tightenable).
    """
    root = os.environ.get("SB3_TWINNING_CACHE_DIR") or os.path.join(Path.home(), ".cache", "sb3_twinning")
    path = Path(root) / kind
    if not _usable(path):
        path = _private_folder(root, tempfile.gettempdir()) / kind
        path.mkdir(mode=0o700, exist_ok=True)
    check_trusted(path.parent)
    check_trusted(path)
    return path


def _make_folders(folder: Path) -> None:
    """Create ``folder`` and each missing folder above it with mode 0o700 (``mkdir(parents=True)`` gives the
    levels above the last the umask's mode, e.g. 0o775, and whoever can write there can rename the rest).

    :param folder: the folder to create.
    :raises OSError: a level cannot be created (or is a file).
    """
    missing: list[Path] = []
    for level in (folder, *folder.parents):
        if level.is_dir():
            break
        missing.append(level)
    for level in reversed(missing):
        level.mkdir(mode=0o700, exist_ok=True)


def _usable(folder: Path) -> bool:
    """Create ``folder`` (:func:`_make_folders`) if missing; whether this process can write to it.

    :param folder: a cache folder.
    """
    try:
        _make_folders(folder)
    except OSError:
        return False
    return os.access(folder, os.W_OK | os.X_OK)


@functools.cache
def _private_folder(unusable: str, tempdir: str) -> Path:
    """A folder of the temporary directory only this user can use, with a warning (once per arguments):
    ``<tempdir>/sb3_twinning-<uid>`` if it is (or can be made) a folder, not a link, of this user without
    access for the group or others, else a new ``tempfile.mkdtemp`` folder (someone else made that name).

    :param unusable: the cache root that cannot be used (named in the warning).
    :param tempdir: the temporary directory (``tempfile.gettempdir()``).
    """
    path = Path(tempdir) / f"sb3_twinning-{os.geteuid()}" if _POSIX else None
    if path is None or not _is_private(path):
        path = Path(tempfile.mkdtemp(prefix="sb3_twinning-", dir=tempdir))
    warnings.warn(
        f"sb3_twinning: the cache folder {unusable} cannot be created or written, so the kernels are "
        f"compiled (and the offline weights calibrated) in the private temporary folder {path}, and again "
        "whenever it is cleaned; set SB3_TWINNING_CACHE_DIR to a folder of yours to keep them.",
        stacklevel=3,
    )
    return path


def _is_private(path: Path) -> bool:
    """Whether ``path``, created (mode 0o700) if missing, is a folder, not a link, of this user without
    access for the group or others.

    :param path: a name in the temporary directory.
    """
    try:
        path.mkdir(mode=0o700)
    except FileExistsError:  # a folder, a file or a link someone made
        pass
    info = path.lstat()
    return stat.S_ISDIR(info.st_mode) and info.st_uid == os.geteuid() and not info.st_mode & 0o077


def _distrust(info: os.stat_result, forbidden: int) -> str | None:
    """Why a folder or file may hold another user's code, or None.

    :param info: its ``stat``.
    :param forbidden: the write bits (:data:`_WRITE_BY_OTHERS` or some of them) it must not have.
    """
    if info.st_uid != os.geteuid():
        return f"is owned by uid {info.st_uid}, not by you (uid {os.geteuid()})"
    writers = [
        who
        for bit, who in ((stat.S_IWGRP, "the group"), (stat.S_IWOTH, "others"))
        if info.st_mode & forbidden & bit
    ]
    if writers:
        return f"is writable by {' and '.join(writers)} (mode {stat.S_IMODE(info.st_mode):#o})"
    return None


def _tighten(path: Path, info: os.stat_result, forbidden: int) -> str | None:
    """Why ``path`` may hold another user's code (:func:`_distrust`), or None; a folder or file of yours with
    forbidden write bits (earlier versions, Python and numba made them with the umask's mode, 0o775 under
    umask 002) loses them first (``chmod go-w`` of those bits, the others kept) and is then trusted.

    :param path: the folder or file (a file: a regular file in a folder no one else can write).
    :param info: its ``stat`` (a file's ``lstat``).
    :param forbidden: the write bits it must not have.
    """
    problem = _distrust(info, forbidden)
    if problem is None or info.st_uid != os.geteuid():
        return problem
    try:
        os.chmod(path, stat.S_IMODE(info.st_mode) & ~forbidden)
    except FileNotFoundError:  # a writer's temporary file, gone meanwhile
        return None
    except OSError as exc:
        return f"{problem} and cannot be tightened (chmod go-w: {exc.strerror or exc})"
    return None


def _refuse(path: Path, problem: str | None) -> None:
    """Raise :class:`PermissionError` for ``path`` if there is a ``problem`` (:func:`_distrust`).

    :param path: the folder or file.
    :param problem: why it may hold another user's code, or None.
    """
    if problem is not None:
        raise PermissionError(
            f"{path} {problem}: sb3_twinning reads its disk cache (generated kernels, numba's pickled cache, "
            "offline weights) only from files no other user can write; remove it, or make it yours and not "
            "writable by the group or others (chown, chmod go-w), or set SB3_TWINNING_CACHE_DIR to a folder "
            "of yours"
        )


def check_trusted(folder: Path, files: Iterable[Path] = ()) -> None:
    """Refuse ``folder`` and ``files`` of it unless no other user can have written them: the folder is this
    user's and not writable by the group or others; each file is a regular file, this user's, and not
    writable by the group or others where the folder lets them reach its files (search permission). Those
    write bits of a folder or file of this user are removed (:func:`_tighten`), the folder's first; only
    another user's folder or file, or one that cannot be tightened, is refused. On POSIX only (elsewhere
    there are no owners and modes to check).

    :param folder: an existing folder.
    :param files: files of it (one that vanished meanwhile, a writer's temporary file, is skipped).
    :raises PermissionError: naming the first folder or file that fails, why, and how to fix it.
    """
    if not _POSIX:
        return
    info = folder.stat()
    _refuse(folder, _tighten(folder, info, _WRITE_BY_OTHERS))
    forbidden = (info.st_mode & _SEARCH_BY_OTHERS) << 1  # g+x -> g+w, o+x -> o+w
    for path in files:
        try:
            file_info = path.lstat()
        except FileNotFoundError:
            continue
        regular = stat.S_ISREG(file_info.st_mode)
        _refuse(path, _tighten(path, file_info, forbidden) if regular else "is not a regular file")


def _module_folders(path: Path) -> list[Path]:
    """The existing folders module file ``path``, its bytecode and its numba cache are read from: its own,
    its ``__pycache__`` (made here with mode 0o700, before Python or numba make it with the umask's mode),
    ``PYTHONPYCACHEPREFIX``'s and, with ``NUMBA_CACHE_DIR``, that folder and numba's sub-folders for it.

    :param path: a module file of :func:`cache_dir`.
    """
    from numba.core import config

    pycache = path.parent / "__pycache__"
    pycache.mkdir(mode=0o700, exist_ok=True)
    folders = [path.parent, pycache, Path(importlib.util.cache_from_source(str(path))).parent]
    if config.CACHE_DIR:
        numba_root = Path(config.CACHE_DIR)
        folders += [numba_root, *numba_root.glob(f"{path.parent.name}_*")]
    return [folder for folder in dict.fromkeys(folders) if folder.is_dir()]


def check_module(path: Path) -> None:
    """Refuse to import generated module ``path`` unless it and the files its bytecode and numba cache
    (pickles: loading them runs code) may be read from are trusted (:func:`check_trusted`): every
    ``<module name>.*`` file of :func:`_module_folders`.

    :param path: a module file of :func:`cache_dir`.
    :raises PermissionError: naming the folder or file that may be another user's.
    """
    for folder in _module_folders(path):
        check_trusted(folder, folder.glob(f"{path.stem}.*"))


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
