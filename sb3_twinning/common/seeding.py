"""The random streams an RT model derives from its seed (apart from SB3's own global seeding).

The random twin start and the GP bootstrap sequences come from two independent generators spawned from
the model's seed, so that the model-free baseline built with the same seed
(:func:`~sb3_twinning.common.baseline.make_baseline`) plays the very same bootstrap episodes.
"""

from __future__ import annotations

import numpy as np


def rt_rngs(seed: int | None) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent generators for the random twin start and the bootstrap sequences, derived from ``seed``.

    :param seed: the model's seed.
    """
    twin_seq, bootstrap_seq = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(twin_seq), np.random.default_rng(bootstrap_seq)


def starts_rng(seed: int | None) -> np.random.Generator:
    """The generator an RT model with ``seed`` draws the replay-buffer start states of its model-based options
    from (:mod:`sb3_twinning.common.model_based`), independent of the two of :func:`rt_rngs`.

    :param seed: the model's seed.
    """
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[2])


def guard_rng(seed: int | None) -> np.random.Generator:
    """The generator an RT model with ``seed`` draws the start states of its model-based guard from
    (``ModelBasedConfig.guard``), independent of :func:`starts_rng`.

    :param seed: the model's seed.
    """
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(4)[3])


def bootstrap_rng(seed: int | None) -> np.random.Generator:
    """The generator an RT model with ``seed`` draws its bootstrap sequences from (shared with the baseline).

    :param seed: the model's seed.
    """
    return rt_rngs(seed)[1]
