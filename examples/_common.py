"""Helpers shared by the paper-case examples: offline calibration of the twin and a summary line."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.database import generate_database
from sb3_twinning.envs.fwmav.twin import FWMAVTwin
from sb3_twinning.envs.fwmav.twin_io import save_twin
from sb3_twinning.twins.calibration import calibrate


def calibrate_offline_twin(path: Path, iterations: int, config: FWMAVConfig | None = None) -> Path:
    """Fit an M3 twin on the (unbiased) drone's 100-trajectory GP database and save it (paper §5.1; the
    same calibration as RTDDPG's ``twin_start="offline"`` with 10 000 iterations).

    :param path: destination ``.json``.
    :param iterations: ADAM iterations.
    :param config: drone constants the database is simulated with.
    """
    twin = FWMAVTwin("M3", config, init_scale=0.0)
    report = calibrate(twin, generate_database(100, seed=0, config=config), n_iter=iterations)
    print(f"offline M3 twin: J_p {report.costs[0]:.3g} -> {report.costs[-1]:.3g} in {iterations} iterations")
    path.parent.mkdir(parents=True, exist_ok=True)
    save_twin(twin, path)
    return path


def summary(name: str, model) -> np.ndarray:
    """Print and return the Monitor episode returns of a trained model.

    :param name: label.
    :param model: a trained SB3 model.
    """
    returns = np.array(model.env.envs[0].get_episode_rewards())
    print(
        f"{name:<18} first {returns[0]:8.2f}   last-10 mean {returns[-10:].mean():8.2f}   best {returns.max():8.2f}"
    )
    return returns
