"""Open-loop trajectory database of ``FWMAV-v0`` under GP actions (paper §5.1)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_twinning.common.gp_actions import GP_LENGTH_SCALE, GP_STD_FRACTION, gp_action_sequences
from sb3_twinning.common.threads import preserve_torch_threads
from sb3_twinning.common.trajectories import Trajectories
from sb3_twinning.envs.fwmav.config import FWMAVConfig
from sb3_twinning.envs.fwmav.dynamics import PhysicsParams, integrate_open_loop


def generate_database(
    n_trajectories: int = 100,
    seed: int = 0,
    length_scale: float = GP_LENGTH_SCALE,
    std_fraction: float = GP_STD_FRACTION,
    config: FWMAVConfig | None = None,
    **env_kwargs: Any,
) -> Trajectories:
    """Simulate ``n_trajectories`` episodes from rest with GP actions, batched and in parallel.

    The result is identical to stepping ``FWMAV-v0`` with the same actions (the same cycle kernel).

    :param n_trajectories: number of episodes.
    :param seed: seed of the GP draw.
    :param length_scale: GP length scale in cycles.
    :param std_fraction: GP standard deviation as a fraction of each action range.
    :param config: drone constants; ``env_kwargs`` override fields of it (as for ``gym.make``).
    :param env_kwargs: :class:`FWMAVConfig` fields, e.g. ``mass_scale=1.33``.
    :return: cycle-averaged states (n, N_c + 1, 6) with s_0 = 0, and the applied actions (n, N_c, 3).
    """
    cfg = (config or FWMAVConfig()).replace(**env_kwargs)
    rng = np.random.default_rng(seed)
    actions = gp_action_sequences(
        rng,
        n_trajectories,
        cfg.n_cycles,
        np.asarray(cfg.action_low),
        np.asarray(cfg.action_high),
        length_scale=length_scale,
        std_fraction=std_fraction,
    )
    physics = PhysicsParams(cfg)
    with preserve_torch_threads():  # the parallel kernel must not change the caller's torch threads
        states, _ = integrate_open_loop(actions, physics.vector, physics.radii, physics.weights, cfg.substeps)
    return Trajectories(states, actions)
