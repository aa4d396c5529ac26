"""The layout is the architecture (docs/architecture.md): imports point one way, the drone stays in its
folder, and nothing in the package executes data."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "sb3_twinning"


def _algorithm_packages() -> set[str]:
    """The packages of the RT algorithms, read from the registry (a new algorithm needs no entry here)."""
    from sb3_twinning.algorithms import ALGORITHMS

    return {e.cls.__module__.split(".")[1] for e in ALGORITHMS.values() if e.is_rt}


#: The RT algorithm packages (``rtddpg``, ``rttd3``, ...): each stands on the shared RT algorithm.
ALGORITHM_PACKAGES = _algorithm_packages()
#: Layer of a module → the layers it may import (function-local imports included).
ALLOWED: dict[str, set[str]] = {
    "common": {"common"},
    "twins": {"common", "twins"},
    "callbacks": {"common", "callbacks"},
    # the RT algorithm every RT<algo> shares; twins: the generic twin of envs without one of their own
    "rt": {"common", "callbacks", "twins", "rt"},
    **{name: {"common", "callbacks", "rt", name} for name in ALGORITHM_PACKAGES},
    "algorithms": {"common", "rt", "algorithms", *ALGORITHM_PACKAGES},  # the registry
    "envs": {"common", "twins", "envs"},
    "root": {
        "common",
        *ALGORITHM_PACKAGES,
    },  # sb3_twinning/__init__.py: exports and the FWMAV-v0 registration
    "hyperparams": {"common", "hyperparams"},  # the files and their reader (the noise registry)
    "experiments": {
        "common",
        "twins",
        "callbacks",
        "rt",
        *ALGORITHM_PACKAGES,
        "algorithms",
        "envs",
        "root",
        "hyperparams",
        "tuning",
        "zoo",
        "experiments",
    },
    "tuning": {"algorithms", "rt", "common"},  # the tuning keys and the tunable classes
    "zoo": {"root", "algorithms", "tuning", "hyperparams", "common"},
}
#: Layers allowed to import the drone (``sb3_twinning.envs``).
DRONE_USERS = {"envs", "experiments"}


def test_every_package_has_a_layer():
    layers = {p.parent.name if p.name == "__init__.py" else p.stem for p in PACKAGE.glob("*/__init__.py")}
    layers |= {p.stem for p in PACKAGE.glob("*.py") if p.name != "__init__.py"}
    assert layers <= set(ALLOWED), sorted(layers - set(ALLOWED))
    assert {"rtddpg", "rttd3"} <= ALGORITHM_PACKAGES


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> str:
    parts = module.split(".")
    if parts[0] != "sb3_twinning":
        raise ValueError(module)
    return "root" if len(parts) == 1 else parts[1]


def _imports(path: Path) -> list[tuple[int, str]]:
    """Every sb3_twinning module ``path`` imports, at any depth of the file (lazy imports too)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.lineno, node.module))
            # ``from sb3_twinning.x import y`` may import the submodule sb3_twinning.x.y
            for alias in node.names:
                candidate = f"{node.module}.{alias.name}"
                if (PACKAGE.parent / Path(*candidate.split("."))).with_suffix(".py").exists():
                    found.append((node.lineno, candidate))
        elif isinstance(node, ast.ImportFrom) and node.level:
            raise AssertionError(f"{path}:{node.lineno}: relative import (the package uses absolute ones)")
    return [
        (line, name) for line, name in found if name == "sb3_twinning" or name.startswith("sb3_twinning.")
    ]


def _graph() -> dict[str, list[tuple[int, str]]]:
    return {_module_name(p): _imports(p) for p in sorted(PACKAGE.rglob("*.py"))}


def test_every_import_points_down_the_layers():
    wrong = [
        f"{module}:{line} ({_layer(module)}) imports {target} ({_layer(target)})"
        for module, imports in _graph().items()
        for line, target in imports
        if _layer(target) != _layer(module) and _layer(target) not in ALLOWED[_layer(module)]
    ]
    assert not wrong, "\n".join(wrong)


def test_no_drone_code_outside_the_drone_folder_and_experiments():
    wrong = [
        f"{module}:{line} imports {target}"
        for module, imports in _graph().items()
        for line, target in imports
        if _layer(target) == "envs" and _layer(module) not in DRONE_USERS
    ]
    assert not wrong, "\n".join(wrong)


def test_the_module_graph_has_no_cycle():
    graph = {m: {t for _, t in imports if t != m} for m, imports in _graph().items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt) :] + [nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if nxt in graph and not state.get(nxt):
                visit(nxt)
        stack.pop()
        state[node] = 2

    for module in sorted(graph):
        if not state.get(module):
            visit(module)


def test_the_checks_see_a_wrong_import(tmp_path, monkeypatch):
    """The graph checks can fail: a core module that imports the drone is reported."""
    fake = tmp_path / "sb3_twinning"
    (fake / "common").mkdir(parents=True)
    (fake / "envs").mkdir()
    (fake / "common" / "bad.py").write_text("def f():\n    from sb3_twinning.envs import fwmav\n")
    (fake / "envs" / "__init__.py").write_text("")
    monkeypatch.setattr(__import__(__name__), "PACKAGE", fake)
    with pytest.raises(AssertionError, match="common.bad:2 imports sb3_twinning.envs"):
        test_no_drone_code_outside_the_drone_folder_and_experiments()
    with pytest.raises(AssertionError, match="common.bad:2"):
        test_every_import_points_down_the_layers()


def test_nothing_in_the_package_calls_eval_or_exec():
    calls = [
        f"{path.relative_to(PACKAGE.parent)}:{node.lineno} {node.func.id}()"
        for path in PACKAGE.rglob("*.py")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("eval", "exec")
    ]
    assert not calls, calls
