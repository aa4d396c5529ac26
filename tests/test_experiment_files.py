"""Every file ``sb3_twinning.experiments`` writes goes through ``sb3_twinning.common.atomic``."""

from __future__ import annotations

import ast
import threading
from pathlib import Path

import numpy as np

import sb3_twinning.envs.fwmav.default_twin as default_twin
import sb3_twinning.envs.fwmav.twin_io as twin_io
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.experiments import cases

EXPERIMENTS = Path(cases.__file__).parent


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


def test_concurrent_offline_twin_writers_do_not_collide(tmp_path, monkeypatch):
    weights = FWMAVTwin(default_twin.DEFAULT_MODEL_SET).get_weights()
    calibrated = threading.Barrier(2, timeout=10)
    saved = threading.Barrier(2, timeout=10)
    real_save = twin_io.save_twin

    def fake_calibration(config, model_set):
        calibrated.wait()  # both runs found no twin file and calibrate at the same time
        return weights

    def save_then_wait(twin, path):
        real_save(twin, path)
        saved.wait()  # both have written before either goes on (e.g. renames a temporary file)

    monkeypatch.setattr(default_twin, "offline_weights", fake_calibration)
    monkeypatch.setattr(twin_io, "save_twin", save_then_wait)
    errors: list[BaseException] = []

    def write() -> None:
        try:
            cases.write_offline_twin(tmp_path)
        except BaseException as exc:  # collected: an exception in a thread does not fail the test
            errors.append(exc)

    target = tmp_path / cases.OFFLINE_TWIN
    for _ in range(30):
        target.unlink(missing_ok=True)
        threads = [threading.Thread(target=write) for _ in range(2)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert errors == []
        np.testing.assert_array_equal(twin_io.load_twin(target).get_weights(), weights)
    assert sorted(p.name for p in tmp_path.iterdir()) == [cases.OFFLINE_TWIN]
