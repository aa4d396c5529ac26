"""Every file ``sb3_twinning.experiments`` writes goes through ``sb3_twinning.common.atomic``."""

from __future__ import annotations

import ast
import threading
from pathlib import Path

import numpy as np

import sb3_twinning.envs.fwmav.default_twin as default_twin
from sb3_twinning.common.twin import OptimizationReport
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.experiments import paper

EXPERIMENTS = Path(paper.__file__).parent


def direct_writes(source: str) -> list[str]:
    """Calls in ``source`` that write a file without the atomic writer (whose handle is named ``handle``)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Constant) and node.value == ".tmp":
            found.append(f"line {node.lineno}: a fixed temporary name")
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
        owner = getattr(func.value, "id", "") if isinstance(func, ast.Attribute) else ""
        first = node.args[0] if node.args else None
        to_handle = isinstance(first, ast.Name) and first.id == "handle"
        mode = node.args[1] if name == "open" and len(node.args) > 1 else None
        mode = next((k.value for k in node.keywords if k.arg == "mode"), mode)
        writes_mode = isinstance(mode, ast.Constant) and any(c in str(mode.value) for c in "wax+")
        if (
            name in ("write_text", "write_bytes")
            or owner == "shutil"
            or (name == "open" and writes_mode)
            or (name == "savefig" and not to_handle)
            or (owner == "np" and name.startswith("save") and not to_handle)
        ):
            found.append(f"line {node.lineno}: {ast.unparse(node)[:80]}")
    return found


def test_no_module_writes_a_file_directly():
    offenders = {
        path.name: found
        for path in sorted(EXPERIMENTS.glob("*.py"))
        if (found := direct_writes(path.read_text()))
    }
    assert offenders == {}


def test_the_check_sees_direct_writes():
    source = (
        "p.write_text('x')\nshutil.copyfile(a, b)\nopen(p, 'w')\nfig.savefig(path)\n"
        "np.savez(path, x=1)\np.with_suffix('.tmp')\nfig.savefig(handle)\nopen(p)\n"
    )
    assert len(direct_writes(source)) == 6


def test_concurrent_offline_cache_writers_do_not_collide(tmp_path, monkeypatch):
    """Two runs that find no cached offline twin calibrate at the same time and both write the cache."""
    monkeypatch.setenv("SB3_TWINNING_CACHE_DIR", str(tmp_path))
    weights = FWMAVTwin(default_twin.DEFAULT_MODEL_SET, seed=1).get_weights()
    calibrated = threading.Barrier(2, timeout=10)

    def fake_calibration(twin, data, n_iter, progress):
        calibrated.wait()  # both are past the cache lookup
        twin.set_weights(weights)
        return OptimizationReport(np.zeros(1))

    monkeypatch.setattr(default_twin, "calibrate", fake_calibration)
    monkeypatch.setattr(default_twin, "generate_database", lambda n, seed, config: None)
    errors: list[BaseException] = []
    results: list[tuple[float, ...]] = []

    def write() -> None:
        try:
            results.append(
                default_twin.offline_weights.__wrapped__(FWMAVConfig(), default_twin.DEFAULT_MODEL_SET)
            )
        except BaseException as exc:  # collected: an exception in a thread does not fail the test
            errors.append(exc)

    cache = default_twin.offline_cache_path(FWMAVConfig())
    for _ in range(10):
        cache.unlink(missing_ok=True)
        threads = [threading.Thread(target=write) for _ in range(2)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert errors == []
        assert default_twin._read_cached(cache, weights.size) == tuple(weights)
    assert sorted(p.name for p in cache.parent.iterdir()) == [cache.name]  # no temporary file left
