"""Default digital twin of ``FWMAV-v0``: the M3 polynomial surrogate built from the env's own config.

The only drone-specific glue of RTDDPG, imported lazily when no ``twin`` is passed. Three starts:

- near-zero random weights (``PolynomialTwin``'s default, N(0, 1e-3²), seeded by the model's seed) —
  paper case 2, online twinning from scratch;
- ``"offline"``: calibrated from zero weights on the open-loop GP trajectory database of the same config
  (paper §5.1: 100 trajectories, seed 0) with :func:`sb3_twinning.twin.calibration.calibrate`
  (:data:`OFFLINE_ITERATIONS` ADAM iterations, decaying rate), fresh ADAM moments afterwards — paper
  case 1 (≈ 20 s once per process, cached; on 80 fresh GP trajectories ρ x/z/θ ≈ 0.999/0.997/0.983);
- a twin file written by :func:`sb3_twinning.twin.io.save_twin` (``*.json``).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from sb3_twinning.envs.config import FWMAVConfig
from sb3_twinning.twin.base import DigitalTwin

#: The paper's closure model set (Table 1: 39 parameters).
DEFAULT_MODEL_SET = "M3"
#: Trajectories and ADAM iterations of the offline calibration (case 1).
OFFLINE_TRAJECTORIES = 100
OFFLINE_ITERATIONS = 10000


def fwmav_config(env: VecEnv) -> FWMAVConfig | None:
    """The ``FWMAVConfig`` of the wrapped env, or None if it is not ``FWMAV-v0``.

    :param env: the training VecEnv.
    """
    from sb3_twinning.envs.fwmav import FWMAVEnv

    unwrapped = env.get_attr("unwrapped")[0]
    return unwrapped.config if isinstance(unwrapped, FWMAVEnv) else None


@functools.lru_cache(maxsize=4)
def offline_weights(config: FWMAVConfig, model_set: str = DEFAULT_MODEL_SET) -> tuple[float, ...]:
    """w_p fitted offline (eq. 10, ADAM) on the GP trajectory database of ``config``; cached per process.

    :param config: drone constants (the database is simulated with them).
    :param model_set: closure model set.
    """
    from sb3_twinning.envs.database import generate_database
    from sb3_twinning.twin.calibration import calibrate
    from sb3_twinning.twin.surrogate import PolynomialTwin

    twin = PolynomialTwin(model_set, config, weights=None, init_scale=0.0)
    data = generate_database(OFFLINE_TRAJECTORIES, seed=0, config=config)
    report = calibrate(twin, data, n_iter=OFFLINE_ITERATIONS)
    if report.diverged:
        raise ValueError(f"the offline calibration of {model_set} diverged")
    return tuple(twin.get_weights())


def offline_start_weights(env: VecEnv) -> np.ndarray:
    """The offline-calibrated M3 weights for the config of the wrapped ``FWMAV-v0``.

    :param env: the training VecEnv.
    """
    return np.array(offline_weights(_require_config(env), DEFAULT_MODEL_SET))


def _require_config(env: VecEnv) -> FWMAVConfig:
    config = fwmav_config(env)
    if config is None:
        raise ValueError(
            f"no default twin for {type(env.get_attr('unwrapped')[0]).__name__}: pass twin=<DigitalTwin or "
            "factory> to RTDDPG (the default M3 twin and its offline calibration only exist for FWMAV-v0)"
        )
    return config


def default_twin_factory(env: VecEnv, start: str | Path, seed: int | None) -> Callable[[], DigitalTwin]:
    """A picklable factory of the M3 ``PolynomialTwin`` for the (wrapped) ``FWMAV-v0``.

    :param env: the training VecEnv; must wrap ``FWMAVEnv``, otherwise pass ``twin=`` to RTDDPG.
    :param start: a ``*.json`` twin file, or anything else for the seeded near-zero M3 (RTDDPG then applies
        ``"random"``/``"offline"`` starts to it; the factory itself stays cheap, so ``load`` is fast).
    :param seed: seed of the near-zero initial weights.
    """
    from sb3_twinning.twin.io import twin_from_dict
    from sb3_twinning.twin.surrogate import PolynomialTwin

    config = _require_config(env)
    if isinstance(start, (str, Path)) and Path(start).suffix == ".json":
        # the file's content goes into the factory, so a saved model does not depend on the file later
        return functools.partial(twin_from_dict, json.loads(Path(start).read_text()), config)
    return functools.partial(PolynomialTwin, DEFAULT_MODEL_SET, config, seed=seed)
