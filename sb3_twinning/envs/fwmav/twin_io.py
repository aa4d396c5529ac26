"""Save and load fitted twin weights as plain JSON (so case 1 of the paper can start from an offline M3).

File format ``sb3_twinning.twin/polynomial`` version 1 (the name predates the package layout and is kept so
that files written by 0.1 load), one JSON object:

- ``format``: ``"sb3_twinning.twin/polynomial"``, ``version``: 1
- ``model``: model-set name (``"M3"``), ``variables``: the closure variables ``[A_phi, beta, A_off, u, w, q]``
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

from sb3_twinning.envs.fwmav.closure import OUTPUTS, VARIABLES, FeatureScaling, drone_model
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.twin import FWMAVTwin

FORMAT = "sb3_twinning.twin/polynomial"
VERSION = 1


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
    Path(path).write_text(json.dumps(twin_to_dict(twin), indent=1))


def twin_from_dict(data: dict, config: FWMAVConfig | None = None, **kwargs: object) -> FWMAVTwin:
    """Rebuild a twin from :func:`twin_to_dict` output.

    :param data: the decoded JSON object.
    :param config: drone constants of the new twin (default FWMAVConfig()).
    :param kwargs: further :class:`FWMAVTwin` keyword arguments (e.g. ``lr``).
    """
    if data.get("format") != FORMAT or data.get("version") != VERSION:
        raise ValueError(
            f"not a twin file: format {data.get('format')!r} version {data.get('version')!r}, "
            f"expected {FORMAT!r} version {VERSION}"
        )
    if list(data["variables"]) != list(VARIABLES):
        raise ValueError(
            f"twin file uses variables {data['variables']}, this version knows {list(VARIABLES)}"
        )
    model = drone_model(str(data["model"]), tuple(tuple(int(p) for p in m) for m in data["monomials"]))
    if list(model.feature_names) != list(data["features"]):
        raise ValueError(f"feature names {data['features']} do not match the monomials {model.feature_names}")
    weights = np.asarray(data["weights"], dtype=np.float64)
    if weights.shape != (len(OUTPUTS), model.n_features):
        raise ValueError(f"weights must be {len(OUTPUTS)} x {model.n_features}, got {weights.shape}")
    scaling = FeatureScaling(**{k: tuple(v) for k, v in data["scaling"].items()})
    options = {"substeps": int(data["substeps"]), "alpha_p": float(data["alpha_p"]), **kwargs}
    return FWMAVTwin(model, config, weights=weights.ravel(), scaling=scaling, **options)


def load_twin(path: str | Path, config: FWMAVConfig | None = None, **kwargs: object) -> FWMAVTwin:
    """Read a file written by :func:`save_twin`.

    :param path: source file.
    :param config: drone constants of the new twin (default FWMAVConfig()).
    :param kwargs: further :class:`FWMAVTwin` keyword arguments.
    """
    return twin_from_dict(json.loads(Path(path).read_text()), config, **kwargs)
