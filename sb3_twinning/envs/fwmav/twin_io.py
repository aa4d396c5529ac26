"""Save and load fitted twin weights as plain JSON (so case 1 of the paper can start from an offline M3).

File format ``sb3_twinning/fwmav-twin`` version 1, one JSON object:

- ``format``: ``"sb3_twinning/fwmav-twin"``, ``version``: 1
- ``model``: model-set name, one of M1–M5 (a file is data: the name and monomials must be a known model
  set, nothing from the file reaches generated code), ``variables``: the closure variables ``[A_phi, beta, A_off, u, w, q]``
- ``features``: feature names, ``monomials``: their exponent lists over ``variables``
- ``outputs``: ``["udot", "wdot", "qdot"]``, the rows of ``weights``
- ``weights``: 3 × n_features nested list, W_ij of ḡ1_i = o_i Σ_j W_ij φ_j(â, v̂) (eq. 25)
- ``scaling``: ``{"action": a_ref, "velocity": [U, U, Q], "output": o}`` (SI units, rad)
- ``substeps``, ``alpha_p``: the integrator and regularisation the weights were fitted with
- ``gravity``, ``dt``: the drone constants of the fit (informative; loading takes a config)

Every entry that is read is checked (:func:`check_twin_dict`: ``version`` and ``substeps`` integers, not
bools or 2.9; numbers finite; the weights a table of numbers): a bad file is one ValueError naming it, the
entry, its value and what is allowed (:func:`read_twin_file`, which ``twin_start="*.json"`` uses too).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sb3_twinning.common.atomic import atomic_write_text
from sb3_twinning.common.validation import is_integer, is_real, real_array
from sb3_twinning.envs.fwmav.closure import MODEL_SETS, OUTPUTS, VARIABLES, FeatureScaling, get_model
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.twin import FWMAVTwin

FORMAT = "sb3_twinning/fwmav-twin"
VERSION = 1
#: Entries every twin file must have.
REQUIRED_KEYS = (
    "format",
    "version",
    "model",
    "variables",
    "features",
    "monomials",
    "weights",
    "scaling",
    "substeps",
    "alpha_p",
)
#: Entries of ``scaling``.
SCALES = ("action", "velocity", "output")


def twin_to_dict(twin: FWMAVTwin) -> dict:
    """The JSON-ready description of ``twin`` (see the module docstring).

    :param twin: the twin to describe.
    """
    return {
        "format": FORMAT,
        "version": VERSION,
        "model": twin.model.name,
        "variables": list(VARIABLES),
        "features": list(twin.model.feature_names),
        "monomials": [list(m) for m in twin.model.monomials],
        "outputs": list(OUTPUTS),
        "weights": twin.get_weights().reshape(len(OUTPUTS), -1).tolist(),
        "scaling": {
            "action": list(twin.scaling.action),
            "velocity": list(twin.scaling.velocity),
            "output": list(twin.scaling.output),
        },
        "substeps": twin.substeps,
        "alpha_p": twin.alpha_p,
        "gravity": twin.config.gravity,
        "dt": twin.config.dt,
    }


def save_twin(twin: FWMAVTwin, path: str | Path) -> None:
    """Write ``twin``'s weights and structure to a JSON file.

    :param twin: the twin to save.
    :param path: destination (conventionally ``*.json``).
    """
    atomic_write_text(path, json.dumps(twin_to_dict(twin), indent=1))


def _entry_error(key: str, value: object, allowed: str) -> ValueError:
    return ValueError(f"{key} = {value!r} is not allowed; {key} must be {allowed}")


def _check_header(data: object) -> dict:
    """``data`` if it is a JSON object of this format and version, with every required entry."""
    if not isinstance(data, dict):
        raise ValueError(f"a twin file holds one JSON object (a mapping), got a {type(data).__name__}")
    found_format, found_version = data.get("format"), data.get("version")
    if found_format != FORMAT or not is_integer(found_version) or found_version != VERSION:
        raise ValueError(
            f"not a twin file: found format {found_format!r} version {found_version!r}, expected format "
            f"{FORMAT!r} version {VERSION} (an integer)"
        )
    missing = sorted(set(REQUIRED_KEYS) - set(data))
    if missing:
        raise ValueError(f"twin file lacks the entries {missing} (required: {list(REQUIRED_KEYS)})")
    return data


def _check_structure(data: dict) -> None:
    """The variables, model set, monomials and feature names this version knows."""
    if data["variables"] != list(VARIABLES):
        raise ValueError(
            f"twin file uses variables {data['variables']!r}, this version knows {list(VARIABLES)}"
        )
    name = data["model"]
    if not isinstance(name, str) or name not in MODEL_SETS:
        raise ValueError(f"twin file names closure model {name!r}; allowed: {sorted(MODEL_SETS)}")
    model = get_model(name)
    if [list(m) for m in model.monomials] != data["monomials"]:
        raise ValueError(f"twin file's monomials are not those of model set {name} ({model.feature_names})")
    if list(model.feature_names) != data["features"]:
        raise ValueError(
            f"feature names {data['features']!r} do not match the monomials {model.feature_names}"
        )


def _check_numbers(data: dict) -> None:
    """The weights table, the feature scales, ``substeps`` and ``alpha_p``."""
    n_features = get_model(data["model"]).n_features
    weights = real_array(data["weights"], f"weights (a {len(OUTPUTS)} x {n_features} table)")
    if weights.shape != (len(OUTPUTS), n_features):
        raise ValueError(f"weights must be {len(OUTPUTS)} x {n_features}, got {weights.shape}")
    bad = np.flatnonzero(~np.isfinite(weights))
    if bad.size:
        raise ValueError(f"weights must be finite; entries {bad[:10].tolist()} (flat) are not")
    scaling = data["scaling"]
    if not isinstance(scaling, dict):
        raise _entry_error("scaling", scaling, f"a mapping with the entries {list(SCALES)}")
    missing = [key for key in SCALES if key not in scaling]
    if missing:
        raise ValueError(f"twin file's scaling lacks the entries {missing} (required: {list(SCALES)})")
    for key in SCALES:
        values = real_array(scaling[key], f"scaling.{key}")
        if values.shape != (3,) or not np.all(np.isfinite(values) & (values > 0)):
            raise _entry_error(f"scaling.{key}", scaling[key], "3 finite positive numbers")
    if not is_integer(data["substeps"]) or data["substeps"] < 1:
        raise _entry_error("substeps", data["substeps"], "an integer >= 1")
    if not is_real(data["alpha_p"]) or data["alpha_p"] < 0:
        raise _entry_error("alpha_p", data["alpha_p"], "a finite number >= 0")


def check_twin_dict(data: object) -> None:
    """ValueError naming the first entry of a decoded twin file that is not what :func:`save_twin` writes
    (module docstring): the key, the value and what is allowed.

    :param data: the decoded JSON.
    """
    checked = _check_header(data)
    _check_structure(checked)
    _check_numbers(checked)


def twin_from_dict(data: dict, config: FWMAVConfig | None = None, **kwargs: object) -> FWMAVTwin:
    """Rebuild a twin from :func:`twin_to_dict` output.

    :param data: the decoded JSON object (checked: :func:`check_twin_dict`).
    :param config: drone constants of the new twin (default FWMAVConfig()).
    :param kwargs: further :class:`FWMAVTwin` keyword arguments (e.g. ``lr``).
    """
    check_twin_dict(data)
    model = get_model(data["model"])
    weights = np.asarray(data["weights"], dtype=np.float64)
    scaling = FeatureScaling(**{k: tuple(data["scaling"][k]) for k in SCALES})
    options = {"substeps": int(data["substeps"]), "alpha_p": float(data["alpha_p"]), **kwargs}
    return FWMAVTwin(model, config, weights=weights.ravel(), scaling=scaling, **options)


def read_twin_file(path: str | Path) -> dict:
    """The checked content of a file written by :func:`save_twin` (:func:`check_twin_dict`).

    :param path: source file.
    :raises ValueError: naming the file, if it cannot be read, is not JSON (or nested too deeply to decode)
        or is not a twin file.
    """
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        reason = "its JSON is nested too deeply" if isinstance(exc, RecursionError) else str(exc)
        raise ValueError(f"cannot read a twin file from {path}: {reason}") from exc
    try:
        check_twin_dict(data)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc
    return data


def load_twin(path: str | Path, config: FWMAVConfig | None = None, **kwargs: object) -> FWMAVTwin:
    """Read a file written by :func:`save_twin`.

    :param path: source file.
    :param config: drone constants of the new twin (default FWMAVConfig()).
    :param kwargs: further :class:`FWMAVTwin` keyword arguments.
    :raises ValueError: naming the file, as :func:`read_twin_file`.
    """
    return twin_from_dict(read_twin_file(path), config, **kwargs)
