"""Files are data: a twin JSON cannot inject code, bad files are refused with an error naming them, and the
offline calibration is cached on disk under a key of everything it depends on."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
import torch

from sb3_twinning.envs.fwmav import default_twin
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.envs.fwmav.twin_io import load_twin, save_twin, twin_to_dict


@pytest.fixture
def twin_file(tmp_path):
    path = tmp_path / "twin.json"
    save_twin(FWMAVTwin("M3", weights=np.full(39, 1e-3)), path)
    return path


def _rewrite(path, **changes):
    data = json.loads(path.read_text())
    data.update(changes)
    path.write_text(json.dumps(data))
    return path


def test_a_model_name_that_would_inject_code_is_refused(twin_file, tmp_path, monkeypatch):
    marker = tmp_path / "pwned"
    payload = f'M3"""\nopen({str(marker)!r}, "w").write("x")\n"""'
    monkeypatch.setenv("SB3_TWINNING_CACHE_DIR", str(tmp_path / "cache"))
    with pytest.raises(ValueError, match="closure model .* allowed: \\['M1', 'M2', 'M3', 'M4', 'M5'\\]"):
        load_twin(_rewrite(twin_file, model=payload))
    assert not marker.exists()
    assert not (tmp_path / "cache" / "kernels").exists() or not list(
        (tmp_path / "cache" / "kernels").iterdir()
    )


def test_unknown_models_and_foreign_monomials_are_refused(twin_file):
    with pytest.raises(ValueError, match="'M9'"):
        load_twin(_rewrite(twin_file, model="M9"))
    data = json.loads(twin_file.read_text())
    data["model"], data["monomials"][0] = "M3", [5, 0, 0, 0, 0, 0]
    twin_file.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="monomials are not those of model set M3"):
        load_twin(twin_file)


def test_generated_kernels_contain_no_model_strings(tmp_path, monkeypatch):
    from sb3_twinning.twins import codegen

    monkeypatch.setenv("SB3_TWINNING_CACHE_DIR", str(tmp_path))
    twin = FWMAVTwin("M1")
    source = codegen.module_source(twin.system, twin.model, twin.reward)
    assert (
        "A_phi" not in source
        and "M1" not in source
        and codegen.source_key(twin.system, twin.model, twin.reward) in source
    )


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("weights"), "lacks the entries \\['weights'\\]"),
        (lambda d: d.update(weights="abc"), "weights"),
        (lambda d: d.update(weights=[[float("nan")] * 13] * 3), "must be finite; entries \\[0"),
        (lambda d: d.update(format="something else"), "not a twin file"),
        (lambda d: d["scaling"].pop("velocity"), "scaling lacks the entries \\['velocity'\\]"),
        (lambda d: d.update(scaling=[1]), "scaling = \\[1\\] is not allowed; scaling must be a mapping"),
        (lambda d: d["scaling"].update(output=[1, 2]), "scaling.output = \\[1, 2\\] .* 3 finite positive"),
        (lambda d: d.update(substeps=2.9), "substeps = 2.9 is not allowed; substeps must be an integer >= 1"),
        (lambda d: d.update(substeps=True), "substeps = True is not allowed"),
        (lambda d: d.update(substeps=0), "substeps = 0 is not allowed"),
        (lambda d: d.update(version=True), "version True, expected .* version 1 \\(an integer\\)"),
        (
            lambda d: d.update(alpha_p="x"),
            "alpha_p = 'x' is not allowed; alpha_p must be a finite number >= 0",
        ),
        (lambda d: d.update(alpha_p=False), "alpha_p = False is not allowed"),
        (lambda d: d.update(model=["M3"]), "closure model \\['M3'\\]; allowed"),
        (lambda d: d.update(features="A_phi"), "feature names 'A_phi' do not match"),
        (lambda d: d["weights"][1].__setitem__(2, True), "weights .* must be numbers .* found True"),
        (lambda d: d["weights"][1].__setitem__(2, "0.5"), "weights .* must be numbers .* found '0.5'"),
    ],
)
def test_bad_twin_files_name_the_file_and_the_problem(twin_file, edit, message):
    data = json.loads(twin_file.read_text())
    edit(data)
    twin_file.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=message) as info:
        load_twin(twin_file)
    assert str(twin_file) in str(info.value)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (lambda good: "{bad", "cannot read a twin file from .*: Expecting property name"),
        (
            lambda good: "[" * 100_000 + "]" * 100_000,
            "cannot read a twin file from .*: its JSON is nested too deeply",
        ),
        (lambda good: "[1, 2]", "holds one JSON object \\(a mapping\\), got a list"),
        (lambda good: good.replace('"substeps": 2', '"substeps": 1e400'), "substeps = inf is not allowed"),
        (lambda good: good.replace('"velocity"', '"speed"'), "scaling lacks the entries \\['velocity'\\]"),
        (lambda good: good.replace('"version": 1', '"version": true'), "version True"),
        (lambda good: None, "cannot read a twin file from .*No such file"),
    ],
)
def test_a_bad_twin_start_file_is_one_error_naming_the_file(twin_file, tmp_path, content, message):
    """RT's twin_start path (the drone's default twin) reads the file through the same checks."""
    from sb3_twinning import RTDDPG

    text = content(twin_file.read_text())
    bad = tmp_path / "bad.json"
    if text is not None:
        bad.write_text(text)
    for load in (lambda: load_twin(bad), lambda: RTDDPG("FWMAV-v0", twin_start=str(bad), device="cpu")):
        with pytest.raises(ValueError, match=message) as info:
            load()
        assert str(bad) in str(info.value)


@pytest.mark.parametrize(
    ("name", "write", "message"),
    [
        ("w.json", lambda p: p.write_text("[1, 2]"), "an object with a 'weights' entry; found a list"),
        ("w.json", lambda p: p.write_text('{"w": 1}'), "an object with a 'weights' entry; found \\['w'\\]"),
        ("w.json", lambda p: p.write_text("{bad"), "cannot read the weights file .*Expecting"),
        ("w.json", lambda p: p.write_text("[" * 100_000 + "]" * 100_000), "nested too deeply"),
        (
            "w.json",
            lambda p: p.write_text('{"weights": [1, true, 0, 0, 0, 0]}'),
            "must be numbers.*found True",
        ),
        ("w.json", lambda p: p.write_text('{"weights": [1, "2", 0, 0, 0, 0]}'), "must be numbers.*found '2'"),
        ("w.json", lambda p: p.write_text('{"weights": [1, 2]}'), "holds 2 weights; the twin has 6"),
        (
            "w.json",
            lambda p: p.write_text('{"weights": [0, NaN, 0, 0, 0, 0]}'),
            "must be finite; entries \\[1\\]",
        ),
        (
            "w.npy",
            lambda p: np.save(p, np.array([{}], dtype=object), allow_pickle=True),
            "allow_pickle=False",
        ),
        ("w.npy", lambda p: p.write_bytes(b"not numpy at all"), "w.npy"),
        ("w.npy", lambda p: np.save(p, np.ones(6, dtype=bool)), "must be numbers.*found True"),
        ("w.npz", lambda p: np.savez(p, other=np.zeros(6)), "a 'weights' array; found \\['other'\\]"),
        ("w.npz", lambda p: p.write_bytes(b"PK not a zip"), "w.npz"),
    ],
)
def test_a_bad_weights_file_is_one_error_naming_the_file(tmp_path, name, write, message):
    """The weights-file start of any twin (here the toy twin, 6 weights)."""
    from sb3_twinning.common.envs.toy import ToyTwin
    from sb3_twinning.common.twin_start import apply_start

    path = tmp_path / name
    write(path)
    twin = ToyTwin()
    before = twin.get_weights().copy()
    with pytest.raises(ValueError, match=message) as info:
        apply_start(twin, path, np.random.default_rng(0))
    assert str(path) in str(info.value)
    np.testing.assert_array_equal(twin.get_weights(), before)


def test_a_good_weights_file_sets_the_weights(tmp_path):
    from sb3_twinning.common.envs.toy import ToyTwin
    from sb3_twinning.common.twin_start import apply_start

    for name, write in [
        ("w.json", lambda p: p.write_text(json.dumps({"weights": [[1, 2, 3], [4, 5, 6.5]]}))),
        ("w.npy", lambda p: np.save(p, np.arange(6, dtype=np.float32))),
        ("w.npz", lambda p: np.savez(p, weights=np.arange(6))),
    ]:
        write(tmp_path / name)
        twin = ToyTwin()
        apply_start(twin, tmp_path / name, np.random.default_rng(0))
        assert twin.get_weights().dtype == np.float64 and twin.get_weights().shape == (6,)


def test_a_file_that_is_not_json_is_named(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_bytes(b"\x00\xffnot json")
    with pytest.raises(ValueError, match="bad.json"):
        load_twin(bad)


def test_saved_twin_round_trips(twin_file):
    assert twin_to_dict(load_twin(twin_file)) == json.loads(twin_file.read_text())


@pytest.fixture
def small_offline(tmp_path, monkeypatch):
    """A tiny offline calibration (5 trajectories, 40 iterations) into a private cache."""
    monkeypatch.setenv("SB3_TWINNING_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(default_twin, "OFFLINE_TRAJECTORIES", 5)
    monkeypatch.setattr(default_twin, "OFFLINE_ITERATIONS", 40)
    default_twin.offline_weights.cache_clear()
    yield FWMAVConfig()
    default_twin.offline_weights.cache_clear()


def test_offline_weights_are_cached_on_disk_and_reused(small_offline, monkeypatch):
    weights = default_twin.offline_weights(small_offline)
    path = default_twin.offline_cache_path(small_offline)
    assert path.is_file() and len(weights) == 39
    default_twin.offline_weights.cache_clear()
    monkeypatch.setattr(
        default_twin, "calibrate", lambda *a, **k: pytest.fail("recalibrated despite the cache")
    )
    assert default_twin.offline_weights(small_offline) == weights


def test_the_cache_key_follows_what_the_weights_depend_on(small_offline, monkeypatch):
    base = default_twin.offline_cache_path(small_offline)
    assert default_twin.offline_cache_path(small_offline.replace(mass_scale=1.33)) != base
    assert default_twin.offline_cache_path(small_offline, "M2") != base
    monkeypatch.setattr(default_twin, "OFFLINE_ITERATIONS", 41)
    assert default_twin.offline_cache_path(small_offline) != base


def test_a_corrupt_cache_file_is_recomputed(small_offline):
    weights = default_twin.offline_weights(small_offline)
    path = default_twin.offline_cache_path(small_offline)
    path.write_text('{"weights": [1, "x"]')
    default_twin.offline_weights.cache_clear()
    assert default_twin.offline_weights(small_offline) == weights
    assert json.loads(path.read_text())["weights"] == list(weights)


def test_a_parallel_kernel_leaves_the_users_torch_threads_alone(monkeypatch):
    from sb3_twinning.envs.fwmav import database

    real = database.integrate_open_loop

    def resets_threads(*args):  # what a shared OpenMP runtime can do inside the parallel region
        torch.set_num_threads(2)
        return real(*args)

    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        database.generate_database(4)
        assert torch.get_num_threads() == 1
        monkeypatch.setattr(database, "integrate_open_loop", resets_threads)
        database.generate_database(4)
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
    assert "torch" in sys.modules
