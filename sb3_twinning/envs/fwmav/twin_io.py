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
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sb3_twinning.common.atomic import atomic_write_text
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


def twin_from_dict(data: dict, config: FWMAVConfig | None = None, **kwargs: object) -> FWMAVTwin:
    """Rebuild a twin from :func:`twin_to_dict` output.

    :param data: the decoded JSON object.
    :param config: drone constants of the new twin (default FWMAVConfig()).
    :param kwargs: further :class:`FWMAVTwin` keyword arguments (e.g. ``lr``).
    """
    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("version") != VERSION:
        found = (data.get("format"), data.get("version")) if isinstance(data, dict) else type(data).__name__
        raise ValueError(f"not a twin file: found {found!r}, expected format {FORMAT!r} version {VERSION}")
    missing = sorted(set(REQUIRED_KEYS) - set(data))
    if missing:
        raise ValueError(f"twin file lacks the entries {missing} (required: {list(REQUIRED_KEYS)})")
    if list(data["variables"]) != list(VARIABLES):
        raise ValueError(
            f"twin file uses variables {data['variables']}, this version knows {list(VARIABLES)}"
        )
    name = data["model"]
    if name not in MODEL_SETS:
        raise ValueError(f"twin file names closure model {name!r}; allowed: {sorted(MODEL_SETS)}")
    model = get_model(name)
    monomials = data["monomials"]
    if not isinstance(monomials, list) or [list(m) for m in model.monomials] != monomials:
        raise ValueError(f"twin file's monomials are not those of model set {name} ({model.feature_names})")
    if list(model.feature_names) != list(data["features"]):
        raise ValueError(f"feature names {data['features']} do not match the monomials {model.feature_names}")
    try:
        weights = np.asarray(data["weights"], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"twin file weights are not a {len(OUTPUTS)} x {model.n_features} table of numbers"
        ) from exc
    if weights.shape != (len(OUTPUTS), model.n_features):
        raise ValueError(f"weights must be {len(OUTPUTS)} x {model.n_features}, got {weights.shape}")
    scaling = FeatureScaling(**{k: tuple(data["scaling"][k]) for k in ("action", "velocity", "output")})
    options = {"substeps": int(data["substeps"]), "alpha_p": float(data["alpha_p"]), **kwargs}
    return FWMAVTwin(model, config, weights=weights.ravel(), scaling=scaling, **options)


def load_twin(path: str | Path, config: FWMAVConfig | None = None, **kwargs: object) -> FWMAVTwin:
    """Read a file written by :func:`save_twin`.

    :param path: source file.
    :param config: drone constants of the new twin (default FWMAVConfig()).
    :param kwargs: further :class:`FWMAVTwin` keyword arguments.
    """
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"cannot read a twin file from {path}: {exc}") from exc
    try:
        return twin_from_dict(data, config, **kwargs)
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: {exc}") from exc
