"""Gaussian-process action sequences (paper §5.1): smooth random open-loop control inputs.

Each action channel is an independent stationary Gaussian process over the cycle index with a
squared-exponential covariance σ² exp(−(k − k')² / (2 ℓ²)); its constant mean is drawn uniformly
inside the channel's bounds, σ is a fraction of the channel's range, and samples are clipped to the
bounds. Used for the trajectory database and for RT's bootstrap episodes.
"""

from __future__ import annotations

import numpy as np

#: Default GP length scale [cycles]: a few smooth variations per 30-cycle episode. With 8 the
#: model-selection study reproduces the paper's correlations (docs/twin.md); the paper gives no value.
GP_LENGTH_SCALE = 8.0
#: Default GP standard deviation as a fraction of each action range.
GP_STD_FRACTION = 0.25


def gp_action_sequences(
    rng: np.random.Generator,
    n_sequences: int,
    n_cycles: int,
    low: np.ndarray,
    high: np.ndarray,
    length_scale: float = GP_LENGTH_SCALE,
    std_fraction: float = GP_STD_FRACTION,
) -> np.ndarray:
    """Draw clipped GP action sequences.

    :param rng: random generator (seeds the whole draw).
    :param n_sequences: number of sequences.
    :param n_cycles: length of each sequence (one action per flapping cycle).
    :param low: lower bounds a_min, shape (d,).
    :param high: upper bounds a_max, shape (d,).
    :param length_scale: ℓ, covariance length scale in cycles.
    :param std_fraction: σ as a fraction of (a_max − a_min).
    :return: actions of shape (n_sequences, n_cycles, d) within [low, high].
    """
    low = np.asarray(low, dtype=np.float64)
    high = np.asarray(high, dtype=np.float64)
    if low.shape != high.shape or low.ndim != 1 or np.any(low >= high):
        raise ValueError(f"need 1-D bounds with low < high, got low={low}, high={high}")
    if n_sequences < 1 or n_cycles < 1:
        raise ValueError(f"n_sequences and n_cycles must be >= 1, got {n_sequences}, {n_cycles}")
    if not (length_scale > 0 and std_fraction >= 0):
        raise ValueError(
            f"length_scale must be > 0 and std_fraction >= 0, got {length_scale}, {std_fraction}"
        )
    k = np.arange(n_cycles, dtype=np.float64)
    cov = np.exp(-0.5 * ((k[:, None] - k[None, :]) / length_scale) ** 2)
    chol = np.linalg.cholesky(cov + 1e-6 * np.eye(n_cycles))
    d = low.shape[0]
    means = rng.uniform(low, high, size=(n_sequences, 1, d))
    noise = np.einsum("ij,njd->nid", chol, rng.standard_normal((n_sequences, n_cycles, d)))
    return np.clip(means + std_fraction * (high - low) * noise, low, high)
