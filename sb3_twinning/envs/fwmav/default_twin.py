"""Default digital twin of ``FWMAV-v0``: the M3 polynomial surrogate built from the env's own config.

``FWMAVEnv.default_twin`` (the :class:`~sb3_twinning.common.twin_start.DefaultTwinProvider` method RT asks)
calls :func:`default_twin`. Starts:

- near-zero random weights (``FWMAVTwin``'s default, N(0, 1e-3²), seeded by the model's seed) —
  paper case 2, online twinning from scratch; ``"as_given"`` and ``"random"`` are applied to it by RT;
- ``"offline"``: calibrated from zero weights on the open-loop GP trajectory database of the same config
  (paper §5.1: 100 trajectories, seed 0) with :func:`sb3_twinning.twins.calibration.calibrate`
  (:data:`OFFLINE_ITERATIONS` ADAM iterations, decaying rate), fresh ADAM moments afterwards — paper
  case 1 (≈ 20 s once per process, cached; on 80 fresh GP trajectories ρ x/z/θ ≈ 0.999/0.997/0.983);
- a twin file written by :func:`sb3_twinning.envs.fwmav.twin_io.save_twin` (``*.json``): its content is
  embedded in the factory, so a saved model does not depend on the file later.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sb3_twinning.common.twin import DigitalTwin
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.database import generate_database
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.envs.fwmav.twin_io import twin_from_dict
from sb3_twinning.twins.calibration import calibrate

#: The paper's closure model set (Table 1: 39 parameters).
DEFAULT_MODEL_SET = "M3"
#: Trajectories and ADAM iterations of the offline calibration (case 1).
OFFLINE_TRAJECTORIES = 100
OFFLINE_ITERATIONS = 10000


@functools.lru_cache(maxsize=4)
def offline_weights(config: FWMAVConfig, model_set: str = DEFAULT_MODEL_SET) -> tuple[float, ...]:
    """w_p fitted offline (eq. 10, ADAM) on the GP trajectory database of ``config``; cached per process.

    :param config: drone constants (the database is simulated with them).
    :param model_set: closure model set.
    """
    twin = FWMAVTwin(model_set, config, weights=None, init_scale=0.0)
    data = generate_database(OFFLINE_TRAJECTORIES, seed=0, config=config)
    report = calibrate(twin, data, n_iter=OFFLINE_ITERATIONS)
    if report.diverged:
        raise ValueError(f"the offline calibration of {model_set} diverged")
    return tuple(twin.get_weights())


def default_twin(
    config: FWMAVConfig, start: str | Path, seed: int | None
) -> tuple[DigitalTwin, Callable[[], DigitalTwin], bool]:
    """The M3 twin of ``config``, a picklable factory of it, and whether ``start`` was applied here.

    :param config: the drone's constants.
    :param start: ``twin_start``: ``"offline"`` and ``*.json`` twin files are applied here, the rest by RT.
    :param seed: seed of the near-zero initial weights.
    """
    if isinstance(start, (str, Path)) and Path(start).suffix == ".json":
        factory = functools.partial(twin_from_dict, json.loads(Path(start).read_text()), config)
        return factory(), factory, True
    factory = functools.partial(FWMAVTwin, DEFAULT_MODEL_SET, config, seed=seed)
    twin = factory()
    if start == "offline":
        twin.set_weights(np.array(offline_weights(config, DEFAULT_MODEL_SET)))
        return twin, factory, True
    return twin, factory, False
