"""Default digital twin of ``FWMAV-v0``: the M3 polynomial surrogate built from the env's own config.

``FWMAVEnv.default_twin`` (the :class:`~sb3_twinning.common.twin_start.DefaultTwinProvider` method RT asks)
calls :func:`default_twin`. Starts:

- near-zero random weights (``FWMAVTwin``'s default, N(0, 1e-3²), seeded by the model's seed) —
  paper case 2, online twinning from scratch; ``"as_given"`` and ``"random"`` are applied to it by RT;
- ``"offline"``: calibrated from zero weights on the open-loop GP trajectory database of the same config
  (paper §5.1: 100 trajectories, seed 0) with :func:`sb3_twinning.twins.calibration.calibrate`
  (:data:`OFFLINE_ITERATIONS` ADAM iterations, decaying rate), fresh ADAM moments afterwards — paper
  case 1 (on 80 fresh GP trajectories ρ x/z/θ ≈ 0.999/0.997/0.983). The calibration (≈ 20 s, with a
  progress bar) runs once per machine: its weights are cached on disk (:func:`offline_cache_path`, keyed
  by everything they depend on) and in the process;
- ``"offline_nominal"``: the ``"offline"`` twin of the *nominal* drone (``FWMAVConfig()``: its weights and
  feature scaling) on whatever drone this env is — paper case 3, a twin that does not know the bias;
- a twin file written by :func:`sb3_twinning.envs.fwmav.twin_io.save_twin` (``*.json``): its content is
  embedded in the factory, so a saved model does not depend on the file later.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.util
import json
import math
from collections.abc import Callable
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from sb3_twinning.common.atomic import atomic_write_text
from sb3_twinning.common.twin import DigitalTwin
from sb3_twinning.envs.fwmav.closure import get_model
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.database import generate_database
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.envs.fwmav.twin_io import read_twin_file, twin_from_dict, twin_to_dict
from sb3_twinning.twins.calibration import calibrate
from sb3_twinning.twins.codegen import cache_dir

#: The paper's closure model set (Table 1: 39 parameters).
DEFAULT_MODEL_SET = "M3"
#: Trajectories and ADAM iterations of the offline calibration (case 1).
OFFLINE_TRAJECTORIES = 100
OFFLINE_ITERATIONS = 10000


#: Modules whose source text determines the offline weights (database, twin, fit), hashed into the key.
OFFLINE_SOURCES = (
    "sb3_twinning.envs.fwmav.config",
    "sb3_twinning.envs.fwmav.frames",
    "sb3_twinning.envs.fwmav.kinematics",
    "sb3_twinning.envs.fwmav.aerodynamics",
    "sb3_twinning.envs.fwmav.dynamics",
    "sb3_twinning.envs.fwmav.database",
    "sb3_twinning.envs.fwmav.closure",
    "sb3_twinning.envs.fwmav.twin",
    "sb3_twinning.envs.fwmav.default_twin",
    "sb3_twinning.common.gp_actions",
    "sb3_twinning.common.adam",
    "sb3_twinning.twins.polynomial",
    "sb3_twinning.twins.calibration",
    "sb3_twinning.twins.integrator",
    "sb3_twinning.twins.symbolic",
    "sb3_twinning.twins.codegen",
)


def _package_version() -> str:
    try:
        return version("sb3-twinning")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "source"


def offline_key(config: FWMAVConfig, model_set: str) -> str:
    """Hash of everything the offline weights depend on: the config's fields, the model set and its
    monomials, the database size and seed, the iterations, the package, numpy and sympy versions and the
    source text of :data:`OFFLINE_SOURCES`.

    :param config: drone constants.
    :param model_set: closure model set.
    """
    digest = hashlib.sha256()
    identity = (
        dataclasses.astuple(config),
        model_set,
        get_model(model_set).monomials,
        OFFLINE_TRAJECTORIES,
        OFFLINE_ITERATIONS,
        _package_version(),
        version("numpy"),
        version("sympy"),
    )
    digest.update(repr(identity).encode())
    for name in OFFLINE_SOURCES:
        digest.update(Path(importlib.util.find_spec(name).origin).read_bytes())
    return digest.hexdigest()[:20]


def offline_cache_path(config: FWMAVConfig, model_set: str = DEFAULT_MODEL_SET) -> Path:
    """The disk-cache file of the offline weights of ``config`` (``$SB3_TWINNING_CACHE_DIR/offline/``).

    :param config: drone constants.
    :param model_set: closure model set.
    """
    return cache_dir("offline") / f"{model_set}_{offline_key(config, model_set)}.json"


def _read_cached(path: Path, n_weights: int) -> tuple[float, ...] | None:
    """The cached weights, or None if the file is missing or not a valid cache entry (then recomputed)."""
    try:
        weights = json.loads(path.read_text())["weights"]
        values = tuple(float(w) for w in weights)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return values if len(values) == n_weights and all(math.isfinite(v) for v in values) else None


@functools.lru_cache(maxsize=4)
def offline_weights(config: FWMAVConfig, model_set: str = DEFAULT_MODEL_SET) -> tuple[float, ...]:
    """w_p fitted offline (eq. 10, ADAM) on the GP trajectory database of ``config``; cached on disk and
    per process (a corrupt or foreign cache file is ignored and rewritten).

    :param config: drone constants (the database is simulated with them).
    :param model_set: closure model set.
    """
    path = offline_cache_path(config, model_set)
    cached = _read_cached(path, get_model(model_set).n_weights)
    if cached is not None:
        return cached
    twin = FWMAVTwin(model_set, config, weights=None, init_scale=0.0)
    data = generate_database(OFFLINE_TRAJECTORIES, seed=0, config=config)
    report = calibrate(twin, data, n_iter=OFFLINE_ITERATIONS, progress=True)
    if report.diverged:
        raise ValueError(f"the offline calibration of {model_set} diverged")
    weights = tuple(float(w) for w in twin.get_weights())
    atomic_write_text(path, json.dumps({"model": model_set, "key": path.stem, "weights": list(weights)}))
    return weights


def nominal_offline_twin() -> dict:
    """The :func:`~sb3_twinning.envs.fwmav.twin_io.twin_to_dict` description of the ``"offline"`` M3 twin of
    the nominal drone (``FWMAVConfig()``), the twin file of ``twin_start="offline_nominal"``."""
    nominal = FWMAVConfig()
    twin = FWMAVTwin(
        DEFAULT_MODEL_SET, nominal, weights=np.array(offline_weights(nominal, DEFAULT_MODEL_SET))
    )
    return twin_to_dict(twin)


def default_twin(
    config: FWMAVConfig, start: str | Path, seed: int | None, **twin_kwargs: object
) -> tuple[DigitalTwin, Callable[[], DigitalTwin], bool]:
    """The M3 twin of ``config``, a picklable factory of it, and whether ``start`` was applied here.

    :param config: the drone's constants.
    :param start: ``twin_start``: ``"offline"``, ``"offline_nominal"`` and ``*.json`` twin files are applied
        here (module docstring), the rest by RT.
    :param seed: seed of the near-zero initial weights.
    :param twin_kwargs: further :class:`~sb3_twinning.envs.fwmav.twin.FWMAVTwin` options (``init_scale``,
        ``lr``, ``policy_lr``, ``alpha_p``, ``substeps``, ...).
    """
    if start == "offline_nominal":
        factory = functools.partial(twin_from_dict, nominal_offline_twin(), config, **twin_kwargs)
        return factory(), factory, True
    if isinstance(start, (str, Path)) and Path(start).suffix == ".json":
        factory = functools.partial(twin_from_dict, read_twin_file(start), config, **twin_kwargs)
        return factory(), factory, True
    factory = functools.partial(FWMAVTwin, DEFAULT_MODEL_SET, config, seed=seed, **twin_kwargs)
    twin = factory()
    if start == "offline":
        twin.set_weights(np.array(offline_weights(config, DEFAULT_MODEL_SET)))
        return twin, factory, True
    return twin, factory, False
