"""The open-loop actions of the N_e bootstrap episodes that start every RT run (Algorithm 1, before step 1).

By default the Gaussian-process sequences of paper §5.1 (:func:`~sb3_twinning.common.gp_actions.gp_action_sequences`);
any ``BootstrapFn`` may replace them. RT and the model-free baseline draw them from the same generator
(:func:`~sb3_twinning.common.seeding.bootstrap_rng`), so both fly the same first episodes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from gymnasium import spaces

from sb3_twinning.common.gp_actions import gp_action_sequences

#: ``f(rng, n, episode_length, low, high) -> (n, episode_length, action_dim)`` physical bootstrap actions.
BootstrapFn = Callable[[np.random.Generator, int, int, np.ndarray, np.ndarray], np.ndarray]


def bootstrap_sequences(
    bootstrap_actions: BootstrapFn | None,
    rng: np.random.Generator,
    n_episodes: int,
    episode_length: int,
    action_space: spaces.Box,
) -> np.ndarray:
    """The open-loop actions of the N_e bootstrap episodes, checked.

    :param bootstrap_actions: the sequence generator; None for the GP sequences.
    :param rng: the generator to draw from (:func:`~sb3_twinning.common.seeding.bootstrap_rng`).
    :param n_episodes: N_e.
    :param episode_length: N_c, actions per episode.
    :param action_space: the Box of physical actions [a_min, a_max].
    :return: finite physical actions of shape (n_episodes, episode_length, action_dim) within the bounds.
    """
    if bootstrap_actions is None:
        bootstrap_actions = gp_action_sequences
    low, high = action_space.low.astype(np.float64), action_space.high.astype(np.float64)
    shape = (n_episodes, episode_length, int(action_space.shape[0]))
    seqs = np.asarray(bootstrap_actions(rng, n_episodes, episode_length, low, high), dtype=np.float64)
    if seqs.shape != shape or not np.all(np.isfinite(seqs)) or np.any(seqs < low) or np.any(seqs > high):
        raise ValueError(
            f"bootstrap_actions must return finite actions of shape {shape} within the bounds, "
            f"got shape {seqs.shape}"
        )
    return seqs
